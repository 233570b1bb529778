//! The finite-strain models on the cornea: small loads reproduce the linear model, Newton converges
//! quadratically, the stiffening laws stiffen under inflation, and bad input is refused.

mod common;

use keratoplan_core::cornea::{Eye, Material};
use keratoplan_core::fem::newton::NewtonOptions;
use keratoplan_core::fem::{DofMap, FillOrdering, Par, State, inflate_finite_strain, inflate_nonlinear};
use keratoplan_core::mesh::wedge::ElementOrder;
use keratoplan_core::mesh::{MeshOptions, Resolution, build};
use keratoplan_core::plan::Preset;
use keratoplan_core::study::{SimulationOptions, simulate};

fn options(order: ElementOrder) -> SimulationOptions {
    SimulationOptions {
        mesh: MeshOptions::new(Resolution::Preview, order),
        ..SimulationOptions::new(Resolution::Preview)
    }
}

/// Every finite-strain law with the linear model's small-strain constants (E 3 MPa, nu 0.45) solving RK 4
/// at `iop_mmhg` on the preview mesh of `order`, with the linear model's outcome: the relative differences
/// of the central change and of the apex's rise, printed.
fn laws_against_linear(iop_mmhg: f64, order: ElementOrder) -> Vec<(&'static str, f64, f64)> {
    let plan = Preset::Rk4.plan();
    let mut eye = Eye::seed_linear();
    eye.iop_mmhg = iop_mmhg;
    let opts = options(order);
    let linear = simulate(&eye, &plan, &opts, None).expect("linear");
    let (e, nu) = (3.0, 0.45);
    let mu = e / (2.0 * (1.0 + nu));
    let bulk = e / (3.0 * (1.0 - 2.0 * nu));
    let models = [
        Material::NeoHookean { young_mpa: e, poisson: nu },
        Material::MooneyRivlin { c10_mpa: 0.3 * mu, c01_mpa: 0.2 * mu, bulk_mpa: bulk },
        Material::Exponential { g_mpa: mu / (2.0 * 1.1), k1: 50.0, k2: 0.1, bulk_mpa: bulk },
        Material::Demiray { mu_mpa: mu, gamma: 5.0, bulk_mpa: bulk },
    ];
    let apex = |o: &keratoplan_core::study::Outcome| o.apex_displacement_mm[2];
    models
        .into_iter()
        .map(|m| {
            eye.material = m;
            let o = simulate(&eye, &plan, &opts, None).expect("finite strain");
            let central = (o.central_change_d - linear.central_change_d).abs() / linear.central_change_d.abs();
            let rise = (apex(&o) - apex(&linear)).abs() / apex(&linear).abs();
            println!(
                "{} at {iop_mmhg} mmHg ({order:?}): central change {:.4} D against linear {:.4} D ({:.2} %), apex {:.2} %",
                m.model_name(),
                o.central_change_d,
                linear.central_change_d,
                100.0 * central,
                100.0 * rise
            );
            (m.model_name(), central, rise)
        })
        .collect()
}

/// At 0.1 mmHg every finite-strain model's surgical effect (RK 4's central change, the apex displacement)
/// is within 0.2 % of the linear model's with the same small-strain constants (quadratic wedges). The
/// difference is first order in the load, not a discrepancy of the laws at rest: for the neo-Hookean cornea
/// it was measured at 1.05 %, 0.105 % and 0.0105 % at 1, 0.1 and 0.01 mmHg (the membrane prestress
/// stiffening the cut cornea's bending, about sigma / E (L / t)^2, thirty times the strain).
#[test]
fn small_loads_reproduce_the_linear_model() {
    for (law, central, rise) in laws_against_linear(0.1, ElementOrder::Quadratic) {
        assert!(central < 2e-3, "{law}: central change {central:.2e} apart");
        assert!(rise < 2e-3, "{law}: apex {rise:.2e} apart");
    }
}

