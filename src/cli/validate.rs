//! `keratoplan validate`: every published case of a literature file simulated on each model asked for,
//! as a table (each point against its spread, each trend), JSON, a picture with one panel per case and a
//! self-contained HTML page.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use base64::Engine as _;
use clap::Args;
use plotters::prelude::*;

use keratoplan_core::study::SimulationOptions;
use keratoplan_core::study::validate::{BUILT_IN, Model, Row, Validation, parse_literature, validate};

use super::inputs::{PATIENT_HELP, load_eye};
use super::values::MeshArg;

/// Run the published cases (by default the shipped copy of the literature file) on each model and compare.
#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// A literature file in the shipped file's format (assets/validation/literature.json).
    #[arg(long)]
    data: Option<PathBuf>,
    #[arg(long, value_enum, default_value_t = MeshArg::Preview)]
    mesh: MeshArg,
    #[arg(long, default_value = "default", help = PATIENT_HELP)]
    patient: String,
    /// Comma-separated: `patient` (the patient's own material and reference: for the default eye the
    /// calibrated Demiray law from the stress-free shape), `linear` (the seed's cornea, E 3 MPa, from the
    /// measured shape) and finite-strain laws (their calibrated defaults, from the stress-free shape).
    #[arg(long, default_value = "patient,linear", value_delimiter = ',')]
    models: Vec<String>,
    #[arg(long)]
    json: Option<PathBuf>,
    /// One panel per case: the published points with their spread, each model's line.
    #[arg(long)]
    png: Option<PathBuf>,
    /// The table, the notes and the picture in one self-contained page.
    #[arg(long)]
    html: Option<PathBuf>,
    /// Each case as the planner previews a dragged cut: the patient's stress-free reference carried onto
    /// the case's mesh, not recovered again (how near the preview is to the final table).
    #[arg(long)]
    drag_preview: bool,
}

