//! The lamellar cornea (`"model": "transversely-isotropic"`, `fem::lamellar`): with isotropic constants it
//! is the linear cornea, its bad constants are refused by name, it has no finite-strain form and says so,
//! and softening its out-of-plane shear turns the closed hexagon from flattening to steepening the centre.

use std::path::Path;

use keratoplan_core::cornea::{Eye, Material, parse_patient};
use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::Preset;
use keratoplan_core::study::validate::{BUILT_IN, parse_literature};
use keratoplan_core::study::{SimulationOptions, simulate};

fn lamellar(shear_transverse_mpa: f64) -> Material {
    let mut m = Material::default_for("transversely-isotropic").expect("a law");
    assert!(m.set("shear_transverse_mpa", shear_transverse_mpa));
    m
}

/// The seed's eye with the lamellar law, its in-plane and transverse constants the seed's: only the
/// out-of-plane shear modulus differs from the isotropic cornea's (E / 2 (1 + nu) = 1.034 MPa).
fn eye_with(material: Material) -> Eye {
    Eye { material, ..Eye::seed_linear() }
}

#[test]
fn with_isotropic_constants_the_lamellar_cornea_is_the_linear_one() {
    let options = SimulationOptions::new(Resolution::Preview);
    let plan = Preset::Arcs60.plan();
    let linear = simulate(&Eye::seed_linear(), &plan, &options, None).expect("solves");
    let iso = simulate(&eye_with(lamellar(3.0 / (2.0 * 1.45))), &plan, &options, None).expect("solves");
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    println!("paired 60 deg arcs: {} against {} D", iso.induced_cylinder_d, linear.induced_cylinder_d);
    assert!(rel(iso.induced_cylinder_d, linear.induced_cylinder_d) < 1e-9, "cylinder");
    assert!(rel(iso.max_displacement_mm, linear.max_displacement_mm) < 1e-9, "displacement");
    assert!(rel(iso.max_principal_stress_mpa, linear.max_principal_stress_mpa) < 1e-9, "stress");
    let label = iso.computed_from.label();
    assert!(label.contains("transversely isotropic"), "{label}");
}

#[test]
fn the_lamellar_law_is_read_checked_and_kept_out_of_finite_strain() {
    let dir = Path::new(".");
    let text = r#"{"version": 1, "material": {"model": "transversely-isotropic", "shear_transverse_mpa": 0.05,
        "young_transverse_mpa": 2.0}, "reference": "as-measured"}"#;
    let eye = parse_patient("p.json", text, dir).expect("reads");
    assert_eq!(eye.material.get("shear_transverse_mpa"), Some(0.05));
    assert_eq!(eye.material.get("young_transverse_mpa"), Some(2.0));
    assert_eq!(eye.material.get("young_mpa"), Some(3.0), "the default in the plane");
    let refused = |text: &str| parse_patient("p.json", text, dir).expect_err("refused").to_string();
    // nu_pt 0.45 with E_t twice E: nu_pt^2 0.2025 against (1 - nu) E / 2 E_t = 0.1375.
    let e = refused(r#"{"version": 1, "material": {"model": "transversely-isotropic", "young_transverse_mpa": 6}}"#);
    assert!(e.contains("material.poisson_transverse") && e.contains("positive definite"), "{e}");
    let e = refused(r#"{"version": 1, "material": {"model": "transversely-isotropic", "shear_transverse_mpa": 0}}"#);
    assert!(e.contains("material.shear_transverse_mpa"), "{e}");
    // Every shell region takes it in the linear model; beside a finite-strain region it is refused by name.
    let shell = r#"{"version": 1, "boundary": "sclera", "reference": "as-measured",
        "material": {"model": "transversely-isotropic"},
        "sclera": {"material": {"model": "transversely-isotropic", "young_mpa": 12}}}"#;
    let options = SimulationOptions::new(Resolution::Preview);
    let eye = parse_patient("p.json", shell, dir).expect("reads");
    let o = simulate(&eye, &Preset::Arcs60.plan(), &options, None).expect("a lamellar wall solves");
    assert!(o.induced_cylinder_d > 0.1, "{}", o.induced_cylinder_d);
    let mut mixed = eye.clone();
    mixed.sclera.material = Material::default_for("neo-hookean").expect("a law");
    let e = simulate(&mixed, &Preset::Arcs60.plan(), &options, None).expect_err("refused").to_string();
    assert!(e.contains("material") && e.contains("no finite-strain form"), "{e}");
}

