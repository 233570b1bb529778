//! `keratoplan render`: a result rendered on the GPU (a software adapter when there is none) to a PNG.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use keratoplan_core::error::shown;
use keratoplan_core::study::{SimulationOptions, simulate};
use keratoplan_render::export::{PictureLayout, compose, write_png};
use keratoplan_render::{Camera, CameraKind, Gpu, Renderer, Scene};

use super::inputs::{PATIENT_HELP, PLAN_HELP, load_eye, load_plan_for, parse_size};
use super::values::{CameraArg, MeshArg, ViewArg};

/// Render a result with the GPU (software adapter when there is none) and write a PNG, no window needed.
#[derive(Debug, Args)]
pub struct RenderArgs {
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    #[arg(long, default_value = "default", help = PLAN_HELP)]
    plan: String,
    #[arg(long, value_enum, default_value_t = ViewArg::Refraction)]
    view: ViewArg,
    #[arg(long)]
    out: PathBuf,
    /// Image size WIDTHxHEIGHT in pixels.
    #[arg(long, default_value = "1600x1000")]
    size: String,
    /// A second plan (a file or a preset name) shown side by side with one shared colour scale.
    #[arg(long)]
    compare: Option<String>,
    #[arg(long, value_enum, default_value_t = MeshArg::Standard)]
    mesh: MeshArg,
    #[arg(long, value_enum, default_value_t = CameraArg::Orbit)]
    camera: CameraArg,
    /// Displacement exaggeration so the gaping cuts show.
    #[arg(long, default_value_t = keratoplan_render::DEFAULT_DISPLACEMENT_SCALE)]
    displacement_scale: f64,
}

pub fn run(args: RenderArgs) -> Result<()> {
    let eye = load_eye(&args.patient)?;
    let (w, h) = parse_size(&args.size)?;
    let scale = args.displacement_scale;
    if !(scale.is_finite() && (0.0..=1000.0).contains(&scale)) {
        anyhow::bail!("--displacement-scale {}: must lie in [0, 1000]", shown(scale));
    }
    let options = SimulationOptions::new(args.mesh.into());
    let mut scenes = Vec::new();
    for p in std::iter::once(args.plan).chain(args.compare) {
        let (plan, _) = load_plan_for(&p, &eye)?;
        let outcome =
            simulate(&eye, &plan, &options, None).with_context(|| format!("simulating plan `{}`", plan.name))?;
        scenes.push(Scene::new(&outcome, &eye.anterior, &plan.name, args.view.into(), scale));
    }
    let gpu = Gpu::new()?;
    let renderer = Renderer::new(&gpu);
    // The whole cornea in every panel: 6.2 mm either side of the apex across (the limbus and a margin),
    // and in the orbit view at least 5 mm up and down (it is foreshortened, so a wide panel need not
    // show more). Side by side, a panel is narrower than tall, and 5 mm cut the limbus off.
    let (pw, ph) = PictureLayout::new(w, h, scenes.len() as u32).panel_size();
    let aspect = pw as f32 / ph.max(1) as f32;
    let cam = match CameraKind::from(args.camera) {
        CameraKind::Top => Camera::top(6.2),
        CameraKind::Orbit => Camera::orbit((6.2 / aspect.max(1.0)).max(5.0)),
    };
    let refs: Vec<&Scene> = scenes.iter().collect();
    let img = compose(&gpu, &renderer, &refs, &cam, w, h)?;
    write_png(&img, &args.out)?;
    println!("wrote {} ({})", args.out.display(), gpu.adapter);
    Ok(())
}
