//! Studies from the command line: sweeps whose rows are single simulates, shards that merge back into the
//! whole sweep, inverse planning against a sweep, the seed study's figures and the HTML report in a real
//! browser.

use std::path::Path;
use std::process::Command;

use keratoplan_core::cornea::Eye;
use keratoplan_core::plan::{Incision, Preset};
use keratoplan_core::study::{SimulationOptions, simulate};

/// The seed's linear cornea on the default eye's shape, for the tests of the studies' mechanics (a tenth
/// of a second a case; the default calibrated cornea has its own tests).
const SEED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/patients/seed-linear.json");

/// A preview sweep of paired 60 deg arcs' arc on the seed's cornea; its values follow.
const ARC_SWEEP: [&str; 10] =
    ["sweep", "--patient", SEED, "--plan", "arcs60", "--mesh", "preview", "--param", "arc_deg", "--values"];

fn keratoplan(dir: &Path, args: &[&str]) -> std::process::Output {
    let runtime = dir.join("runtime");
    std::fs::create_dir_all(&runtime).expect("runtime dir");
    Command::new(env!("CARGO_BIN_EXE_keratoplan"))
        .args(args)
        .current_dir(dir)
        .env("XDG_RUNTIME_DIR", &runtime)
        .env("KERATOPLAN_CACHE_DIR", dir.join("cache"))
        .output()
        .expect("binary runs")
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let out = keratoplan(dir, args);
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{args:?} failed: {stderr}");
    stderr
}

fn failure(dir: &Path, args: &[&str]) -> String {
    let out = keratoplan(dir, args);
    assert!(!out.status.success(), "{args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A CSV as header and rows (the csv crate reads the error column's quoting).
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = r.headers().expect("header").iter().map(str::to_string).collect();
    let rows = r.records().map(|r| r.expect("row").iter().map(str::to_string).collect()).collect();
    (header, rows)
}

/// The JSON value at a dotted path (`keratometric_change_d.horizontal`, `apex_displacement_mm.2`).
fn at_path<'a>(v: &'a serde_json::Value, path: &str) -> Option<&'a serde_json::Value> {
    path.split('.').try_fold(v, |v, k| match k.parse::<usize>() {
        Ok(i) if v.is_array() => v.get(i),
        _ => v.get(k),
    })
}

#[test]
fn a_sweep_s_rows_are_single_simulates_number_for_number() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    ok(
        d,
        &[
            "sweep",
            "--patient",
            SEED,
            "--plan",
            "rk4",
            "--mesh",
            "preview",
            "--param",
            "optical_zone_mm",
            "--values",
            "3,3.5",
            "--param",
            "iop_mmhg",
            "--range",
            "10:20:10",
            "--csv",
            "sweep.csv",
            "--png",
            "sweep.png",
            "--svg",
            "sweep.svg",
        ],
    );
    let (header, rows) = read_csv(&d.join("sweep.csv"));
    assert_eq!(&header[..3], ["case", "optical_zone_mm", "iop_mmhg"]);
    assert_eq!(header.last().map(String::as_str), Some("error"));
    assert_eq!(rows.len(), 4, "a 2 x 2 grid");
    let expected = [(3.0, 10.0), (3.0, 20.0), (3.5, 10.0), (3.5, 20.0)];
    let mut compared = 0;
    for (row, &(oz, iop)) in rows.iter().zip(&expected) {
        assert_eq!(
            (row[1].parse::<f64>().unwrap(), row[2].parse::<f64>().unwrap()),
            (oz, iop),
            "first parameter slowest"
        );
        assert_eq!(row.last().map(String::as_str), Some(""), "no error");
        // The same case made by hand, not through the sweep's parameter code.
        let mut eye = Eye::seed_linear();
        eye.iop_mmhg = iop;
        let mut plan = Preset::Rk4.plan();
        if let Incision::Radial { optical_zone_mm, .. } = &mut plan.incisions[0] {
            *optical_zone_mm = oz;
        }
        let outcome = simulate(&eye, &plan, &SimulationOptions::new(keratoplan_core::mesh::Resolution::Preview), None)
            .expect("simulates");
        let json = serde_json::to_value(&outcome).expect("JSON");
        for (name, cell) in header.iter().zip(row).skip(3).filter(|(n, _)| *n != "error" && !n.starts_with("timings_s"))
        {
            let v = at_path(&json, name).unwrap_or_else(|| panic!("column {name} is not in simulate's JSON"));
            let want = if v.is_null() { String::new() } else { v.to_string() };
            assert_eq!(cell, &want, "case oz {oz}, iop {iop}: {name}");
            compared += 1;
        }
    }
    assert!(compared > 300, "only {compared} numbers compared");
    for picture in ["sweep.png", "sweep.svg"] {
        assert!(std::fs::metadata(d.join(picture)).is_ok_and(|m| m.len() > 5_000), "{picture} written");
    }
    let svg = std::fs::read_to_string(d.join("sweep.svg")).expect("svg");
    assert!(svg.contains("optical zone (mm)") && svg.contains("central change (D)"), "axis labels with units");
    assert!(
        svg.contains("seed linear schematic eye") && svg.contains("preview mesh"),
        "the caption names eye and mesh"
    );
}

