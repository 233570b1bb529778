//! `keratoplan export`: the model as a CalculiX/Abaqus deck, or the deformed mesh with its fields as .vtu.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};

use keratoplan_core::fem::inp::to_inp;
use keratoplan_core::mesh::MeshOptions;
use keratoplan_core::study::{SimulationOptions, simulate};

use super::inputs::{PATIENT_HELP, PLAN_HELP, load_eye, load_plan_for};
use super::values::{MeshArg, OrderArg, StateArg};

/// Export the model: the deformed mesh with its fields (.vtu) or an Abaqus/CalculiX input deck (.inp).
#[derive(Debug, Args)]
pub struct ExportArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long, default_value = "default", help = PLAN_HELP)]
    plan: String,
    #[arg(long, value_enum)]
    format: ExportFormat,
    #[arg(long, value_enum, default_value_t = StateArg::Incised)]
    state: StateArg,
    #[arg(long, value_enum, default_value_t = MeshArg::Standard)]
    mesh: MeshArg,
    #[arg(long, value_enum, default_value_t = OrderArg::Quadratic)]
    order: OrderArg,
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ExportFormat {
    Inp,
    Vtu,
}

pub fn run(args: ExportArgs) -> Result<()> {
    let eye = load_eye(&args.patient)?;
    let (plan, _) = load_plan_for(&args.plan, &eye)?;
    let out = &args.out;
    match args.format {
        ExportFormat::Inp => {
            let m = keratoplan_core::mesh::build(&eye, &plan, &MeshOptions::new(args.mesh.into(), args.order.into()))
                .with_context(|| format!("meshing plan `{}`", plan.name))?;
            let problem = keratoplan_core::model::problem(&eye)?;
            let deck = to_inp(&m, &problem, args.state.into(), &format!("{} | {}", eye.describe(), plan.describe()))?;
            std::fs::write(out, deck).with_context(|| format!("writing {}", out.display()))?;
        }
        ExportFormat::Vtu => {
            let mut options = SimulationOptions::new(args.mesh.into());
            options.mesh.order = args.order.into();
            let outcome =
                simulate(&eye, &plan, &options, None).with_context(|| format!("simulating plan `{}`", plan.name))?;
            keratoplan_core::study::export::write_vtu(&outcome, args.state.into(), out)?;
        }
    }
    println!("wrote {}", out.display());
    Ok(())
}
