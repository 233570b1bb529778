//! What the GPU draws, built on the CPU from an outcome: the displaced anterior surface and cut walls with a
//! scalar per vertex, and overlay lines. No GPU types here, so scenes are testable anywhere.

use std::sync::{Arc, OnceLock};

use rayon::prelude::*;

use keratoplan_core::cornea::Surface;
use keratoplan_core::cornea::{Anterior, Reference};
use keratoplan_core::mesh::Region;
use keratoplan_core::optics::{ColourScale, DeformedSurface, DiopterStep, SurfaceQuantity};
use keratoplan_core::plan::CutPath;
use keratoplan_core::study::Outcome;

use crate::probe::Probe;

/// Which field colours the surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum View {
    /// Axial refractive change, incised minus intact (D).
    Refraction,
    /// Displacement magnitude of the incised cornea (um).
    Displacement,
    /// Axial power of the incised cornea at IOP (D).
    Axial,
    /// Tangential power of the incised cornea at IOP (D).
    Tangential,
    /// Elevation of the incised cornea at IOP above its best-fit sphere (um, fitted over 8 mm).
    Elevation,
}

impl View {
    pub fn title(self) -> &'static str {
        match self {
            View::Refraction => "Refractive change (axial)",
            View::Displacement => "Displacement magnitude",
            View::Axial => "Axial power after surgery",
            View::Tangential => "Tangential power after surgery",
            View::Elevation => "Elevation above best-fit sphere after surgery",
        }
    }
    /// The field's name in a sentence ("refractive change 0.25 D").
    pub fn quantity(self) -> &'static str {
        match self {
            View::Refraction => "refractive change",
            View::Displacement => "displacement",
            View::Axial => "axial power",
            View::Tangential => "tangential power",
            View::Elevation => "elevation",
        }
    }
    /// The optics quantity this view colours the surface with; None for the displacement, the solution's.
    pub fn quantity_shown(self) -> Option<SurfaceQuantity> {
        match self {
            View::Refraction => Some(SurfaceQuantity::RefractiveChange),
            View::Displacement => None,
            View::Axial => Some(SurfaceQuantity::AxialPower),
            View::Tangential => Some(SurfaceQuantity::TangentialPower),
            View::Elevation => Some(SurfaceQuantity::Elevation),
        }
    }

    pub fn unit(self) -> &'static str {
        match self {
            View::Displacement | View::Elevation => "um",
            _ => "D",
        }
    }
}

/// One vertex of the surface mesh.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SurfaceVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub value: f32,
    /// 0 surface, 1 cut wall.
    pub kind: f32,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LineVertex {
    pub position: [f32; 3],
    pub colour: [f32; 3],
}

/// The displacement's default exaggeration (planner, `render`, report): the default cornea's cuts gape by
/// up to about 250 um at their lips, drawn 0.5 mm at this scale; the seed's stiffer linear cornea moves a
/// fifth as much (about 50 um at most) and reads better at 15-20.
pub const DEFAULT_DISPLACEMENT_SCALE: f64 = 2.0;

