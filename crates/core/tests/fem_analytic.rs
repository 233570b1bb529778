//! The FE core against exact solutions: the patch test and the thick-walled sphere (Lame).

mod common;

use keratoplan_core::cornea::{Anterior, AnteriorShape, Posterior};
use keratoplan_core::cornea::{Conic, Eye, Material};
use keratoplan_core::fem::assembly::assemble;
use keratoplan_core::fem::loads::pressure_forces;
use keratoplan_core::fem::material::{LinearElastic, MaterialLaw, Materials};
use keratoplan_core::fem::pattern::{Pattern, symmetric_mul};
use keratoplan_core::fem::{DofMap, FemError, FillOrdering, Par, inflate_with};
use keratoplan_core::mesh::{ElementOrder, MeshOptions, Resolution, build};
use keratoplan_core::plan::Preset;

/// A linear displacement field gives constant stress, which is in equilibrium: the assembled internal
/// forces vanish at every node not on the boundary (to round-off) on a patch of arbitrarily shaped,
/// graded in-plane triangles with the cuts open, for both element orders (B-bar included). The patch is the
/// cornea's own mesh laid flat (layers parallel, edges straight), where the 9-point rule is exact; on the
/// curved cornea the same check holds to the quadrature error, shown by the second loop.
#[test]
fn patch_test_passes_to_round_off() {
    let eye = Eye::seed_linear();
    for (order, flat, tolerance) in [
        (ElementOrder::Linear, true, 1e-10),
        (ElementOrder::Quadratic, true, 1e-10),
        (ElementOrder::Linear, false, 1e-10),
        (ElementOrder::Quadratic, false, 1e-3),
    ] {
        let mut mesh = build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, order)).expect("mesh");
        if flat {
            for (x, info) in mesh.nodes.iter_mut().zip(&mesh.node_info) {
                *x = [info.planar[0], info.planar[1], -0.55 * info.fraction];
            }
            if order == ElementOrder::Quadratic {
                const MID: [(usize, usize, usize); 9] = [
                    (6, 0, 1),
                    (7, 1, 2),
                    (8, 2, 0),
                    (9, 3, 4),
                    (10, 4, 5),
                    (11, 5, 3),
                    (12, 0, 3),
                    (13, 1, 4),
                    (14, 2, 5),
                ];
                for e in 0..mesh.element_count() {
                    let el = mesh.element(e).to_vec();
                    for (m, a, b) in MID {
                        let (pa, pb) = (mesh.nodes[el[a]], mesh.nodes[el[b]]);
                        mesh.nodes[el[m]] = [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1]), 0.5 * (pa[2] + pb[2])];
                    }
                }
            }
        }
        let dofs = DofMap::unsupported(&mesh);
        let pattern = Pattern::new(&mesh, &dofs);
        let values =
            assemble(&mesh, &dofs, &pattern, &Materials::uniform(LinearElastic::new(3.0, 0.49))).expect("assembled");
        let a = [[1e-3, 2e-3, -1e-3], [0.5e-3, -1e-3, 3e-3], [2e-3, 1e-3, 1.5e-3]];
        let u: Vec<f64> = mesh
            .nodes
            .iter()
            .flat_map(|x| (0..3).map(move |i| (0..3).map(|j| a[i][j] * x[j]).sum::<f64>() + 0.01))
            .collect();
        let f = symmetric_mul(&pattern, &values, &u);
        let mut on_boundary = vec![false; mesh.nodes.len()];
        for face in mesh.boundary_faces() {
            for v in mesh.face_nodes(face) {
                on_boundary[v] = true;
            }
        }
        let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let interior_worst = (0..mesh.nodes.len())
            .filter(|&v| !on_boundary[v])
            .flat_map(|v| (0..3).map(move |k| 3 * v + k))
            .map(|i| f[i].abs())
            .fold(0.0f64, f64::max);
        assert!(scale > 0.0);
        println!("{order:?} flat {flat}: interior/boundary force {:.2e}", interior_worst / scale);
        assert!(
            interior_worst < tolerance * scale,
            "{order:?} flat {flat}: interior force {interior_worst:e} vs boundary {scale:e}"
        );
    }
}

