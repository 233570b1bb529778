//! `keratoplan map`: a curvature or elevation map of the anterior surface as a PNG.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};

use keratoplan_core::optics::write_map_png;
use keratoplan_core::optics::{ColourScale, MapQuantity, PolarGrid};
use keratoplan_core::optics::{elevation_map, power_map};

use super::inputs::{PATIENT_HELP, load_eye, parse_size};
use super::values::{MethodArg, StepArg};

/// Write a curvature or elevation map of the anterior surface as a PNG with its legend.
#[derive(Debug, Args)]
pub struct MapArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long, value_enum)]
    kind: MapKind,
    #[arg(long)]
    out: PathBuf,
    /// Step of the absolute diopter scale (axial and tangential maps).
    #[arg(long, value_enum, default_value_t = StepArg::OneAndHalf)]
    step: StepArg,
    /// Map diameter in mm (default: the limbus diameter).
    #[arg(long)]
    diameter: Option<f64>,
    /// Image size WIDTHxHEIGHT in pixels.
    #[arg(long, default_value = "900x700")]
    size: String,
    #[arg(long, value_enum, default_value_t = MethodArg::Analytic)]
    method: MethodArg,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum MapKind {
    Axial,
    Tangential,
    Elevation,
}

pub fn run(args: MapArgs) -> Result<()> {
    let eye = load_eye(&args.patient)?;
    let size = parse_size(&args.size)?;
    let radius = args.diameter.map(|d| 0.5 * d).unwrap_or(eye.limbus_radius_mm());
    if !(radius > 0.0 && radius.is_finite()) {
        anyhow::bail!("--diameter must be a positive number of mm");
    }
    let grid = PolarGrid::new(radius, 121, 360);
    let (map, scale) = match args.kind {
        MapKind::Axial | MapKind::Tangential => {
            let q = if matches!(args.kind, MapKind::Axial) {
                MapQuantity::AxialPower
            } else {
                MapQuantity::TangentialPower
            };
            let map = power_map(&eye.anterior, q, &grid, args.method.into(), &eye.describe())?;
            (map, ColourScale::absolute_diopter(args.step.into()))
        }
        MapKind::Elevation => {
            let map = elevation_map(&eye.anterior, &grid, 4.0, &eye.describe())?;
            let (lo, hi) = map.min_max();
            let scale = ColourScale::diverging(lo.abs().max(hi.abs()), "um");
            (map, scale)
        }
    };
    let title = format!("{} ({}) - {}", map.quantity.title(), map.unit, eye.name);
    write_map_png(&map, &scale, &title, size, &args.out)?;
    println!("wrote {}", args.out.display());
    Ok(())
}
