//! `keratoplan plan`: write a preset plan, or check a plan file against a patient.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use keratoplan_core::plan::{Preset, plan_to_json};

use super::inputs::{PATIENT_HELP, load_eye, load_plan_for};
use super::values::PresetArg;

/// Write a preset plan as a plan file, or check a plan file against a patient.
#[derive(Debug, Args)]
pub struct PlanArgs {
    #[arg(long, value_enum)]
    preset: Option<PresetArg>,
    /// Check this plan file (against --patient) instead of writing a preset.
    #[arg(long)]
    check: Option<PathBuf>,
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: PlanArgs) -> Result<()> {
    match (args.preset, args.check) {
        (Some(preset), None) => {
            let text = plan_to_json(&Preset::from(preset).plan());
            match args.out {
                Some(out) => {
                    std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))?;
                    println!("wrote {}", out.display());
                }
                None => print!("{text}"),
            }
        }
        (None, Some(file)) => {
            let eye = load_eye(&args.patient)?;
            let (plan, cuts) = load_plan_for(&file.display().to_string(), &eye)?;
            println!(
                "{}: {} incision(s), {} cut(s), valid for {}",
                plan.name,
                plan.incisions.len(),
                cuts.len(),
                eye.name
            );
        }
        _ => anyhow::bail!("give either --preset NAME or --check FILE"),
    }
    Ok(())
}
