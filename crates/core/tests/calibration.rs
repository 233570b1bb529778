//! The tissue calibrated to inflation data (`study::calibrate`), the age rule, and `validate` against the
//! published tables: each calibrated law reads the target tangent modulus in the program's own inflation,
//! the exponential laws stiffen, age moves the tangent along Knox Cartwright's line, and the validation
//! table's numbers are simulate's.

use keratoplan_core::cornea::{Eye, Material, parse_patient};
use keratoplan_core::mesh::Resolution;
use keratoplan_core::study::calibrate::{FitPoint, calibration_eye, knox_cartwright_mpa, tangent_moduli};
use keratoplan_core::study::inflation::inflation_curve;
use keratoplan_core::study::validate::{BUILT_IN, Model, parse_literature, validate};
use keratoplan_core::study::{SimulationOptions, simulate};
use keratoplan_core::tissue::REFERENCE_AGE_YEARS;

/// The secant tangent modulus at `p` mmHg, interpolated between the secants' mid pressures.
fn at(points: &[FitPoint], p: f64) -> (f64, f64) {
    let k = points.windows(2).position(|w| w[0].pressure_mmhg <= p && p <= w[1].pressure_mmhg).expect("inside");
    let (a, b) = (points[k], points[k + 1]);
    let t = (p - a.pressure_mmhg) / (b.pressure_mmhg - a.pressure_mmhg);
    (a.model_mpa + t * (b.model_mpa - a.model_mpa), a.target_mpa + t * (b.target_mpa - a.target_mpa))
}

/// Within 10 % of the target at 15 and 30 mmHg, on the preview mesh, at the reference age; and it stiffens:
/// the apex rises less from 15 to 30 mmHg than from 0 to 15.
fn reads_the_target(model: &str) {
    let options = SimulationOptions::new(Resolution::Preview);
    let eye = calibration_eye(Material::default_for(model).expect("a law"));
    let points = tangent_moduli(&eye, REFERENCE_AGE_YEARS, &options).expect("inflates");
    for p in [15.0, 30.0] {
        let (got, want) = at(&points, p);
        println!("{model} at {p} mmHg: E_t {got:.4} MPa, target {want:.4} ({:+.1} %)", 100.0 * (got / want - 1.0));
        assert!((got / want - 1.0).abs() < 0.1, "{model} at {p} mmHg: {got:.3} MPa against {want:.3}");
    }
    let curve = inflation_curve(&eye, &options, 30.0, 2, None, &|_| {}).expect("inflates");
    let rise: Vec<f64> = curve.points.iter().map(|p| p.apex_rise_um).collect();
    assert!(rise[2] - rise[1] < rise[1] - rise[0], "{model} stiffens: apex rise {rise:?} um at 0, 15, 30 mmHg");
}

#[test]
fn the_calibrated_demiray_law_reads_the_inflation_target() {
    reads_the_target("demiray");
}

#[test]
#[ignore = "full tier: two more stress-free inflations (about 20 s)"]
fn the_calibrated_exponential_law_reads_the_inflation_target() {
    reads_the_target("exponential");
}

/// HGO's best fit misses the target, as docs/model.md says (+14 % at 15 mmHg, -15 % at 30): pinned, so a
/// change of the fibre law or field shows.
#[test]
#[ignore = "full tier: a stress-free inflation (about 10 s)"]
fn the_calibrated_hgo_law_misses_the_target_as_documented() {
    let options = SimulationOptions::new(Resolution::Preview);
    let eye = calibration_eye(Material::default_for("hgo").expect("a law"));
    let points = tangent_moduli(&eye, REFERENCE_AGE_YEARS, &options).expect("inflates");
    let ratio = |p: f64| {
        let (got, want) = at(&points, p);
        got / want
    };
    assert!((ratio(15.0) - 1.14).abs() < 0.02 && (ratio(30.0) - 0.855).abs() < 0.02, "{} {}", ratio(15.0), ratio(30.0));
}

/// Age 20 and 80 differ in the tangent at 15 mmHg as Knox Cartwright's line says, within 10 %.
#[test]
fn age_moves_the_tangent_along_knox_cartwright_s_line() {
    let options = SimulationOptions::new(Resolution::Preview);
    let tangent = |age: f64| {
        let mut eye = calibration_eye(Material::default_for("demiray").expect("a law"));
        eye.age_years = Some(age);
        at(&tangent_moduli(&eye, age, &options).expect("inflates"), 15.0)
    };
    let ((young, young_target), (old, old_target)) = (tangent(20.0), tangent(80.0));
    let (ratio, want) = (old / young, knox_cartwright_mpa(80.0) / knox_cartwright_mpa(20.0));
    println!(
        "E_t at 15 mmHg: {young:.4} MPa at 20 years (target {young_target:.4}), {old:.4} at 80 ({old_target:.4}); ratio {ratio:.3} against {want:.3}"
    );
    assert!((ratio / want - 1.0).abs() < 0.1, "old / young {ratio:.3} against {want:.3}");
    assert!((young / young_target - 1.0).abs() < 0.1, "20 years: {young:.3} MPa against {young_target:.3}");
    assert!((old / old_target - 1.0).abs() < 0.1, "80 years: {old:.3} MPa against {old_target:.3}");
}

