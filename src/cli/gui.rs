//! `keratoplan gui` (and `keratoplan` alone): the desktop planner.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Parser;

use keratoplan::app::document::EyeSettings;
use keratoplan::app::{PlannerOptions, SmokeResult};
use keratoplan_core::cornea::{Eye, SchematicEye};
use keratoplan_core::plan::Preset;

use super::inputs::{load_eye, load_plan_for};
use super::values::MeshArg;

/// Open the desktop planner (what running keratoplan with no subcommand does).
#[derive(Debug, Parser)]
pub struct GuiArgs {
    /// Plan A to open (a plan file, or a preset by name); default: RK 4.
    #[arg(long)]
    plan: Option<PathBuf>,
    /// The eye to open on: a patient file, or a schematic eye by name (default, steep, flat,
    /// with-the-rule, thin); default: the default eye.
    #[arg(long)]
    patient: Option<String>,
    /// Mesh a settled plan is solved on (drags are always previewed on the preview mesh).
    #[arg(long, value_enum, default_value_t = MeshArg::Standard)]
    mesh: MeshArg,
    /// Directory for screenshots (button or F12).
    #[arg(long, default_value = ".")]
    screenshot_dir: PathBuf,
    /// Smoke test: once the first result is on screen, capture the window to this PNG and exit.
    #[arg(long)]
    screenshot_and_exit: Option<PathBuf>,
    /// Do not read or write the autosave file.
    #[arg(long)]
    no_autosave: bool,
    /// With --screenshot-and-exit: then re-solve plan A as RK 8 while repainting for this many seconds
    /// and print the window's frame intervals.
    #[arg(long)]
    frame_report: Option<f64>,
    /// Print, for every mouse drag, how long after the last pointer move the map showed its draft,
    /// and when on the system's monotonic clock (which `cargo bench --bench window` reads too).
    #[arg(long)]
    drag_report: bool,
    /// Open in the compare view, plan A beside plan B.
    #[arg(long)]
    compare: bool,
    /// The window's size, WIDTHxHEIGHT in points.
    #[arg(long, default_value = "1280x800", value_parser = parse_window_size)]
    window_size: (u32, u32),
    /// With --screenshot-and-exit: put the pointer over X,Y mm of the cornea first, so the picture shows
    /// the value under it.
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pointer_at: Option<[f64; 2]>,
}

/// "WIDTHxHEIGHT", each within what a screen has and the planner's panels need.
fn parse_window_size(text: &str) -> Result<(u32, u32), String> {
    let bad = || format!("{text}: give WIDTHxHEIGHT in points, for example 1280x800");
    let (w, h) = text.split_once('x').ok_or_else(bad)?;
    let (w, h): (u32, u32) = (w.trim().parse().map_err(|_| bad())?, h.trim().parse().map_err(|_| bad())?);
    if !(800..=7680).contains(&w) || !(600..=4320).contains(&h) {
        return Err(format!("{text}: the window must be 800-7680 wide and 600-4320 high"));
    }
    Ok((w, h))
}

/// "X,Y" in millimetres.
fn parse_point(text: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    match parts.as_slice() {
        [x, y] => match (x.parse::<f64>(), y.parse::<f64>()) {
            (Ok(x), Ok(y)) if x.is_finite() && y.is_finite() && x.hypot(y) < 7.0 => Ok([x, y]),
            (Ok(_), Ok(_)) => Err(format!("{text}: the point must lie within 7 mm of the apex")),
            _ => Err(format!("{text}: give two numbers, X,Y in mm")),
        },
        _ => Err(format!("{text}: give X,Y in mm, for example 1.5,-0.5")),
    }
}

impl GuiArgs {
    /// The planner as `keratoplan` alone opens it: every option at its default.
    pub fn defaults() -> Result<Self> {
        Ok(Self::try_parse_from(["keratoplan gui"])?)
    }
}

pub fn run(args: GuiArgs) -> Result<()> {
    // The patient is read here too, so that a broken file is refused before any window opens (the planner
    // then reads it again, as its Patient page does).
    let (eye, settings) = match &args.patient {
        None => (Eye::default_eye(), EyeSettings::default()),
        Some(name) => {
            let eye = load_eye(name)?;
            let settings = match SchematicEye::ALL.into_iter().find(|e| e.name() == name) {
                Some(schematic) if !Path::new(name).exists() => EyeSettings { schematic, ..EyeSettings::default() },
                _ => EyeSettings {
                    patient_file: Some(std::path::absolute(name).with_context(|| format!("the path {name}"))?),
                    ..EyeSettings::default()
                },
            };
            (eye, settings)
        }
    };
    // Checked here against the eye the planner opens on, as `simulate` checks its plan: an impossible plan
    // is refused with its file, line and incision before any window opens.
    let (plan, file) = match args.plan {
        // A file (not a preset's name): Save then writes it back, as after Open.
        Some(p) => (load_plan_for(&p.to_string_lossy(), &eye)?.0, Some(p).filter(|p| p.is_file())),
        None => (Preset::Rk4.plan(), None),
    };
    let mut options = PlannerOptions::new(plan);
    options.eye = settings;
    options.plan_file = file;
    options.resolution = args.mesh.into();
    options.screenshot_dir = args.screenshot_dir;
    options.screenshot_and_exit = args.screenshot_and_exit.clone();
    if args.no_autosave {
        options.autosave = None;
    }
    if let Some(secs) = args.frame_report {
        anyhow::ensure!(secs.is_finite() && secs > 0.0 && secs < 600.0, "--frame-report {secs}: give 0-600 seconds");
        options.frame_report = Some(std::time::Duration::from_secs_f64(secs));
    }
    options.drag_report = args.drag_report;
    options.compare = args.compare;
    options.window_size = [args.window_size.0 as f32, args.window_size.1 as f32];
    anyhow::ensure!(
        args.pointer_at.is_none() || args.screenshot_and_exit.is_some(),
        "--pointer-at places the pointer for --screenshot-and-exit's picture; give that too"
    );
    options.pointer_at_mm = args.pointer_at;
    let smoke = SmokeResult::default();
    keratoplan::app::run(options, Arc::clone(&smoke)).map_err(|e| anyhow::anyhow!("the planner window failed: {e}"))?;
    if args.screenshot_and_exit.is_some() {
        let result = smoke.lock().map_err(|_| anyhow::anyhow!("smoke-test state poisoned"))?.take();
        match result {
            Some(Ok(path)) => println!("screenshot written to {}", path.display()),
            Some(Err(e)) => anyhow::bail!("smoke test failed: {e}"),
            None => anyhow::bail!("smoke test failed: the window closed before a screenshot was taken"),
        }
    }
    Ok(())
}
