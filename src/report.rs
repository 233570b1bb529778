//! The plan report: one self-contained HTML page for the patient's record (every picture embedded): the
//! patient, the plan drawn from above with each incision's numbers, the refractive-change map and the
//! displacement view, the numbers, the meridian plot and what it was computed from; with two plans, both and
//! their difference. `keratoplan report` and the planner's Report... write it.

use std::fmt::Write as _;
use std::io::Cursor;

use base64::Engine as _;
use plotters::prelude::*;

use keratoplan_core::cornea::{Eye, Material, Posterior};
use keratoplan_core::optics::{ColourScale, Map, SimK, at_axis, render_map};
use keratoplan_core::plan::{Plan, describe_incision};
use keratoplan_core::study::Outcome;
use keratoplan_core::study::sweep::outcome_numbers;
use keratoplan_render::export::compose;
use keratoplan_render::{Camera, Gpu, Renderer, Scene, View};

use crate::app::results::{meridian_profiles, solver_label};

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Core(#[from] keratoplan_core::error::Error),
    #[error("drawing the meridian plot: {0}")]
    Plot(String),
    #[error("encoding a picture: {0}")]
    Image(#[from] image::ImageError),
    #[error("writing the page: {0}")]
    Format(#[from] std::fmt::Error),
}

static FONT: std::sync::Once = std::sync::Once::new();

/// plotters draws text with ab_glyph here (no system fonts needed): the UI's font, registered once.
pub fn register_plot_font() {
    FONT.call_once(|| {
        // A font that does not load leaves plotters without text; drawing then fails with its own error.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    });
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn png_data_uri(img: &image::RgbImage) -> Result<String, ReportError> {
    let mut bytes = Cursor::new(vec![]);
    img.write_to(&mut bytes, image::ImageFormat::Png)?;
    Ok(format!("data:image/png;base64,{}", base64::engine::general_purpose::STANDARD.encode(bytes.into_inner())))
}

/// The plan from above: the limbus, the optical-zone circle, every cut, each incision numbered.
fn plan_svg(plan: &Plan, eye: &Eye) -> String {
    let r = eye.limbus_radius_mm();
    let (size, scale) = (360.0, 360.0 / (2.0 * r + 1.0));
    let at = |p: [f64; 2]| (size / 2.0 + p[0] * scale, size / 2.0 - p[1] * scale);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{size}" height="{size}" viewBox="0 0 {size} {size}">"#
    );
    let (cx, cy) = at([0.0, 0.0]);
    let _ = write!(
        s,
        r##"<circle cx="{cx}" cy="{cy}" r="{}" fill="#f4f1ec" stroke="#555" stroke-width="1.5"/>"##,
        r * scale
    );
    let _ = write!(
        s,
        r##"<line x1="{}" y1="{cy}" x2="{}" y2="{cy}" stroke="#bbb"/><line x1="{cx}" y1="{}" x2="{cx}" y2="{}" stroke="#bbb"/>"##,
        cx - r * scale,
        cx + r * scale,
        cy - r * scale,
        cy + r * scale
    );
    for (i, inc) in plan.incisions.iter().enumerate() {
        let Ok(paths) = inc.paths() else { continue };
        for path in &paths {
            let pts: Vec<String> = path
                .sample(0.05)
                .into_iter()
                .map(|p| {
                    let (x, y) = at(p);
                    format!("{x:.1},{y:.1}")
                })
                .collect();
            let _ = write!(
                s,
                r##"<polyline points="{}" fill="none" stroke="#8b1a1a" stroke-width="2.5"/>"##,
                pts.join(" ")
            );
        }
        if let Some(mid) = paths.first().map(|p| p.sample(0.05)).and_then(|v| v.get(v.len() / 2).copied()) {
            let (x, y) = at(mid);
            let _ = write!(
                s,
                r##"<text x="{:.1}" y="{:.1}" font-family="sans-serif" font-size="14" fill="#000">{}</text>"##,
                x + 6.0,
                y - 6.0,
                i + 1
            );
        }
    }
    s.push_str("</svg>");
    s
}

/// The refractive change along the steep and flat meridians (0 and 90 deg without an axis), as the planner
/// plots it, as an inline SVG.
fn meridian_svg(outcome: &Outcome) -> Result<String, ReportError> {
    meridian_plot(outcome).map_err(|e| ReportError::Plot(e.to_string()))
}

fn meridian_plot(outcome: &Outcome) -> Result<String, Box<dyn std::error::Error>> {
    register_plot_font();
    let profiles = meridian_profiles(outcome);
    let r = outcome.refractive_change_map.grid.max_radius_mm;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (520, 300)).into_drawing_area();
        root.fill(&WHITE)?;
        let all = profiles.iter().flat_map(|p| p.points.iter().map(|q| q[1]));
        let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
        let pad = 0.1 * (hi - lo).max(0.1);
        let mut chart = ChartBuilder::on(&root)
            .caption("Refractive change along the meridians", ("sans-serif", 15))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d(-r..r, (lo - pad)..(hi + pad))?;
        chart.configure_mesh().x_desc("mm from the apex, + toward the meridian's angle").y_desc("D").draw()?;
        for (p, colour) in profiles.iter().zip([RED, BLUE]) {
            let points = p.points.iter().map(|q| (q[0], q[1]));
            chart
                .draw_series(LineSeries::new(points, colour.stroke_width(2)))?
                .label(p.name.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], colour));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
        root.present()?;
    }
    Ok(out)
}

/// The numbers table of one or two plans (with A - B).
fn numbers_table(outcomes: &[&Outcome]) -> String {
    let mut rows: Vec<(&str, Vec<String>, Option<f64>)> = vec![];
    let num = |f: &dyn Fn(&Outcome) -> f64, digits: usize, unit: &str| -> (Vec<String>, Option<f64>) {
        let v: Vec<f64> = outcomes.iter().map(|o| f(o)).collect();
        let diff = (v.len() == 2).then(|| v[0] - v[1]);
        (v.iter().map(|x| format!("{x:+.digits$} {unit}")).collect(), diff)
    };
    for (name, f, digits, unit) in [
        ("Central change", (&|o: &Outcome| o.central_change_d) as &dyn Fn(&Outcome) -> f64, 2, "D"),
        ("K change 1.5 mm horizontal", &|o: &Outcome| o.keratometric_change_d.horizontal, 2, "D"),
        ("K change 1.5 mm vertical", &|o: &Outcome| o.keratometric_change_d.vertical, 2, "D"),
        ("Induced cylinder", &|o: &Outcome| o.induced_cylinder_d, 2, "D"),
        ("Max displacement", &|o: &Outcome| o.max_displacement_mm * 1e3, 2, "um"),
        ("Max principal stress", &|o: &Outcome| o.max_principal_stress_mpa, 3, "MPa"),
    ] {
        let (cells, diff) = num(f, digits, unit);
        rows.push((name, cells, diff));
    }
    let text_row =
        |name: &'static str, f: &dyn Fn(&Outcome) -> String| (name, outcomes.iter().map(|o| f(o)).collect(), None);
    let sim_k = |k: &SimK| format!("{:.2} / {:.2} D{}", k.k1_d, k.k2_d, at_axis(k.cylinder_d, k.steep_axis_deg));
    rows.push(text_row("Sim-K before", &|o| sim_k(&o.sim_k_before)));
    rows.push(text_row("Sim-K after", &|o| sim_k(&o.sim_k_after)));
    rows.push(text_row("Induced axis", &|o| format!("{:.0} deg", o.induced_axis_deg)));
    rows.push(text_row("Coupling ratio", &|o| o.coupling_ratio.map_or("-".into(), |c| format!("{c:.2}"))));
    rows.push(text_row("Unknowns", &|o| o.unknowns.to_string()));
    rows.push(text_row("Worst relative residual", &|o| format!("{:.1e}", o.relative_residual)));
    let mut s = String::from("<table class=\"numbers\"><tr><th></th>");
    for (i, _) in outcomes.iter().enumerate() {
        let _ =
            write!(s, "<th>{}</th>", if outcomes.len() == 1 { "value".to_string() } else { ["A", "B"][i].to_string() });
    }
    if outcomes.len() == 2 {
        s.push_str("<th>A - B</th>");
    }
    s.push_str("</tr>");
    for (name, cells, diff) in rows {
        let _ = write!(s, "<tr><td>{name}</td>");
        for c in cells {
            let _ = write!(s, "<td>{}</td>", escape(&c));
        }
        if outcomes.len() == 2 {
            let _ = write!(s, "<td>{}</td>", diff.map_or(String::new(), |d| format!("{d:+.2}")));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    s
}

/// Every number `simulate --json` gives, as it gives them.
fn all_numbers(outcome: &Outcome) -> String {
    let mut s = String::from(
        "<details><summary>Every number (as <code>simulate --json</code> writes them)</summary><table class=\"all\">",
    );
    for (k, v) in outcome_numbers(outcome) {
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td></tr>",
            escape(&k),
            if v.is_null() { String::new() } else { v.to_string() }
        );
    }
    s.push_str("</table></details>");
    s
}

fn utc_now() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, rest) = ((secs / 86_400) as i64, secs % 86_400);
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02} UTC", rest / 3600, rest % 3600 / 60)
}

