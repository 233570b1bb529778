//! The layered cornea mesh (with a scleral shell beyond the limbus where the eye has one): in-plane
//! triangulation with the cuts as constraints, extrusion into wedges between the anterior and posterior
//! surfaces, and the cuts opened by node duplication.

mod domain;
mod extrude;
mod open;
pub mod planar;
mod quality;
pub mod transfer;
pub mod vtk;
pub mod wedge;

pub use domain::{Domain, Region, ShellDomain};
pub use extrude::{MIN_LAYER_FRACTION, interface_depth, layer_fractions};
pub use planar::{CutEdge, PlanarMesh, SizeField};
pub use quality::QualityReport;
pub use wedge::ElementOrder;

use rayon::prelude::*;

use crate::cornea::Eye;
use crate::plan::{Cut, IncisionError, Plan, cuts_for};

/// Mesh resolution knob.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Resolution {
    Preview,
    Standard,
    Fine,
}

impl Resolution {
    /// In-plane size field of this resolution for quadratic wedges (`MeshOptions::size_field` scales it for
    /// linear ones).
    pub fn size_field(self) -> SizeField {
        let (far, cut, tip) = match self {
            Resolution::Preview => (0.55, 0.3, 0.15),
            Resolution::Standard => (0.4, 0.2, 0.1),
            Resolution::Fine => (0.25, 0.12, 0.06),
        };
        SizeField { far_mm: far, cut_mm: cut, tip_mm: tip, growth: 0.3 }
    }
}

/// In-plane edge lengths of linear meshes relative to the resolution's (`MeshOptions::new`).
const LINEAR_IN_PLANE: f64 = 0.77;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshOptions {
    pub resolution: Resolution,
    pub order: ElementOrder,
    /// Layers through the thickness before the incision depths are added (at least 2).
    pub base_layers: usize,
}

impl MeshOptions {
    /// The layering and in-plane density suited to the element order. Where each order's error comes from
    /// was measured (central change of 4-incision RK on the default eye, fine quadratic mesh -2.466 D):
    /// - quadratic wedges need the layers: 5 base layers give -2.444 D, 3 give -2.406 D at similar cost
    ///   per unknown;
    /// - linear wedges do not: 5, 4, 3 and 2 base layers gave -1.708, -1.709, -1.709 and -1.717 D on the
    ///   preview's in-plane mesh (before the wedges had incompatible modes), while a 0.7 times finer
    ///   in-plane mesh gave -1.94 D. So linear meshes take 2 base layers and a finer in-plane mesh, and
    ///   their factorisation is half as costly (fewer unknowns per column of the tree).
    /// - with incompatible modes (`fem::element`) a linear wedge costs about twice as much to integrate and
    ///   is much less stiff in bending: at 0.7 times, -2.161 D (18.3k unknowns); at 0.77 times, -2.079 D
    ///   (15.4k unknowns) in the time the 0.7 mesh without modes took (-1.942 D). The preview takes 0.77:
    ///   the same speed, nearer the standard result for every sample plan but the hexagonal one (README).
    pub fn new(resolution: Resolution, order: ElementOrder) -> Self {
        let base_layers = match order {
            ElementOrder::Linear => 2,
            ElementOrder::Quadratic => 5,
        };
        Self { resolution, order, base_layers }
    }

    /// The in-plane size field: the resolution's, 0.77 times finer for linear wedges (see `new`).
    pub fn size_field(&self) -> SizeField {
        let field = self.resolution.size_field();
        match self.order {
            ElementOrder::Quadratic => field,
            ElementOrder::Linear => SizeField {
                far_mm: LINEAR_IN_PLANE * field.far_mm,
                cut_mm: LINEAR_IN_PLANE * field.cut_mm,
                tip_mm: LINEAR_IN_PLANE * field.tip_mm,
                growth: field.growth,
            },
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    #[error(transparent)]
    Incision(#[from] IncisionError),
    #[error("triangulation failed: {0}")]
    Triangulation(String),
    #[error("mesh options: {0}")]
    Options(String),
    #[error(
        "the mesh has {count} inverted element(s), the first at ({x:.3}, {y:.3}) mm, depth {depth:.2}; the geometry is too distorted to mesh"
    )]
    Inverted { count: usize, x: f64, y: f64, depth: f64 },
}

/// Where a mesh node sits in the layered parametrisation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeInfo {
    /// In-plane position (mm) of the node's column.
    pub planar: [f64; 2],
    /// Depth as a fraction of the local thickness (0 anterior, 1 posterior).
    pub fraction: f64,
    /// The node this one was copied from when a cut was opened (itself otherwise).
    pub original: usize,
    /// In-plane node index (vertex or, for quadratic meshes, edge midpoint) of the column.
    pub planar_node: usize,
}

