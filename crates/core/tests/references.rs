//! The patient's stress-free reference kept once per patient and mesh options (`study::references`): a
//! result from a kept reference (in memory or read from disk) is the one computed with it fresh, a damaged
//! entry is recomputed and never used, any change of the patient or the mesh options finds another entry,
//! and starting from the kept reference converges to the reference recovered from the measured shape.

use keratoplan_core::cornea::{Boundary, Eye, Material, Reference};
use keratoplan_core::fem::FillOrdering;
use keratoplan_core::mesh::{ElementOrder, MeshOptions, Resolution};
use keratoplan_core::plan::Preset;
use keratoplan_core::study::references::{CacheSource, Key, ReferenceCache};
use keratoplan_core::study::{Outcome, SimulationError, SimulationOptions, simulate_with_references};

fn stress_free(material: Material) -> Eye {
    Eye { material, reference: Reference::StressFree, ..Eye::seed_linear() }
}

fn demiray() -> Eye {
    stress_free(Material::default_for("demiray").expect("a law"))
}

fn linear() -> Eye {
    stress_free(Material::Linear { young_mpa: 3.0, poisson: 0.45 })
}

fn run(eye: &Eye, cache: Option<&ReferenceCache>) -> Outcome {
    let options = SimulationOptions::new(Resolution::Preview);
    simulate_with_references(eye, &Preset::Rk4.plan(), &options, cache, None).expect("simulates")
}

/// The largest difference of the two results' central change, keratometry and displacement fields.
fn difference(a: &Outcome, b: &Outcome) -> f64 {
    let fields = |o: &Outcome| {
        let f = &o.fields;
        f.intact.displacements.iter().chain(&f.incised.displacements).flatten().copied().collect::<Vec<f64>>()
    };
    let worst = fields(a).iter().zip(fields(b)).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    worst
        .max((a.central_change_d - b.central_change_d).abs())
        .max((a.keratometric_change_d.horizontal - b.keratometric_change_d.horizontal).abs())
        .max((a.sim_k_before.k1_d - b.sim_k_before.k1_d).abs())
}

fn source(o: &Outcome) -> CacheSource {
    o.reference_cache.as_ref().expect("the recovery started from the patient's reference").source
}

#[test]
fn a_kept_reference_gives_the_result_a_fresh_one_gives() {
    let dir = tempfile::tempdir().expect("a directory");
    let eye = demiray();
    let cache = ReferenceCache::with_dir(dir.path().to_path_buf());
    let fresh = run(&eye, Some(&cache));
    assert_eq!(source(&fresh), CacheSource::Computed);
    let remembered = run(&eye, Some(&cache));
    assert_eq!(source(&remembered), CacheSource::Memory);
    // Another process: nothing in memory, the entry on disk.
    let read = run(&eye, Some(&ReferenceCache::with_dir(dir.path().to_path_buf())));
    assert_eq!(source(&read), CacheSource::Disk);
    for (what, o) in [("memory", &remembered), ("disk", &read)] {
        let d = difference(&fresh, o);
        assert!(d <= 1e-12, "{what}: {d:e} from the fresh result");
    }
    // Started from the kept reference, the plan's recovery meets the measured surface as the recovery
    // from the measured shape does, and in fewer iterations; both are within the surface tolerance, so
    // their results differ by what 0.1 um of reference moves.
    let cold = run(&eye, None);
    assert!(cold.reference_cache.is_none());
    for o in [&fresh, &cold] {
        assert!(o.reference.max_surface_error_um <= 0.1, "{}", o.reference.max_surface_error_um);
    }
    assert!(
        fresh.reference.iterations < cold.reference.iterations,
        "from the kept reference {} iterations, from the measured shape {}",
        fresh.reference.iterations,
        cold.reference.iterations
    );
    let dc = (fresh.central_change_d - cold.central_change_d).abs();
    let dk = (fresh.sim_k_before.k1_d - cold.sim_k_before.k1_d).abs();
    println!(
        "central change {:.5} D kept, {:.5} D cold; K1 before {dk:.2e} D apart",
        fresh.central_change_d, cold.central_change_d
    );
    assert!(dc < 2e-3 && dk < 2e-2, "central change {dc:e} D, K1 {dk:e} D apart");
}

#[test]
fn a_damaged_entry_is_recomputed_not_used() {
    let dir = tempfile::tempdir().expect("a directory");
    let eye = linear();
    let fresh = run(&eye, Some(&ReferenceCache::with_dir(dir.path().to_path_buf())));
    let entry = std::fs::read_dir(dir.path()).expect("listed").next().expect("an entry").expect("read").path();
    let bytes = std::fs::read(&entry).expect("read");
    let damages: [(&str, Vec<u8>); 3] = [
        ("truncated", bytes[..bytes.len() / 2].to_vec()),
        ("one byte changed", {
            let mut b = bytes.clone();
            b[bytes.len() / 3] ^= 0x40;
            b
        }),
        ("empty", Vec::new()),
    ];
    for (what, damaged) in damages {
        std::fs::write(&entry, &damaged).expect("written");
        let again = run(&eye, Some(&ReferenceCache::with_dir(dir.path().to_path_buf())));
        let used = again.reference_cache.as_ref().expect("kept reference");
        assert_eq!(used.source, CacheSource::Computed, "{what}");
        assert!(used.discarded.is_some(), "{what}: the result says the entry was not used");
        assert!(difference(&fresh, &again) <= 1e-12, "{what}");
        // The recomputed entry replaced the damaged one.
        assert_eq!(std::fs::read(&entry).expect("read"), bytes, "{what}");
    }
}

