//! `keratoplan report`: the plan report (`keratoplan::report`) as an HTML file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use keratoplan::report::report_html;
use keratoplan_core::study::{SimulationOptions, simulate};
use keratoplan_render::{Gpu, Renderer};

use super::inputs::{PATIENT_HELP, PLAN_HELP, load_eye, load_plan_for};
use super::values::MeshArg;

/// Write one self-contained HTML page for the record: patient, plan, maps, numbers and their provenance.
#[derive(Debug, Args)]
pub struct ReportArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long, default_value = "default", help = PLAN_HELP)]
    plan: String,
    /// A second plan to set beside the first, with their difference.
    #[arg(long)]
    compare: Option<String>,
    #[arg(long, value_enum, default_value_t = MeshArg::Standard)]
    mesh: MeshArg,
    #[arg(long)]
    out: PathBuf,
}

pub fn run(args: ReportArgs) -> Result<()> {
    let eye = load_eye(&args.patient)?;
    let options = SimulationOptions::new(args.mesh.into());
    let mut plans = vec![];
    for p in std::iter::once(&args.plan).chain(args.compare.as_ref()) {
        let (plan, _) = load_plan_for(p, &eye)?;
        let outcome =
            simulate(&eye, &plan, &options, None).with_context(|| format!("simulating plan `{}`", plan.name))?;
        plans.push((plan, outcome));
    }
    let gpu = Gpu::new()?;
    let renderer = Renderer::new(&gpu);
    let refs: Vec<_> = plans.iter().map(|(p, o)| (p, o)).collect();
    let h = report_html(&eye, &refs, &gpu, &renderer)?;
    std::fs::write(&args.out, h).with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(())
}