/// A drawable scene in millimetres (displacements scaled), with the range of its values.
#[derive(Debug, Clone)]
pub struct Scene {
    pub vertices: Vec<SurfaceVertex>,
    pub triangles: Vec<u32>,
    pub lines: Vec<LineVertex>,
    pub view: View,
    pub displacement_scale: f64,
    /// Finite values over the central 9 mm (for choosing a scale).
    pub central_range: (f64, f64),
    pub label: String,
    pub plan_name: String,
    /// The anterior surface's change as drawn (before `aligned_to`: the geometry, not the optics), for
    /// overlays and picking that must lie on what the GPU shows (`displaced_point`).
    drawn: Drawn,
    /// Each vertex's planar point (the reference position, mm), for reading values under a point.
    pub planar: Vec<[f32; 2]>,
    /// How many of `triangles`' indices are the anterior surface's (the cut walls follow).
    surface_indices: usize,
    /// Built on the first `value_at`: most scenes (drag previews) are never probed.
    probe: OnceLock<(Probe, Vec<[u32; 3]>)>,
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

impl Scene {
    pub fn new(outcome: &Outcome, anterior: &Anterior, plan_name: &str, view: View, displacement_scale: f64) -> Self {
        let f = &outcome.fields;
        let mesh = &f.mesh;
        let u = &f.incised.displacements;
        let fit = outcome.computed_from.surface_fit_radius_mm;
        let extent = mesh.planar.radius_mm;
        let points: Vec<[f64; 2]> = f.anterior_nodes.iter().map(|&v| mesh.node_info[v].planar).collect();
        let at_anterior = |s: &[[f64; 3]]| -> Vec<[f64; 3]> { f.anterior_nodes.iter().map(|&v| s[v]).collect() };
        let intact = DeformedSurface::new(anterior.clone(), points, &at_anterior(&f.intact.displacements), fit, extent);
        // The incised surface where it is drawn (not aligned: the picture shows the eye as it moved).
        let incised = Arc::new(intact.sibling(&at_anterior(u)));
        // What is drawn, exaggerated, is the incised cornea's displacement from the measured one. From the
        // measured shape that is the solution's own; from the stress-free shape the solution is the whole
        // inflation (hundreds of micrometres, which the exaggeration would blow past the frame), and the
        // measured cornea is where the intact model lands (within 1 um), so it is the cut's: incised less
        // intact, drawn from the intact model's place.
        let (to_measured, drawn) = match outcome.computed_from.reference {
            Reference::AsMeasured => (vec![[0.0; 3]; u.len()], Drawn::FromReference(incised)),
            Reference::StressFree => {
                (f.intact.displacements.clone(), Drawn::FromIntact { incised, intact: Arc::new(intact) })
            }
        };
        let moved = |node: usize| -> [f64; 3] { std::array::from_fn(|k| u[node][k] - to_measured[node][k]) };
        let position = |node: usize| {
            let (x, m, d) = (mesh.nodes[node], to_measured[node], moved(node));
            std::array::from_fn::<f64, 3, _>(|k| x[k] + m[k] + displacement_scale * d[k])
        };
        // Each (node, kind) becomes one vertex, in first-use order; kind 1 marks cut walls.
        let mut keys: Vec<(usize, f32)> = Vec::new();
        let mut triangles = Vec::new();
        let mut index_of = std::collections::HashMap::new();
        let mut index = |node: usize, kind: f32, keys: &mut Vec<(usize, f32)>| -> u32 {
            *index_of.entry((node, kind.to_bits())).or_insert_with(|| {
                keys.push((node, kind));
                (keys.len() - 1) as u32
            })
        };
        let quadratic = mesh.order == keratoplan_core::mesh::ElementOrder::Quadratic;
        // A scleral shell's anterior faces are drawn after the cornea's and the cut walls, in a neutral
        // colour (kind 2) and outside `surface_indices`: the maps and the values under the pointer are the
        // cornea's.
        let mut shell_faces = Vec::new();
        // A 6-node triangle (corners 0-2, mids 3-5 on edges 0-1, 1-2, 2-0) is drawn as four triangles.
        let face_triangles = |n: &[usize]| -> Vec<[usize; 3]> {
            if quadratic {
                vec![[n[0], n[3], n[5]], [n[3], n[1], n[4]], [n[5], n[4], n[2]], [n[3], n[4], n[5]]]
            } else {
                vec![[n[0], n[1], n[2]]]
            }
        };
        for face in mesh.anterior_faces() {
            if mesh.element_region[face.element] != Region::Cornea {
                shell_faces.push(face);
                continue;
            }
            for t in face_triangles(&mesh.face_nodes(face)) {
                for v in t {
                    triangles.push(index(v, 0.0, &mut keys));
                }
            }
        }
        let surface_indices = triangles.len();
        for &face in &mesh.cut_faces {
            let n = mesh.face_nodes(face);
            for t in [[n[0], n[1], n[2]], [n[0], n[2], n[3]]] {
                for v in t {
                    triangles.push(index(v, 1.0, &mut keys));
                }
            }
        }
        for face in shell_faces {
            for t in face_triangles(&mesh.face_nodes(face)) {
                for v in t {
                    triangles.push(index(v, 2.0, &mut keys));
                }
            }
        }
        // The surface's values come from the optics the numbers were measured with (`Fields::surface_values`);
        // the displacement is the solution's own. Cut walls and the shell carry none.
        let on_surface: Vec<usize> = (0..keys.len()).filter(|&k| keys[k].1 < 0.5).collect();
        let surface_values: Vec<f64> = match view.quantity_shown() {
            Some(quantity) => {
                let points: Vec<[f64; 2]> = on_surface.iter().map(|&k| mesh.node_info[keys[k].0].planar).collect();
                f.surface_values(&points, quantity)
            }
            None => on_surface
                .iter()
                .map(|&k| {
                    let d = moved(keys[k].0);
                    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() * 1e3
                })
                .collect(),
        };
        let mut values = vec![0.0; keys.len()];
        for (&k, v) in on_surface.iter().zip(surface_values) {
            values[k] = v;
        }
        let mut range = (f64::INFINITY, f64::NEG_INFINITY);
        let mut vertices = Vec::with_capacity(keys.len());
        let mut planar_points = Vec::with_capacity(keys.len());
        for (&(node, kind), &value) in keys.iter().zip(&values) {
            let planar = mesh.node_info[node].planar;
            planar_points.push([planar[0] as f32, planar[1] as f32]);
            if kind < 0.5 && value.is_finite() && planar[0].hypot(planar[1]) <= 4.5 {
                range = (range.0.min(value), range.1.max(value));
            }
            let p = position(node);
            vertices.push(SurfaceVertex {
                position: [p[0] as f32, p[1] as f32, p[2] as f32],
                normal: [0.0; 3],
                value: value as f32,
                kind,
            });
        }
        // Vertex normals: area-weighted face normals, oriented out of the eye (+z side) for the surface.
        let mut normals = vec![[0.0f64; 3]; vertices.len()];
        for t in triangles.chunks(3) {
            let p: Vec<[f64; 3]> = t.iter().map(|&i| vertices[i as usize].position.map(f64::from)).collect();
            let n = cross(sub(p[1], p[0]), sub(p[2], p[0]));
            for &i in t {
                for k in 0..3 {
                    normals[i as usize][k] += n[k];
                }
            }
        }
        for (v, n) in vertices.iter_mut().zip(&normals) {
            let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-30);
            v.normal = [(n[0] / len) as f32, (n[1] / len) as f32, (n[2] / len) as f32];
        }
        let lines =
            overlay_lines(outcome, |x, y| exaggerated(anterior, displacement_scale, x, y, drawn.sag_change(x, y)));
        if !range.0.is_finite() {
            range = (0.0, 1.0);
        }
        Scene {
            vertices,
            triangles,
            lines,
            view,
            displacement_scale,
            central_range: range,
            label: outcome.computed_from.label(),
            plan_name: plan_name.to_string(),
            drawn,
            planar: planar_points,
            surface_indices,
            probe: OnceLock::new(),
        }
    }