/// The same on the preview mesh of linear wedges at 1 mmHg: with the linear kernel's incompatible modes in
/// the finite-strain wedge every law's RK 4 is within 2 % of the linear model's (without them the
/// neo-Hookean cornea fell 12 % short of the linear model here: the element, not the tissue, decided).
#[test]
fn the_preview_wedge_at_small_load_is_the_linear_one() {
    for (law, central, _) in laws_against_linear(1.0, ElementOrder::Linear) {
        assert!(central < 0.02, "{law}: central change {central:.2e} apart");
    }
}

/// Newton's residual falls quadratically near the solution: printed, and each of the last iterations
/// squares the previous residual (in orders of magnitude, at least 1.6 times as many).
#[test]
fn newton_converges_quadratically() {
    let mut eye = Eye::seed_linear();
    eye.material = Material::Exponential { g_mpa: 0.2, k1: 200.0, k2: 0.1, bulk_mpa: 5.0 };
    eye.iop_mmhg = 40.0;
    let mesh =
        build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh");
    // The default options take the whole load in one step.
    assert_eq!(NewtonOptions::default().first_increment, 1.0);
    let s = inflate_nonlinear(&mesh, &common::model(&eye), State::Incised).expect("converges");
    let mut checked = 0;
    for step in s.report.steps.iter().filter(|s| s.converged) {
        let mut history: Vec<f64> = step.iterations.iter().map(|i| i.residual).collect();
        history.push(step.final_residual);
        println!(
            "{:.2} mmHg: {:?}",
            step.pressure_mmhg,
            history.iter().map(|r| format!("{r:.2e}")).collect::<Vec<_>>()
        );
        for w in history.windows(2) {
            // In the quadratic range: below 1e-2 and above the round-off floor.
            if w[0] < 1e-2 && w[1] > 1e-11 {
                let order = w[1].log10() / w[0].log10();
                assert!(order > 1.6, "residual {:.2e} -> {:.2e}: order {order:.2}", w[0], w[1]);
                checked += 1;
            }
        }
    }
    assert!(checked >= 1, "no iteration in the quadratic range: {:?}", s.report);
}

/// The inflation test (`keratoplan inflate`): the apex rises with pressure, and its tangent stiffness
/// (d pressure / d apex rise) grows from 5 to 40 mmHg for the stiffening laws (soft at rest, as inflation
/// tests of corneas are) well beyond the neo-Hookean law's, whose change is the geometry's alone.
#[test]
fn stiffening_laws_stiffen_under_inflation() {
    use keratoplan_core::study::inflation::inflation_curve;
    let opts = SimulationOptions::new(Resolution::Preview);
    let growth = |m: Material| {
        let mut eye = Eye::seed_linear();
        eye.material = m;
        let c = inflation_curve(&eye, &opts, 40.0, 8, None, &|_| {}).expect("inflates");
        let rises: Vec<f64> = c.points.iter().map(|p| p.apex_rise_um).collect();
        assert!(rises.windows(2).all(|w| w[1] > w[0]), "{}: the apex rises {rises:?}", m.model_name());
        let t: Vec<f64> = c.points.iter().filter_map(|p| p.tangent_mmhg_per_um).collect();
        let g = t[t.len() - 1] / t[0];
        println!(
            "{}: tangent {:.3} -> {:.3} mmHg/um ({g:.2} x); {:.1} iterations per step",
            m.model_name(),
            t[0],
            t[t.len() - 1],
            c.newton.iterations_per_step()
        );
        g
    };
    let neo = growth(Material::NeoHookean { young_mpa: 0.3, poisson: 0.45 });
    for m in [
        Material::Exponential { g_mpa: 0.05, k1: 1500.0, k2: 0.1, bulk_mpa: 5.0 },
        Material::Demiray { mu_mpa: 0.1, gamma: 60.0, bulk_mpa: 5.0 },
        Material::published_hgo(),
    ] {
        let g = growth(m);
        assert!(g > 1.5 * neo, "{}: the tangent grows {g:.2} x against neo-Hookean's {neo:.2} x", m.model_name());
    }
}

