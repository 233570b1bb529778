//! `keratoplan export-topography`: a virtual topographer that writes a patient's anterior surface.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};

use keratoplan_core::cornea::Surface;
use keratoplan_core::cornea::{CurvatureKind, CurvatureUnit, ElevationGrid};
use keratoplan_core::error::shown;
use keratoplan_core::optics::sample_meridian_curvature;

use super::inputs::{PATIENT_HELP, load_eye};

/// Act as a virtual topographer: write a patient's anterior surface as a topography file.
#[derive(Debug, Args)]
pub struct ExportTopographyArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long, value_enum)]
    format: TopographyFormat,
    /// Curvature written for the meridian-curvature format.
    #[arg(long, value_enum, default_value_t = Curvature::Tangential)]
    curvature: Curvature,
    /// Number of semi-meridians (meridian-curvature format).
    #[arg(long, default_value_t = 32)]
    meridians: usize,
    /// Radial (meridian-curvature) or grid (elevation-grid) spacing in mm.
    #[arg(long, default_value_t = 0.25)]
    step_mm: f64,
    #[arg(long)]
    out: PathBuf,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum TopographyFormat {
    MeridianCurvature,
    ElevationGrid,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Curvature {
    Axial,
    Tangential,
}

pub fn run(args: ExportTopographyArgs) -> Result<()> {
    let eye = load_eye(&args.patient)?;
    let step_mm = args.step_mm;
    if !(step_mm > 0.005 && step_mm <= 1.0) {
        anyhow::bail!("--step-mm {}: must lie in (0.005, 1] mm", shown(step_mm));
    }
    if !(4..=720).contains(&args.meridians) {
        anyhow::bail!("--meridians {}: must lie in 4..=720", args.meridians);
    }
    // Cover the limbus: the last sample lies at or beyond it (inside the surface's extent).
    let outer = eye.limbus_radius_mm();
    let text = match args.format {
        TopographyFormat::MeridianCurvature => {
            let n = (outer / step_mm - 1e-9).ceil() as usize;
            let mut radii: Vec<f64> = (0..=n).map(|i| i as f64 * step_mm).collect();
            let extent = eye.anterior.extent_radius_mm();
            radii.retain(|&r| r <= extent);
            let kind = match args.curvature {
                Curvature::Axial => CurvatureKind::Axial,
                Curvature::Tangential => CurvatureKind::Tangential,
            };
            sample_meridian_curvature(&eye.anterior, kind, &radii, args.meridians).to_csv(CurvatureUnit::Diopter)
        }
        TopographyFormat::ElevationGrid => {
            let half = (outer / step_mm).ceil() * step_mm;
            ElevationGrid::sample(&eye.anterior, half, step_mm).to_csv()
        }
    };
    std::fs::write(&args.out, text).with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(())
}