/// A cap of a thick-walled sphere (outer radius b, inner a) under internal pressure, its limbal face a cone
/// through the centre on which nodes slide radially (symmetry): the radial displacement is Lame's
/// u(r) = p a^3 / (E (b^3 - a^3)) ((1 - 2 nu) r + (1 + nu) b^3 / (2 r^2)).
#[test]
fn thick_sphere_matches_lame() {
    let (b, t) = (7.8f64, 0.6f64);
    let a = b - t;
    let mut eye = Eye::seed_linear();
    eye.anterior = Anterior { shape: AnteriorShape::Conic(Conic::new(b, 0.0)), zernike: None };
    eye.posterior = Posterior::ThicknessProfile { central_mm: t, peripheral_mm: t };
    let (e, p) = (3.0, eye.iop_mpa());
    let centre = [0.0, 0.0, -b];
    for (order, nu, tolerance) in [
        (ElementOrder::Quadratic, 0.45, 1e-4),
        (ElementOrder::Linear, 0.45, 5e-3),
        (ElementOrder::Quadratic, 0.49, 1e-4),
        (ElementOrder::Linear, 0.49, 5e-3),
    ] {
        // Nearly incompressible too: neither element locks.
        eye.material = Material::Linear { young_mpa: e, poisson: nu };
        let exact = |r: f64| {
            p * a.powi(3) / (e * (b.powi(3) - a.powi(3)))
                * ((1.0 - 2.0 * nu) * r + (1.0 + nu) * b.powi(3) / (2.0 * r * r))
        };
        let mesh = build(&eye, &Preset::Empty.plan(), &MeshOptions::new(Resolution::Standard, order)).expect("mesh");
        let mut dofs = DofMap::sliding_on_rays(&mesh, centre);
        let s = inflate_with(&mesh, &common::model(&eye), &mut dofs, FillOrdering::NestedDissection, Par::Seq)
            .expect("solves");
        let mut worst = 0.0f64;
        for (x, u) in mesh.nodes.iter().zip(&s.displacements) {
            let d = [x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]];
            let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let radial = (u[0] * d[0] + u[1] * d[1] + u[2] * d[2]) / r;
            worst = worst.max((radial - exact(r)).abs() / exact(r));
        }
        println!("{order:?} nu {nu}: worst relative error of u_r {:.5} %", worst * 100.0);
        assert!(worst < tolerance, "{order:?} nu {nu}: u_r off by {:.4} %", worst * 100.0);
        // The pressure load integrates to p times the projected inner area (cap of the inner sphere).
        let f = pressure_forces(&mesh, &mesh.posterior_faces(), p);
        let fz: f64 = f.iter().map(|v| v[2]).sum();
        let inner_rim = a * (5.85 / b);
        let expect = p * std::f64::consts::PI * inner_rim * inner_rim;
        assert!((fz - expect).abs() / expect < 1e-3, "resultant {fz} vs {expect}");
    }
}