/// Parameters that make no usable energy are refused with the field and the reason.
#[test]
fn bad_material_parameters_are_refused() {
    use keratoplan_core::cornea::parse_patient;
    let bad = [
        (r#"{"model": "mooney-rivlin", "c10_mpa": 0.0, "c01_mpa": 0.0}"#, "material.c10_mpa"),
        (r#"{"model": "hgo", "kappa": 0.5}"#, "material.kappa"),
        (r#"{"model": "hgo", "k2": 0}"#, "material.k2"),
        (r#"{"model": "exponential", "g_mpa": -1}"#, "material.g_mpa"),
        (r#"{"model": "demiray", "young_mpa": 3}"#, "material.young_mpa"),
        (r#"{"model": "ogden"}"#, "material.model"),
        (r#"{"model": "neo-hookean", "poisson": 0.5}"#, "material.poisson"),
    ];
    for (material, field) in bad {
        let text = format!(r#"{{"version": 1, "material": {material}}}"#);
        let err = parse_patient("p.json", &text, std::path::Path::new(".")).expect_err(material).to_string();
        assert!(err.contains(field) && err.contains("p.json"), "{material}: {err}");
    }
    let ok = parse_patient(
        "p.json",
        r#"{"version": 1, "material": {"model": "hgo", "kappa": 0.2}}"#,
        std::path::Path::new("."),
    )
    .expect("a valid HGO cornea");
    assert!(matches!(ok.material, Material::Hgo { kappa, .. } if kappa == 0.2));
}

/// The stress-free reference: the intact model inflated from the recovered shape meets the measured
/// anterior surface within 1 um, on the default eye, a toric eye and a topography eye, for a linear and
/// a finite-strain cornea; the iterations are printed.
#[test]
fn the_stress_free_shape_inflates_onto_the_measured_cornea() {
    use keratoplan_core::cornea::{Reference, SchematicEye, load_patient};
    use keratoplan_core::fem::reference::recover;
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/patients/topography-grid.json");
    let eyes =
        [Eye::seed_linear(), SchematicEye::WithTheRule.eye(), load_patient(&root).expect("the topography patient")];
    for base in eyes {
        for material in [Material::Linear { young_mpa: 3.0, poisson: 0.45 }, Material::published_hgo()] {
            let mut eye = base.clone();
            eye.material = material;
            eye.reference = Reference::StressFree;
            let mesh = build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear))
                .expect("mesh");
            let found = recover(&mesh, &common::model(&eye), FillOrdering::Auto, None, &|_, _| {}).expect("recovered");
            let (nodes, report) = (found.nodes, found.report);
            println!(
                "{} / {}: {} iterations, {:.4} um",
                eye.name,
                material.model_name(),
                report.iterations,
                report.max_surface_error_um
            );
            assert!(report.max_surface_error_um < 1.0 && report.iterations >= 2, "{report:?}");
            // Independently: inflate the recovered shape and measure the anterior nodes' distance.
            let recovered = keratoplan_core::mesh::Mesh { nodes: nodes.clone(), ..mesh.clone() };
            let u = if material.is_linear() {
                keratoplan_core::fem::inflate(&recovered, &common::model(&eye), State::Intact, FillOrdering::Auto)
                    .expect("solves")
                    .displacements
            } else {
                inflate_nonlinear(&recovered, &common::model(&eye), State::Intact)
                    .expect("solves")
                    .solution
                    .displacements
            };
            let worst = (0..mesh.nodes.len())
                .filter(|&v| mesh.node_info[v].fraction == 0.0)
                .map(|v| (0..3).map(|c| (nodes[v][c] + u[v][c] - mesh.nodes[v][c]).powi(2)).sum::<f64>().sqrt())
                .fold(0.0, f64::max);
            assert!(worst < 1e-3, "{}: {worst} mm off", eye.name);
            // The fixed point's last solve, which simulate takes as the intact model, is that inflation.
            let last = found.intact.expect("the intact model of the last iteration").displacements;
            let size = u.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            let apart = last.iter().flatten().zip(u.iter().flatten()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(
                apart < 1e-6 * size,
                "{}: the last iteration's intact model {apart:e} mm from a fresh one",
                eye.name
            );
            // The unloaded cornea sits behind the measured one at the apex.
            let apex = mesh.apex_node();
            assert!(
                nodes[apex][2] < mesh.nodes[apex][2] - 1e-3,
                "the apex moved {}",
                nodes[apex][2] - mesh.nodes[apex][2]
            );
        }
    }
}

/// A stress-free finite-strain simulate tells its progress through the recovery too: each Newton iteration
/// of the fixed point's intact solves comes with the fixed point's iteration, 1 up to as many as it took
/// (the patient's recovery on the uncut mesh first, where it ran), and then only the incised model is
/// solved (the last recovery solve is the intact model).
#[test]
fn the_stress_free_recovery_reports_its_iterations_and_leaves_only_the_incised_model() {
    use keratoplan_core::cornea::Reference;
    use keratoplan_core::study::{SolvePhase, SolveProgress, simulate_reporting};
    use std::sync::Mutex;
    let mut eye = Eye::seed_linear();
    eye.material = Material::seed_exponential();
    eye.reference = Reference::StressFree;
    let heard: Mutex<Vec<SolveProgress>> = Mutex::new(Vec::new());
    let record = |p: SolveProgress| heard.lock().expect("not poisoned").push(p);
    let out = simulate_reporting(&eye, &Preset::Rk4.plan(), &options(ElementOrder::Linear), None, &mut None, &record)
        .expect("solves");
    let heard = heard.into_inner().expect("not poisoned");
    // The fixed point's iterations on the plan's mesh (false) or the patient's uncut one (true).
    let iterations = |on_patient: bool| -> Vec<usize> {
        let of = |p: &SolveProgress| match p.phase {
            SolvePhase::PatientReference { iteration } if on_patient => Some(iteration),
            SolvePhase::Reference { iteration } if !on_patient => Some(iteration),
            _ => None,
        };
        heard.iter().filter_map(of).collect()
    };
    let (recovery, patient) = (iterations(false), iterations(true));
    let kept = out.reference_cache.as_ref().expect("the shared cache kept the patient's reference");
    // The patient's recovery reports only where it ran in this simulate (another test may have kept it).
    if kept.source == keratoplan_core::study::references::CacheSource::Computed {
        assert_eq!(patient.iter().max(), Some(&kept.patient.iterations), "{patient:?}");
        assert!(
            heard.iter().position(|p| matches!(p.phase, SolvePhase::PatientReference { .. }))
                < heard.iter().position(|p| matches!(p.phase, SolvePhase::Reference { .. }))
        );
    } else {
        assert!(patient.is_empty(), "{patient:?}");
    }
    println!(
        "{} progress reports, fixed-point iterations {recovery:?}, {} of the incised model",
        heard.len(),
        heard.iter().filter(|p| p.state == State::Incised).count()
    );
    assert_eq!(recovery.first(), Some(&1));
    assert_eq!(recovery.iter().max(), Some(&out.reference.iterations), "{:?}", out.reference);
    assert!(recovery.windows(2).all(|w| w[0] <= w[1]), "in order: {recovery:?}");
    assert!(heard.iter().filter(|p| p.phase != SolvePhase::Models).all(|p| p.state == State::Intact));
    let after: Vec<&SolveProgress> = heard.iter().filter(|p| p.phase == SolvePhase::Models).collect();
    assert!(!after.is_empty() && after.iter().all(|p| p.state == State::Incised), "only the incised model is left");
}

/// A load that does not converge is an error naming where it stopped and the last converged load, and the
/// states reached before it are kept.
#[test]
fn a_load_that_does_not_converge_says_where() {
    use keratoplan_core::fem::FemError;
    use keratoplan_core::fem::newton::{Problem, solve};
    let mut eye = Eye::seed_linear();
    eye.material = Material::published_hgo();
    eye.iop_mmhg = 40.0;
    let mesh =
        build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh");
    let mut dofs = DofMap::new(&mesh, &common::model(&eye).support, State::Incised);
    let (system, _) = keratoplan_core::fem::analyse(&mesh, &mut dofs, FillOrdering::Auto, None).expect("analysis");
    let laws = keratoplan_core::fem::laws(&common::model(&eye)).expect("laws");
    let fibres = keratoplan_core::fem::newton::element_fibres(&mesh, &laws, eye.limbus_radius_mm());
    let problem = Problem {
        mesh: &mesh,
        dofs: &dofs,
        system: &system,
        laws: &laws,
        fibres: &fibres,
        faces: mesh.posterior_faces(),
        pressure_mpa: eye.iop_mpa(),
        modes: keratoplan_core::fem::newton::ModeStore::for_mesh(&mesh),
    };
    // Two Newton iterations a step and no step below a quarter of the load: 10 mmHg converges, 20 does not.
    let options = NewtonOptions {
        first_increment: 0.25,
        min_increment: 0.25,
        max_iterations: 2,
        easy_iterations: 0,
        ..NewtonOptions::default()
    };
    let failure =
        solve(&problem, &[0.25, 1.0], &options, Par::rayon(0), None, &|_| {}).expect_err("too few iterations");
    match &failure.error {
        FemError::NotConverged { at_mmhg, last_converged_mmhg, reason } => {
            assert!(*at_mmhg > *last_converged_mmhg && *at_mmhg <= 40.0, "{}", failure.error);
            assert!(reason.contains("iterations"), "{reason}");
        }
        e => panic!("not a convergence failure: {e}"),
    }
    let text = failure.error.to_string();
    assert!(text.contains("mmHg") && text.contains("last converged"), "{text}");
    println!("{text}");
    assert_eq!(failure.reached.len(), usize::from(failure.report.converged_steps() > 0), "{:?}", failure.report);
}

/// The incised model started from the intact state (each copy of a cut's node from its twin) converges to
/// the state Newton reaches from rest, within Newton's tolerance, in fewer iterations.
#[test]
fn the_incised_model_from_the_intact_state_is_the_one_from_rest() {
    let mut eye = Eye::seed_linear();
    eye.material = Material::default_for("demiray").expect("a law");
    let mesh =
        build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh");
    let problem = common::model(&eye);
    let newton = NewtonOptions::default();
    let solve = |state: State, start: Option<&[[f64; 3]]>| {
        let mut dofs = DofMap::new(&mesh, &problem.support, state);
        inflate_finite_strain(
            &mesh,
            &problem,
            &mut dofs,
            start,
            FillOrdering::Auto,
            &newton,
            &[1.0],
            Par::rayon(0),
            None,
            &|_| {},
        )
        .expect("converges")
    };
    let intact = solve(State::Intact, None);
    let cold = solve(State::Incised, None);
    let warm = solve(State::Incised, Some(&intact.solution.displacements));
    let size = cold.solution.displacements.iter().flatten().map(|u| u.abs()).fold(0.0, f64::max);
    let apart = cold
        .solution
        .displacements
        .iter()
        .zip(&warm.solution.displacements)
        .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
        .fold(0.0, f64::max);
    println!(
        "from rest {} iterations, from the intact state {}; {:.1e} of the largest displacement apart",
        cold.report.newton_iterations,
        warm.report.newton_iterations,
        apart / size
    );
    assert!(apart <= 1e-7 * size, "{apart:e} mm apart of {size:e}");
    assert!(warm.report.newton_iterations < cold.report.newton_iterations);
    assert!(warm.solution.relative_residual <= newton.residual_tolerance);
}
