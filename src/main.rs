//! keratoplan command line. With no subcommand it opens the desktop planner on the built-in default eye and
//! plan; the subcommands are the headless tools.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};

use keratoplan::cornea::surface::Surface;
use keratoplan::cornea::{CurvatureKind, CurvatureUnit, ElevationGrid, Eye, SchematicEye, load_patient};
use keratoplan::fem::{Ordering, State};
use keratoplan::mesh::vtk::write_vtu;
use keratoplan::mesh::{ElementOrder, MeshOptions, Resolution};
use keratoplan::optics::map::{elevation_map, power_map};
use keratoplan::optics::map_image::write_map_png;
use keratoplan::optics::report::TopographyReport;
use keratoplan::optics::{
    ColourScale, CurvatureMethod, DiopterStep, MapQuantity, PolarGrid, sample_meridian_curvature,
};
use keratoplan::plan::{Cut, Plan, Preset, cuts_for, parse_plan, plan_to_json, validate_plan_file};
use keratoplan::render::{Camera, CameraKind, Gpu, Renderer, Scene, View};
use keratoplan::study::{SimulationOptions, simulate};

#[derive(Parser)]
#[command(name = "keratoplan", version, about = "Planner for corneal incisional refractive surgery")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Open the desktop planner (what running keratoplan with no subcommand does).
    Gui {
        /// Plan A to open (a plan file, or a preset by name); default: RK 4.
        #[arg(long)]
        plan: Option<PathBuf>,
        /// Mesh a settled plan is solved on (drags are always previewed on the preview mesh).
        #[arg(long, value_enum, default_value_t = Resolution::Standard)]
        mesh: Resolution,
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
    },
    /// The headless pipeline on the default eye and plan: topography summary, then the simulated RK 4.
    Pipeline,
    /// Topography summary of a patient: Sim-K, central power, keratometry, astigmatism.
    Topo {
        /// Patient file (JSON), or a schematic eye by name: default, steep, flat, with-the-rule, thin.
        #[arg(long, default_value = "default")]
        patient: String,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        #[arg(long, value_enum, default_value_t = Method::Analytic)]
        method: Method,
    },
    /// Write a curvature or elevation map of the anterior surface as a PNG with its legend.
    Map {
        /// Patient file (JSON), or a schematic eye by name: default, steep, flat, with-the-rule, thin.
        #[arg(long, default_value = "default")]
        patient: String,
        #[arg(long, value_enum)]
        kind: MapKind,
        #[arg(long)]
        out: PathBuf,
        /// Step of the absolute diopter scale (axial and tangential maps).
        #[arg(long, value_enum, default_value_t = DiopterStep::OneAndHalf)]
        step: DiopterStep,
        /// Map diameter in mm (default: the limbus diameter).
        #[arg(long)]
        diameter: Option<f64>,
        /// Image size WIDTHxHEIGHT in pixels.
        #[arg(long, default_value = "900x700")]
        size: String,
        #[arg(long, value_enum, default_value_t = Method::Analytic)]
        method: Method,
    },
    /// Act as a virtual topographer: write a patient's anterior surface as a topography file.
    ExportTopography {
        /// Patient file (JSON), or a schematic eye by name: default, steep, flat, with-the-rule, thin.
        #[arg(long, default_value = "default")]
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
    },
    /// Build the layered mesh of a patient with a plan's cuts opened; print its quality, write .vtu.
    Mesh {
        /// Patient file (JSON), or a schematic eye by name: default, steep, flat, with-the-rule, thin.
        #[arg(long, default_value = "default")]
        patient: String,
        /// Plan file (JSON), or a preset by name (rk4, arcs60, ...; `default` is rk4).
        #[arg(long, default_value = "default")]
        plan: String,
        #[arg(long, value_enum, default_value_t = Resolution::Standard)]
        resolution: Resolution,
        #[arg(long, value_enum, default_value_t = ElementOrder::Quadratic)]
        order: ElementOrder,
        /// Write the mesh as VTK XML (.vtu).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the quality report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Inflate the intact and the incised cornea and report the surgical effect.
    Simulate {
        /// Patient file (JSON), or a schematic eye by name: default, steep, flat, with-the-rule, thin.
        #[arg(long, default_value = "default")]
        patient: String,
        /// Plan file (JSON), or a preset by name (rk4, arcs60, ...; `default` is rk4).
        #[arg(long, default_value = "default")]
        plan: String,
        #[arg(long, value_enum, default_value_t = Resolution::Standard)]
        mesh: Resolution,
        /// Fill-reducing ordering of the sparse solve.
        #[arg(long, value_enum, default_value_t = Ordering::Auto)]
        ordering: Ordering,
        /// Write the full outcome as JSON.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Export the model: the deformed mesh with its fields (.vtu) or an Abaqus/CalculiX input deck (.inp).
    Export {
        /// Patient file (JSON), or a schematic eye by name: default, steep, flat, with-the-rule, thin.
        #[arg(long, default_value = "default")]
        patient: String,
        /// Plan file (JSON), or a preset by name (rk4, arcs60, ...; `default` is rk4).
        #[arg(long, default_value = "default")]
        plan: String,
        #[arg(long, value_enum)]
        format: ExportFormat,
        #[arg(long, value_enum, default_value_t = State::Incised)]
        state: State,
        #[arg(long, value_enum, default_value_t = Resolution::Standard)]
        mesh: Resolution,
        #[arg(long, value_enum, default_value_t = ElementOrder::Quadratic)]
        order: ElementOrder,
        #[arg(long)]
        out: PathBuf,
    },
    /// Render a result with the GPU (software adapter when there is none) and write a PNG, no window needed.
    Render {
        /// Patient file (JSON), or a schematic eye by name: default, steep, flat, with-the-rule, thin.
        #[arg(long, default_value = "default")]
        patient: String,
        /// Plan file (JSON), or a preset by name (rk4, arcs60, ...; `default` is rk4).
        #[arg(long, default_value = "default")]
        plan: String,
        #[arg(long, value_enum, default_value_t = View::Refraction)]
        view: View,
        #[arg(long)]
        out: PathBuf,
        /// Image size WIDTHxHEIGHT in pixels.
        #[arg(long, default_value = "1600x1000")]
        size: String,
        /// A second plan (a file or a preset name) shown side by side with one shared colour scale.
        #[arg(long)]
        compare: Option<String>,
        #[arg(long, value_enum, default_value_t = Resolution::Standard)]
        mesh: Resolution,
        #[arg(long, value_enum, default_value_t = CameraKind::Orbit)]
        camera: CameraKind,
        /// Displacement exaggeration so the gaping cuts show.
        #[arg(long, default_value_t = 15.0)]
        displacement_scale: f64,
    },
    /// Speed and memory figures on this machine (default eye), printed as a table.
    Bench {
        /// Runs per case (the median is reported).
        #[arg(long, default_value_t = 5)]
        runs: usize,
        /// Also run the standard-mesh cases (tens of seconds each).
        #[arg(long)]
        standard: bool,
    },
    /// Write a preset plan as a plan file, or check a plan file against a patient.
    Plan {
        #[arg(long, value_enum)]
        preset: Option<Preset>,
        /// Check this plan file (against --patient) instead of writing a preset.
        #[arg(long)]
        check: Option<PathBuf>,
        /// Patient file (JSON), or a schematic eye by name: default, steep, flat, with-the-rule, thin.
        #[arg(long, default_value = "default")]
        patient: String,
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum ExportFormat {
    Inp,
    Vtu,
}

#[derive(Clone, Copy, ValueEnum)]
enum TopographyFormat {
    MeridianCurvature,
    ElevationGrid,
}

#[derive(Clone, Copy, ValueEnum)]
enum Curvature {
    Axial,
    Tangential,
}

#[derive(Clone, Copy, ValueEnum)]
enum MapKind {
    Axial,
    Tangential,
    Elevation,
}

#[derive(Clone, Copy, ValueEnum)]
enum Method {
    Analytic,
    ThreePoint,
}

impl From<Method> for CurvatureMethod {
    fn from(m: Method) -> Self {
        match m {
            Method::Analytic => CurvatureMethod::Analytic,
            Method::ThreePoint => CurvatureMethod::ThreePointCircle,
        }
    }
}

/// A patient by file name; where no such file exists, a schematic eye by name (`default`, `steep`, ...).
fn load_eye(patient: &str) -> Result<Eye> {
    let exists = Path::new(patient).exists();
    if !exists {
        if let Some(e) = SchematicEye::ALL.into_iter().find(|e| e.name() == patient) {
            return Ok(e.eye());
        }
    }
    load_patient(Path::new(patient)).with_context(|| {
        // A file that is there but broken needs no word about names.
        let names: Vec<&str> = SchematicEye::ALL.iter().map(|e| e.name()).collect();
        let hint =
            if exists { String::new() } else { format!(" (a patient file, or a schematic eye: {})", names.join(", ")) };
        format!("loading patient {patient}{hint}")
    })
}

/// A plan by file name, validated against the eye with located errors; where no such file exists, a preset
/// by name (`rk4`, `arcs60`, ...; `default` is `rk4`).
fn load_plan_for(arg: &str, eye: &Eye) -> Result<(Plan, Vec<Cut>)> {
    let preset = if arg == "default" { Some(Preset::Rk4) } else { Preset::from_str(arg, true).ok() };
    if let Some(preset) = preset.filter(|_| !Path::new(arg).exists()) {
        let plan = preset.plan();
        let cuts = cuts_for(&plan, eye).with_context(|| format!("the preset plan {arg}"))?;
        return Ok((plan, cuts));
    }
    let text = std::fs::read_to_string(arg).with_context(|| {
        let presets: Vec<String> = Preset::value_variants()
            .iter()
            .filter_map(|p| p.to_possible_value())
            .map(|v| v.get_name().to_string())
            .collect();
        format!("reading plan {arg} (a plan file, or a preset: {})", presets.join(", "))
    })?;
    let plan = parse_plan(arg, &text)?;
    let cuts = validate_plan_file(&plan, eye, arg, &text)?;
    Ok((plan, cuts))
}

fn parse_size(s: &str) -> Result<(u32, u32)> {
    let (w, h) = s.split_once('x').with_context(|| format!("--size {s}: expected WIDTHxHEIGHT, e.g. 900x700"))?;
    Ok((w.trim().parse().context("--size width")?, h.trim().parse().context("--size height")?))
}

fn run_gui(
    plan: Option<PathBuf>,
    mesh: Resolution,
    screenshot_dir: PathBuf,
    screenshot_and_exit: Option<PathBuf>,
    no_autosave: bool,
    frame_report: Option<f64>,
    drag_report: bool,
) -> Result<()> {
    // Checked here against the eye the planner opens on, as `simulate` checks its plan: an impossible plan
    // is refused with its file, line and incision before any window opens.
    let (plan, file) = match plan {
        // A file (not a preset's name): Save then writes it back, as after Open.
        Some(p) => (load_plan_for(&p.to_string_lossy(), &Eye::default_eye())?.0, Some(p).filter(|p| p.is_file())),
        None => (Preset::Rk4.plan(), None),
    };
    let mut options = keratoplan::app::PlannerOptions::new(plan);
    options.plan_file = file;
    options.resolution = mesh;
    options.screenshot_dir = screenshot_dir;
    options.screenshot_and_exit = screenshot_and_exit.clone();
    if no_autosave {
        options.autosave = None;
    }
    if let Some(secs) = frame_report {
        anyhow::ensure!(secs.is_finite() && secs > 0.0 && secs < 600.0, "--frame-report {secs}: give 0-600 seconds");
        options.frame_report = Some(std::time::Duration::from_secs_f64(secs));
    }
    options.drag_report = drag_report;
    let smoke = keratoplan::app::SmokeResult::default();
    keratoplan::app::run(options, std::sync::Arc::clone(&smoke))
        .map_err(|e| anyhow::anyhow!("the planner window failed: {e}"))?;
    if screenshot_and_exit.is_some() {
        let result = smoke.lock().map_err(|_| anyhow::anyhow!("smoke-test state poisoned"))?.take();
        match result {
            Some(Ok(path)) => println!("screenshot written to {}", path.display()),
            Some(Err(e)) => anyhow::bail!("smoke test failed: {e}"),
            None => anyhow::bail!("smoke test failed: the window closed before a screenshot was taken"),
        }
    }
    Ok(())
}

/// An error is printed as one line, context first and then its causes ("writing x.json: No such file or
/// directory (os error 2)"), exit status 1. Returned from `main`, anyhow would add a stack backtrace
/// whenever RUST_BACKTRACE is set, which tells nothing to someone who typed a wrong path.
fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {}", one_line(&e));
            std::process::ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by ": ", leaving out a cause its parent's message already says (the
/// library's errors name their cause in their own message, for the planner's one-line messages).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !line.contains(&text) {
            if !line.is_empty() {
                line.push_str(": ");
            }
            line.push_str(&text);
        }
    }
    line
}

fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        None => run_gui(None, Resolution::Standard, PathBuf::from("."), None, false, None, false)?,
        Some(Command::Gui {
            plan,
            mesh,
            screenshot_dir,
            screenshot_and_exit,
            no_autosave,
            frame_report,
            drag_report,
        }) => run_gui(plan, mesh, screenshot_dir, screenshot_and_exit, no_autosave, frame_report, drag_report)?,
        Some(Command::Pipeline) => {
            let eye = Eye::default_eye();
            let plan = Preset::Rk4.plan();
            println!("keratoplan: headless pipeline on the built-in default eye and plan\n");
            print!("{}", TopographyReport::of(&eye, CurvatureMethod::Analytic).to_text());
            println!();
            let outcome = simulate(&eye, &plan, &SimulationOptions::new(Resolution::Standard), None)
                .with_context(|| format!("simulating the default plan `{}`", plan.name))?;
            print!("{}", outcome.to_text());
            println!("\nSee `keratoplan --help` for the commands.");
        }
        Some(Command::Topo { patient, json, method }) => {
            let eye = load_eye(&patient)?;
            let report = TopographyReport::of(&eye, method.into());
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", report.to_text());
            }
        }
        Some(Command::Map { patient, kind, out, step, diameter, size, method }) => {
            let eye = load_eye(&patient)?;
            let size = parse_size(&size)?;
            let radius = diameter.map(|d| 0.5 * d).unwrap_or(eye.limbus_radius_mm());
            if !(radius > 0.0 && radius.is_finite()) {
                anyhow::bail!("--diameter must be a positive number of mm");
            }
            let grid = PolarGrid::new(radius, 121, 360);
            let (map, scale) = match kind {
                MapKind::Axial | MapKind::Tangential => {
                    let q = if matches!(kind, MapKind::Axial) {
                        MapQuantity::AxialPower
                    } else {
                        MapQuantity::TangentialPower
                    };
                    let map = power_map(&eye.anterior, q, &grid, method.into(), &eye.describe())?;
                    (map, ColourScale::absolute_diopter(step))
                }
                MapKind::Elevation => {
                    let map = elevation_map(&eye.anterior, &grid, 4.0, &eye.describe())?;
                    let (lo, hi) = map.min_max();
                    let scale = ColourScale::diverging(lo.abs().max(hi.abs()), "um");
                    (map, scale)
                }
            };
            let title = format!("{} ({}) - {}", map.quantity.title(), map.unit, eye.name);
            write_map_png(&map, &scale, &title, size, &out)?;
            println!("wrote {}", out.display());
        }
        Some(Command::Mesh { patient, plan, resolution, order, out, json }) => {
            let eye = load_eye(&patient)?;
            let (plan, cuts) = load_plan_for(&plan, &eye)?;
            let t0 = std::time::Instant::now();
            let mesh = keratoplan::mesh::build_with_cuts(&eye, cuts, &MeshOptions::new(resolution, order))
                .with_context(|| format!("meshing plan `{}`", plan.name))?;
            let elapsed = t0.elapsed().as_secs_f64();
            let q = mesh.quality();
            if json {
                println!("{}", serde_json::to_string_pretty(&q)?);
            } else {
                println!("patient         {}\nplan            {}", eye.name, plan.describe());
                print!("{}", q.to_text());
                println!("built in        {elapsed:.3} s");
            }
            if let Some(out) = out {
                write_vtu(&mesh, &[], &out)?;
                eprintln!("wrote {}", out.display());
            }
        }
        Some(Command::Simulate { patient, plan, mesh, ordering, json }) => {
            let eye = load_eye(&patient)?;
            let (plan, _) = load_plan_for(&plan, &eye)?;
            let mut options = SimulationOptions::new(mesh);
            options.ordering = ordering;
            let outcome =
                simulate(&eye, &plan, &options, None).with_context(|| format!("simulating plan `{}`", plan.name))?;
            print!("{}", outcome.to_text());
            if let Some(path) = json {
                let text = serde_json::to_string_pretty(&outcome)?;
                std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
                eprintln!("wrote {}", path.display());
            }
        }
        Some(Command::Export { patient, plan, format, state, mesh, order, out }) => {
            let eye = load_eye(&patient)?;
            let (plan, _) = load_plan_for(&plan, &eye)?;
            match format {
                ExportFormat::Inp => {
                    let m = keratoplan::mesh::build(&eye, &plan, &MeshOptions::new(mesh, order))
                        .with_context(|| format!("meshing plan `{}`", plan.name))?;
                    let deck = keratoplan::fem::inp::to_inp(
                        &m,
                        &eye,
                        state,
                        &format!("{} | {}", eye.describe(), plan.describe()),
                    )?;
                    std::fs::write(&out, deck).with_context(|| format!("writing {}", out.display()))?;
                }
                ExportFormat::Vtu => {
                    let mut options = SimulationOptions::new(mesh);
                    options.mesh.order = order;
                    let outcome = simulate(&eye, &plan, &options, None)
                        .with_context(|| format!("simulating plan `{}`", plan.name))?;
                    keratoplan::study::export::write_vtu(&outcome, state, &out)?;
                }
            }
            println!("wrote {}", out.display());
        }
        Some(Command::Render { patient, plan, view, out, size, compare, mesh, camera, displacement_scale }) => {
            let eye = load_eye(&patient)?;
            let (w, h) = parse_size(&size)?;
            if !(displacement_scale.is_finite() && (0.0..=1000.0).contains(&displacement_scale)) {
                anyhow::bail!(
                    "--displacement-scale {}: must lie in [0, 1000]",
                    keratoplan::error::shown(displacement_scale)
                );
            }
            let options = SimulationOptions::new(mesh);
            let mut scenes = Vec::new();
            for p in std::iter::once(plan).chain(compare) {
                let (plan, _) = load_plan_for(&p, &eye)?;
                let outcome = simulate(&eye, &plan, &options, None)
                    .with_context(|| format!("simulating plan `{}`", plan.name))?;
                scenes.push(Scene::new(&outcome, &eye.anterior, &plan.name, view, displacement_scale));
            }
            let gpu = Gpu::new()?;
            let renderer = Renderer::new(&gpu);
            // The whole cornea in every panel: 6.2 mm either side of the apex across (the limbus and a margin),
            // and in the orbit view at least 5 mm up and down (it is foreshortened, so a wide panel need not
            // show more). Side by side, a panel is narrower than tall, and 5 mm cut the limbus off.
            let (pw, ph) = keratoplan::render::export::PictureLayout::new(w, h, scenes.len() as u32).panel_size();
            let aspect = pw as f32 / ph.max(1) as f32;
            let cam = match camera {
                CameraKind::Top => Camera::top(6.2),
                CameraKind::Orbit => Camera::orbit((6.2 / aspect.max(1.0)).max(5.0)),
            };
            let refs: Vec<&Scene> = scenes.iter().collect();
            let img = keratoplan::render::export::compose(&gpu, &renderer, &refs, &cam, w, h)?;
            keratoplan::render::export::write_png(&img, &out)?;
            println!("wrote {} ({})", out.display(), gpu.adapter);
        }
        Some(Command::Bench { runs, standard }) => {
            println!(
                "{:<62} {:>9} {:>5} {:>10} {:>10} {:>10}",
                "case", "unknowns", "runs", "median s", "min s", "peak MiB"
            );
            keratoplan::study::bench::run(runs, standard, |r| {
                let mem = r.peak_rss_mib.map(|m| format!("{m:.0}")).unwrap_or_else(|| "?".into());
                println!(
                    "{:<62} {:>9} {:>5} {:>10.3} {:>10.3} {:>10}",
                    r.case, r.unknowns, r.runs, r.median_s, r.min_s, mem
                );
            })
            .map_err(anyhow::Error::msg)?;
            if standard {
                for r in keratoplan::render::bench::run(runs).map_err(anyhow::Error::msg)? {
                    let mem = r.peak_rss_mib.map(|m| format!("{m:.0}")).unwrap_or_else(|| "?".into());
                    println!(
                        "{:<62} {:>9} {:>5} {:>10.3} {:>10.3} {:>10}",
                        r.case, r.unknowns, r.runs, r.median_s, r.min_s, mem
                    );
                }
            }
        }
        Some(Command::Plan { preset, check, patient, out }) => match (preset, check) {
            (Some(preset), None) => {
                let text = plan_to_json(&preset.plan());
                match out {
                    Some(out) => {
                        std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))?;
                        println!("wrote {}", out.display());
                    }
                    None => print!("{text}"),
                }
            }
            (None, Some(file)) => {
                let eye = load_eye(&patient)?;
                let (plan, cuts) = load_plan_for(&file.display().to_string(), &eye)?;
                println!(
                    "{}: {} incision(s), {} cut(s), valid for {}",
                    plan.name,
                    plan.incisions.len(),
                    cuts.len(),
                    eye.name
                );
            }
            _ => anyhow::bail!("give either --preset NAME or --check FILE"),
        },
        Some(Command::ExportTopography { patient, format, curvature, meridians, step_mm, out }) => {
            let eye = load_eye(&patient)?;
            if !(step_mm > 0.005 && step_mm <= 1.0) {
                anyhow::bail!("--step-mm {}: must lie in (0.005, 1] mm", keratoplan::error::shown(step_mm));
            }
            if !(4..=720).contains(&meridians) {
                anyhow::bail!("--meridians {meridians}: must lie in 4..=720");
            }
            // Cover the limbus: the last sample lies at or beyond it (inside the surface's extent).
            let outer = eye.limbus_radius_mm();
            let text = match format {
                TopographyFormat::MeridianCurvature => {
                    let n = (outer / step_mm - 1e-9).ceil() as usize;
                    let mut radii: Vec<f64> = (0..=n).map(|i| i as f64 * step_mm).collect();
                    let extent = eye.anterior.extent_radius_mm();
                    radii.retain(|&r| r <= extent);
                    let kind = match curvature {
                        Curvature::Axial => CurvatureKind::Axial,
                        Curvature::Tangential => CurvatureKind::Tangential,
                    };
                    sample_meridian_curvature(&eye.anterior, kind, &radii, meridians).to_csv(CurvatureUnit::Diopter)
                }
                TopographyFormat::ElevationGrid => {
                    let half = (outer / step_mm).ceil() * step_mm;
                    ElevationGrid::sample(&eye.anterior, half, step_mm).to_csv()
                }
            };
            std::fs::write(&out, text).with_context(|| format!("writing {}", out.display()))?;
            println!("wrote {}", out.display());
        }
    }
    Ok(())
}
