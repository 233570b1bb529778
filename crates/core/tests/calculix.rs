//! Cross-check with an independent FE code: the same model exported as a CalculiX deck (C3D15 quadratic
//! wedges, hinge as *EQUATION, IOP as *DLOAD) and solved by `ccx` agrees with our displacements.

mod common;

use std::process::Command;

use keratoplan_core::cornea::{Boundary, Eye, Material};
use keratoplan_core::fem::inp::{parse_ccx_displacements, to_inp};
use keratoplan_core::fem::{FillOrdering, State, inflate};
use keratoplan_core::mesh::{ElementOrder, MeshOptions, Region, Resolution, build};
use keratoplan_core::plan::{Plan, Preset};

fn ccx_available() {
    let found = Command::new("ccx").arg("-v").output();
    assert!(
        found.is_ok(),
        "CalculiX is not installed: `ccx` was not found on PATH. Install the Debian package calculix-ccx \
         (apt-get install calculix-ccx; .ci/run does this)."
    );
}

/// The quadratic preview mesh with two base layers instead of five: what CI's CalculiX checks run on, so
/// that ccx takes seconds instead of minutes.
fn coarse() -> MeshOptions {
    MeshOptions { base_layers: 2, ..MeshOptions::new(Resolution::Preview, ElementOrder::Quadratic) }
}

/// The quadratic preview mesh as the program builds it (five base layers): the full tier's.
fn five_layers() -> MeshOptions {
    MeshOptions::new(Resolution::Preview, ElementOrder::Quadratic)
}

