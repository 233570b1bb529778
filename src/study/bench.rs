//! `keratoplan bench`: the speed and memory figures the issues ask for, as a table.

use std::time::Instant;

use crate::cornea::Eye;
use crate::fem::{self, Ordering, State};
use crate::mesh::{self, ElementOrder, MeshOptions, Resolution};
use crate::plan::Preset;

use super::{SimulationOptions, simulate};

/// One row of the table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchRow {
    pub case: String,
    pub unknowns: usize,
    pub runs: usize,
    pub median_s: f64,
    pub min_s: f64,
    /// Peak resident memory of the process after this case (MiB); cases run smallest first, so this is
    /// the peak of this case or an earlier, smaller one.
    pub peak_rss_mib: Option<f64>,
}

/// Peak resident set size so far (Linux /proc), MiB.
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn time_runs(runs: usize, mut f: impl FnMut() -> Result<usize, String>) -> Result<(usize, f64, f64), String> {
    let mut times = Vec::with_capacity(runs);
    let mut unknowns = 0;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        unknowns = f()?;
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    Ok((unknowns, times[times.len() / 2], times[0]))
}

/// Median and minimum of each stage of a simulate over runs; stages the two inflations run side by side
/// report the slower of the two.
fn stage_rows(runs: &[super::Timings]) -> Vec<(&'static str, (f64, f64))> {
    let stat = |f: &dyn Fn(&super::Timings) -> f64| {
        let mut v: Vec<f64> = runs.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        (v.get(v.len() / 2).copied().unwrap_or(0.0), v.first().copied().unwrap_or(0.0))
    };
    vec![
        ("mesh", stat(&|t| t.mesh_s)),
        ("pattern", stat(&|t| t.intact.pattern_s.max(t.incised.pattern_s))),
        ("symbolic analysis", stat(&|t| t.intact.symbolic_s.max(t.incised.symbolic_s))),
        ("assembly (both models)", stat(&|t| t.intact.assemble_s)),
        ("factor + solve", stat(&|t| t.intact.factor_solve_s.max(t.incised.factor_solve_s))),
        ("optics", stat(&|t| t.optics_s)),
    ]
}

/// Run the benchmark cases on the default eye; `standard` adds the standard-mesh cases (slow).
pub fn run(runs: usize, standard: bool, mut report: impl FnMut(&BenchRow)) -> Result<Vec<BenchRow>, String> {
    let eye = Eye::default_eye();
    let mut rows = Vec::new();
    let mut push = |case: &str, runs: usize, r: (usize, f64, f64)| {
        let row = BenchRow {
            case: case.into(),
            unknowns: r.0,
            runs,
            median_s: r.1,
            min_s: r.2,
            peak_rss_mib: peak_rss_mib(),
        };
        report(&row);
        rows.push(row);
    };
    let rk8 = Preset::Rk8.plan();
    let rk4 = Preset::Rk4.plan();
    let opts = MeshOptions::new(Resolution::Standard, ElementOrder::Quadratic);
    push(
        "mesh: RK8, standard, quadratic",
        runs,
        time_runs(runs, || mesh::build(&eye, &rk8, &opts).map(|m| 3 * m.nodes.len()).map_err(|e| e.to_string()))?,
    );
    let preview = SimulationOptions::new(Resolution::Preview);
    let mut stages = Vec::new();
    let r = time_runs(runs, || {
        let o = simulate(&eye, &rk4, &preview, None).map_err(|e| e.to_string())?;
        stages.push(o.timings_s);
        Ok(o.unknowns)
    })?;
    push("simulate: RK4, preview (linear), both inflations + map", runs, r);
    for (name, rows) in stage_rows(&stages) {
        push(&format!("  stage: {name}"), runs, (r.0, rows.0, rows.1));
    }
    if standard {
        let m = mesh::build(&eye, &rk4, &opts).map_err(|e| e.to_string())?;
        for ordering in [Ordering::NestedDissection, Ordering::Amd] {
            push(
                &format!("inflate: RK4 incised, standard (quadratic), {ordering:?}"),
                1,
                time_runs(1, || {
                    fem::inflate(&m, &eye, State::Incised, ordering).map(|s| s.unknowns).map_err(|e| e.to_string())
                })?,
            );
        }
        let standard = SimulationOptions::new(Resolution::Standard);
        push(
            "simulate: RK4, standard (quadratic), both inflations + map",
            runs,
            time_runs(runs, || simulate(&eye, &rk4, &standard, None).map(|o| o.unknowns).map_err(|e| e.to_string()))?,
        );
    }
    Ok(rows)
}
