//! `keratoplan sweep`: a parametric study, one simulate per case of a grid, a CSV row per case, plots; and
//! `--shard K/N`, which runs one slice and writes its part for `keratoplan merge`.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{ArgMatches, Args};
use indicatif::{ProgressBar, ProgressStyle};

use keratoplan_core::study::outputs::Output;
use keratoplan_core::study::sweep::{CaseRow, ParamSpec, Shard, Sweep, parse_range, parse_values};
use keratoplan_core::study::table::Table;

use super::inputs::{PATIENT_HELP, PLAN_HELP, load_eye, load_plan_for};
use super::plot::{PlotSpec, write_plot};
use super::values::MeshArg;

/// Seconds between writes of the table so far.
const PARTIAL_WRITE_S: f64 = 5.0;

/// Cases solved at once by default: measured faster than one at a time on two cores (docs/performance.md).
pub const DEFAULT_JOBS: usize = 2;

/// Run a parametric study: every case of a grid of parameter values simulated, one CSV row each.
#[derive(Debug, Args)]
pub struct SweepArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long, default_value = "default", help = PLAN_HELP)]
    plan: String,
    /// A parameter to vary, followed by its --values or --range; repeat for a grid. A plan field of every
    /// incision that has it (optical_zone_mm, outer_diameter_mm, length_mm, depth_fraction, depth_um,
    /// count, arc_deg, axis_deg, distance_mm), or of one as incisions[i].NAME (i from 0), or the eye's
    /// young_mpa, poisson, iop_mmhg, central_mm.
    #[arg(long = "param", required = true)]
    params: Vec<String>,
    /// The values of the --param before it: a,b,c.
    #[arg(long)]
    values: Vec<String>,
    /// The values of the --param before it: start:stop:step (stop included).
    #[arg(long)]
    range: Vec<String>,
    #[arg(long, value_enum, default_value_t = MeshArg::Standard)]
    mesh: MeshArg,
    /// The table: one row per case (with --shard, this shard's part).
    #[arg(long)]
    csv: PathBuf,
    /// Plot the --plot outputs against the first parameter (one line per value of a second).
    #[arg(long)]
    png: Option<PathBuf>,
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Outputs to plot, by their column names.
    #[arg(long, value_delimiter = ',', default_value = "central_change_d")]
    plot: Vec<String>,
    /// Cases solved at once (each case's solve uses the same two threads).
    #[arg(long, default_value_t = DEFAULT_JOBS)]
    jobs: usize,
    /// Run only the K-th of N slices of the cases (K from 1) and write its part.
    #[arg(long)]
    shard: Option<String>,
}

/// Pair each --param with the --values or --range that follows it on the command line.
fn pair_params(args: &SweepArgs, matches: Option<&ArgMatches>) -> Result<Vec<ParamSpec>> {
    let indices =
        |id: &str| -> Vec<usize> { matches.and_then(|m| m.indices_of(id)).map(|i| i.collect()).unwrap_or_default() };
    let (p, v, r) = (indices("params"), indices("values"), indices("range"));
    let mut specs: Vec<(usize, &str, bool)> =
        v.iter().zip(&args.values).map(|(&i, s)| (i, s.as_str(), false)).collect();
    specs.extend(r.iter().zip(&args.range).map(|(&i, s)| (i, s.as_str(), true)));
    specs.sort_by_key(|s| s.0);
    if p.len() != args.params.len() || specs.len() != args.values.len() + args.range.len() {
        bail!("could not read the order of --param, --values and --range");
    }
    let mut out = vec![];
    for (j, (name, &at)) in args.params.iter().zip(&p).enumerate() {
        let next = p.get(j + 1).copied().unwrap_or(usize::MAX);
        let own: Vec<&(usize, &str, bool)> = specs.iter().filter(|s| s.0 > at && s.0 < next).collect();
        let values = match own.as_slice() {
            [(_, text, true)] => parse_range(text).map_err(anyhow::Error::msg)?,
            [(_, text, false)] => parse_values(text).map_err(anyhow::Error::msg)?,
            [] => bail!("--param {name}: give its values after it, with --values a,b,c or --range start:stop:step"),
            _ => bail!("--param {name}: give one --values or --range after it, not several"),
        };
        out.push(ParamSpec { name: name.clone(), values });
    }
    if specs.first().is_some_and(|s| s.0 < p[0]) {
        bail!("--values and --range follow the --param they belong to");
    }
    Ok(out)
}

