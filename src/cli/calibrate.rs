//! `keratoplan calibrate`: fit a finite-strain law's constants to the inflation data of the literature's
//! calibration entries (`study::calibrate`), printing each secant's tangent modulus against its target.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use keratoplan_core::study::SimulationOptions;
use keratoplan_core::study::calibrate::{REFERENCE_AGE_YEARS, calibrate, stiffens};
use keratoplan_core::tissue::Material;

use super::values::MeshArg;

/// Fit a law's scale and stiffening to the tangent modulus of inflation experiments (proportional to the
/// IOP, Knox Cartwright's magnitude at 15 mmHg), on the default eye's intact stress-free inflation.
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// The law: neo-hookean, mooney-rivlin, exponential, demiray or hgo.
    #[arg(long)]
    model: String,
    /// The age the target is for (years); the defaults are fitted at the reference age.
    #[arg(long, default_value_t = REFERENCE_AGE_YEARS)]
    age: f64,
    /// Start of the scale (MPa: the linear laws' Young's modulus, Mooney-Rivlin's small-strain shear
    /// modulus, the exponential law's g, Demiray's mu, HGO's C10), default the law's current default.
    #[arg(long)]
    scale: Option<f64>,
    /// Start of the stiffening constant (Demiray gamma, exponential k1, HGO k2).
    #[arg(long)]
    stiffening: Option<f64>,
    /// Inflations the search may run.
    #[arg(long, default_value_t = 60)]
    max_evaluations: usize,
    #[arg(long, value_enum, default_value_t = MeshArg::Preview)]
    mesh: MeshArg,
    /// The fit as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// The scale and stiffening of a law's current default, where the search starts.
fn start_of(model: &str) -> (f64, f64) {
    match Material::default_for(model) {
        Some(Material::NeoHookean { young_mpa, .. }) => (young_mpa, 1.0),
        Some(Material::MooneyRivlin { c10_mpa, c01_mpa, .. }) => (2.0 * (c10_mpa + c01_mpa), 1.0),
        Some(Material::Exponential { g_mpa, k1, .. }) => (g_mpa, k1),
        Some(Material::Demiray { mu_mpa, gamma, .. }) => (mu_mpa, gamma),
        Some(Material::Hgo { c10_mpa, k2, .. }) => (c10_mpa, k2),
        _ => (1.0, 1.0),
    }
}

pub fn run(args: CalibrateArgs) -> Result<()> {
    let (scale0, stiffening0) = start_of(&args.model);
    let start = (args.scale.unwrap_or(scale0), args.stiffening.unwrap_or(stiffening0));
    let options = SimulationOptions::new(args.mesh.into());
    let fit = calibrate(&args.model, start, args.age, &options, args.max_evaluations, &|n, best| {
        eprint!("\rcalibrating {}: inflation {n}, rms log error {best:.4}   ", args.model);
    })
    .with_context(|| format!("calibrating {}", args.model))?;
    eprintln!();
    println!("pressure_mmhg,model_mpa,target_mpa,ratio");
    for p in &fit.points {
        println!("{:.2},{:.4},{:.4},{:.4}", p.pressure_mmhg, p.model_mpa, p.target_mpa, p.model_mpa / p.target_mpa);
    }
    println!(
        "# {} at {} years: {}; rms log error {:.4} ({}), {} inflations, {:.0} s",
        fit.model,
        fit.age_years,
        fit.material.describe(),
        fit.rms_log_error,
        if stiffens(&fit.model) { "scale and stiffening fitted" } else { "scale fitted: the law does not stiffen" },
        fit.evaluations,
        fit.seconds
    );
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&fit)?;
        std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
