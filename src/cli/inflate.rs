//! `keratoplan inflate`: the intact cornea's inflation test, pressure against apex rise (and central
//! power), the J-shaped curve of an inflation experiment, as CSV and a plot.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use keratoplan_core::study::SimulationOptions;
use keratoplan_core::study::inflation::inflation_curve;
use keratoplan_core::study::table::Table;

use super::inputs::{PATIENT_HELP, load_eye};
use super::plot::{PlotSpec, write_plot};
use super::values::MeshArg;

/// Inflate the intact cornea from 0 to a pressure with its finite-strain model and write the curve.
#[derive(Debug, Args)]
pub struct InflateArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    /// The final pressure (mmHg).
    #[arg(long, default_value_t = 40.0)]
    to: f64,
    /// Equal pressure steps from rest to --to.
    #[arg(long, default_value_t = 20)]
    steps: usize,
    #[arg(long, value_enum, default_value_t = MeshArg::Preview)]
    mesh: MeshArg,
    /// The curve as CSV (pressure_mmhg, apex_rise_um, central_power_d, tangent_mmhg_per_um,
    /// tangent_modulus_mpa: the modulus an inflation experiment reads from the slope).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Pressure against apex rise as a PNG.
    #[arg(long)]
    png: Option<PathBuf>,
    /// The same plot as SVG.
    #[arg(long)]
    svg: Option<PathBuf>,
}

pub fn run(args: InflateArgs) -> Result<()> {
    let eye = load_eye(&args.patient)?;
    let options = SimulationOptions::new(args.mesh.into());
    let curve = inflation_curve(&eye, &options, args.to, args.steps, None, &|p| {
        eprint!("\rinflating: {:.1} mmHg, iteration {}, residual {:.1e}   ", p.pressure_mmhg, p.iteration, p.residual);
    })
    .with_context(|| format!("inflating {} to {} mmHg", eye.name, args.to))?;
    eprintln!();
    let csv = curve.to_csv();
    print!("{csv}");
    println!(
        "# {}: {} load steps, {:.1} Newton iterations per step, {} factorisations, {:.2} s",
        curve.material,
        curve.newton.converged_steps(),
        curve.newton.iterations_per_step(),
        curve.newton.factorisations,
        curve.newton.seconds
    );
    let shell = curve.apparent_modulus;
    println!(
        "# tangent_modulus_mpa = (dP/dw) R^2 (1 - nu) / (2 t), the thin shell of the experiments: R {:.3} mm, t {:.3} mm, nu {}",
        shell.radius_mm, shell.thickness_mm, shell.poisson
    );
    if let Some(path) = &args.csv {
        std::fs::write(path, &csv).with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    let header: Vec<String> = csv.lines().next().unwrap_or_default().split(',').map(str::to_string).collect();
    let rows: Vec<Vec<String>> = csv.lines().skip(1).map(|l| l.split(',').map(str::to_string).collect()).collect();
    let table = Table { header, rows };
    let caption = format!("{} ({}), intact, {:?} mesh", eye.name, curve.material, args.mesh);
    let spec = PlotSpec {
        table: &table,
        params: &["apex_rise_um".to_string()],
        param_labels: &["apex rise (um)"],
        outputs: &["pressure_mmhg".to_string()],
        caption: &caption,
    };
    for path in [&args.png, &args.svg].into_iter().flatten() {
        write_plot(&spec, path, (900, 600))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
