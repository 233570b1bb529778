//! The layered mesh: volume, opened cuts exactly along the incisions and down to their depth, shared tips,
//! watertight surfaces, all incision types and crossings.

use std::collections::HashMap;
use std::path::Path;

use keratoplan_core::cornea::{Anterior, AnteriorShape, Posterior};
use keratoplan_core::cornea::{Conic, Eye};
use keratoplan_core::mesh::{ElementOrder, FaceRef, Mesh, MeshOptions, Resolution, build};
use keratoplan_core::plan::{CutPath, Depth, Incision, Plan, Preset, load_plan};

fn mesh_of(eye: &Eye, plan: &Plan, order: ElementOrder) -> Mesh {
    build(eye, plan, &MeshOptions::new(Resolution::Standard, order)).unwrap_or_else(|e| panic!("{}: {e}", plan.name))
}

fn sphere_shell() -> Eye {
    let mut eye = Eye::seed_linear();
    eye.anterior = Anterior { shape: AnteriorShape::Conic(Conic::new(7.8, 0.0)), zernike: None };
    eye.posterior = Posterior::ThicknessProfile { central_mm: 0.6, peripheral_mm: 0.6 };
    eye
}

#[test]
fn volume_of_a_spherical_shell_is_exact_within_half_a_percent() {
    // Offsetting a sphere along its normal gives a concentric sphere, and the limbal face is a cone through
    // the centre: V = 2 pi / 3 (1 - cos theta) (R^3 - (R - t)^3), sin theta = r_limbus / R.
    let eye = sphere_shell();
    let (r, t) = (7.8f64, 0.6f64);
    let cos_t = (1.0 - (5.85 / r).powi(2)).sqrt();
    let exact = 2.0 * std::f64::consts::PI / 3.0 * (1.0 - cos_t) * (r.powi(3) - (r - t).powi(3));
    for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
        for plan in [Preset::Empty.plan(), Preset::Rk8.plan()] {
            let v = mesh_of(&eye, &plan, order).volume();
            let rel = (v - exact).abs() / exact;
            assert!(rel < 0.005, "{order:?} {}: volume {v} vs {exact} ({:.3} %)", plan.name, rel * 100.0);
            if order == ElementOrder::Quadratic {
                assert!(rel < 1e-4, "quadratic wedges on the curved shell: {:.4} %", rel * 100.0);
            }
        }
    }
}

/// Volume of the default eye's shell by direct quadrature of X(x, y, f) = A - f t n over the disk.
#[test]
fn volume_of_the_default_cornea_matches_direct_quadrature() {
    let eye = Eye::seed_linear();
    let x = |px: f64, py: f64, f: f64| {
        let (p, _) = eye.posterior_below(px, py);
        let a = keratoplan_core::cornea::Surface::point(&eye.anterior, px, py);
        [a[0] + f * (p[0] - a[0]), a[1] + f * (p[1] - a[1]), a[2] + f * (p[2] - a[2])]
    };
    let (nr, np, nf, h) = (120, 120, 4, 1e-5);
    let mut v = 0.0;
    for i in 0..nr {
        let r = 5.85 * (i as f64 + 0.5) / nr as f64;
        for j in 0..np {
            let phi = std::f64::consts::TAU * (j as f64 + 0.5) / np as f64;
            let (px, py) = (r * phi.cos(), r * phi.sin());
            for k in 0..nf {
                let f = (k as f64 + 0.5) / nf as f64;
                let d = |g: &dyn Fn(f64) -> [f64; 3]| {
                    let (a, b) = (g(h), g(-h));
                    [(a[0] - b[0]) / (2.0 * h), (a[1] - b[1]) / (2.0 * h), (a[2] - b[2]) / (2.0 * h)]
                };
                let jx = d(&|e| x(px + e, py, f));
                let jy = d(&|e| x(px, py + e, f));
                let jf = d(&|e| x(px, py, f + e));
                let det = jx[0] * (jy[1] * jf[2] - jy[2] * jf[1]) - jx[1] * (jy[0] * jf[2] - jy[2] * jf[0])
                    + jx[2] * (jy[0] * jf[1] - jy[1] * jf[0]);
                v += det.abs() * r * (5.85 / nr as f64) * (std::f64::consts::TAU / np as f64) / nf as f64;
            }
        }
    }
    let m = mesh_of(&eye, &Preset::Rk4.plan(), ElementOrder::Quadratic).volume();
    assert!((m - v).abs() / v < 0.005, "mesh {m} vs quadrature {v}");
}

fn is_on_path(p: [f64; 2], path: &CutPath) -> bool {
    let pts = path.sample(0.002);
    pts.windows(2).any(|w| keratoplan_core::plan::point_segment_distance(p, w[0], w[1]) < 1e-5)
}