/// A face of the mesh: element and local face index (see `wedge::faces`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FaceRef {
    pub element: usize,
    pub face: usize,
}

/// The layered solid mesh with its cuts opened.
#[derive(Debug, Clone)]
pub struct Mesh {
    pub order: ElementOrder,
    pub nodes: Vec<[f64; 3]>,
    pub node_info: Vec<NodeInfo>,
    /// Connectivity, `order.nodes_per_element()` per element.
    pub elements: Vec<usize>,
    /// Layer of each element (0 at the anterior surface).
    pub element_layer: Vec<usize>,
    /// Planar triangle of each element.
    pub element_triangle: Vec<usize>,
    /// Tissue of each element.
    pub element_region: Vec<Region>,
    /// Interfaces between layers as fractions of the thickness, 0 and 1 included.
    pub layer_fractions: Vec<f64>,
    pub planar: PlanarMesh,
    pub cuts: Vec<Cut>,
    /// Faces on cut walls, both sides (each cut face of the uncut mesh appears twice).
    pub cut_faces: Vec<FaceRef>,
    /// How many nodes were added by opening the cuts.
    pub duplicated_nodes: usize,
}

impl Mesh {
    pub fn element_count(&self) -> usize {
        self.element_layer.len()
    }
    pub fn element(&self, e: usize) -> &[usize] {
        let n = self.order.nodes_per_element();
        &self.elements[e * n..(e + 1) * n]
    }
    /// Node ids of a face, corners first.
    pub fn face_nodes(&self, f: FaceRef) -> Vec<usize> {
        let el = self.element(f.element);
        wedge::faces(self.order)[f.face].iter().map(|&k| el[k]).collect()
    }
    pub fn layers(&self) -> usize {
        self.layer_fractions.len() - 1
    }
    /// Posterior surface faces (bottom faces of the deepest layer): where the IOP acts.
    pub fn posterior_faces(&self) -> Vec<FaceRef> {
        let last = self.layers() - 1;
        (0..self.element_count())
            .filter(|&e| self.element_layer[e] == last)
            .map(|element| FaceRef { element, face: wedge::FACE_BOTTOM })
            .collect()
    }
    /// Anterior surface faces (top faces of the first layer).
    pub fn anterior_faces(&self) -> Vec<FaceRef> {
        (0..self.element_count())
            .filter(|&e| self.element_layer[e] == 0)
            .map(|element| FaceRef { element, face: wedge::FACE_TOP })
            .collect()
    }
    /// The anterior node nearest the apex (the apex is a mesh vertex, so this is it).
    pub fn apex_node(&self) -> usize {
        (0..self.nodes.len())
            .filter(|&v| self.node_info[v].fraction == 0.0)
            .min_by(|&a, &b| {
                let (pa, pb) = (self.node_info[a].planar, self.node_info[b].planar);
                pa[0].hypot(pa[1]).total_cmp(&pb[0].hypot(pb[1]))
            })
            .unwrap_or(0)
    }
    /// Whether node `v` lies on the cornea (inside or on the limbus): what the optics measure.
    pub fn is_corneal(&self, v: usize) -> bool {
        let p = self.node_info[v].planar;
        p[0].hypot(p[1]) <= self.planar.radius_mm + 1e-9
    }

    /// Whether the mesh goes on past the limbus into a scleral shell.
    pub fn has_shell(&self) -> bool {
        self.planar.domain.shell.is_some()
    }