/// Our linear solve of `plan` on `eye` against ccx's on the exported deck: the largest nodal difference
/// over the largest displacement.
fn compare(eye: &Eye, plan: &Plan, state: State, options: &MeshOptions) -> f64 {
    let mesh = build(eye, plan, options).expect("mesh");
    let deck = to_inp(&mesh, &common::model(eye), state, &plan.name).expect("deck");
    let (theirs, _) = run_ccx(&deck);
    let ours = inflate(&mesh, &common::model(eye), state, FillOrdering::NestedDissection).expect("our solve");
    let (mut max_diff, mut max_u, mut compared) = (0.0f64, 0.0f64, 0);
    for (v, u) in ours.displacements.iter().enumerate() {
        let id = match state {
            State::Intact => mesh.node_info[v].original + 1,
            State::Incised => v + 1,
        };
        let c = theirs.get(&id).unwrap_or_else(|| panic!("ccx printed no displacement for node {id}"));
        max_diff = max_diff.max(((u[0] - c[0]).powi(2) + (u[1] - c[1]).powi(2) + (u[2] - c[2]).powi(2)).sqrt());
        max_u = max_u.max((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt());
        compared += 1;
    }
    assert!(compared == mesh.nodes.len() && max_u > 1e-3, "compared {compared} nodes, max |u| {max_u}");
    let rel = max_diff / max_u;
    println!(
        "{state:?} {:?} {}, {} base layers: max |u| {:.3} um, max difference {:.2e} mm = {:.4} % of max",
        eye.boundary,
        plan.name,
        options.base_layers,
        max_u * 1e3,
        max_diff,
        rel * 100.0
    );
    rel
}

/// One linear cross-check: an eye, a plan, the models compared and the bound on the largest nodal
/// difference over the largest displacement.
struct LinearCase {
    eye: Eye,
    plan: Plan,
    states: &'static [State],
    bound: f64,
}

/// The hinged RK 4 (intact and incised), clamped paired 60 deg arcs, and the corneo-scleral deck (three
/// element sets with their own materials, the sclera's and the limbus's moduli made unlike the defaults so
/// a mix-up shows, the far edge on its rays by *EQUATION; paired 90 deg arcs at 7 mm). The shell's far
/// edge and its wide wedges leave a little more than the cornea (measured 0.024 % with five layers).
fn linear_cases() -> [LinearCase; 3] {
    let mut clamped = Eye::seed_linear();
    clamped.boundary = Boundary::Clamped;
    let mut shell = Eye::seed_linear();
    shell.boundary = Boundary::Sclera;
    shell.sclera.material = Material::Linear { young_mpa: 9.0, poisson: 0.42 };
    shell.sclera.limbus_material = Material::Linear { young_mpa: 6.0, poisson: 0.45 };
    [
        LinearCase {
            eye: Eye::seed_linear(),
            plan: Preset::Rk4.plan(),
            states: &[State::Intact, State::Incised],
            bound: 1e-4,
        },
        LinearCase { eye: clamped, plan: Preset::Arcs60.plan(), states: &[State::Incised], bound: 1e-4 },
        LinearCase { eye: shell, plan: Preset::Arcs90.plan(), states: &[State::Incised], bound: 3e-4 },
    ]
}

fn check_linear(case: &LinearCase, options: &MeshOptions) {
    for &state in case.states {
        let rel = compare(&case.eye, &case.plan, state, options);
        assert!(
            rel < case.bound,
            "{:?} {} {state:?}: displacements differ by {:.4} % of the maximum (bound {:.2} %)",
            case.eye.boundary,
            case.plan.name,
            rel * 100.0,
            case.bound * 100.0
        );
    }
}

#[test]
fn calculix_agrees_on_intact_and_incised_hinged_models() {
    ccx_available();
    check_linear(&linear_cases()[0], &coarse());
}

#[test]
fn calculix_agrees_on_a_clamped_arcuate_model() {
    ccx_available();
    check_linear(&linear_cases()[1], &coarse());
}

#[test]
fn calculix_agrees_on_a_corneo_scleral_model_with_three_materials() {
    ccx_available();
    let case = &linear_cases()[2];
    let mesh = build(&case.eye, &case.plan, &coarse()).expect("mesh");
    let deck = to_inp(&mesh, &common::model(&case.eye), State::Incised, &case.plan.name).expect("deck");
    for set in ["*ELSET, ELSET=CORNEA", "*ELSET, ELSET=LIMBUS", "*ELSET, ELSET=SCLERA", "*EQUATION"] {
        assert!(deck.contains(set), "the deck lacks {set}");
    }
    assert!(deck.contains("9.000000000e0, 4.200000000e-1"), "the sclera's material is not in the deck");
    check_linear(case, &coarse());
}

/// The lamellar cornea (transversely isotropic, out-of-plane shear a hundredth of E) as engineering
/// constants with an orientation per element, its axis 3 through the thickness: the closed hexagon, whose
/// button the soft shear lets ride over its ligament, incised on the hinge.
#[test]
fn calculix_agrees_on_the_lamellar_cornea_with_an_orientation_per_element() {
    ccx_available();
    let mut eye = Eye::seed_linear();
    eye.material = Material::default_for("transversely-isotropic").expect("a law");
    let plan = Preset::Hexagonal.plan();
    let mesh = build(&eye, &plan, &coarse()).expect("mesh");
    let deck = to_inp(&mesh, &common::model(&eye), State::Incised, &plan.name).expect("deck");
    for card in
        ["*ELASTIC, TYPE=ENGINEERING CONSTANTS", "*ORIENTATION, NAME=OR1, SYSTEM=RECTANGULAR", "ORIENTATION=OR1\n"]
    {
        assert!(deck.contains(card), "the deck lacks {card}");
    }
    check_linear(&LinearCase { eye, plan, states: &[State::Incised], bound: 1e-4 }, &coarse());
}

/// The same linear decks on the mesh the program builds (five base layers).
#[test]
#[ignore = "full tier: four linear decks on the five-layer quadratic preview mesh; run with --ignored"]
fn calculix_agrees_on_every_linear_deck_with_five_layers() {
    ccx_available();
    for case in &linear_cases() {
        check_linear(case, &five_layers());
    }
}

/// ccx on the deck of `eye` (run in a temporary folder): its displacements by deck node id, and how long it took.
fn run_ccx(deck: &str) -> (std::collections::HashMap<usize, [f64; 3]>, f64) {
    let dir = tempfile::tempdir().expect("temp dir");
    std::fs::write(dir.path().join("model.inp"), deck).expect("write deck");
    let t = std::time::Instant::now();
    let out = Command::new("ccx")
        .arg("model")
        .current_dir(dir.path())
        .env("OMP_NUM_THREADS", "2")
        .output()
        .expect("ccx runs");
    let seconds = t.elapsed().as_secs_f64();
    let log = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success() && !log.contains("*ERROR"), "ccx failed:\n{log}");
    let dat = std::fs::read_to_string(dir.path().join("model.dat")).expect("ccx wrote model.dat");
    (parse_ccx_displacements(&dat), seconds)
}