/// The report's page for one plan or two (A, B), each with its outcome on `eye`.
pub fn report_html(
    eye: &Eye,
    plans: &[(&Plan, &Outcome)],
    gpu: &Gpu,
    renderer: &Renderer,
) -> Result<String, ReportError> {
    let outcomes: Vec<&Outcome> = plans.iter().map(|(_, o)| *o).collect();
    // One colour scale for the maps set side by side.
    let max_abs = outcomes
        .iter()
        .map(|o| {
            let (lo, hi) = o.refractive_change_map.min_max();
            lo.abs().max(hi.abs())
        })
        .fold(0.05, f64::max);
    let scale = ColourScale::diverging(max_abs, "D");
    let material = match eye.material {
        Material::Linear { young_mpa, poisson } => {
            format!("linear elastic, E {young_mpa} MPa, Poisson's ratio {poisson}")
        }
        m => m.describe(),
    };
    let thickness = match eye.posterior {
        Posterior::ThicknessProfile { central_mm, peripheral_mm } => {
            format!("{:.0} um central, {:.0} um at the limbus", central_mm * 1e3, peripheral_mm * 1e3)
        }
        Posterior::Conic { central_thickness_mm, .. } => format!("{:.0} um central", central_thickness_mm * 1e3),
    };
    let boundary = eye.boundary.name();
    let k = &plans[0].1.sim_k_before;
    let mut h = String::new();
    let title = match plans {
        [(a, _), (b, _)] => format!("{} compared with {}", a.name, b.name),
        _ => plans[0].0.name.clone(),
    };
    write!(
        h,
        r#"<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>keratoplan report: {t}</title>
<style>body{{font-family:sans-serif;margin:24px;color:#111;max-width:1200px}} h1{{font-size:22px}} h2{{font-size:18px;margin-top:28px;border-bottom:1px solid #ccc}}
table{{border-collapse:collapse}} td,th{{padding:3px 10px;border-bottom:1px solid #e4e4e4;text-align:left}} .plans{{display:flex;gap:24px;flex-wrap:wrap}} .plans>div{{flex:1;min-width:360px}} img{{max-width:100%}} .small{{color:#555;font-size:13px}}</style></head><body>"#,
        t = escape(&title)
    )?;
    write!(
        h,
        "<h1>keratoplan report: {}</h1><p class=\"small\">generated {} by keratoplan {}</p>",
        escape(&title),
        utc_now(),
        env!("CARGO_PKG_VERSION")
    )?;
    write!(
        h,
        "<h2>Patient</h2><table><tr><td>Eye</td><td>{}</td></tr><tr><td>Sim-K (intact, at IOP)</td><td>{:.2} / {:.2} D{} (cylinder {:.2} D)</td></tr><tr><td>Thickness</td><td>{}</td></tr><tr><td>Material</td><td>{}</td></tr><tr><td>IOP</td><td>{} mmHg</td></tr><tr><td>Limbus</td><td>{boundary}</td></tr></table>",
        escape(&eye.name),
        k.k1_d,
        k.k2_d,
        at_axis(k.cylinder_d, k.steep_axis_deg),
        k.cylinder_d,
        thickness,
        escape(&material),
        eye.iop_mmhg
    )?;
    h.push_str("<div class=\"plans\">");
    for (i, (plan, outcome)) in plans.iter().enumerate() {
        let label = if plans.len() == 2 { format!("Plan {}: ", ["A", "B"][i]) } else { "Plan: ".to_string() };
        write!(h, "<div><h2>{label}{}</h2>{}<ol>", escape(&plan.name), plan_svg(plan, eye))?;
        for inc in &plan.incisions {
            write!(h, "<li>{}</li>", escape(&describe_incision(inc)))?;
        }
        h.push_str("</ol>");
        let map = render_map(&outcome.refractive_change_map, &scale, "Refractive change (axial, D)", 560, 460)?;
        write!(h, "<h3>Refractive change</h3><img alt=\"refractive-change map\" src=\"{}\">", png_data_uri(&map)?)?;
        let scene = Scene::new(
            outcome,
            &eye.anterior,
            &plan.name,
            View::Displacement,
            keratoplan_render::DEFAULT_DISPLACEMENT_SCALE,
        );
        let view = compose(gpu, renderer, &[&scene], &Camera::orbit(5.5), 560, 420)?;
        write!(h, "<h3>Displacement (x15)</h3><img alt=\"displacement view\" src=\"{}\">", png_data_uri(&view)?)?;
        write!(h, "<h3>Along the meridians</h3>{}", meridian_svg(outcome)?)?;
        write!(
            h,
            "<p class=\"small\">computed from: {} | solver {} | worst relative residual {:.1e}</p>{}</div>",
            escape(&outcome.computed_from.label()),
            solver_label(&outcome.computed_from.solver),
            outcome.relative_residual,
            all_numbers(outcome)
        )?;
    }
    h.push_str("</div>");
    write!(h, "<h2>Numbers</h2>{}", numbers_table(&outcomes))?;
    if let [a, b] = &outcomes[..] {
        let d = Map::difference(&a.refractive_change_map, &b.refractive_change_map)?;
        let (lo, hi) = d.min_max();
        let img = render_map(
            &d,
            &ColourScale::diverging(lo.abs().max(hi.abs()).max(0.05), "D"),
            "Refractive change, A minus B (D)",
            560,
            460,
        )?;
        write!(h, "<h2>A minus B</h2><img alt=\"difference map\" src=\"{}\">", png_data_uri(&img)?)?;
    }
    write!(
        h,
        "<p class=\"small\">Rendered on {}. keratoplan {}: a linear finite-element model of the cornea under IOP; see its docs/model.md and docs/validation.md.</p></body></html>",
        escape(&gpu.adapter),
        env!("CARGO_PKG_VERSION")
    )?;
    Ok(h)
}
