//! `keratoplan simulate`: the intact and the incised cornea inflated, and the surgical effect.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use keratoplan_core::study::{SimulationOptions, Solve, simulate};

use super::inputs::{PATIENT_HELP, PLAN_HELP, load_eye, load_plan_for};
use super::values::{MeshArg, OrderingArg};

/// Inflate the intact and the incised cornea and report the surgical effect.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long, default_value = "default", help = PLAN_HELP)]
    plan: String,
    #[arg(long, value_enum, default_value_t = MeshArg::Standard)]
    mesh: MeshArg,
    /// Fill-reducing ordering of the sparse solve.
    #[arg(long, value_enum, default_value_t = OrderingArg::Auto)]
    ordering: OrderingArg,
    /// Write the full outcome as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// What the planner shows while a cut is dragged: the patient's kept stress-free shape carried onto the
    /// plan's mesh and not recovered again (models from the stress-free shape; any other simulate is
    /// final, and the output says which it is).
    #[arg(long)]
    drag_preview: bool,
}

pub fn run(args: SimulateArgs) -> Result<()> {
    let eye = load_eye(&args.patient)?;
    let (plan, _) = load_plan_for(&args.plan, &eye)?;
    let mut options = SimulationOptions::new(args.mesh.into());
    options.ordering = args.ordering.into();
    if args.drag_preview {
        options.solve = Solve::DragPreview;
    }
    let outcome = simulate(&eye, &plan, &options, None).with_context(|| format!("simulating plan `{}`", plan.name))?;
    print!("{}", outcome.to_text());
    if let Some(path) = args.json {
        let text = serde_json::to_string_pretty(&outcome)?;
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