#[test]
fn shards_merge_into_the_unsharded_sweep_in_any_order_and_other_sweeps_are_refused() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let sweep = |extra: &[&str], values: &str| {
        let mut args = ARC_SWEEP.to_vec();
        args.push(values);
        args.extend_from_slice(extra);
        ok(d, &args);
    };
    sweep(&["--csv", "whole.csv"], "30,45,60,75,90");
    sweep(&["--csv", "part1.csv", "--shard", "1/2"], "30,45,60,75,90");
    sweep(&["--csv", "part2.csv", "--shard", "2/2"], "30,45,60,75,90");
    sweep(&["--csv", "other2.csv", "--shard", "2/2"], "30,45,60,75");
    let part = std::fs::read_to_string(d.join("part1.csv")).expect("part");
    assert!(part.starts_with("# keratoplan sweep part 1/2: {"), "a part carries the sweep's definition");
    ok(d, &["merge", "part2.csv", "part1.csv", "--csv", "merged.csv"]);
    let (h1, r1) = read_csv(&d.join("whole.csv"));
    let (h2, r2) = read_csv(&d.join("merged.csv"));
    assert_eq!(h1, h2);
    assert_eq!(r1.len(), 5);
    for (a, b) in r1.iter().zip(&r2) {
        for ((name, x), y) in h1.iter().zip(a).zip(b) {
            if !name.starts_with("timings_s") {
                assert_eq!(x, y, "case {}: {name}", a[0]);
            }
        }
    }
    let e = failure(d, &["merge", "part1.csv", "other2.csv", "--csv", "bad.csv"]);
    assert!(e.contains("other2.csv is a part of another sweep") && e.contains("parameters"), "{e}");
    let e = failure(d, &["merge", "part1.csv", "--csv", "bad.csv"]);
    assert!(e.contains("shards missing: 2/2"), "{e}");
    let e = failure(d, &["merge", "whole.csv", "--csv", "bad.csv"]);
    assert!(e.contains("whole.csv: not a sweep part"), "{e}");
}

