//! The command line: one file per subcommand, each with its clap arguments and what it runs. With no
//! subcommand keratoplan opens the desktop planner on the built-in default eye and plan.

mod bench;
mod calibrate;
mod export;
mod export_topography;
mod fit;
mod gui;
mod inflate;
mod inputs;
mod map;
mod merge;
mod mesh;
mod pipeline;
mod plan;
mod plot;
mod render;
mod report;
mod simulate;
mod study;
mod sweep;
mod topo;
mod validate;
mod values;

use anyhow::Result;
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

#[derive(Parser)]
#[command(name = "keratoplan", version, about = "Planner for corneal incisional refractive surgery")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Recover every stress-free reference from the measured shape instead of starting from the patient's
    /// kept one (in memory and in the cache directory, `$KERATOPLAN_CACHE_DIR` or `~/.cache/keratoplan`)
    #[arg(long, global = true)]
    no_cache: bool,
}

#[derive(Subcommand)]
enum Command {
    Gui(gui::GuiArgs),
    /// The headless pipeline on the default eye and plan: topography summary, then the simulated RK 4.
    Pipeline,
    Topo(topo::TopoArgs),
    Map(map::MapArgs),
    ExportTopography(export_topography::ExportTopographyArgs),
    Mesh(mesh::MeshArgs),
    Simulate(simulate::SimulateArgs),
    Inflate(inflate::InflateArgs),
    Calibrate(calibrate::CalibrateArgs),
    Export(export::ExportArgs),
    Render(render::RenderArgs),
    Bench(bench::BenchArgs),
    Plan(plan::PlanArgs),
    Sweep(sweep::SweepArgs),
    Merge(merge::MergeArgs),
    Fit(fit::FitArgs),
    Study(study::StudyArgs),
    Report(report::ReportArgs),
    Validate(validate::ValidateArgs),
}

/// Parses the command line and runs what it asks for.
pub fn run() -> Result<()> {
    // The matches are kept: `sweep` pairs each --param with the --values or --range after it by position.
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    use keratoplan_core::study::references::{SharedPolicy, configure_shared, default_dir};
    configure_shared(match (cli.no_cache, default_dir()) {
        (true, _) => SharedPolicy::Off,
        (false, Some(dir)) => SharedPolicy::Disk(dir),
        (false, None) => SharedPolicy::Memory,
    });
    match cli.command {
        None => gui::run(gui::GuiArgs::defaults()?),
        Some(Command::Gui(args)) => gui::run(args),
        Some(Command::Pipeline) => pipeline::run(),
        Some(Command::Topo(args)) => topo::run(args),
        Some(Command::Map(args)) => map::run(args),
        Some(Command::ExportTopography(args)) => export_topography::run(args),
        Some(Command::Mesh(args)) => mesh::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Inflate(args)) => inflate::run(args),
        Some(Command::Calibrate(args)) => calibrate::run(args),
        Some(Command::Export(args)) => export::run(args),
        Some(Command::Render(args)) => render::run(args),
        Some(Command::Bench(args)) => bench::run(args),
        Some(Command::Plan(args)) => plan::run(args),
        Some(Command::Sweep(args)) => sweep::run(args, matches.subcommand_matches("sweep")),
        Some(Command::Merge(args)) => merge::run(args),
        Some(Command::Fit(args)) => fit::run(args),
        Some(Command::Study(args)) => study::run(args),
        Some(Command::Report(args)) => report::run(args),
        Some(Command::Validate(args)) => validate::run(args),
    }
}

/// The error and its causes joined by ": ", leaving out a cause its parent's message already says (the
/// library's errors name their cause in their own message, for the planner's one-line messages).
pub fn one_line(e: &anyhow::Error) -> String {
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
