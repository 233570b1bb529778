//! `keratoplan bench`: speed and peak memory of mesh and simulate on this machine, as a table.

use anyhow::Result;
use clap::Args;

use keratoplan_core::study::bench::BenchRow;

/// Speed and memory figures on this machine (default eye), printed as a table.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Runs per case (the median is reported).
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// Also run the standard-mesh cases (tens of seconds each).
    #[arg(long)]
    standard: bool,
    /// Also time the finite-strain solve against CalculiX's on the same deck (ccx on PATH; minutes).
    #[arg(long)]
    calculix: bool,
    /// Also time the whole preview validation table on both default models (about a minute).
    #[arg(long)]
    validate: bool,
    /// Also time the calibrated Demiray cornea from its stress-free shape on the standard mesh: a new
    /// patient's reference, then RK 4 with it kept and without a cache (several minutes, one run each).
    #[arg(long)]
    stress_free_standard: bool,
}

fn print_row(r: &BenchRow) {
    let mem = r.peak_rss_mib.map(|m| format!("{m:.0}")).unwrap_or_else(|| "?".into());
    println!("{:<72} {:>9} {:>5} {:>10.3} {:>10.3} {:>10}", r.case, r.unknowns, r.runs, r.median_s, r.min_s, mem);
}

pub fn run(args: BenchArgs) -> Result<()> {
    println!("{:<72} {:>9} {:>5} {:>10} {:>10} {:>10}", "case", "unknowns", "runs", "median s", "min s", "peak MiB");
    keratoplan_core::study::bench::run(
        args.runs,
        args.standard,
        args.stress_free_standard,
        args.calculix,
        args.validate,
        print_row,
    )
    .map_err(anyhow::Error::msg)?;
    if args.standard {
        for r in keratoplan_render::bench::run(args.runs).map_err(anyhow::Error::msg)? {
            print_row(&r);
        }
    }
    Ok(())
}