/// Our finite-strain solve of `mesh` against ccx's on the exported deck: the apex's relative difference and
/// the largest nodal difference over the largest displacement, printed with both timings.
fn compare_nlgeom(mesh: &keratoplan_core::mesh::Mesh, eye: &Eye, state: State, what: &str) -> (f64, f64) {
    use keratoplan_core::fem::inflate_nonlinear;
    let deck = to_inp(mesh, &common::model(eye), state, what).expect("deck");
    assert!(deck.contains("NLGEOM"), "not a finite-strain deck");
    let (theirs, ccx_s) = run_ccx(&deck);
    let t = std::time::Instant::now();
    let ours = inflate_nonlinear(mesh, &common::model(eye), state).expect("converges");
    let our_s = t.elapsed().as_secs_f64();
    let id = |v: usize| match state {
        State::Intact => mesh.node_info[v].original + 1,
        State::Incised => v + 1,
    };
    let (mut max_diff, mut max_u) = (0.0f64, 0.0f64);
    for (v, u) in ours.solution.displacements.iter().enumerate() {
        let c = theirs.get(&id(v)).unwrap_or_else(|| panic!("ccx printed no displacement for node {}", id(v)));
        max_diff = max_diff.max(((u[0] - c[0]).powi(2) + (u[1] - c[1]).powi(2) + (u[2] - c[2]).powi(2)).sqrt());
        max_u = max_u.max((u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt());
    }
    let apex = mesh.apex_node();
    let (a, c) = (ours.solution.displacements[apex][2], theirs[&id(apex)][2]);
    let apex_rel = (a - c).abs() / c.abs();
    println!(
        "{what}, {} mmHg {state:?}: apex {:.3} um (ccx {:.3}), {:.3} %; max difference {:.3} % of max |u|; ccx {ccx_s:.1} s, ours {our_s:.1} s, {}",
        eye.iop_mmhg,
        a * 1e3,
        c * 1e3,
        apex_rel * 100.0,
        max_diff / max_u * 100.0,
        ours.solution.method
    );
    (apex_rel, max_diff / max_u)
}

/// The bound on finite-strain agreement with CalculiX, apex and every node, relative to the largest
/// displacement (measured at most 0.018 % on the quadratic preview mesh).
const NLGEOM_BOUND: f64 = 5e-4;

/// The NLGEOM check CI runs on every change: the neo-Hookean cornea, intact and incised by RK 4 at 40 mmHg
/// (the pressure a follower load in both), on the quadratic preview mesh with two base layers instead of
/// five, so that CalculiX takes seconds instead of minutes. The full tier runs the five-layer meshes below.
#[test]
fn calculix_nlgeom_agrees_on_a_coarse_neo_hookean_rk4_at_40_mmhg() {
    ccx_available();
    let mut eye = Eye::seed_linear();
    eye.material = Material::NeoHookean { young_mpa: 3.0, poisson: 0.45 };
    eye.iop_mmhg = 40.0;
    let plan = Preset::Rk4.plan();
    let mesh = build(&eye, &plan, &coarse()).expect("mesh");
    for state in [State::Intact, State::Incised] {
        let (apex, nodes) = compare_nlgeom(&mesh, &eye, state, "neo-Hookean, coarse");
        assert!(apex < NLGEOM_BOUND, "{state:?}: apex {apex:.2e} apart");
        assert!(nodes < NLGEOM_BOUND, "{state:?}: nodes {nodes:.2e} of max |u| apart");
    }
}

/// Finite strain against CalculiX with NLGEOM: the neo-Hookean cornea, intact and incised by RK 4, at 15
/// and 40 mmHg (the pressure a follower load in both), apex displacement and every node's within
/// `NLGEOM_BOUND` of the largest.
#[test]
#[ignore = "full tier: four NLGEOM decks on the quadratic preview mesh take minutes in CalculiX; run with --ignored"]
fn calculix_nlgeom_agrees_on_neo_hookean_rk4_at_15_and_40_mmhg() {
    ccx_available();
    let mut eye = Eye::seed_linear();
    eye.material = Material::NeoHookean { young_mpa: 3.0, poisson: 0.45 };
    let plan = Preset::Rk4.plan();
    let mesh = build(&eye, &plan, &five_layers()).expect("mesh");
    for iop in [15.0, 40.0] {
        eye.iop_mmhg = iop;
        for state in [State::Intact, State::Incised] {
            let (apex, nodes) = compare_nlgeom(&mesh, &eye, state, "neo-Hookean");
            assert!(apex < NLGEOM_BOUND, "{iop} mmHg {state:?}: apex {apex:.2e} apart");
            assert!(nodes < NLGEOM_BOUND, "{iop} mmHg {state:?}: nodes {nodes:.2e} of max |u| apart");
        }
    }
}

/// The fibre model against CalculiX's ELASTIC_FIBER (HGO without dispersion, each element's two fibre
/// directions its own material): the default HGO cornea, intact and incised by RK 4 at 15 mmHg, apex and
/// every node within `NLGEOM_BOUND` of the largest displacement. A deck with dispersion is refused.
#[test]
#[ignore = "full tier: two NLGEOM fibre decks on the quadratic preview mesh take minutes in CalculiX; run with --ignored"]
fn calculix_nlgeom_agrees_on_the_fibre_model_without_dispersion() {
    ccx_available();
    let mut eye = Eye::seed_linear();
    eye.material = Material::published_hgo();
    assert!(matches!(eye.material, Material::Hgo { kappa, .. } if kappa == 0.0), "the default HGO has no dispersion");
    let plan = Preset::Rk4.plan();
    let mesh = build(&eye, &plan, &five_layers()).expect("mesh");
    for state in [State::Intact, State::Incised] {
        let deck = to_inp(&mesh, &common::model(&eye), state, "hgo").expect("deck");
        assert_eq!(deck.matches("*MATERIAL, NAME=ELASTIC_FIBER_").count(), mesh.element_count());
        assert!(!deck.contains("ELSET=STROMA"), "EALL names the cornea: no set that no section uses");
        let (apex, nodes) = compare_nlgeom(&mesh, &eye, state, "HGO kappa 0");
        assert!(apex < NLGEOM_BOUND, "{state:?}: apex {apex:.2e} apart");
        assert!(nodes < NLGEOM_BOUND, "{state:?}: nodes {nodes:.2e} of max |u| apart");
    }
    assert!(eye.material.set("kappa", 0.1), "HGO has kappa");
    let err = to_inp(&mesh, &common::model(&eye), State::Incised, "hgo").expect_err("no deck with dispersion");
    assert!(err.to_string().contains("no fibre dispersion"), "{err}");
}

/// A shell whose regions have laws of their own at finite strain: a neo-Hookean cornea and sclera and a
/// fibred limbus (HGO without dispersion, its fibres circumferential: one ELASTIC_FIBER material per limbal
/// element), paired arcs at 10 mm, the incised model at 15 mmHg against CalculiX: apex and every node
/// within `NLGEOM_BOUND` of the largest displacement.
#[test]
#[ignore = "full tier: an NLGEOM corneo-scleral deck takes minutes in CalculiX; run with --ignored"]
fn calculix_nlgeom_agrees_on_a_shell_with_a_fibred_limbus() {
    ccx_available();
    let mut eye = Eye::seed_linear();
    eye.boundary = Boundary::Sclera;
    eye.material = Material::NeoHookean { young_mpa: 3.0, poisson: 0.45 };
    eye.sclera.material = Material::NeoHookean { young_mpa: 12.0, poisson: 0.45 };
    eye.sclera.limbus_material = Material::Hgo { c10_mpa: 0.5, k1_mpa: 2.0, k2: 50.0, kappa: 0.0, bulk_mpa: 10.0 };
    let plan = Preset::Arcs90.plan();
    let mesh = build(&eye, &plan, &five_layers()).expect("mesh");
    let deck = to_inp(&mesh, &common::model(&eye), State::Incised, "shell").expect("deck");
    let limbal = (0..mesh.element_count()).filter(|&e| mesh.element_region[e] == Region::Limbus).count();
    assert_eq!(deck.matches("*MATERIAL, NAME=ELASTIC_FIBER_").count(), limbal, "one per limbal element");
    assert!(deck.contains("*MATERIAL, NAME=MCORNEA\n*HYPERELASTIC, NEO HOOKE"), "the cornea's own law");
    let (apex, nodes) = compare_nlgeom(&mesh, &eye, State::Incised, "NH cornea and sclera, HGO limbus");
    assert!(apex < NLGEOM_BOUND, "apex {apex:.2e} apart");
    assert!(nodes < NLGEOM_BOUND, "nodes {nodes:.2e} of max |u| apart");
}

/// Laws CalculiX has no model for are refused by the exporter, naming the model.
#[test]
fn decks_for_laws_calculix_lacks_are_refused() {
    let mut eye = Eye::seed_linear();
    eye.material = Material::seed_exponential();
    let mesh =
        build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh");
    let err = to_inp(&mesh, &common::model(&eye), State::Incised, "rk4").expect_err("no deck");
    assert!(err.to_string().contains("no equivalent of the exponential model"), "{err}");
}
