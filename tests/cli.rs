//! The command line as a user runs it: JSON output, PNG export, and errors that say what is wrong.

use std::process::Command;

use keratoplan_core::optics::MapLayout;
use keratoplan_core::optics::{ColourScale, DiopterStep};

/// The binary with its reference cache in a folder of the test run's own, so that no test writes to the
/// user's cache directory or reads what another run left there.
fn command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_keratoplan"));
    c.env("KERATOPLAN_CACHE_DIR", std::env::temp_dir().join(format!("keratoplan-cli-tests-{}", std::process::id())));
    c
}

fn keratoplan(args: &[&str]) -> std::process::Output {
    command().args(args).output().expect("binary runs")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = keratoplan(args);
    assert!(out.status.success(), "{args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("valid JSON")
}

/// The planner's patient is read before any window opens: a missing file is refused by name.
#[test]
fn gui_refuses_a_missing_patient_before_opening() {
    let out = keratoplan(&["gui", "--no-autosave", "--patient", "/no/such/patient.json"]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("loading patient /no/such/patient.json"), "{err}");
}

#[test]
fn topo_json_of_the_default_eye() {
    let v = json(&["topo", "--patient", "default", "--json"]);
    let k = &v["sim_k"];
    for f in ["k1_d", "k2_d", "steep_axis_deg", "cylinder_d"] {
        assert!(k[f].is_number(), "sim_k.{f} missing in {v}");
    }
    // A conic of revolution: no cylinder, and Sim-K equals the axial power at r = 1.5 mm.
    let expect = 337.5 / (7.72f64 * 7.72 + 0.26 * 1.5 * 1.5).sqrt();
    assert!((k["k1_d"].as_f64().expect("number") - expect).abs() < 1e-6);
    assert!(k["cylinder_d"].as_f64().expect("number") < 1e-9);
    assert!((v["central_power_d"].as_f64().expect("number") - 337.5 / 7.72).abs() < 1e-9);
}

#[test]
fn topo_json_of_the_sample_topographies_agree_with_their_source() {
    let source = json(&["topo", "--patient", "assets/patients/astigmatic-irregular.json", "--json"]);
    for file in ["assets/patients/topography-meridians.json", "assets/patients/topography-grid.json"] {
        let v = json(&["topo", "--patient", file, "--json"]);
        for f in ["k1_d", "k2_d", "cylinder_d"] {
            let (a, b) = (v["sim_k"][f].as_f64().expect("number"), source["sim_k"][f].as_f64().expect("number"));
            assert!((a - b).abs() < 0.01, "{file}: sim_k.{f} {a} vs {b}");
        }
        let axis = v["sim_k"]["steep_axis_deg"].as_f64().expect("number");
        assert!((axis - 90.0).abs() < 0.5, "{file}: steep axis {axis}");
    }
}

#[test]
fn bad_patient_file_fails_with_its_name_and_line() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("broken.json");
    std::fs::write(&path, "{\"version\": 1,\n \"iop_mmhg\": \"high\"}").expect("write");
    let out = keratoplan(&["topo", "--patient", path.to_str().expect("utf-8 path")]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.json:2"), "stderr: {err}");
    assert!(!err.contains("panicked"), "stderr: {err}");
}

#[test]
fn map_png_shows_the_map_in_its_legend_colours() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("axial.png");
    let out = keratoplan(&[
        "map",
        "--patient",
        "default",
        "--kind",
        "axial",
        "--step",
        "0.5",
        "--size",
        "900x700",
        "--out",
        path.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let img = image::open(&path).expect("PNG decodes").to_rgb8();
    assert_eq!(img.dimensions(), (900, 700));
    let layout = MapLayout::new(900, 700);
    let scale = ColourScale::absolute_diopter(DiopterStep::Half);
    // The apex of the default eye: 337.5 / 7.72 = 43.72 D; at 5 mm radius the prolate cornea is flatter.
    let probe = |x_mm: f64, y_mm: f64| {
        let (px, py) = layout.pixel_of(x_mm, y_mm, 5.85);
        img.get_pixel(px as u32, py as u32).0
    };
    assert_eq!(probe(0.0, 0.0), scale.colour_of(43.72));
    let edge_power = 337.5 / (7.72f64 * 7.72 + 0.26 * 25.0).sqrt();
    assert_eq!(probe(0.0, -5.0), scale.colour_of(edge_power));
    assert_ne!(probe(0.0, 0.0), probe(0.0, -5.0), "the map shows the prolate flattening");
    // The legend shows every bin's colour in its column, lowest at the bottom.
    let lx = layout.legend_x + layout.legend_width / 2;
    let bottom = img.get_pixel(lx, layout.legend_bottom - 3).0;
    let top = img.get_pixel(lx, layout.legend_top + 3).0;
    assert_eq!(bottom, scale.colours[0]);
    assert_eq!(top, scale.colours[scale.colours.len() - 1]);
    // Tick labels and the title are drawn: dark pixels right of the legend bar and in the title band.
    let dark = |x0: u32, y0: u32, x1: u32, y1: u32| {
        (y0..y1).flat_map(|y| (x0..x1).map(move |x| (x, y))).filter(|&(x, y)| img.get_pixel(x, y).0[0] < 80).count()
    };
    assert!(dark(layout.legend_x + layout.legend_width + 8, layout.legend_top, 900, layout.legend_bottom) > 200);
    assert!(dark(0, 0, 900, 40) > 300);
}

#[test]
fn elevation_and_tangential_maps_are_written() {
    let dir = tempfile::tempdir().expect("temp dir");
    for kind in ["elevation", "tangential"] {
        let path = dir.path().join(format!("{kind}.png"));
        let out = keratoplan(&[
            "map",
            "--patient",
            "assets/patients/astigmatic-irregular.json",
            "--kind",
            kind,
            "--out",
            path.to_str().expect("utf-8"),
        ]);
        assert!(out.status.success(), "{kind}: {}", String::from_utf8_lossy(&out.stderr));
        let img = image::open(&path).expect("PNG decodes").to_rgb8();
        assert_eq!(img.dimensions(), (900, 700));
    }
    let out = keratoplan(&[
        "map",
        "--kind",
        "axial",
        "--size",
        "10x10",
        "--out",
        dir.path().join("x.png").to_str().expect("utf-8"),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("image size"));
}

#[test]
fn exported_topography_round_trips_through_a_patient_file() {
    let dir = tempfile::tempdir().expect("temp dir");
    let csv = dir.path().join("m.csv");
    let out = keratoplan(&[
        "export-topography",
        "--patient",
        "assets/patients/astigmatic-irregular.json",
        "--format",
        "meridian-curvature",
        "--curvature",
        "axial",
        "--out",
        csv.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let patient = dir.path().join("p.json");
    std::fs::write(
        &patient,
        r#"{"version": 1, "anterior": {"type": "topography", "file": "m.csv", "format": "meridian-curvature"}}"#,
    )
    .expect("write");
    let a = json(&["topo", "--patient", patient.to_str().expect("utf-8"), "--json"]);
    let b = json(&["topo", "--patient", "assets/patients/astigmatic-irregular.json", "--json"]);
    let d = (a["central_power_d"].as_f64().expect("n") - b["central_power_d"].as_f64().expect("n")).abs();
    assert!(d < 0.01, "central power differs by {d} D");
}

#[test]
fn simulate_json_has_every_documented_field() {
    let dir = tempfile::tempdir().expect("temp dir");
    let path = dir.path().join("out.json");
    let out = keratoplan(&[
        "simulate",
        "--plan",
        "assets/plans/arcs90-oz7.json",
        "--mesh",
        "preview",
        "--json",
        path.to_str().expect("utf-8"),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).expect("json written")).expect("valid JSON");
    for f in [
        "central_change_d",
        "induced_cylinder_d",
        "induced_axis_deg",
        "induced_tilt_deg",
        "max_displacement_mm",
        "max_principal_stress_mpa",
        "unknowns",
        "relative_residual",
    ] {
        assert!(v[f].is_number(), "{f} missing or not a number");
    }
    for f in ["horizontal", "vertical"] {
        assert!(v["keratometric_change_d"][f].is_number());
    }
    for k in ["sim_k_before", "sim_k_after"] {
        for f in ["k1_d", "k2_d", "steep_axis_deg"] {
            assert!(v[k][f].is_number(), "{k}.{f}");
        }
    }
    assert_eq!(v["apex_displacement_mm"].as_array().map(Vec::len), Some(3));
    assert_eq!(v["intact"]["apex_displacement_mm"].as_array().map(Vec::len), Some(3));
    assert!(v["intact"]["sim_k"]["k1_d"].is_number());
    assert!(v["timings_s"]["total_s"].is_number());
    assert!(v["relative_residual"].as_f64().expect("number") < 1e-8);
    // Paired arcs at 90 deg flatten the vertical meridian and steepen the horizontal one (coupling).
    let cr = v["coupling_ratio"].as_f64().expect("astigmatic plan has a coupling ratio");
    assert!(cr > 0.0, "coupling ratio {cr}");
    assert!(v["keratometric_change_d"]["vertical"].as_f64().expect("n") < 0.0);
    let axis = v["induced_axis_deg"].as_f64().expect("n");
    assert!(
        ((axis - 90.0 + 90.0).rem_euclid(180.0) - 90.0).abs() < 5.0
            || ((axis + 90.0).rem_euclid(180.0) - 90.0).abs() < 5.0,
        "induced axis {axis}"
    );
    assert!(v["computed_from"]["plan"].as_str().expect("label").contains("arcs"));
    let grid = &v["refractive_change_map"]["grid"];
    let n = grid["rings"].as_u64().expect("n") * grid["meridians"].as_u64().expect("n");
    assert_eq!(v["refractive_change_map"]["values"].as_array().map(Vec::len), Some(n as usize));
    // An RK plan has no astigmatic incision: no coupling ratio.
    let path = dir.path().join("rk.json");
    let out = keratoplan(&["simulate", "--mesh", "preview", "--json", path.to_str().expect("utf-8")]);
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).expect("json")).expect("valid");
    assert!(v["coupling_ratio"].is_null());
    assert!(v["central_change_d"].as_f64().expect("n") < -0.5, "RK flattens the centre");
}

#[test]
fn impossible_plan_is_refused_with_the_incision_named() {
    let dir = tempfile::tempdir().expect("temp dir");
    let plan = dir.path().join("bad.json");
    std::fs::write(
        &plan,
        "{\"version\": 1, \"incisions\": [\n {\"type\": \"radial\", \"count\": 4, \"optical_zone_mm\": 3, \"outer_diameter_mm\": 9, \"depth_fraction\": 0.9},\n {\"type\": \"polyline\", \"points_mm\": [[0.2, 0], [3, 0]], \"depth_fraction\": 0.9}]}",
    )
    .expect("write");
    let out = keratoplan(&["simulate", "--mesh", "preview", "--plan", plan.to_str().expect("utf-8")]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("bad.json:3") && err.contains("incision 2 (polyline)") && err.contains("optical axis"),
        "{err}"
    );
    let out = keratoplan(&[
        "export",
        "--format",
        "inp",
        "--mesh",
        "preview",
        "--plan",
        plan.to_str().expect("utf-8"),
        "--out",
        "/dev/null",
    ]);
    assert!(!out.status.success());
    // The planner refuses it too, before any window opens (no display is needed to see it).
    let out = command()
        .args(["gui", "--no-autosave", "--plan", plan.to_str().expect("utf-8")])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .expect("binary runs");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.json:3") && err.contains("incision 2 (polyline)"), "{err}");
}

#[test]
fn an_error_is_one_line_that_names_the_file_and_why_even_with_rust_backtrace_set() {
    // With RUST_BACKTRACE=1 (set here, and by many developers), a mistyped path printed a 40-line stack
    // backtrace, and the operating system's reason twice.
    let out = command()
        .args(["simulate", "--patient", "/no/such/patient.json", "--plan", "rk4"])
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("binary runs");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(err.starts_with("Error: loading patient /no/such/patient.json"), "{err}");
    assert!(err.contains(": cannot read /no/such/patient.json: No such file or directory"), "{err}");
    assert_eq!(err.matches("No such file or directory").count(), 1, "the reason once: {err}");
}

#[test]
fn a_plan_is_a_file_or_a_preset_by_name() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let out = dir.path().join("arcs.json");
    let run =
        keratoplan(&["simulate", "--plan", "arcs90", "--mesh", "preview", "--json", out.to_str().expect("utf-8")]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).expect("written")).expect("JSON");
    let plan = v["computed_from"]["plan"].as_str().expect("plan named");
    assert!(plan.starts_with("paired 90 deg arcs at 7 mm"), "{plan}");
    // A name that is neither says what would do.
    let bad = keratoplan(&["simulate", "--plan", "rk5", "--mesh", "preview"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("reading plan rk5") && err.contains("rk4, rk8, arcs45"), "{err}");
}

#[test]
fn a_patient_is_a_file_or_a_schematic_eye_by_name() {
    let v = json(&["topo", "--patient", "steep", "--json"]);
    assert!(v["computed_from"].as_str().expect("text").contains("steep schematic eye"), "{v}");
    // The steep eye's apical radius is 7.3 mm: its central power is 337.5 / 7.3 D.
    assert!((v["central_power_d"].as_f64().expect("number") - 337.5 / 7.3).abs() < 1e-9, "{v}");
    let thin = json(&["topo", "--patient", "thin", "--json"]);
    assert!(thin["computed_from"].as_str().expect("text").contains("thickness 0.480"), "{thin}");
    let bad = keratoplan(&["topo", "--patient", "stiff"]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("default, steep, flat, with-the-rule, thin"), "{err}");
    // A file that is there but broken is named with what is wrong in it, and no word about names.
    let dir = tempfile::tempdir().expect("temporary directory");
    let broken = dir.path().join("broken.json");
    std::fs::write(&broken, r#"{"version": 1, "iop_mmhg": 500}"#).expect("written");
    let out = keratoplan(&["topo", "--patient", broken.to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("broken.json:1: field `iop_mmhg`"), "{err}");
    assert!(!err.contains("schematic eye"), "{err}");
}

/// `validate` on the patient's model writes its table, JSON, picture and page; a malformed literature file is
/// refused naming the case and the field, and an unknown model names the valid ones.
#[test]
fn validate_writes_the_table_and_refuses_a_malformed_file_by_case_and_field() {
    let dir = tempfile::tempdir().expect("tmp");
    let (json_path, png, html) = (dir.path().join("v.json"), dir.path().join("v.png"), dir.path().join("v.html"));
    let out = keratoplan(&[
        "validate",
        "--models",
        "patient",
        "--json",
        json_path.to_str().expect("utf-8"),
        "--png",
        png.to_str().expect("utf-8"),
        "--html",
        html.to_str().expect("utf-8"),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        text.contains("salz-1985-rk8") && text.contains("-9.06") && text.contains("compared by trend only"),
        "{text}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json_path).expect("json")).expect("valid");
    assert_eq!(v["rows"].as_array().expect("rows").len(), 9);
    let salz = &v["rows"][0];
    assert_eq!((salz["published"].as_f64(), salz["kind"].as_str()), (Some(-9.06), Some("cadaver-immediate")));
    assert!(salz["predictions"][0]["value"].as_f64().expect("a value") < 0.0, "RK 8 flattens");
    let img = image::open(&png).expect("a PNG");
    assert!(img.width() >= 1000 && img.height() >= 700);
    let page = std::fs::read_to_string(&html).expect("page");
    assert!(page.contains("data:image/png;base64,") && page.contains("lri-paralimbal-series"));

    let text = std::fs::read_to_string("assets/validation/literature.json").expect("the shipped file");
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, text.replacen("\"value\": -6.44", "\"value\": \"-6.44\"", 1)).expect("written");
    let out = keratoplan(&["validate", "--data", bad.to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("salz-1985-rk8.points[1].value"), "{err}");
    let out = keratoplan(&["validate", "--models", "patient,demiray-ish"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("demiray-ish") && err.contains("hgo"), "{err}");
    // The lamellar law is linear and not calibrated: it is validated as a patient's, not as a calibrated law.
    let out = keratoplan(&["validate", "--models", "patient,transversely-isotropic"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("valid: patient, linear, neo-hookean"), "{err}");
}

/// A stress-free simulate keeps the patient's reference in the cache directory: the next run reads it
/// (and says so) and gives the same numbers, `--no-cache` recovers it from the measured shape, and a
/// damaged entry is recomputed, said, and replaced.
#[test]
fn simulate_keeps_the_patient_s_reference_in_the_cache_directory() {
    let dir = tempfile::tempdir().expect("temp dir");
    let patient = dir.path().join("patient.json");
    std::fs::write(&patient, r#"{"version": 1, "name": "stress-free", "reference": "stress-free"}"#).expect("written");
    let cache = dir.path().join("cache");
    let run = |extra: &[&str], name: &str| -> (serde_json::Value, String) {
        let out_json = dir.path().join(name);
        let patient = patient.to_str().expect("utf-8");
        let mut args = vec!["simulate", "--patient", patient, "--mesh", "preview", "--json"];
        args.push(out_json.to_str().expect("utf-8"));
        args.extend_from_slice(extra);
        let out = Command::new(env!("CARGO_BIN_EXE_keratoplan"))
            .args(&args)
            .env("KERATOPLAN_CACHE_DIR", &cache)
            .output()
            .expect("runs");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v = serde_json::from_str(&std::fs::read_to_string(&out_json).expect("written")).expect("JSON");
        (v, String::from_utf8_lossy(&out.stdout).into_owned())
    };
    let (first, _) = run(&[], "first.json");
    assert_eq!(first["reference_cache"]["source"], "computed");
    let (second, text) = run(&[], "second.json");
    assert_eq!(second["reference_cache"]["source"], "disk");
    assert!(text.contains("read from the cache"), "{text}");
    assert_eq!(first["central_change_d"], second["central_change_d"]);
    let (cold, _) = run(&["--no-cache"], "cold.json");
    assert!(cold["reference_cache"].is_null());
    let a = first["central_change_d"].as_f64().expect("a number");
    let b = cold["central_change_d"].as_f64().expect("a number");
    assert!((a - b).abs() < 1e-3, "kept {a} D, recovered from the measured shape {b} D");
    let entry = std::fs::read_dir(cache.join("references"))
        .expect("the cache folder")
        .next()
        .expect("an entry")
        .expect("read")
        .path();
    std::fs::write(&entry, b"not an entry").expect("damaged");
    let (damaged, _) = run(&[], "damaged.json");
    assert_eq!(damaged["reference_cache"]["source"], "computed");
    assert!(damaged["reference_cache"]["discarded"].as_str().is_some_and(|d| d.contains("checksum")), "{damaged}");
    assert_eq!(damaged["central_change_d"], first["central_change_d"]);
}
