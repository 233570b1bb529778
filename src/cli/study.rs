//! `keratoplan study seed`: the seed study's parametric figures reproduced with this model: 4-incision RK's
//! refractive change against incision length, optical zone, depth, E, nu and IOP, one figure each (PNG,
//! SVG, CSV) and an index that lists them with the trend each shows.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, Subcommand};

use keratoplan_core::cornea::Eye;
use keratoplan_core::plan::Preset;
use keratoplan_core::study::sweep::{ParamSpec, Sweep, parse_range};
use keratoplan_core::study::table::Table;

use super::plot::{PlotSpec, write_plot};
use super::sweep::{DEFAULT_JOBS, Progress};
use super::values::MeshArg;

/// Studies made of sweeps.
#[derive(Debug, Args)]
pub struct StudyArgs {
    #[command(subcommand)]
    study: StudyKind,
}

#[derive(Debug, Subcommand)]
enum StudyKind {
    /// The seed study's figures: RK 4 on the default eye against incision length, optical zone, depth,
    /// E, nu and IOP.
    Seed(SeedArgs),
}

#[derive(Debug, Args)]
struct SeedArgs {
    /// Directory for the figures, their tables and index.md.
    #[arg(long)]
    out: PathBuf,
    #[arg(long, value_enum, default_value_t = MeshArg::Preview)]
    mesh: MeshArg,
    /// Cases solved at once.
    #[arg(long, default_value_t = DEFAULT_JOBS)]
    jobs: usize,
}

/// One figure: its file stem, the parameter, its range, and the seed's statement it is set beside.
struct Figure {
    stem: &'static str,
    param: &'static str,
    range: &'static str,
    title: &'static str,
    seed_says: &'static str,
}

const FIGURES: [Figure; 6] = [
    Figure {
        stem: "length",
        param: "length_mm",
        range: "1:4:0.5",
        title: "Incision length",
        seed_says: "longer incisions flatten more, with diminishing returns",
    },
    Figure {
        stem: "optical-zone",
        param: "optical_zone_mm",
        range: "2.5:5:0.5",
        title: "Optical zone (outer end fixed at 9 mm)",
        seed_says: "a larger optical zone flattens less",
    },
    Figure {
        stem: "depth",
        param: "depth_fraction",
        range: "0.5:0.95:0.05",
        title: "Incision depth",
        seed_says: "depth acts almost linearly",
    },
    Figure {
        stem: "young",
        param: "young_mpa",
        range: "1:6:1",
        title: "Young's modulus",
        seed_says: "a softer cornea corrects more (a linear model: as 1 / E)",
    },
    Figure {
        stem: "poisson",
        param: "poisson",
        range: "0.2:0.48:0.04",
        title: "Poisson's ratio",
        seed_says: "Poisson's ratio between 0.2 and 0.4 barely matters",
    },
    Figure {
        stem: "iop",
        param: "iop_mmhg",
        range: "10:40:5",
        title: "Intraocular pressure",
        seed_says: "higher IOP gives more effect (a linear model: in proportion)",
    },
];

pub fn run(args: StudyArgs) -> Result<()> {
    match args.study {
        StudyKind::Seed(a) => seed(a),
    }
}

fn seed(args: SeedArgs) -> Result<()> {
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    // The seed study's figures are the seed's model's: its linear cornea from the measured shape.
    let eye = Eye::seed_linear();
    let plan = Preset::Rk4.plan();
    let resolution: keratoplan_core::mesh::Resolution = args.mesh.into();
    let mesh_name = format!("{resolution:?}").to_lowercase();
    let mut index = String::new();
    writeln!(index, "# The seed study's figures, reproduced\n")?;
    writeln!(
        index,
        "4-incision radial keratotomy (optical zone 3 mm, outer end 9 mm, 90 % deep) on the {} (E 3 MPa, nu 0.45, \
         IOP 15 mmHg, hinged limbus), {} mesh, one parameter varied at a time. Made by `keratoplan study seed --out DIR \
         --mesh {}`.\n",
        eye.name, mesh_name, mesh_name
    )?;
    writeln!(index, "| figure | varied | the seed says | this model gives | files |\n|---|---|---|---|---|")?;
    for f in &FIGURES {
        let values = parse_range(f.range).map_err(anyhow::Error::msg)?;
        let params = vec![ParamSpec { name: f.param.into(), values }];
        let sweep = Sweep::new("default", eye.clone(), plan.clone(), resolution, params).map_err(anyhow::Error::msg)?;
        let names = sweep.param_names();
        let cases = sweep.cases(None);
        eprintln!("{}: {} cases", f.title, cases.len());
        let progress = Progress::new(cases.len());
        let rows = sweep.run(&cases, args.jobs, None, &|row, s| progress.case(row, &names, s));
        progress.finish();
        let table = Table::new(&names, &rows);
        let csv = args.out.join(format!("{}.csv", f.stem));
        std::fs::write(&csv, table.to_csv(None).map_err(anyhow::Error::msg)?)
            .with_context(|| format!("writing {}", csv.display()))?;
        let caption = format!("RK 4, OZ 3 mm to 9 mm, 90 %; {}; {} mesh; {} varied", eye.name, mesh_name, f.param);
        let outputs = vec!["central_change_d".to_string()];
        let spec = PlotSpec {
            table: &table,
            params: &names,
            param_labels: &sweep.param_labels(),
            outputs: &outputs,
            caption: &caption,
        };
        for ext in ["png", "svg"] {
            write_plot(&spec, &args.out.join(format!("{}.{ext}", f.stem)), (900, 620))?;
        }
        let xs = table.column(f.param).unwrap_or_default();
        let ys = table.column("central_change_d").unwrap_or_default();
        let points: Vec<(f64, f64)> = xs.iter().zip(&ys).filter_map(|(x, y)| Some(((*x)?, (*y)?))).collect();
        let gives = match (points.first(), points.last()) {
            (Some(a), Some(b)) => format!("{:+.2} D at {} to {:+.2} D at {}", a.1, a.0, b.1, b.0),
            _ => "no case solved".to_string(),
        };
        let failed = rows.iter().filter(|r| r.outputs.is_err()).count();
        let failed = if failed > 0 { format!(" ({failed} cases failed: see the CSV)") } else { String::new() };
        writeln!(
            index,
            "| {title} | `{param}` {range} | {says} | central change {gives}{failed} | [PNG]({stem}.png) [SVG]({stem}.svg) [CSV]({stem}.csv) |",
            title = f.title,
            param = f.param,
            range = f.range,
            says = f.seed_says,
            stem = f.stem
        )?;
    }
    writeln!(index)?;
    let mut listing = String::new();
    for f in &FIGURES {
        writeln!(listing, "## {}\n\n![{}]({}.png)\n", f.title, f.title, f.stem)?;
    }
    let text = format!("{index}{listing}");
    let path = args.out.join("index.md");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("wrote {} and {} figures", path.display(), FIGURES.len());
    Ok(())
}
