//! Bad input gets a clear error naming the file, the line and the field; nothing panics.

use std::path::Path;

use keratoplan_core::cornea::{ElevationGrid, MeridianCurvature, ReconstructedSurface, parse_patient};

fn patient_error(text: &str) -> String {
    match parse_patient("patient.json", text, Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/patients")))
    {
        Ok(_) => panic!("accepted bad patient file:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn assert_names(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "error message `{msg}` does not mention `{p}`");
    }
}

#[test]
fn malformed_and_truncated_json() {
    let msg = patient_error("{\"version\": 1,\n \"anterior\": {\"type\": \"conic\", \"radius_mm\": 7.7,,}\n}");
    assert_names(&msg, &["patient.json:2:", "invalid patient file"]);
    let msg = patient_error("{\"version\": 1,\n \"anterior\": {\"type\": \"conic\",\n");
    assert_names(&msg, &["patient.json:3:", "EOF"]);
    // JSON has no NaN literal; it must be reported, not read as a number.
    let msg = patient_error("{\"version\": 1,\n \"iop_mmhg\": NaN}");
    assert_names(&msg, &["patient.json:2:"]);
}

#[test]
fn out_of_range_fields_name_field_and_line() {
    let msg = patient_error("{\"version\": 1,\n \"thickness\": {\n  \"central_mm\": 0.0\n }\n}");
    assert_names(&msg, &["patient.json:3:", "field `thickness.central_mm`", "out of range"]);
    let msg = patient_error("{\"version\": 1,\n\"material\": {\"model\": \"linear\", \"poisson\": 0.5}}");
    assert_names(&msg, &["patient.json:2:", "material.poisson"]);
    let msg = patient_error("{\"version\": 1, \"iop_mmhg\": -3}");
    assert_names(&msg, &["patient.json:1:", "iop_mmhg"]);
    let msg = patient_error("{\"version\": 2}");
    assert_names(&msg, &["field `version`", "not supported"]);
    let msg = patient_error(
        "{\"version\": 1,\n \"anterior\": {\"type\": \"toric\", \"flat_radius_mm\": 7.5, \"steep_radius_mm\": 7.9, \"steep_axis_deg\": 90}}",
    );
    assert_names(&msg, &["patient.json:2:", "anterior.steep_radius_mm", "larger than the flat radius"]);
}

#[test]
fn unknown_types_and_models() {
    let msg = patient_error("{\"version\": 1,\n \"anterior\": {\"type\": \"ellipsoid\", \"radius_mm\": 7.7}}");
    assert_names(&msg, &["patient.json:2:", "unknown variant `ellipsoid`"]);
    let msg = patient_error("{\"version\": 1,\n \"material\": {\"model\": \"ogden\"}}");
    assert_names(&msg, &["patient.json", "material.model", "unknown model \"ogden\"", "neo-hookean"]);
    let msg = patient_error("{\"version\": 1,\n \"material\": {\"model\": \"hgo\", \"young_mpa\": 3}}");
    assert_names(&msg, &["patient.json", "material.young_mpa", "no field young_mpa", "kappa"]);
    let msg = patient_error(
        "{\"version\": 1, \"zernike\": {\"radius_mm\": 4, \"terms\": [{\"n\": 3, \"m\": 2, \"um\": 1}]}}",
    );
    assert_names(&msg, &["zernike.terms", "not a Zernike polynomial"]);
}

#[test]
fn thickness_that_vanishes_is_rejected() {
    // A posterior conic far steeper than the anterior one cuts through it inside the limbus.
    let msg = patient_error("{\"version\": 1,\n \"posterior\": {\"type\": \"conic\", \"radius_mm\": 9.5}}");
    assert_names(&msg, &["field `posterior`", "thick"]);
}

#[test]
fn missing_topography_file() {
    let msg = patient_error(
        "{\"version\": 1,\n \"anterior\": {\"type\": \"topography\", \"file\": \"nope.csv\", \"format\": \"meridian-curvature\"}}",
    );
    assert_names(&msg, &["patient.json:2:", "anterior.file", "nope.csv"]);
}

fn meridian_csv(rows: impl Fn(usize, f64) -> Option<String>) -> String {
    let mut s = String::from("# curvature: tangential\n# unit: diopter\nmeridian_deg,radius_mm,value\n");
    for j in 0..8 {
        for i in 0..=24 {
            if let Some(row) = rows(j, i as f64 * 0.25) {
                s += &row;
                s += "\n";
            }
        }
    }
    s
}

fn topo_error(text: &str) -> String {
    match MeridianCurvature::parse("meridians.csv", text)
        .and_then(|d| ReconstructedSurface::from_meridians("meridians.csv", &d))
    {
        Ok(_) => panic!("accepted bad topography:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// The control for the refusals below: the same file with good values reads and rebuilds into the sphere
/// it describes (43 D of tangential power everywhere: radius 337.5 / 43 mm).
#[test]
fn good_meridian_file_is_accepted() {
    use keratoplan_core::cornea::Surface;
    let text = meridian_csv(|j, r| Some(format!("{},{r},43.0", j as f64 * 45.0)));
    let data = MeridianCurvature::parse("m.csv", &text).expect("valid file");
    let surface = ReconstructedSurface::from_meridians("m.csv", &data).expect("rebuilds");
    assert_eq!(surface.meridian_count(), 8);
    let radius = 337.5 / 43.0;
    for (x, y) in [(0.0f64, 0.0f64), (1.0, 0.5), (-2.0, 1.5), (0.0, -2.5)] {
        let expect = radius - (radius * radius - x * x - y * y).sqrt();
        let sag = surface.elevation(x, y).abs();
        assert!((sag - expect).abs() < 1e-6, "sag at ({x}, {y}): {sag} mm against the sphere's {expect} mm");
    }
}

#[test]
fn bad_meridian_files() {
    // NaN value: line 4 is the first data row.
    let msg = topo_error(&meridian_csv(|j, r| {
        Some(format!("{},{r},{}", j as f64 * 45.0, if j == 0 && r == 0.0 { "NaN" } else { "43" }))
    }));
    assert_names(&msg, &["meridians.csv:4:", "field `value`", "not a finite number"]);
    // Truncated final row.
    let mut t = meridian_csv(|j, r| Some(format!("{},{r},43", j as f64 * 45.0)));
    t.push_str("315,6.25");
    let lines = t.lines().count();
    assert_names(&topo_error(&t), &[&format!("meridians.csv:{lines}:"), "truncated"]);
    // Duplicate radius.
    let msg = topo_error(&meridian_csv(|j, r| {
        let r = if j == 2 && (r - 0.5).abs() < 1e-9 { 0.25 } else { r };
        Some(format!("{},{r},43", j as f64 * 45.0))
    }));
    assert_names(&msg, &["duplicate radius 0.25 mm in meridian 90 deg", "field `radius_mm`"]);
    // Unsorted radii.
    let msg = topo_error(&meridian_csv(|j, r| {
        let r = if j == 1 && (r - 1.0).abs() < 1e-9 { 0.1 } else { r };
        Some(format!("{},{r},43", j as f64 * 45.0))
    }));
    assert_names(&msg, &["must increase", "meridian 45 deg"]);
    // A missing meridian.
    let msg = topo_error(&meridian_csv(|j, r| (j != 5).then(|| format!("{},{r},43", j as f64 * 45.0))));
    assert_names(&msg, &["missing meridian(s) at 225.00 deg", "field `meridian_deg`"]);
    // Curvature too steep to integrate: 20 mm^-1... 120 D makes sin(theta) reach 1 inside 3 mm.
    let msg = topo_error(&meridian_csv(|j, r| {
        Some(format!("{},{r},{}", j as f64 * 45.0, if j == 3 { 160.0 } else { 43.0 }))
    }));
    assert_names(&msg, &["meridian 135 deg", "too steep to integrate", "field `value`"]);
    // Missing directives and header.
    assert_names(&topo_error("meridian_deg,radius_mm,value\n0,0,43\n"), &["# curvature"]);
    assert_names(&topo_error("# curvature: axial\n# unit: diopter\n0,0,43\n"), &["meridians.csv:3:", "header"]);
    assert_names(
        &topo_error("# curvature: axial\n# unit: furlongs\nmeridian_deg,radius_mm,value\n0,0,43\n"),
        &["meridians.csv:2:", "field `unit`"],
    );
    assert_names(&topo_error(""), &["no header"]);
    // Negative curvature values and out-of-range meridians.
    assert_names(
        &topo_error(&meridian_csv(|j, r| {
            Some(format!("{},{r},{}", j as f64 * 45.0, if j == 1 { -4.0 } else { 43.0 }))
        })),
        &["must be positive", "field `value`"],
    );
    // More meridians than are read (the transform would take minutes).
    let mut t = String::from("# curvature: tangential\n# unit: diopter\nmeridian_deg,radius_mm,value\n");
    for j in 0..2000 {
        for r in [0.0, 2.0, 4.0, 6.0] {
            t += &format!("{},{r},43\n", j as f64 * 0.18);
        }
    }
    assert_names(&topo_error(&t), &["2000 meridians found; at most 1440", "field `meridian_deg`"]);
    // A radius far outside any cornea (a unit error): refused on its line, not integrated out to it (1e300
    // overflowed the integration grid's size and panicked).
    let mut t = meridian_csv(|j, r| Some(format!("{},{r},43", j as f64 * 45.0)));
    t.push_str("315,1e300,43\n");
    let lines = t.lines().count();
    assert_names(&topo_error(&t), &[&format!("meridians.csv:{lines}:"), "field `radius_mm`", "radius 1e300 mm"]);
}

#[test]
fn bad_elevation_grids() {
    let grid = |skip: Option<(i32, i32)>, dup: bool, nan: bool| {
        let mut s = String::from("x_mm,y_mm,sag_mm\n");
        for j in -5..=5 {
            for i in -5..=5 {
                if skip == Some((i, j)) {
                    continue;
                }
                let v = if nan && i == 0 && j == 0 {
                    "nan".to_string()
                } else {
                    format!("{}", 0.01 * (i * i + j * j) as f64)
                };
                s += &format!("{i},{j},{v}\n");
            }
        }
        if dup {
            s += "1,1,0.02\n";
        }
        s
    };
    ElevationGrid::parse("g.csv", &grid(None, false, false)).expect("complete grid");
    let e = |t: &str| ElevationGrid::parse("grid.csv", t).expect_err("bad grid").to_string();
    assert_names(&e(&grid(Some((2, 3)), false, false)), &["grid.csv", "incomplete", "(2, 3)"]);
    assert_names(&e(&grid(None, true, false)), &["grid.csv:123:", "duplicate grid point (1, 1)"]);
    // Coordinates that differ only by rounding are one point, and the message says so.
    let near = grid(None, false, false) + "1.0000000001,1,0.02\n";
    assert_names(&e(&near), &["grid.csv:123:", "(1.0000000001, 1)", "as (1, 1)", "within 1e-9 mm are one point"]);
    assert_names(&e(&grid(None, false, true)), &["grid.csv:", "field `sag_mm`", "not a finite number"]);
    assert_names(&e("x_mm,y_mm\n1,2\n"), &["grid.csv:1:", "header"]);
    let far = grid(None, false, false).replacen("\n-5,-5,", "\n-5e300,-5,", 1);
    assert_names(&e(&far), &["grid.csv:2:", "field `x_mm`", "x_mm -5e300 is more than 12 mm"]);
}

/// The error `eye_with_topography` gives for a topography file with this text.
fn topography_eye_error(name: &str, text: &str) -> String {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join(name);
    std::fs::write(&path, text).expect("written");
    match keratoplan_core::cornea::eye_with_topography(&keratoplan_core::cornea::Eye::seed_linear(), &path) {
        Ok(_) => panic!("accepted a topography no cornea has:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn topographies_no_cornea_has_are_refused() {
    // Both readers accept these files; the surfaces they make are no cornea, and every number from them was
    // nonsense: 0 D Sim-K, a NaN central power.
    let grid = |sag: &dyn Fn(i32, i32) -> f64| {
        let mut s = String::from("x_mm,y_mm,sag_mm\n");
        for j in -6..=6 {
            for i in -6..=6 {
                s += &format!("{i},{j},{}\n", sag(i, j));
            }
        }
        s
    };
    let msg = topography_eye_error("flat.csv", &grid(&|_, _| 0.0));
    assert_names(&msg, &["flat.csv", "field `anterior`", "radius of curvature at the apex is infinite"]);
    let msg =
        topography_eye_error("huge.csv", &grid(&|i, j| if i == 1 { 1e300 } else { f64::from(i * i + j * j) / 15.4 }));
    assert_names(&msg, &["huge.csv", "at the apex is undefined"]);
    // 1 mm of sag at 1 mm from the apex: an apical radius of 0.5 mm.
    let msg = topography_eye_error("steep.csv", &grid(&|i, j| f64::from(i * i + j * j)));
    assert_names(&msg, &["radius of curvature at the apex is 0.500 mm", "between 3.5 and 20 mm"]);
    let msg = topography_eye_error(
        "flat-dioptres.csv",
        &meridian_csv(|j, r| Some(format!("{},{r},1e-300", j as f64 * 45.0))),
    );
    assert_names(&msg, &["flat-dioptres.csv", "infinite"]);
    // A sphere of 7.7 mm joined to a bowl 8 mm deep beyond 4 mm: right at the apex, not inside the limbus.
    let msg = topography_eye_error(
        "deep.csv",
        &grid(&|i, j| {
            let r2 = f64::from(i * i + j * j);
            if r2 > 16.0 { 8.0 } else { 7.7 - (7.7f64 * 7.7 - r2).sqrt() }
        }),
    );
    assert_names(&msg, &["deep.csv", "mm behind the apex at", "between -0.5 and 6 mm"]);
}