    /// The value the scene shows over planar (x, y) mm: its surface triangle's vertex values interpolated
    /// linearly, as the GPU colours it. None off the modelled surface or where the value is not finite.
    pub fn value_at(&self, x: f64, y: f64) -> Option<f64> {
        let (probe, tris) = self.probe.get_or_init(|| {
            let tris: Vec<[u32; 3]> =
                self.triangles[..self.surface_indices].chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
            (Probe::new(&self.planar, &tris), tris)
        });
        let (t, w) = probe.locate(&self.planar, tris, [x, y])?;
        let v: f64 = (0..3).map(|k| w[k] * f64::from(self.vertices[tris[t][k] as usize].value)).sum();
        v.is_finite().then_some(v)
    }

    /// The point of the drawn (displaced, exaggerated) anterior surface over planar (x, y), where the cut
    /// outlines and meridians of `lines` lie: the measured sag plus `displacement_scale` times the drawn
    /// sag change (to first order the same surface as the displaced vertices).
    pub fn displaced_point(&self, anterior: &Anterior, x: f64, y: f64) -> [f64; 3] {
        exaggerated(anterior, self.displacement_scale, x, y, self.drawn.sag_change(x, y))
    }

    /// The sag change drawn at (x, y) (mm, before the exaggeration): the incised surface's from the
    /// measured one.
    pub fn drawn_sag_change(&self, x: f64, y: f64) -> f64 {
        self.drawn.sag_change(x, y)
    }

    /// `displaced_point` with the drawn sag change `delta_mm` at (x, y) given (a cached value).
    pub fn displaced_with(&self, anterior: &Anterior, x: f64, y: f64, delta_mm: f64) -> [f64; 3] {
        exaggerated(anterior, self.displacement_scale, x, y, delta_mm)
    }

    /// The colour scale a view is read with, from the values of the scenes shown together.
    pub fn scale_for(view: View, scenes: &[&Scene]) -> ColourScale {
        let (lo, hi) = scenes.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s.central_range.0), hi.max(s.central_range.1))
        });
        match view {
            View::Refraction => ColourScale::diverging(lo.abs().max(hi.abs()).max(0.05), "D"),
            View::Displacement => ColourScale::sequential(hi.max(1e-3), "um"),
            View::Elevation => ColourScale::diverging(lo.abs().max(hi.abs()).max(1e-3), "um"),
            View::Axial | View::Tangential => ColourScale::absolute_diopter(DiopterStep::Half),
        }
    }
}

