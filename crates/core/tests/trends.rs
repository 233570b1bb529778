//! The seed study's parametric trends, and mesh convergence of the surgical effect.

use keratoplan_core::cornea::{Eye, Material};
use keratoplan_core::mesh::{ElementOrder, Resolution};
use keratoplan_core::plan::{Depth, Incision, Plan};
use keratoplan_core::study::{SimulationOptions, simulate};

fn rk4(optical_zone_mm: f64, outer_diameter_mm: f64, depth: f64) -> Plan {
    Plan {
        name: format!("RK4 OZ {optical_zone_mm} to {outer_diameter_mm} at {depth}"),
        incisions: vec![Incision::Radial {
            count: 4,
            optical_zone_mm,
            outer_diameter_mm: Some(outer_diameter_mm),
            length_mm: None,
            axis_deg: 0.0,
            depth: Depth::fraction(depth),
        }],
    }
}

fn outcome(eye: &Eye, plan: &Plan, resolution: Resolution) -> keratoplan_core::study::Outcome {
    let mut options = SimulationOptions::new(resolution);
    options.mesh.order = ElementOrder::Quadratic;
    let out = simulate(eye, plan, &options, None).unwrap_or_else(|e| panic!("{}: {e}", plan.name));
    assert!(out.relative_residual < 1e-8);
    println!(
        "{:<40} {:?}: {} unknowns, central change {:+.4} D, apex uz intact {:.4} um, incised {:.4} um",
        plan.name,
        resolution,
        out.unknowns,
        out.central_change_d,
        out.intact.apex_displacement_mm[2] * 1e3,
        out.apex_displacement_mm[2] * 1e3
    );
    out
}

fn central_change(eye: &Eye, plan: &Plan, resolution: Resolution) -> f64 {
    outcome(eye, plan, resolution).central_change_d
}

#[test]
fn seed_trends_hold() {
    let eye = Eye::seed_linear();
    let r = Resolution::Preview;
    // Longer incisions flatten more, with diminishing returns towards the limbus (in this model the gain per
    // millimetre grows up to about 8 mm outer diameter and falls beyond it).
    let l: Vec<f64> = [8.0, 9.5, 11.0].iter().map(|&o| central_change(&eye, &rk4(3.0, o, 0.9), r)).collect();
    assert!(l[0] < 0.0 && l[1] < l[0] && l[2] < l[1], "longer cuts must flatten more: {l:?}");
    assert!((l[2] - l[1]).abs() < (l[1] - l[0]).abs(), "diminishing returns: {l:?}");
    // A larger optical zone flattens less.
    let oz: Vec<f64> = [3.0, 4.0, 5.0].iter().map(|&z| central_change(&eye, &rk4(z, 9.0, 0.9), r)).collect();
    assert!(oz[0] < oz[1] && oz[1] < oz[2] && oz[2] < 0.0, "larger optical zone must flatten less: {oz:?}");
    // Depth acts almost linearly.
    let d: Vec<f64> = [0.5, 0.7, 0.9].iter().map(|&f| central_change(&eye, &rk4(3.0, 9.0, f), r)).collect();
    assert!(d[0] > d[1] && d[1] > d[2], "deeper cuts flatten more: {d:?}");
    let (s1, s2) = (d[1] - d[0], d[2] - d[1]);
    assert!((s2 / s1 - 1.0).abs() < 0.5, "depth response far from linear: slopes {s1} {s2}");
    // A softer cornea corrects more; higher IOP gives more effect (linear elasticity: effect ~ IOP / E).
    let plan = rk4(3.0, 9.0, 0.9);
    let base = central_change(&eye, &plan, r);
    let mut soft = eye.clone();
    soft.material = Material::Linear { young_mpa: 2.0, poisson: 0.45 };
    let softer = central_change(&soft, &plan, r);
    assert!(softer < base, "softer cornea must correct more: {softer} vs {base}");
    assert!((softer / base - 1.5).abs() < 1e-6, "linear model: effect scales with 1/E ({})", softer / base);
    let mut high = eye.clone();
    high.iop_mmhg = 25.0;
    let higher = central_change(&high, &plan, r);
    assert!((higher / base - 25.0 / 15.0).abs() < 1e-6, "linear model: effect scales with IOP ({})", higher / base);
    // Poisson's ratio between 0.2 and 0.4 barely matters.
    let nu: Vec<f64> = [0.2, 0.3, 0.4]
        .iter()
        .map(|&n| {
            let mut e = eye.clone();
            e.material = Material::Linear { young_mpa: 3.0, poisson: n };
            central_change(&e, &plan, r)
        })
        .collect();
    let spread = nu.iter().fold(f64::NEG_INFINITY, |m, &v| m.max(v)) - nu.iter().fold(f64::INFINITY, |m, &v| m.min(v));
    assert!(spread < 0.15 * base.abs(), "Poisson's ratio 0.2-0.4 changes the effect by {spread} D of {base}");
}