/// The closed 5 mm hexagon at 85 % depth (the literature file's case) steepens cadaver centres by
/// +10.3 D; the isotropic cornea flattens them. With the lamellae's out-of-plane shear softened toward the
/// elastography's hundredth of E the keratometric mean rises monotonically and changes sign (measured on
/// the preview: -1.52, -1.15, -0.31, +0.95 D at G_t 1.03, 0.3, 0.1, 0.03 MPa), though it stays far short
/// of the cadavers' +10.3 (docs/model.md, "The lamellar cornea").
#[test]
fn soft_out_of_plane_shear_turns_the_closed_hexagon_to_steepening() {
    let literature = parse_literature("built-in", BUILT_IN).expect("reads");
    let case = literature.cases.iter().find(|c| c.id == "hexagon-closed-cadaver").expect("the hexagon case");
    let point = &case.points[0];
    let options = SimulationOptions::new(Resolution::Preview);
    let values: Vec<f64> = [3.0 / 2.9, 0.3, 0.1, 0.03]
        .iter()
        .map(|&g| {
            let o = simulate(&eye_with(lamellar(g)), &point.plan, &options, None).expect("solves");
            let v = case.measure.of(&o).expect("a keratometric mean");
            println!("closed hexagon, G_t {g:.3} MPa: {v:+.3} D");
            v
        })
        .collect();
    assert!(values.windows(2).all(|w| w[1] > w[0]), "softer shear, more steepening: {values:?}");
    assert!(values[0] < -1.0 && values[3] > 0.5, "the sign turns: {values:?}");
}

/// Paired 80 deg arcs near the limbus couple about 1:1 clinically while their effect falls toward it. On
/// the scleral shell the isotropic cornea's coupling collapses (the limbus ovalises: measured 0.14, -0.11,
/// -0.16 at 9, 10, 11 mm); the lamellar cornea on the same shell keeps it (0.80, 0.77, 0.74) and its
/// effect falls (3.05, 2.28, 1.69 D: 9 over 11 mm 1.8, the clinical series 3.3).
#[test]
fn on_the_scleral_shell_the_lamellar_cornea_keeps_paired_arcs_coupled_as_their_effect_falls() {
    use keratoplan_core::cornea::{Boundary, Reference};
    use keratoplan_core::plan::Incision;
    let options = SimulationOptions::new(Resolution::Preview);
    let arcs = |zone: f64| {
        let mut plan = Preset::Arcs90.plan();
        if let Incision::Arcuate { optical_zone_mm, arc_deg, .. } = &mut plan.incisions[0] {
            (*optical_zone_mm, *arc_deg) = (zone, 80.0);
        }
        plan
    };
    let on_shell = |material: Material| Eye {
        material,
        boundary: Boundary::Sclera,
        reference: Reference::AsMeasured,
        ..Eye::seed_linear()
    };
    let run = |eye: &Eye| -> Vec<(f64, f64)> {
        [9.0, 10.0, 11.0]
            .iter()
            .map(|&zone| {
                let o = simulate(eye, &arcs(zone), &options, None).expect("solves");
                (o.induced_cylinder_d, o.coupling_ratio.expect("arcs have a coupling ratio"))
            })
            .collect()
    };
    let isotropic = run(&on_shell(Material::SEED_LINEAR));
    let layered = run(&on_shell(lamellar(0.03)));
    println!("paired 80 deg arcs at 9, 10, 11 mm on the shell (cylinder D, coupling): isotropic {isotropic:?}");
    println!("  lamellar {layered:?}");
    assert!(isotropic.iter().all(|&(_, c)| c < 0.3), "the isotropic cornea's coupling collapses: {isotropic:?}");
    assert!(layered.iter().all(|&(_, c)| (0.6..1.3).contains(&c)), "the lamellar cornea couples: {layered:?}");
    assert!(layered.windows(2).all(|w| w[1].0 < w[0].0), "the effect falls toward the limbus: {layered:?}");
    assert!(layered[0].0 > 1.5 * layered[2].0, "9 mm against 11 mm: {layered:?}");
}