#[test]
fn fit_lands_within_the_sweep_s_interpolation_and_says_when_a_target_is_out_of_reach() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    ok(d, &[&ARC_SWEEP[..], &["30,40,50,60,70,80,90", "--csv", "arcs.csv"]].concat());
    let (header, rows) = read_csv(&d.join("arcs.csv"));
    let col = header.iter().position(|h| h == "induced_cylinder_d").expect("column");
    let points: Vec<(f64, f64)> = rows.iter().map(|r| (r[1].parse().unwrap(), r[col].parse().unwrap())).collect();
    let target = 1.5;
    let i =
        points.windows(2).position(|w| (w[0].1 - target) * (w[1].1 - target) <= 0.0).expect("the sweep crosses 1.5 D");
    let ((x0, y0), (x1, y1)) = (points[i], points[i + 1]);
    let interpolated = x0 + (target - y0) * (x1 - x0) / (y1 - y0);
    let fit_args =
        ["fit", "--patient", SEED, "--plan", "arcs60", "--mesh", "preview", "--param", "arc_deg", "--range", "20:90"];
    ok(d, &[&fit_args[..], &["--target", "induced_cylinder_d=1.5", "--json", "fit.json"]].concat());
    let fit: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("fit.json")).expect("json")).expect("JSON");
    let value = fit["value"].as_f64().expect("value");
    let reached = fit["reached"].as_f64().expect("reached");
    let evaluations = fit["evaluations"].as_array().expect("evaluations");
    assert!(value >= x0 && value <= x1, "{value} deg outside the sweep's bracket [{x0}, {x1}]");
    assert!((value - interpolated).abs() < 0.2 * (x1 - x0), "{value} deg against the sweep's {interpolated:.2}");
    assert!((reached - target).abs() <= 0.01, "reached {reached} D");
    assert!(evaluations.len() <= 10, "{} preview solves", evaluations.len());
    assert!(evaluations.iter().all(|e| e["mesh"] == "preview" && e["value"].is_number() && e["output"].is_number()));
    assert_eq!(
        (fit["param"].as_str(), fit["output"].as_str(), fit["target"].as_f64()),
        (Some("arc_deg"), Some("induced_cylinder_d"), Some(1.5))
    );
    let fit_to = |target: &str| failure(d, &[&fit_args[..], &["--target", target]].concat());
    let e = fit_to("induced_cylinder_d=9");
    assert!(e.contains("out of reach") && e.contains("the nearest reached is") && e.contains("at arc_deg = 90"), "{e}");
    let e = fit_to("cylinder=1");
    assert!(e.contains("unknown output `cylinder`") && e.contains("induced_cylinder_d"), "{e}");
    // The output is checked before any file is read or any model solved: with a patient file that does not
    // exist, the error is still the output's.
    let e = failure(
        d,
        &["fit", "--patient", "no-such.json", "--param", "arc_deg", "--range", "20:90", "--target", "cylinder=1"],
    );
    assert!(e.contains("--target: unknown output `cylinder`") && !e.contains("no-such.json"), "{e}");
}

#[test]
fn bad_sweeps_say_what_is_wrong_and_a_failing_case_leaves_the_others() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let base = ["sweep", "--patient", SEED, "--plan", "rk4", "--mesh", "preview", "--csv", "x.csv"];
    let run = |extra: &[&str]| failure(d, &[&base[..], extra].concat());
    // A misspelled --plot output is refused before the first case is solved.
    let e = run(&["--param", "optical_zone_mm", "--values", "3", "--png", "x.png", "--plot", "central_chang_d"]);
    assert!(e.contains("--plot: unknown output `central_chang_d`") && e.contains("central_change_d"), "{e}");
    assert!(!d.join("x.csv").exists(), "no case was solved");
    let e = run(&["--param", "zone", "--values", "1"]);
    assert!(e.contains("unknown parameter `zone`") && e.contains("optical_zone_mm") && e.contains("iop_mmhg"), "{e}");
    assert!(run(&["--param", "optical_zone_mm", "--range", "5:3:0.5"]).contains("reversed"));
    assert!(run(&["--param", "optical_zone_mm", "--range", "3:5:0"]).contains("the step must be positive"));
    assert!(run(&["--param", "poisson", "--values", "0.45,0.7"]).contains("poisson = 0.7 is outside"));
    assert!(run(&["--param", "optical_zone_mm"]).contains("give its values after it"));
    assert!(run(&["--param", "arc_deg", "--values", "30"]).contains("no incision of plan"));
    // An optical zone beyond the cuts' outer end (9 mm) cannot be cut: that case says so, the others finish.
    ok(d, &[&base[..], &["--param", "optical_zone_mm", "--values", "3,9.5,4"]].concat());
    let (header, rows) = read_csv(&d.join("x.csv"));
    let error = header.len() - 1;
    let central = header.iter().position(|h| h == "central_change_d").expect("column");
    assert_eq!(rows.len(), 3);
    assert!(rows[1][error].contains("incision 1"), "the failed case names the incision: {:?}", rows[1][error]);
    assert!(rows[1][central].is_empty());
    for r in [&rows[0], &rows[2]] {
        assert!(r[error].is_empty() && r[central].parse::<f64>().is_ok(), "{r:?}");
    }
}

