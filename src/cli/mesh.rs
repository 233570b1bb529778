//! `keratoplan mesh`: the layered mesh with a plan's cuts opened, its quality report and VTK.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use keratoplan_core::mesh::vtk::write_vtu;
use keratoplan_core::mesh::{MeshOptions, build_with_cuts};

use super::inputs::{PATIENT_HELP, PLAN_HELP, load_eye, load_plan_for};
use super::values::{MeshArg, OrderArg};

/// Build the layered mesh of a patient with a plan's cuts opened; print its quality, write .vtu.
#[derive(Debug, Args)]
pub struct MeshArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long, default_value = "default", help = PLAN_HELP)]
    plan: String,
    #[arg(long, value_enum, default_value_t = MeshArg::Standard)]
    resolution: MeshArg,
    #[arg(long, value_enum, default_value_t = OrderArg::Quadratic)]
    order: OrderArg,
    /// Write the mesh as VTK XML (.vtu).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the quality report as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: MeshArgs) -> Result<()> {
    let eye = load_eye(&args.patient)?;
    let (plan, cuts) = load_plan_for(&args.plan, &eye)?;
    let t0 = std::time::Instant::now();
    let mesh = build_with_cuts(&eye, cuts, &MeshOptions::new(args.resolution.into(), args.order.into()))
        .with_context(|| format!("meshing plan `{}`", plan.name))?;
    let elapsed = t0.elapsed().as_secs_f64();
    let q = mesh.quality();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&q)?);
    } else {
        println!("patient         {}\nplan            {}", eye.name, plan.describe());
        print!("{}", q.to_text());
        println!("built in        {elapsed:.3} s");
    }
    if let Some(out) = args.out {
        write_vtu(&mesh, &[], &out)?;
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}