/// Every field of the patient the model is built from, and every mesh option, finds its own entry; the name,
/// which moves nothing, does not.
#[test]
fn any_change_of_the_patient_or_mesh_finds_another_entry() {
    let eye = demiray();
    let options = MeshOptions::new(Resolution::Preview, ElementOrder::Linear);
    let key = |e: &Eye, o: &MeshOptions| Key::new(e, o, FillOrdering::Auto);
    let base = key(&eye, &options);
    assert_eq!(base, key(&Eye { name: "renamed".into(), ..eye.clone() }, &options));
    let mut changed: Vec<(&str, Eye)> = vec![
        ("iop", Eye { iop_mmhg: 16.0, ..eye.clone() }),
        ("age", Eye { age_years: Some(60.0), ..eye.clone() }),
        ("limbus", Eye { limbus_diameter_mm: 11.8, ..eye.clone() }),
        ("boundary", Eye { boundary: Boundary::Clamped, ..eye.clone() }),
        ("reference", Eye { reference: Reference::AsMeasured, ..eye.clone() }),
        ("material", Eye { material: Material::default_for("neo-hookean").expect("a law"), ..eye.clone() }),
    ];
    if let Material::Demiray { mu_mpa, gamma, bulk_mpa } = eye.material {
        changed.push((
            "mu",
            Eye { material: Material::Demiray { mu_mpa: mu_mpa * 1.001, gamma, bulk_mpa }, ..eye.clone() },
        ));
        changed.push((
            "bulk",
            Eye { material: Material::Demiray { mu_mpa, gamma, bulk_mpa: bulk_mpa + 0.01 }, ..eye.clone() },
        ));
    }
    let mut sclera = eye.clone();
    sclera.sclera.radius_mm += 0.5;
    changed.push(("sclera", sclera));
    let mut anterior = Eye::seed_linear();
    anterior.material = eye.material;
    anterior.reference = eye.reference;
    anterior.anterior = keratoplan_core::cornea::parse_patient(
        "p.json",
        r#"{"version": 1, "name": "x", "anterior": {"type": "conic", "radius_mm": 7.8, "q": -0.26}}"#,
        std::path::Path::new("."),
    )
    .expect("parses")
    .anterior;
    changed.push(("anterior", anterior));
    for (what, e) in &changed {
        assert_ne!(key(e, &options), base, "{what}");
    }
    for (what, o) in [
        ("layers", MeshOptions { base_layers: 3, ..options }),
        ("order", MeshOptions::new(Resolution::Preview, ElementOrder::Quadratic)),
        ("resolution", MeshOptions::new(Resolution::Standard, ElementOrder::Linear)),
    ] {
        assert_ne!(key(&eye, &o), base, "{what}");
    }
    assert_ne!(Key::new(&eye, &options, FillOrdering::Amd), base, "ordering");
}

/// A cancelled recovery keeps nothing: the next simulate recovers the patient's reference itself.
#[test]
fn a_cancelled_recovery_keeps_nothing() {
    let eye = linear();
    let cache = ReferenceCache::in_memory();
    let cancelled = std::sync::atomic::AtomicBool::new(true);
    let options = SimulationOptions::new(Resolution::Preview);
    let err = simulate_with_references(&eye, &Preset::Rk4.plan(), &options, Some(&cache), Some(&cancelled))
        .expect_err("cancelled");
    assert_eq!(err, SimulationError::Cancelled);
    assert_eq!(source(&run(&eye, Some(&cache))), CacheSource::Computed);
}

/// A dragged cut's preview (`Solve::DragPreview`) inflates from the patient's reference carried onto the
/// plan's mesh, not recovered again: it says so, reports the carried reference's surface error, and its
/// surgical effect is the final result's within 0.5 % (RK 4's central change, paired arcs' cylinder).
#[test]
fn a_drag_preview_is_labelled_and_near_the_final_result() {
    use keratoplan_core::study::{Response, Solve};
    let eye = demiray();
    let cache = ReferenceCache::in_memory();
    let plans = [Preset::Rk4.plan(), Preset::Arcs60.plan()];
    for plan in &plans {
        let final_options = SimulationOptions::new(Resolution::Preview);
        let preview_options = SimulationOptions { solve: Solve::DragPreview, ..final_options };
        let last = simulate_with_references(&eye, plan, &final_options, Some(&cache), None).expect("simulates");
        let preview = simulate_with_references(&eye, plan, &preview_options, Some(&cache), None).expect("simulates");
        assert_eq!(last.computed_from.response, Response::Final);
        assert_eq!(preview.computed_from.response, Response::DragPreview);
        assert!(preview.computed_from.label().contains("drag preview"), "{}", preview.computed_from.label());
        assert_eq!(preview.reference.iterations, 0, "not recovered on the plan's mesh");
        let error = preview.reference.max_surface_error_um;
        assert!(error > 0.1 && error < 20.0, "the carried reference's surface error {error} um");
        let (a, b) = match plan.astigmatic_meridian_deg() {
            Some(_) => (last.induced_cylinder_d, preview.induced_cylinder_d),
            None => (last.central_change_d, preview.central_change_d),
        };
        println!("{}: final {a:.4} D, preview {b:.4} D; carried surface error {error:.2} um", plan.name);
        assert!((a - b).abs() <= 5e-3 * a.abs(), "{}: final {a} D, preview {b} D", plan.name);
    }
    // Without a cache there is no kept reference to carry: the simulate is final, and says so.
    let options = SimulationOptions { solve: Solve::DragPreview, ..SimulationOptions::new(Resolution::Preview) };
    let uncached = simulate_with_references(&eye, &plans[0], &options, None, None).expect("simulates");
    assert_eq!(uncached.computed_from.response, Response::Final);
}