#[test]
fn the_seed_study_reproduces_the_trends_with_a_figure_each() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    ok(d, &["study", "seed", "--out", "seed", "--mesh", "preview"]);
    let index = std::fs::read_to_string(d.join("seed/index.md")).expect("index.md");
    let central = |stem: &str| -> Vec<(f64, f64)> {
        let (header, rows) = read_csv(&d.join(format!("seed/{stem}.csv")));
        let c = header.iter().position(|h| h == "central_change_d").expect("column");
        rows.iter().map(|r| (r[1].parse().unwrap(), r[c].parse().unwrap())).collect()
    };
    for stem in ["length", "optical-zone", "depth", "young", "poisson", "iop"] {
        for ext in ["png", "svg", "csv"] {
            assert!(d.join(format!("seed/{stem}.{ext}")).is_file(), "{stem}.{ext}");
            assert!(index.contains(&format!("({stem}.{ext})")), "index.md links {stem}.{ext}");
        }
    }
    // Longer cuts flatten more, with diminishing returns; a larger optical zone flattens less; deeper cuts
    // flatten more; the linear model's effect goes as IOP / E.
    let l = central("length");
    assert!(l.windows(2).all(|w| w[1].1 < w[0].1), "longer flattens more: {l:?}");
    let (first, last) = (l[1].1 - l[0].1, l[l.len() - 1].1 - l[l.len() - 2].1);
    assert!(last.abs() < first.abs(), "diminishing returns: first step {first}, last {last}");
    let oz = central("optical-zone");
    assert!(oz.windows(2).all(|w| w[1].1 > w[0].1), "a larger optical zone flattens less: {oz:?}");
    let depth = central("depth");
    assert!(depth.windows(2).all(|w| w[1].1 < w[0].1), "deeper flattens more: {depth:?}");
    let iop = central("iop");
    let at = |v: &[(f64, f64)], x: f64| v.iter().find(|p| (p.0 - x).abs() < 1e-9).map(|p| p.1).expect("value");
    let ratio = at(&iop, 30.0) / at(&iop, 15.0);
    assert!((ratio - 2.0).abs() < 0.05, "twice the IOP, twice the effect: {ratio}");
    let young = central("young");
    let ratio = at(&young, 2.0) / at(&young, 4.0);
    assert!((ratio - 2.0).abs() < 0.05, "half the modulus, twice the effect: {ratio}");
}