/// Incision outlines, the optical-zone circle of the first incision that has one, and the 0-180 and 90-270
/// meridians, lying on the displaced surface.
/// What a scene's drawn surface changes from (see `Scene::new`).
#[derive(Debug, Clone)]
enum Drawn {
    /// The model's reference is the measured cornea: the incised surface's change from it.
    FromReference(Arc<DeformedSurface<Anterior>>),
    /// From the stress-free shape: the incised surface's change from the intact one, which lands on the
    /// measured cornea.
    FromIntact { incised: Arc<DeformedSurface<Anterior>>, intact: Arc<DeformedSurface<Anterior>> },
}

impl Drawn {
    fn sag_change(&self, x: f64, y: f64) -> f64 {
        match self {
            Drawn::FromReference(incised) => incised.delta_sag(x, y).s,
            Drawn::FromIntact { incised, intact } => {
                let [a, b] = intact.sag_together(incised, x, y);
                b.s - a.s
            }
        }
    }
}

/// The displaced sag over (x, y), exaggerated like the surface: its change `delta_mm` times `scale`.
fn exaggerated(anterior: &Anterior, scale: f64, x: f64, y: f64, delta_mm: f64) -> [f64; 3] {
    [x, y, -(anterior.sag(x, y).s + scale * delta_mm)]
}

/// The limbus ring's colour where a scleral shell is drawn (dark blue: apart from the cuts' near black and
/// the meridians' grey).
const LIMBUS_COLOUR: [f32; 3] = [0.1, 0.2, 0.55];

fn overlay_lines(outcome: &Outcome, point: impl Fn(f64, f64) -> [f64; 3] + Sync) -> Vec<LineVertex> {
    let mesh = &outcome.fields.mesh;
    let mut out = Vec::new();
    // Each sample is a local fit of the deformed surface (several hundred per scene, on the drag
    // preview's path): taken once per point, not once per segment end, and in parallel.
    let polyline = |pts: &[[f64; 2]], colour: [f32; 3], out: &mut Vec<LineVertex>| {
        let on_surface: Vec<[f32; 3]> = pts.par_iter().map(|p| point(p[0], p[1]).map(|c| c as f32)).collect();
        for w in on_surface.windows(2) {
            out.push(LineVertex { position: w[0], colour });
            out.push(LineVertex { position: w[1], colour });
        }
    };
    for cut in &mesh.cuts {
        polyline(&cut.path.sample(0.1), [0.05, 0.05, 0.05], &mut out);
    }
    if mesh.has_shell() {
        // The limbus, where the cornea meets the drawn sclera.
        let rl = mesh.planar.radius_mm;
        let ring: Vec<[f64; 2]> = (0..=180)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 180.0;
                [rl * a.cos(), rl * a.sin()]
            })
            .collect();
        polyline(&ring, LIMBUS_COLOUR, &mut out);
    }
    let r = mesh.planar.radius_mm * 0.98;
    // Meridians sampled densely so they follow the dome instead of cutting under it.
    let n = 120;
    let axis = |dx: f64, dy: f64| -> Vec<[f64; 2]> {
        (0..=n)
            .map(|k| {
                let t = -r + 2.0 * r * k as f64 / n as f64;
                [t * dx, t * dy]
            })
            .collect()
    };
    polyline(&axis(1.0, 0.0), [0.35, 0.35, 0.35], &mut out);
    polyline(&axis(0.0, 1.0), [0.35, 0.35, 0.35], &mut out);
    // The first cut's optical zone: an arc's radius, a polyline's nearest approach to the axis.
    let zone = mesh.cuts.first().map(|c| match &c.path {
        CutPath::Arc { radius, .. } => *radius,
        CutPath::Polyline(p) => p.iter().map(|q| q[0].hypot(q[1])).fold(f64::INFINITY, f64::min),
    });
    if let Some(rz) = zone {
        let circle: Vec<[f64; 2]> = (0..=180)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / 180.0;
                [rz * a.cos(), rz * a.sin()]
            })
            .collect();
        polyline(&circle, [1.0, 1.0, 1.0], &mut out);
    }
    out
}
