//! `keratoplan pipeline`: the headless pipeline on the built-in default eye and plan.

use anyhow::{Context, Result};

use keratoplan_core::cornea::Eye;
use keratoplan_core::mesh::Resolution;
use keratoplan_core::optics::CurvatureMethod;
use keratoplan_core::optics::TopographyReport;
use keratoplan_core::plan::Preset;
use keratoplan_core::study::{SimulationOptions, simulate};

pub fn run() -> Result<()> {
    let eye = Eye::default_eye();
    let plan = Preset::Rk4.plan();
    println!("keratoplan: headless pipeline on the built-in default eye and plan\n");
    print!("{}", TopographyReport::of(&eye, CurvatureMethod::Analytic).to_text());
    println!();
    let outcome = simulate(&eye, &plan, &SimulationOptions::new(Resolution::Standard), None)
        .with_context(|| format!("simulating the default plan `{}`", plan.name))?;
    print!("{}", outcome.to_text());
    println!("\nSee `keratoplan --help` for the commands.");
    Ok(())
}