/// The central refractive change of 4-incision RK (3 mm optical zone, 90 % depth, E 3 MPa, nu 0.45,
/// 15 mmHg) on the three successively refined quadratic meshes: the finest two within 0.05 D. The hinged
/// apex displacement converges too (a line hinge would keep growing with refinement). Full tier: the fine
/// mesh's solve alone takes minutes here (`cargo test --release -- --ignored`).
#[test]
#[ignore = "full tier: the fine mesh (about 350k unknowns) takes minutes; run with --ignored"]
fn central_change_converges_with_the_mesh() {
    let eye = Eye::seed_linear();
    let plan = rk4(3.0, 9.0, 0.9);
    let outs: Vec<_> = [Resolution::Preview, Resolution::Standard, Resolution::Fine]
        .iter()
        .map(|&r| outcome(&eye, &plan, r))
        .collect();
    let apex: Vec<f64> = outs.iter().map(|o| o.intact.apex_displacement_mm[2]).collect();
    assert!((apex[2] - apex[1]).abs() / apex[2] < 0.005, "intact apex displacement not converged: {apex:?}");
    assert!(
        (apex[2] - apex[1]).abs() <= (apex[1] - apex[0]).abs() + 1e-6,
        "intact apex displacement diverges: {apex:?}"
    );
    let c: Vec<f64> = outs.iter().map(|o| o.central_change_d).collect();
    assert!((c[2] - c[1]).abs() < 0.05, "finest two differ by {} D: {c:?}", (c[2] - c[1]).abs());
    assert!((c[2] - c[1]).abs() < (c[1] - c[0]).abs() + 0.01, "not converging: {c:?}");
}

/// The convergence pair CI runs on every change: on the two coarsest quadratic meshes (preview and
/// standard) RK 4's central change grows toward the fine mesh's (measured -2.340 and -2.444 D; fine -2.466
/// D in the full tier) and the two lie within 0.12 D; the intact apex displacement within 0.5 % (0.11 %).
/// The planner's live preview (linear wedges with incompatible modes on the
/// preview mesh) lies within 18 % of the standard result (measured 14.9 %; the plain 6-node wedges lay
/// 20.5 % short, -1.942 against -2.444 D).
#[test]
fn the_two_coarsest_meshes_agree_and_the_preview_is_near_them() {
    let eye = Eye::seed_linear();
    let plan = rk4(3.0, 9.0, 0.9);
    let outs: Vec<_> = [Resolution::Preview, Resolution::Standard].iter().map(|&r| outcome(&eye, &plan, r)).collect();
    let apex: Vec<f64> = outs.iter().map(|o| o.intact.apex_displacement_mm[2]).collect();
    assert!((apex[1] - apex[0]).abs() / apex[1] < 0.005, "intact apex displacement: {apex:?}");
    let c: Vec<f64> = outs.iter().map(|o| o.central_change_d).collect();
    assert!(c[1] < c[0] && c[0] < 0.0, "refining flattens more, as toward the fine mesh: {c:?}");
    assert!((c[1] - c[0]).abs() < 0.12, "preview and standard differ by {} D: {c:?}", (c[1] - c[0]).abs());
    let preview = simulate(&eye, &plan, &SimulationOptions::new(Resolution::Preview), None).expect("preview");
    assert_eq!(preview.computed_from.element_order, ElementOrder::Linear);
    let off = (preview.central_change_d - c[1]).abs() / c[1].abs();
    println!(
        "preview (linear) central change {:+.4} D, {:.1} % from the standard",
        preview.central_change_d,
        off * 100.0
    );
    assert!(
        off < 0.18,
        "the preview lies {:.1} % from the standard: {} against {} D",
        off * 100.0,
        preview.central_change_d,
        c[1]
    );
}