/// A model with nothing holding it (no limbal support) is singular: a clear error, not a panic or garbage.
#[test]
fn unsupported_model_is_reported_singular() {
    let eye = Eye::seed_linear();
    let mesh =
        build(&eye, &Preset::Empty.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh");
    let mut dofs = DofMap::unsupported(&mesh);
    let err = inflate_with(&mesh, &common::model(&eye), &mut dofs, FillOrdering::NestedDissection, Par::Seq)
        .expect_err("rigid motions are free");
    // The factorisation meets a pivot that is not positive: singular, before any residual is computed.
    let msg = err.to_string();
    assert!(matches!(err, FemError::Singular(_)), "{err:?}");
    assert!(msg.contains("not positive definite") && msg.contains("singular or ill-posed"), "{msg}");
}

/// The symbolic analysis is reused for a new material on the same pattern, and the answer scales as 1/E.
#[test]
fn symbolic_analysis_is_reused_for_new_values() {
    let eye = Eye::seed_linear();
    let mesh =
        build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh");
    let mut dofs = DofMap::new(&mesh, &common::model(&eye).support, keratoplan_core::fem::State::Incised);
    let (system, _) =
        keratoplan_core::fem::analyse(&mesh, &mut dofs, FillOrdering::NestedDissection, None).expect("symbolic");
    let rhs = dofs.gather(&pressure_forces(&mesh, &mesh.posterior_faces(), eye.iop_mpa()));
    let mut first = None;
    for young in [3.0, 6.0] {
        let values = assemble(&mesh, &dofs, &system.pattern, &Materials::uniform(LinearElastic::new(young, 0.45)))
            .expect("assembled");
        let (x, residual, method) = system.solve(&values, std::slice::from_ref(&rhs), Par::Seq, None).expect("solves");
        assert!(residual < 1e-10);
        // The single-precision factor preconditions conjugate gradients, which converge in a few steps.
        assert!(
            matches!(method, keratoplan_core::fem::Method::PreconditionedCg { iterations } if iterations <= 10),
            "{method:?}"
        );
        let (direct, _) = system.solve_direct(&values, std::slice::from_ref(&rhs), Par::Seq).expect("direct");
        let scale = direct[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let gap = direct[0].iter().zip(&x[0]).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        assert!(gap < 1e-9 * scale, "preconditioned CG and the direct solve differ by {gap:e} (max |u| {scale:e})");
        match &first {
            None => first = Some(x[0].clone()),
            Some(f) => {
                let worst = f.iter().zip(&x[0]).map(|(a, b)| (a - 2.0 * b).abs()).fold(0.0f64, f64::max);
                let scale = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                assert!(worst < 1e-9 * scale, "doubling E must halve u");
            }
        }
    }
}

/// The same eye and plan give the same numbers to the last bit, with the two models ordered by METIS side
/// by side (its random numbers come from one process-wide state, so concurrent orderings used to differ
/// from run to run), and with element matrices taken over from an earlier plan's simulate.
#[test]
fn simulate_is_reproducible_to_the_bit() {
    use keratoplan_core::study::{SimulationOptions, simulate};
    let eye = Eye::seed_linear();
    let mut options = SimulationOptions::new(Resolution::Preview);
    options.ordering = FillOrdering::NestedDissection;
    let runs: Vec<_> =
        (0..3).map(|_| simulate(&eye, &Preset::Rk8.plan(), &options, None).expect("simulates")).collect();
    for run in &runs[1..] {
        assert_eq!(run.central_change_d.to_bits(), runs[0].central_change_d.to_bits());
        assert_eq!(run.fields.incised.displacements, runs[0].fields.incised.displacements);
        assert_eq!(run.fields.intact.displacements, runs[0].fields.intact.displacements);
        assert_eq!(run.refractive_change_map.values, runs[0].refractive_change_map.values);
    }
    // Taking over the element matrices of an earlier simulate (another plan on the same eye, as a drag's
    // previous preview) changes nothing either.
    use keratoplan_core::study::simulate_reusing;
    let mut store = None;
    simulate_reusing(&eye, &Preset::Rk4.plan(), &options, None, &mut store).expect("simulates");
    assert!(store.as_ref().is_some_and(|s| s.reused() == 0), "a preview keeps its element store");
    let reused = simulate_reusing(&eye, &Preset::Rk8.plan(), &options, None, &mut store).expect("simulates");
    assert!(store.as_ref().is_some_and(|s| s.reused() > 0), "RK 8 shares elements with RK 4");
    assert_eq!(reused.central_change_d.to_bits(), runs[0].central_change_d.to_bits());
    assert_eq!(reused.fields.incised.displacements, runs[0].fields.incised.displacements);
    assert_eq!(reused.fields.intact.displacements, runs[0].fields.intact.displacements);
    assert_eq!(reused.refractive_change_map.values, runs[0].refractive_change_map.values);
    assert_eq!(reused.max_principal_stress_mpa.to_bits(), runs[0].max_principal_stress_mpa.to_bits());
}

/// A slender cantilever (10 x 1 x 1, clamped at x = 0, a shear load at the free end) of 6-node wedges, two
/// triangles per in-plane square and layers through its depth: the bending a thin cornea does. Without
/// incompatible modes the linear wedge locks in shear (its triangle cannot bend): on 10 squares and 2 layers
/// its tip deflects 22 % less than Timoshenko's beam, P L^3 / (3 E I) + P L / (k G A). With them it comes
/// within 5 % (+4.4 %, the two layers leave it a little soft), and on 20 squares and 4 layers within 1 %
/// (the clamped root makes the solid a little stiffer than the beam).
#[test]
fn linear_wedges_with_incompatible_modes_bend_without_locking() {
    use keratoplan_core::fem::element::{stiffness, stiffness_without_modes};
    let (length, e, nu, load) = (10.0f64, 1000.0f64, 0.3f64, 1.0f64);
    let shear_modulus = e / (2.0 * (1.0 + nu));
    let timoshenko = load * length.powi(3) / (3.0 * e / 12.0) + load * length / (5.0 / 6.0 * shear_modulus);
    let lame = LinearElastic::new(e, nu).isotropic_lame().expect("isotropic");
    // Mean tip deflection of the beam on nx squares and `levels` node levels through the depth.
    let tip = |nx: usize, levels: usize, with_modes: bool| -> f64 {
        let id = |i: usize, j: usize, k: usize| (i * 2 + j) * levels + k;
        let mut nodes = vec![[0.0; 3]; (nx + 1) * 2 * levels];
        for i in 0..=nx {
            for j in 0..2 {
                for k in 0..levels {
                    nodes[id(i, j, k)] = [i as f64 * length / nx as f64, j as f64, k as f64 / (levels - 1) as f64];
                }
            }
        }
        let n = 3 * nodes.len();
        let mut k = vec![0.0; n * n];
        for i in 0..nx {
            // Counter-clockwise triangles seen from +z, the lower face of each layer first (C3D6 order).
            for tri in [[(i, 0), (i + 1, 0), (i + 1, 1)], [(i, 0), (i + 1, 1), (i, 1)]] {
                for l in 0..levels - 1 {
                    let el: Vec<usize> = tri
                        .iter()
                        .map(|&(a, b)| id(a, b, l))
                        .chain(tri.iter().map(|&(a, b)| id(a, b, l + 1)))
                        .collect();
                    let coords: Vec<[f64; 3]> = el.iter().map(|&v| nodes[v]).collect();
                    let ke = if with_modes {
                        stiffness(ElementOrder::Linear, &coords, lame)
                    } else {
                        stiffness_without_modes(&coords, lame)
                    };
                    for (a, &va) in el.iter().enumerate() {
                        for (b, &vb) in el.iter().enumerate() {
                            for r in 0..3 {
                                for c in 0..3 {
                                    k[(3 * va + r) * n + 3 * vb + c] += ke[(3 * a + r) * 18 + 3 * b + c];
                                }
                            }
                        }
                    }
                }
            }
        }
        let end: Vec<usize> = (0..2).flat_map(|j| (0..levels).map(move |l| id(nx, j, l))).collect();
        // Clamp x = 0; the rest by Gauss (symmetric positive definite: no pivoting needed).
        let free: Vec<usize> = (0..n).filter(|&r| nodes[r / 3][0] > 0.0).collect();
        let m = free.len();
        let k = &k;
        let mut a: Vec<f64> = free.iter().flat_map(|&r| free.iter().map(move |&c| k[r * n + c])).collect();
        let mut x: Vec<f64> = free
            .iter()
            .map(|&r| if r % 3 == 2 && end.contains(&(r / 3)) { load / end.len() as f64 } else { 0.0 })
            .collect();
        for p in 0..m {
            for r in p + 1..m {
                let factor = a[r * m + p] / a[p * m + p];
                if factor != 0.0 {
                    for c in p..m {
                        a[r * m + c] -= factor * a[p * m + c];
                    }
                    x[r] -= factor * x[p];
                }
            }
        }
        for p in (0..m).rev() {
            let s: f64 = (p + 1..m).map(|c| a[p * m + c] * x[c]).sum();
            x[p] = (x[p] - s) / a[p * m + p];
        }
        let uz = |v: usize| x[free.iter().position(|&r| r == 3 * v + 2).expect("a free unknown")];
        end.iter().map(|&v| uz(v)).sum::<f64>() / end.len() as f64
    };
    let (with, without) = (tip(10, 3, true), tip(10, 3, false));
    let finer = tip(20, 5, true);
    println!(
        "tip deflection, Timoshenko {timoshenko:.4}: 10 x 2 layers {with:.4} with modes, {without:.4} without; 20 x 4 layers {finer:.4} with modes"
    );
    assert!((with - timoshenko).abs() < 0.05 * timoshenko, "with modes {with} vs {timoshenko}");
    assert!(without < 0.8 * timoshenko, "without modes {without}: this test no longer shows the locking");
    assert!((finer - timoshenko).abs() < 0.01 * timoshenko, "finer mesh with modes {finer} vs {timoshenko}");
}