#[test]
fn the_patient_file_reads_the_age_and_refuses_one_out_of_range() {
    let eye = parse_patient("p.json", r#"{"version": 1, "age_years": 72}"#, std::path::Path::new(".")).expect("reads");
    assert_eq!((eye.age_years, eye.age()), (Some(72.0), 72.0));
    assert_eq!(Eye::seed_linear().age(), REFERENCE_AGE_YEARS, "no age: the reference age");
    let err = parse_patient("p.json", r#"{"version": 1, "age_years": 5}"#, std::path::Path::new("."))
        .expect_err("too young")
        .to_string();
    assert!(err.contains("age_years") && err.contains("10"), "{err}");
    assert!(eye.describe().contains("age 72 years"), "{}", eye.describe());
}

/// Each number of the validation table is simulate's for the same eye and plan: every point on the
/// patient's model, and one on the calibrated law (the whole table is the full tier's).
#[test]
fn the_validation_table_s_numbers_are_simulate_s() {
    let options = SimulationOptions::new(Resolution::Preview);
    let eye = Eye::seed_linear();
    let literature = parse_literature("built-in", BUILT_IN).expect("reads");
    let table = validate(&literature, &eye, &[Model::Patient], &options, &|_, _| {}).expect("runs");
    let mut k = 0;
    for case in &literature.cases {
        for point in &case.points {
            let row = &table.rows[k];
            k += 1;
            let o = simulate(&eye, &point.plan, &options, None).expect("simulates");
            assert_eq!(row.predictions[0].value, case.measure.of(&o), "{} at {:?}", case.id, point.x);
            assert_eq!(row.published, point.value);
        }
    }
    assert_eq!(k, table.rows.len());
    let mut one = literature.clone();
    one.cases.truncate(1);
    one.cases[0].points.truncate(1);
    let model = Model::Calibrated("demiray");
    let table = validate(&one, &eye, std::slice::from_ref(&model), &options, &|_, _| {}).expect("runs");
    let o = simulate(&model.eye(&eye), &one.cases[0].points[0].plan, &options, None).expect("simulates");
    assert_eq!(table.rows[0].predictions[0].value, one.cases[0].measure.of(&o));
    let label = table.rows[0].predictions[0].computed_from.clone().expect("labelled");
    assert!(label.contains("demiray at finite strain") && label.contains("stress-free"), "{label}");
}

#[test]
#[ignore = "full tier: the whole preview table on both default models (about 2 min)"]
fn the_whole_preview_table_is_simulate_s() {
    let options = SimulationOptions::new(Resolution::Preview);
    let eye = Eye::seed_linear();
    let literature = parse_literature("built-in", BUILT_IN).expect("reads");
    let models = [Model::Patient, Model::Calibrated("demiray")];
    let table = validate(&literature, &eye, &models, &options, &|_, _| {}).expect("runs");
    let mut k = 0;
    for case in &literature.cases {
        for point in &case.points {
            for (m, model) in models.iter().enumerate() {
                let o = simulate(&model.eye(&eye), &point.plan, &options, None).expect("simulates");
                assert_eq!(table.rows[k].predictions[m].value, case.measure.of(&o), "{} {:?} {m}", case.id, point.x);
            }
            k += 1;
        }
    }
}

/// The default eye is the calibrated cornea: the Demiray law fitted to inflation data, from its recovered
/// stress-free shape, the seed's linear cornea one patient-file field pair away; and it is the model that
/// gives the radial cuts' effect at the cadavers' size, where the seed's cornea gives half of it or less
/// (RK 8 at 3 mm: -10.8 against -4.6 D on the standard mesh, docs/validation.md, and -9.7 against -3.3 D
/// on the preview; the cadavers' -9.1 D).
#[test]
fn the_default_eye_is_the_calibrated_cornea_and_the_seed_s_is_one_field_pair_away() {
    use keratoplan_core::cornea::Reference;
    let default = Eye::default_eye();
    assert_eq!(default.material, Material::default_for("demiray").expect("a law"));
    assert_eq!(default.reference, Reference::StressFree);
    let dir = std::path::Path::new(".");
    let file = parse_patient("p.json", r#"{"version": 1}"#, dir).expect("reads");
    assert_eq!((file.material, file.reference), (default.material, default.reference), "a file's defaults");
    let tuned = parse_patient("p.json", r#"{"version": 1, "material": {"gamma": 80}}"#, dir).expect("reads");
    assert!(matches!(tuned.material, Material::Demiray { gamma, .. } if gamma == 80.0), "the default law's field");
    let seed_file = r#"{"version": 1, "material": {"model": "linear"}, "reference": "as-measured"}"#;
    let seed = parse_patient("p.json", seed_file, dir).expect("reads");
    let seed_eye = Eye::seed_linear();
    assert_eq!((seed.material, seed.reference), (seed_eye.material, seed_eye.reference));
    let shape = |e: &Eye| (e.anterior.describe(), e.posterior.clone(), e.limbus_diameter_mm, e.iop_mmhg, e.boundary);
    assert_eq!(shape(&seed_eye), shape(&default), "the same schematic eye");

    let options = SimulationOptions::new(Resolution::Preview);
    let plan = keratoplan_core::plan::Preset::Rk8.plan();
    let calibrated = simulate(&default, &plan, &options, None).expect("the default eye solves");
    let linear = simulate(&seed_eye, &plan, &options, None).expect("the seed's eye solves");
    let from = &calibrated.computed_from;
    assert_eq!((from.material, from.reference), (default.material, Reference::StressFree));
    let ratio = calibrated.central_change_d / linear.central_change_d;
    println!(
        "RK 8 at 3 mm, preview: default {:.3} D, seed linear {:.3} D (x {ratio:.2})",
        calibrated.central_change_d, linear.central_change_d
    );
    // Salz's cadavers: -9.06 D, counted within 30 % (docs/validation.md).
    let within = |d: f64| (d / -9.06 - 1.0).abs() <= 0.3;
    assert!(
        within(calibrated.central_change_d),
        "the default within the cadavers' band: {}",
        calibrated.central_change_d
    );
    assert!(!within(linear.central_change_d) && ratio > 1.7, "the seed's cornea gives half or less: x {ratio:.2}");
}
