//! The command line: one file per subcommand, each with its clap arguments and what it runs. With no
//! subcommand keratoplan opens the desktop planner on the built-in default eye and plan.

mod bench;
mod export;
mod export_topography;
mod gui;
mod inputs;
mod map;
mod mesh;
mod pipeline;
mod plan;
mod render;
mod simulate;
mod topo;
mod values;

use anyhow::Result;
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "keratoplan", version, about = "Planner for corneal incisional refractive surgery")]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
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
    Export(export::ExportArgs),
    Render(render::RenderArgs),
    Bench(bench::BenchArgs),
    Plan(plan::PlanArgs),
}

/// Parses the command line and runs what it asks for.
pub fn run() -> Result<()> {
    match Cli::parse().command {
        None => gui::run(gui::GuiArgs::defaults()?),
        Some(Command::Gui(args)) => gui::run(args),
        Some(Command::Pipeline) => pipeline::run(),
        Some(Command::Topo(args)) => topo::run(args),
        Some(Command::Map(args)) => map::run(args),
        Some(Command::ExportTopography(args)) => export_topography::run(args),
        Some(Command::Mesh(args)) => mesh::run(args),
        Some(Command::Simulate(args)) => simulate::run(args),
        Some(Command::Export(args)) => export::run(args),
        Some(Command::Render(args)) => render::run(args),
        Some(Command::Bench(args)) => bench::run(args),
        Some(Command::Plan(args)) => plan::run(args),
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