pub fn run(args: ValidateArgs) -> Result<()> {
    let (name, text) = match &args.data {
        Some(path) => (
            path.display().to_string(),
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?,
        ),
        None => ("assets/validation/literature.json (built in)".to_string(), BUILT_IN.to_string()),
    };
    let literature = parse_literature(&name, &text)?;
    let mut models = Vec::new();
    for m in &args.models {
        match Model::parse(m) {
            Some(model) => models.push(model),
            None => bail!("--models {m}: unknown model; valid: {}", Model::names().join(", ")),
        }
    }
    let eye = load_eye(&args.patient)?;
    let mut options = SimulationOptions::new(args.mesh.into());
    if args.drag_preview {
        options.solve = keratoplan_core::study::Solve::DragPreview;
    }
    let total: usize = literature.cases.iter().map(|c| c.points.len()).sum::<usize>() * models.len();
    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = indicatif::ProgressBar::new(total as u64);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} simulations, {elapsed} gone, ~{eta} left")
        {
            bar.set_style(style);
        }
        bar
    });
    let result = validate(&literature, &eye, &models, &options, &|done, total| match &bar {
        Some(bar) => bar.set_position(done as u64),
        None => eprintln!("simulation {done} of {total} done"),
    })?;
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    print!("{}", result.to_text());
    for (model, within, of) in result.within_counts() {
        println!("{model}: {within} of {of} cadaver points within the published spread");
    }
    for note in &result.notes {
        println!("note: {note}");
    }
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&result)?)
            .with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    let picture = if args.png.is_some() || args.html.is_some() { Some(plot_png(&result)?) } else { None };
    if let (Some(path), Some(png)) = (&args.png, &picture) {
        std::fs::write(path, png).with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    if let (Some(path), Some(png)) = (&args.html, &picture) {
        std::fs::write(path, html(&result, &name, png)).with_context(|| format!("writing {}", path.display()))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}

/// The picture as PNG bytes: one panel per case.
fn plot_png(v: &Validation) -> Result<Vec<u8>> {
    let cases: Vec<&str> = {
        let mut ids: Vec<&str> = v.rows.iter().map(|r| r.case.as_str()).collect();
        ids.dedup();
        ids
    };
    let columns = 2usize;
    let (w, h) = (560u32, 400u32);
    let size = (w * columns as u32, h * cases.len().div_ceil(columns) as u32);
    let mut buffer = vec![0u8; (size.0 * size.1 * 3) as usize];
    {
        keratoplan::report::register_plot_font();
        let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
        root.fill(&WHITE)?;
        let panels = root.split_evenly((cases.len().div_ceil(columns), columns));
        for (panel, case) in panels.iter().zip(&cases) {
            let rows: Vec<&Row> = v.rows.iter().filter(|r| r.case == *case).collect();
            draw_case(panel, &rows, &v.models).with_context(|| format!("drawing case {case}"))?;
        }
        root.present()?;
    }
    let img = image::RgbImage::from_raw(size.0, size.1, buffer).context("the picture's buffer")?;
    let mut bytes = std::io::Cursor::new(Vec::new());
    img.write_to(&mut bytes, image::ImageFormat::Png)?;
    Ok(bytes.into_inner())
}

fn draw_case<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    rows: &[&Row],
    models: &[String],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let first = rows.first().context("a case without points")?;
    // Single-point cases are drawn at x = 0.
    let x_of = |r: &Row| r.x.unwrap_or(0.0);
    let mut ys: Vec<f64> = rows.iter().flat_map(|r| [r.band.0, r.band.1]).collect();
    ys.extend(rows.iter().flat_map(|r| r.predictions.iter().filter_map(|p| p.value)));
    let (y0, y1) = ys.iter().fold((0.0f64, 0.0f64), |(a, b), &y| (a.min(y), b.max(y)));
    let (x0, x1) = rows.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), r| (a.min(x_of(r)), b.max(x_of(r))));
    let (x0, x1) = if x1 > x0 { (x0 - 0.3, x1 + 0.3) } else { (x0 - 1.0, x0 + 1.0) };
    let pad = 0.08 * (y1 - y0).max(0.5);
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{} ({})", first.case, first.measure.name()), ("sans-serif", 16))
        .margin(12)
        .x_label_area_size(34)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))?;
    chart
        .configure_mesh()
        .x_desc(first.vary.clone().unwrap_or_else(|| "single plan".into()))
        .label_style(("sans-serif", 12))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let black = ShapeStyle { color: BLACK.to_rgba(), filled: true, stroke_width: 2 };
    chart
        .draw_series(rows.iter().map(|r| ErrorBar::new_vertical(x_of(r), r.band.0, r.published, r.band.1, black, 8)))?
        .label("published, with its spread")
        .legend(move |(x, y)| Circle::new((x + 9, y), 3, black));
    for (m, name) in models.iter().enumerate() {
        let colour = Palette99::pick(m + 1).to_rgba();
        let style = ShapeStyle { color: colour, filled: true, stroke_width: 2 };
        let points: Vec<(f64, f64)> = rows.iter().filter_map(|r| Some((x_of(r), r.predictions[m].value?))).collect();
        chart
            .draw_series(LineSeries::new(points.iter().copied(), style))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], style));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, style)))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 12))
        .draw()?;
    Ok(())
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The page: the table, the trends, the counts, the notes and the picture.
fn html(v: &Validation, data: &str, png: &[u8]) -> String {
    let mut s = String::from(
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>keratoplan validate</title><style>\
         body{font-family:sans-serif;margin:2em}table{border-collapse:collapse}td,th{border:1px solid #ccc;\
         padding:3px 8px;text-align:right}td.l,th.l{text-align:left}.in{background:#e3f4e3}.out{background:#f8e1e1}\
         </style></head><body><h1>Predictions against published tables</h1>",
    );
    s.push_str(&format!(
        "<p>Data: {}; mesh: {}; models: {}.</p>",
        escape(data),
        escape(&v.mesh),
        escape(&v.models.join(", "))
    ));
    s.push_str(
        "<table><tr><th class=\"l\">case</th><th class=\"l\">kind</th><th>point</th><th>published</th><th>band</th>",
    );
    for m in &v.models {
        s.push_str(&format!("<th>{}</th>", escape(m)));
    }
    s.push_str("</tr>");
    for r in &v.rows {
        let point = match (&r.vary, r.x) {
            (Some(name), Some(x)) => format!("{name} {x}"),
            _ => r.measure.name().to_string(),
        };
        s.push_str(&format!(
            "<tr><td class=\"l\">{}</td><td class=\"l\">{:?}</td><td>{}</td><td>{:.2}</td><td>[{:.2}, {:.2}]</td>",
            escape(&r.case),
            r.kind,
            escape(&point),
            r.published,
            r.band.0,
            r.band.1
        ));
        for p in &r.predictions {
            let class = match p.within {
                Some(true) => " class=\"in\"",
                Some(false) => " class=\"out\"",
                None => "",
            };
            let text = p
                .value
                .map_or_else(|| format!("failed: {}", p.error.clone().unwrap_or_default()), |x| format!("{x:.2}"));
            s.push_str(&format!("<td{class}>{}</td>", escape(&text)));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table><h2>Trends (first point over last)</h2><table><tr><th class=\"l\">case</th><th>published</th><th>band</th>");
    for m in &v.models {
        s.push_str(&format!("<th>{}</th>", escape(m)));
    }
    s.push_str("</tr>");
    for t in &v.trends {
        s.push_str(&format!(
            "<tr><td class=\"l\">{}</td><td>{:.2}</td><td>[{:.2}, {:.2}]</td>",
            escape(&t.case),
            t.published_ratio,
            t.band.0,
            t.band.1
        ));
        for p in &t.models {
            let class = if p.within == Some(true) { " class=\"in\"" } else { " class=\"out\"" };
            s.push_str(&format!("<td{class}>{}</td>", p.ratio.map_or("-".to_string(), |r| format!("{r:.2}"))));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table><ul>");
    for (model, within, of) in v.within_counts() {
        s.push_str(&format!(
            "<li>{}: {within} of {of} cadaver points within the published spread</li>",
            escape(&model)
        ));
    }
    for note in &v.notes {
        s.push_str(&format!("<li>{}</li>", escape(note)));
    }
    s.push_str(&format!(
        "</ul><img alt=\"each case: published points and each model's predictions\" src=\"data:image/png;base64,{}\"></body></html>",
        base64::engine::general_purpose::STANDARD.encode(png)
    ));
    s
}