/// The checks every opened mesh must pass.
fn check_opened(mesh: &Mesh) {
    let boundary = mesh.boundary_faces();
    let cut: std::collections::HashSet<FaceRef> = mesh.cut_faces.iter().copied().collect();
    let rl = mesh.planar.radius_mm;
    // Every boundary face is anterior, posterior, limbal or a cut wall; every cut wall is on the boundary.
    let mut cut_on_boundary = 0;
    for &f in &boundary {
        let nodes = mesh.face_nodes(f);
        let infos: Vec<_> = nodes.iter().map(|&n| mesh.node_info[n]).collect();
        let anterior = infos.iter().all(|i| i.fraction == 0.0);
        let posterior = infos.iter().all(|i| i.fraction == 1.0);
        let limbal = infos.iter().all(|i| (i.planar[0].hypot(i.planar[1]) - rl).abs() < 1e-9);
        if cut.contains(&f) {
            cut_on_boundary += 1;
        } else {
            assert!(anterior || posterior || limbal, "stray boundary face {f:?} at {:?}", infos[0]);
        }
    }
    assert_eq!(cut_on_boundary, cut.len(), "every cut wall is a boundary face");
    assert_eq!(cut.len() % 2, 0);
    // Cut walls pair up: same positions, different nodes, on a cut path, no deeper than its depth.
    let key = |f: FaceRef| {
        let mut k: Vec<usize> = mesh.face_nodes(f)[..4].iter().map(|&n| mesh.node_info[n].original).collect();
        k.sort_unstable();
        k
    };
    let mut pairs: HashMap<Vec<usize>, Vec<FaceRef>> = HashMap::new();
    for &f in &cut {
        pairs.entry(key(f)).or_default().push(f);
    }
    for (k, sides) in &pairs {
        assert_eq!(sides.len(), 2, "cut wall {k:?} has {} sides", sides.len());
        let (a, b) = (mesh.face_nodes(sides[0]), mesh.face_nodes(sides[1]));
        let mut a_sorted = a.clone();
        let mut b_sorted = b.clone();
        a_sorted.sort_unstable();
        b_sorted.sort_unstable();
        assert_ne!(a_sorted, b_sorted, "the two sides of a cut share all nodes");
        let infos: Vec<_> = a.iter().map(|&n| mesh.node_info[n]).collect();
        let owner = mesh.cuts.iter().find(|c| infos.iter().all(|i| is_on_path(i.planar, &c.path)));
        let owner = owner.unwrap_or_else(|| panic!("cut wall at {:?} lies on no incision", infos[0].planar));
        assert!(infos.iter().all(|i| i.fraction <= owner.depth_fraction + 1e-9));
    }
    // Each cut reaches exactly down to its depth.
    for c in &mesh.cuts {
        let deepest = cut
            .iter()
            .flat_map(|&f| mesh.face_nodes(f))
            .map(|n| mesh.node_info[n])
            .filter(|i| is_on_path(i.planar, &c.path))
            .map(|i| i.fraction)
            .fold(0.0f64, f64::max);
        assert!(deepest >= c.depth_fraction - 1e-9, "cut reaches {deepest}, depth {}", c.depth_fraction);
    }
    // Duplicated nodes: only on cut paths, above the bottom of the cut, never at a free tip.
    for (n, info) in mesh.node_info.iter().enumerate() {
        if info.original == n {
            continue;
        }
        let owner =
            mesh.cuts.iter().find(|c| is_on_path(info.planar, &c.path) && info.fraction < c.depth_fraction - 1e-9);
        assert!(owner.is_some(), "node {n} duplicated off the cuts at {:?} depth {}", info.planar, info.fraction);
    }
    for c in &mesh.cuts {
        for tip in c.path.ends() {
            let meets_other = mesh.cuts.iter().any(|o| !std::ptr::eq(o, c) && is_on_path(tip, &o.path));
            if meets_other {
                continue;
            }
            let copies =
                mesh.node_info.iter().filter(|i| (i.planar[0] - tip[0]).hypot(i.planar[1] - tip[1]) < 1e-9).count();
            let levels = match mesh.order {
                ElementOrder::Linear => mesh.layers() + 1,
                ElementOrder::Quadratic => 2 * mesh.layers() + 1,
            };
            assert_eq!(copies, levels, "tip {tip:?} is not shared: {copies} nodes over {levels} levels");
        }
    }
    // Watertight: every edge of the boundary surface is shared by exactly two boundary faces.
    let open = mesh.open_boundary_edges();
    assert!(open.is_empty(), "{} boundary edges are not shared by two faces, e.g. {:?}", open.len(), open.first());
    // The layer interface is exactly at every incision depth.
    for c in &mesh.cuts {
        assert!(mesh.layer_fractions.contains(&c.depth_fraction));
    }
    assert_eq!(mesh.quality().inverted_elements, 0);
}

