//! `keratoplan topo`: the topography summary of a patient.

use anyhow::Result;
use clap::Args;

use keratoplan_core::optics::TopographyReport;

use super::inputs::{PATIENT_HELP, load_eye};
use super::values::MethodArg;

/// Topography summary of a patient: Sim-K, central power, keratometry, astigmatism.
#[derive(Debug, Args)]
pub struct TopoArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
    #[arg(long, value_enum, default_value_t = MethodArg::Analytic)]
    method: MethodArg,
}

pub fn run(args: TopoArgs) -> Result<()> {
    let eye = load_eye(&args.patient)?;
    let report = TopographyReport::of(&eye, args.method.into());
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_text());
    }
    Ok(())
}