#[test]
fn the_report_opens_in_a_browser_and_holds_the_numbers_simulate_gives() {
    let chromium = ["chromium", "chromium-browser"]
        .into_iter()
        .find(|c| Command::new(c).arg("--version").output().is_ok_and(|o| o.status.success()))
        .expect("headless Chromium not found: install the Debian package chromium (.ci/run does)");
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    ok(d, &["report", "--plan", "rk4", "--compare", "arcs60", "--mesh", "preview", "--out", "report.html"]);
    let html = std::fs::read_to_string(d.join("report.html")).expect("report");
    assert!(!html.contains("src=\"http") && !html.contains("src=\"file"), "self-contained: every picture embedded");
    assert!(html.matches("data:image/png;base64,").count() >= 5, "two maps, two displacement views, A - B");
    for plan in ["rk4", "arcs60"] {
        ok(d, &["simulate", "--plan", plan, "--mesh", "preview", "--json", "s.json"]);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("s.json")).expect("json")).expect("JSON");
        for key in ["central_change_d", "induced_cylinder_d", "max_principal_stress_mpa", "unknowns"] {
            let n = v[key].to_string();
            assert!(html.contains(&format!("<td>{key}</td><td>{n}</td>")), "{plan}: {key} = {n} is in the report");
        }
    }
    let shot = d.join("report.png");
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1280,1600",
        ])
        .arg(format!("--user-data-dir={}", d.join("profile").display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", d.join("report.html").display()))
        .output()
        .expect("chromium runs");
    assert!(shot.is_file(), "no screenshot: {}", String::from_utf8_lossy(&out.stderr));
    let img = image::open(&shot).expect("PNG").to_rgb8();
    // The refractive-change maps' colours: RK's blue flattening and the arcs' red steepening.
    let (mut blue, mut red) = (0, 0);
    for p in img.pixels() {
        let [r, g, b] = p.0;
        blue += usize::from(b > 150 && b as i32 - r as i32 > 70 && g < 180);
        red += usize::from(r > 170 && r as i32 - b as i32 > 60 && g < 150);
    }
    assert!(blue > 5_000 && red > 1_000, "the maps are on the page: {blue} blue, {red} red pixels");
}

#[test]
fn an_interrupted_sweep_keeps_the_cases_it_finished() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    let mut child = Command::new(env!("CARGO_BIN_EXE_keratoplan"))
        .args(["sweep", "--patient", SEED, "--plan", "rk4", "--mesh", "preview", "--param", "optical_zone_mm"])
        .args(["--range", "2:4.99:0.01"])
        .args(["--csv", "long.csv"])
        .current_dir(d)
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("starts");
    // The table so far is written every 5 s; 300 preview cases take far longer than the 9 s waited here.
    std::thread::sleep(std::time::Duration::from_secs(9));
    child.kill().expect("killed");
    let _ = child.wait();
    let (header, rows) = read_csv(&d.join("long.csv"));
    assert!(!rows.is_empty() && rows.len() < 300, "{} of 300 cases kept", rows.len());
    let central = header.iter().position(|h| h == "central_change_d").expect("column");
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), header.len(), "row {i} is whole");
        assert!(r[central].parse::<f64>().is_ok(), "row {i} has its numbers");
    }
}

/// A finite-strain model's fields sweep like any other parameter (`material.NAME`), and a field the
/// patient's model lacks is refused before solving, naming the model's own.
#[test]
fn a_material_field_sweeps_and_one_the_model_lacks_is_refused() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path();
    std::fs::write(
        d.join("exp.json"),
        r#"{"version": 1, "name": "exponential cornea", "material": {"model": "exponential", "g_mpa": 0.47}}"#,
    )
    .expect("patient");
    let base = ["sweep", "--patient", "exp.json", "--plan", "rk4", "--mesh", "preview", "--csv", "m.csv"];
    ok(d, &[&base[..], &["--param", "material.g_mpa", "--values", "0.3,0.6"]].concat());
    let (header, rows) = read_csv(&d.join("m.csv"));
    let central = header.iter().position(|h| h == "central_change_d").expect("column");
    let c: Vec<f64> = rows.iter().map(|r| r[central].parse().expect("a number")).collect();
    assert_eq!(c.len(), 2);
    // A stiffer matrix flattens less: the effect shrinks with G.
    assert!(c[0] < 0.0 && c[1] < 0.0 && c[1].abs() < c[0].abs(), "central change at G 0.3 / 0.6: {c:?}");
    let e = failure(
        d,
        &[
            "sweep",
            "--plan",
            "rk4",
            "--mesh",
            "preview",
            "--csv",
            "x.csv",
            "--param",
            "material.kappa",
            "--values",
            "0.1",
        ],
    );
    assert!(e.contains("material.kappa is not a parameter of this eye's demiray material"), "{e}");
    let e = failure(d, &[&base[..], &["--param", "young_mpa", "--values", "3"]].concat());
    assert!(e.contains("exponential") && e.contains("material.g_mpa"), "{e}");
}