    /// Side faces on the outer edge: the limbus, or the scleral shell's far edge.
    pub fn limbal_faces(&self) -> Vec<FaceRef> {
        let mut out = Vec::new();
        for e in 0..self.element_count() {
            let t = self.planar.triangles[self.element_triangle[e]];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                if self.planar.is_boundary_edge(a, b) {
                    out.push(FaceRef { element: e, face: 2 + k });
                }
            }
        }
        out
    }
    /// Nodes on the outer edge's faces (for the boundary condition).
    pub fn limbal_nodes(&self) -> Vec<usize> {
        let mut v: Vec<usize> = self.limbal_faces().iter().flat_map(|&f| self.face_nodes(f)).collect();
        v.sort_unstable();
        v.dedup();
        v
    }
    /// Faces that belong to exactly one element.
    pub fn boundary_faces(&self) -> Vec<FaceRef> {
        open::boundary_faces(self)
    }
    /// Edges of the boundary surface not shared by exactly two boundary faces, as sorted node pairs with
    /// the number of faces that have them: empty for a watertight mesh (cut walls included).
    pub fn open_boundary_edges(&self) -> Vec<([usize; 2], usize)> {
        let mut edges: std::collections::HashMap<[usize; 2], usize> = std::collections::HashMap::new();
        for f in self.boundary_faces() {
            let nodes = self.face_nodes(f);
            // Triangles are faces 0 and 1 of a wedge; the rest are quadrilaterals. The corners come first.
            let corners = if f.face < 2 { 3 } else { 4 };
            for k in 0..corners {
                let (a, b) = (nodes[k], nodes[(k + 1) % corners]);
                *edges.entry([a.min(b), a.max(b)]).or_default() += 1;
            }
        }
        let mut open: Vec<_> = edges.into_iter().filter(|&(_, n)| n != 2).collect();
        open.sort_unstable();
        open
    }
    /// Volume (mm^3) by Gauss quadrature of the isoparametric elements.
    /// Corner (and mid-edge) coordinates of an element, on the stack: the per-element loops over the
    /// whole mesh run on every solve, where a heap allocation per element showed in profiles.
    pub fn element_coords(&self, e: usize) -> ([[f64; 3]; wedge::MAX_NODES], usize) {
        let mut coords = [[0.0; 3]; wedge::MAX_NODES];
        let nodes = self.element(e);
        for (c, &n) in coords.iter_mut().zip(nodes) {
            *c = self.nodes[n];
        }
        (coords, nodes.len())
    }

    pub fn volume(&self) -> f64 {
        let q = wedge::quadrature(self.order);
        let shapes: Vec<_> = q.iter().map(|(p, w)| (wedge::shape(self.order, *p).1, *w)).collect();
        // Element volumes in parallel, summed in element order so the total does not depend on scheduling.
        let volumes: Vec<f64> = (0..self.element_count())
            .into_par_iter()
            .map(|e| {
                let (coords, n) = self.element_coords(e);
                shapes.iter().map(|(d, w)| w * wedge::jacobian(d, &coords[..n]).1).sum::<f64>()
            })
            .collect();
        volumes.iter().sum()
    }
    pub fn quality(&self) -> QualityReport {
        quality::report(self)
    }
}

/// The scleral shell's largest in-plane edge as a multiple of the cornea's far size. The shell carries
/// membrane stress that varies slowly away from the limbus, so its elements may be large; the limit is the
/// faceting of flat-faced linear wedges on the curved wall (a uniform sphere inflates within 4.3 % of
/// Lame's solution at 5 times, 7.6 % at 8 times; quadratic wedges, curved, within 0.05 % and 0.2 %:
/// `tests/sclera.rs`). The surgical effect is insensitive to it: paired arcs at 7 mm on the preview mesh
/// give 1.894, 1.882 and 1.848 D at 3, 4 and 8 times.
pub fn shell_size_factor(order: ElementOrder) -> f64 {
    match order {
        ElementOrder::Linear => 5.0,
        ElementOrder::Quadratic => 8.0,
    }
}

/// Build the mesh of an eye with a plan's cuts opened.
pub fn build(eye: &Eye, plan: &Plan, options: &MeshOptions) -> Result<Mesh, MeshError> {
    let cuts = cuts_for(plan, eye)?;
    build_with_cuts(eye, cuts, options)
}

/// Build from already validated cuts.
pub fn build_with_cuts(eye: &Eye, cuts: Vec<Cut>, options: &MeshOptions) -> Result<Mesh, MeshError> {
    if options.base_layers < 2 || options.base_layers > 40 {
        return Err(MeshError::Options(format!("base_layers {} must lie in 2..=40", options.base_layers)));
    }
    let size = options.size_field();
    // A shell the patient file, the panel or a study would have refused is refused here too, by its field,
    // before it makes a mesh of nonsense (an arcsine past 1, a far edge inside the limbal zone).
    if eye.boundary == crate::cornea::Boundary::Sclera {
        eye.sclera
            .check(eye.limbus_radius_mm())
            .map_err(|(field, why)| MeshError::Options(format!("{field}: {why}")))?;
    }
    let domain = match eye.shell() {
        None => Domain::disk(eye.limbus_radius_mm()),
        Some(g) => Domain {
            limbus_mm: eye.limbus_radius_mm(),
            shell: Some(ShellDomain {
                zone_mm: g.zone_radius_mm(),
                outer_mm: g.outer_radius_mm(),
                max_size_mm: shell_size_factor(options.order) * size.far_mm,
            }),
        },
    };
    let planar = planar::triangulate(&domain, &cuts, &size)?;
    let mut mesh = extrude::extrude(eye, planar, cuts, options);
    mesh.duplicated_nodes = open::open_cuts(&mut mesh);
    let inverted = quality::inverted_list(&mesh);
    if let Some(&first) = inverted.first() {
        let el = mesh.element(first);
        let info = mesh.node_info[el[0]];
        return Err(MeshError::Inverted {
            count: inverted.len(),
            x: info.planar[0],
            y: info.planar[1],
            depth: info.fraction,
        });
    }
    Ok(mesh)
}
