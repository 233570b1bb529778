//! `keratoplan fit`: inverse planning, the one parameter value that makes an output hit a target.

use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;

use keratoplan_core::study::fit::{FitSpec, fit};
use keratoplan_core::study::outputs::Output;
use keratoplan_core::study::params::Target;

use super::inputs::{PATIENT_HELP, PLAN_HELP, load_eye, load_plan_for};
use super::values::MeshArg;

/// Solve for the plan (or eye) parameter that makes an output hit a target, on the FE model.
#[derive(Debug, Args)]
pub struct FitArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long, default_value = "default", help = PLAN_HELP)]
    plan: String,
    /// The parameter solved for, named as for `sweep --param`.
    #[arg(long)]
    param: String,
    /// Where to look: lo:hi.
    #[arg(long)]
    range: String,
    /// OUTPUT=VALUE, the output by its column name in a sweep's table (induced_cylinder_d=1.5).
    #[arg(long, allow_hyphen_values = true)]
    target: String,
    /// How near the output must come, in its own unit.
    #[arg(long, default_value_t = 0.01)]
    tolerance: f64,
    /// The mesh the answer is finished on (the preview mesh brackets it first).
    #[arg(long, value_enum, default_value_t = MeshArg::Standard)]
    mesh: MeshArg,
    /// Write the answer and every solve made as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

pub fn run(args: FitArgs) -> Result<()> {
    let (lo, hi) = match args.range.split_once(':').map(|(a, b)| (a.trim().parse::<f64>(), b.trim().parse::<f64>())) {
        Some((Ok(lo), Ok(hi))) => (lo, hi),
        _ => bail!("--range {}: give lo:hi, for example 20:90", args.range),
    };
    let (output, target) = match args.target.split_once('=').map(|(o, v)| (o.trim(), v.trim().parse::<f64>())) {
        Some((o, Ok(v))) if !o.is_empty() => (o, v),
        _ => bail!("--target {}: give OUTPUT=VALUE, for example induced_cylinder_d=1.5", args.target),
    };
    // Both names are checked before any file is read or any model solved.
    let output = Output::parse(output).map_err(|e| anyhow!("--target: {e}"))?;
    let param = Target::parse(&args.param).map_err(|e| anyhow!("--param: {e}"))?;
    let eye = load_eye(&args.patient)?;
    let (plan, _) = load_plan_for(&args.plan, &eye)?;
    let spec = FitSpec { param, lo, hi, output, target, tolerance: args.tolerance, mesh: args.mesh.into() };
    let write = |value: &serde_json::Value| -> Result<()> {
        if let Some(path) = &args.json {
            std::fs::write(path, serde_json::to_string_pretty(value)?)
                .with_context(|| format!("writing {}", path.display()))?;
            eprintln!("wrote {}", path.display());
        }
        Ok(())
    };
    match fit(&eye, &plan, &spec, None) {
        Ok(found) => {
            for e in &found.evaluations {
                eprintln!(
                    "  {} = {:.4} on the {} mesh: {} = {:.4}",
                    found.param, e.value, e.mesh, found.output, e.output
                );
            }
            println!(
                "{} = {:.4} gives {} = {:.4} (target {}), {} solves",
                found.param,
                found.value,
                found.output,
                found.reached,
                found.target,
                found.evaluations.len()
            );
            write(&serde_json::to_value(&found)?)
        }
        Err(e) => {
            write(&serde_json::json!({ "error": e.message, "evaluations": e.evaluations }))?;
            bail!("{}", e.message)
        }
    }
}