/// How each finished case is told: a bar with the time left on a terminal, plain lines otherwise.
pub struct Progress {
    bar: Option<ProgressBar>,
    total: usize,
    done: std::sync::atomic::AtomicUsize,
    started: std::time::Instant,
}

impl Progress {
    pub fn new(total: usize) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total as u64);
            if let Ok(style) =
                ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {elapsed} gone, ~{eta} left {msg}")
            {
                bar.set_style(style);
            }
            bar
        });
        Self { bar, total, done: Default::default(), started: std::time::Instant::now() }
    }

    pub fn case(&self, row: &CaseRow, names: &[String], seconds: f64) {
        let n = self.done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        let what: Vec<String> = names.iter().zip(&row.values).map(|(k, v)| format!("{k} {v}")).collect();
        let status = match &row.outputs {
            Ok(_) => format!("{seconds:.2} s"),
            Err(e) => format!("failed: {e}"),
        };
        match &self.bar {
            Some(bar) => {
                bar.set_message(format!("({})", what.join(", ")));
                bar.inc(1);
                if row.outputs.is_err() {
                    bar.println(format!("case {} ({}) {status}", row.case, what.join(", ")));
                }
            }
            None => {
                let per_case = self.started.elapsed().as_secs_f64() / n as f64;
                let left = per_case * (self.total - n) as f64;
                eprintln!("case {n}/{} ({}): {status}; about {left:.0} s left", self.total, what.join(", "));
            }
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish();
        }
    }
}

pub fn run(args: SweepArgs, matches: Option<&ArgMatches>) -> Result<()> {
    let params = pair_params(&args, matches)?;
    // The outputs to plot are checked before any case is solved.
    let plot: Vec<String> = args
        .plot
        .iter()
        .map(|name| Output::parse(name).map(|o| o.name().to_string()))
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("--plot: {e}"))?;
    let shard = args.shard.as_deref().map(Shard::parse).transpose().map_err(anyhow::Error::msg)?;
    anyhow::ensure!(args.jobs >= 1, "--jobs must be 1 or more");
    let eye = load_eye(&args.patient)?;
    let (plan, _) = load_plan_for(&args.plan, &eye)?;
    let sweep =
        Sweep::new(&args.patient, eye.clone(), plan.clone(), args.mesh.into(), params).map_err(anyhow::Error::msg)?;
    let cases = sweep.cases(shard);
    let names = sweep.param_names();
    let progress = Progress::new(cases.len());
    let part = shard.map(|s| (s, &sweep.definition));
    let write = |rows: &[CaseRow]| -> Result<()> {
        let text = Table::new(&names, rows).to_csv(part).map_err(anyhow::Error::msg)?;
        std::fs::write(&args.csv, text).with_context(|| format!("writing {}", args.csv.display()))
    };
    // The table so far is written every few seconds, so an interrupted sweep keeps the cases it finished.
    let so_far = std::sync::Mutex::new((Vec::<CaseRow>::new(), std::time::Instant::now()));
    let rows = sweep.run(&cases, args.jobs, None, &|row, s| {
        progress.case(row, &names, s);
        if let Ok(mut guard) = so_far.lock() {
            let (rows, last) = &mut *guard;
            rows.push(row.clone());
            if last.elapsed().as_secs_f64() >= PARTIAL_WRITE_S {
                rows.sort_by_key(|r| r.case);
                if let Err(e) = write(rows) {
                    eprintln!("the table so far could not be written: {e:#}");
                }
                *last = std::time::Instant::now();
            }
        }
    });
    progress.finish();
    let table = Table::new(&names, &rows);
    let failed = rows.iter().filter(|r| r.outputs.is_err()).count();
    write(&rows)?;
    eprintln!("wrote {} ({} cases, {failed} failed)", args.csv.display(), rows.len());
    let caption = format!(
        "{} | plan: {} | {} mesh | keratoplan {}",
        eye.name,
        plan.describe(),
        sweep.definition.mesh,
        env!("CARGO_PKG_VERSION")
    );
    for path in [&args.png, &args.svg].into_iter().flatten() {
        if shard.is_some() {
            bail!("plot the merged table: a shard has only part of the cases");
        }
        let spec = PlotSpec {
            table: &table,
            params: &names,
            param_labels: &sweep.param_labels(),
            outputs: &plot,
            caption: &caption,
        };
        write_plot(&spec, path, (900, 620))?;
        eprintln!("wrote {}", path.display());
    }
    if failed == rows.len() && !rows.is_empty() {
        bail!("every case failed; the table says why");
    }
    Ok(())
}