#[test]
fn every_sample_plan_opens_correctly() {
    let eye = Eye::seed_linear();
    for entry in
        std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/plans")).expect("assets/plans exists")
    {
        let path = entry.expect("dir entry").path();
        let plan = load_plan(&path).unwrap_or_else(|e| panic!("{e}"));
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let mesh = mesh_of(&eye, &plan, order);
            check_opened(&mesh);
            if plan.incisions.is_empty() {
                assert_eq!(mesh.duplicated_nodes, 0);
            } else {
                assert!(mesh.duplicated_nodes > 0, "{}: nothing opened", path.display());
            }
        }
    }
}

/// Two cuts given the same depth in micrometres where the cornea is a hair thicker under one: one layer
/// interface serves both (no layer a few nanometres thick), each cut ends on it, and the mesh stays the
/// size of a one-depth plan.
#[test]
fn cuts_of_one_depth_in_micrometres_share_a_layer_interface() {
    let eye = Eye::seed_linear();
    let cut = |x: f64| Incision::Polyline { points_mm: vec![[x, 1.0], [x, 3.0]], depth: Depth::Micrometres(400.0) };
    let pair = Plan { name: "pair".into(), incisions: vec![cut(1.0), cut(-1.001)] };
    let fractions: Vec<f64> =
        keratoplan_core::plan::cuts_for(&pair, &eye).expect("valid").iter().map(|c| c.depth_fraction).collect();
    assert!(fractions[0] != fractions[1] && (fractions[0] - fractions[1]).abs() < 1e-3, "{fractions:?}");
    let single = Plan { name: "single".into(), incisions: vec![cut(1.0), cut(-1.0)] };
    for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
        let mesh = mesh_of(&eye, &pair, order);
        check_opened(&mesh);
        let thinnest = mesh.layer_fractions.windows(2).map(|w| w[1] - w[0]).fold(f64::INFINITY, f64::min);
        assert!(thinnest >= keratoplan_core::mesh::MIN_LAYER_FRACTION, "{:?}", mesh.layer_fractions);
        assert_eq!(mesh.layer_fractions.len(), mesh_of(&eye, &single, order).layer_fractions.len());
        for (c, f) in mesh.cuts.iter().zip(&fractions) {
            assert!((c.depth_fraction - f).abs() < keratoplan_core::mesh::MIN_LAYER_FRACTION);
        }
    }
}

#[test]
fn crossing_cuts_split_into_four_then_two() {
    let eye = Eye::seed_linear();
    let plan = load_plan(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/plans/crossing.json")))
        .expect("sample plan");
    let mesh = mesh_of(&eye, &plan, ElementOrder::Linear);
    // The radial cut on 90 deg (depth 0.9) crosses the transverse cut (depth 0.7) at (0, 3).
    let at = |f: f64| {
        mesh.node_info
            .iter()
            .filter(|i| i.planar[0].abs() < 1e-9 && (i.planar[1] - 3.0).abs() < 1e-9 && (i.fraction - f).abs() < 1e-9)
            .count()
    };
    assert_eq!(at(0.0), 4, "four corners meet at the crossing on the surface");
    let between = mesh.layer_fractions.iter().copied().find(|&f| f > 0.7 + 1e-9 && f < 0.9 - 1e-9);
    if let Some(f) = between {
        assert_eq!(at(f), 2, "below the shallow cut only the deep one separates");
    }
    assert_eq!(at(0.9), 1, "the bottom of the deeper cut stays attached");
    assert_eq!(at(1.0), 1);
}

#[test]
fn mesh_sizes_match_their_resolution() {
    let eye = Eye::seed_linear();
    let plan = Preset::Rk8.plan();
    let mut last = 0;
    for r in [Resolution::Preview, Resolution::Standard, Resolution::Fine] {
        let q = build(&eye, &plan, &MeshOptions::new(r, ElementOrder::Quadratic)).expect("mesh").quality();
        assert!(q.unknowns > last, "{r:?} is not finer");
        assert!(q.min_angle_deg >= 24.9, "{r:?}: min angle {}", q.min_angle_deg);
        assert!(q.layers >= 5);
        last = q.unknowns;
    }
    let preview =
        build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh");
    let q = preview.quality();
    assert!((10_000..40_000).contains(&q.unknowns), "preview unknowns {}", q.unknowns);
    let standard = build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Standard, ElementOrder::Quadratic))
        .expect("mesh");
    assert!(standard.quality().unknowns >= 150_000);
}

#[test]
fn vtu_export_lists_every_node_and_cell() {
    let eye = Eye::seed_linear();
    let mesh = mesh_of(&eye, &Preset::Rk4.plan(), ElementOrder::Quadratic);
    let text = keratoplan_core::mesh::vtk::to_vtu(&mesh, &[]);
    assert!(text.contains(&format!(
        "NumberOfPoints=\"{}\" NumberOfCells=\"{}\"",
        mesh.nodes.len(),
        mesh.element_count()
    )));
    let types = text.split("Name=\"types\"").nth(1).and_then(|s| s.split("</DataArray>").next()).expect("types array");
    assert_eq!(types.split_whitespace().filter(|t| *t == "26").count(), mesh.element_count());
}