/// A fifth radial cut at 45 deg beside RK 4 tilts the central cornea (no half-turn symmetry). The tilt is
/// taken out before the powers are measured, so the refractive change is continuous through the apex:
/// 0.1 mm from it, every meridian's value lies near the apex's. Measured about the fixed axis, the tilt
/// read as about (n - 1) tilt / r, near 6 D of difference between opposite sides at that radius.
#[test]
fn an_asymmetric_plan_s_tilt_leaves_no_spike_at_the_apex() {
    let eye = Eye::seed_linear();
    let mut plan = rk4(3.0, 9.0, 0.9);
    plan.incisions.push(Incision::Radial {
        count: 1,
        optical_zone_mm: 3.0,
        outer_diameter_mm: Some(8.5),
        length_mm: None,
        axis_deg: 45.0,
        depth: Depth::fraction(0.9),
    });
    let out = simulate(&eye, &plan, &SimulationOptions::new(Resolution::Preview), None).expect("solves");
    assert!((0.05..0.5).contains(&out.induced_tilt_deg), "tilt {} deg", out.induced_tilt_deg);
    let map = &out.refractive_change_map;
    assert!((map.grid.radius(1) - 0.1).abs() < 1e-12);
    let apex = map.value(0, 0);
    let ring: Vec<f64> = (0..map.grid.meridians).map(|j| map.value(j, 1)).collect();
    let worst = ring.iter().map(|v| (v - apex).abs()).fold(0.0, f64::max);
    assert!(worst < 0.8, "0.1 mm from the apex: {ring:?} against {apex}");
    // A symmetric plan has next to no tilt.
    let symmetric =
        simulate(&eye, &rk4(3.0, 9.0, 0.9), &SimulationOptions::new(Resolution::Preview), None).expect("solves");
    assert!(symmetric.induced_tilt_deg < 0.02, "RK 4 tilt {} deg", symmetric.induced_tilt_deg);
}

/// A hexagon of cuts joined at its corners, at a 5 mm zone: a ring with no tips. The central island stays
/// attached through the uncut 10 % below the cut, so the model solves, and IOP pushes the island forward.
/// Clinically a connected hexagonal keratotomy steepens the centre; this linear model with a hinged limbus
/// flattens it, by 1.47 D on the preview mesh, and so do the scleral shell and the HGO cornea
/// (docs/model.md: the uncut tenth carries the island's tension below its mid-surface). The values are
/// pinned to what the model gives now (linear preview -1.473 D, quadratic preview -1.399 D, apex 43.72 um
/// against 20.29 um intact), so that a change of the model that moves them, toward the clinical sign or
/// away from it, is seen and the docs' figures are revisited.
#[test]
fn a_connected_hexagon_is_a_ring_cut_whose_island_stays_attached_and_bulges() {
    let corners: Vec<[f64; 2]> = (0..=6)
        .map(|k| {
            let a = (60.0 * (k % 6) as f64 + 30.0).to_radians();
            [2.5 * a.cos(), 2.5 * a.sin()]
        })
        .collect();
    let hexagon = Plan {
        name: "connected hexagon, 5 mm".into(),
        incisions: vec![Incision::Polyline { points_mm: corners, depth: Depth::fraction(0.9) }],
    };
    let eye = Eye::seed_linear();
    let paths = hexagon.incisions[0].paths().expect("a valid curve");
    assert!(paths[0].is_closed(), "the last corner is the first: a loop");
    let mut options = SimulationOptions::new(Resolution::Preview);
    options.mesh.order = ElementOrder::Linear;
    let out = simulate(&eye, &hexagon, &options, None).expect("the island is attached: the model solves");
    assert!(out.relative_residual < 1e-8);
    println!(
        "hexagon: central change {:+.3} D, apex uz {:.3} um (intact {:.3} um), max displacement {:.2} um",
        out.central_change_d,
        out.apex_displacement_mm[2] * 1e3,
        out.intact.apex_displacement_mm[2] * 1e3,
        out.max_displacement_mm * 1e3
    );
    let linear = out.central_change_d;
    assert!((linear - -1.473).abs() < 0.01, "the linear preview's central change moved: {linear:+.4} D");
    // The island bulges: its apex rises well above the intact cornea's.
    let (apex_um, intact_um) = (out.apex_displacement_mm[2] * 1e3, out.intact.apex_displacement_mm[2] * 1e3);
    assert!((apex_um - 43.72).abs() < 0.1 && (intact_um - 20.29).abs() < 0.1, "apex {apex_um} um, intact {intact_um}");
    // And the same ring in the quadratic model agrees in sign and size.
    let quadratic = central_change(&eye, &hexagon, Resolution::Preview);
    assert!((quadratic - -1.399).abs() < 0.01, "the quadratic preview's central change moved: {quadratic:+.4} D");
}
