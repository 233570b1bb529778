//! The results side of the window: the numbers of a result, its meridian plot and the compare table. Thin
//! immediate-mode code that reads `Planner` and changes nothing.

use eframe::egui::{self, Color32, RichText};
use egui_plot::{AxisHints, Line, LineStyle, Plot, log_grid_spacer};

use keratoplan_core::optics::{Astigmatism, PowerVector};
use keratoplan_core::study::Outcome;

use super::state::{PlanId, Planner};

use keratoplan_core::optics::{AXIS_FROM_D, at_axis, axis_text};

/// The numbers of one result, in rows (label, value).
pub fn outcome_rows(o: &Outcome) -> Vec<(&'static str, String)> {
    let k = |s: &keratoplan_core::optics::SimK| {
        format!("{:.2} / {:.2} D{}", s.k1_d, s.k2_d, at_axis(s.cylinder_d, s.steep_axis_deg))
    };
    let pv = |s: &keratoplan_core::optics::SimK| {
        let p = PowerVector::from_sim_k(s);
        format!("J0 {:+.2}, J45 {:+.2} D", p.j0_d, p.j45_d)
    };
    let pre = Astigmatism::from_sim_k(&o.sim_k_before);
    let post = Astigmatism::from_sim_k(&o.sim_k_after);
    vec![
        ("Central change", format!("{:+.2} D", o.central_change_d)),
        ("K change 1.5 mm H", format!("{:+.2} D", o.keratometric_change_d.horizontal)),
        ("K change 1.5 mm V", format!("{:+.2} D", o.keratometric_change_d.vertical)),
        ("Sim-K before", k(&o.sim_k_before)),
        ("Sim-K after", k(&o.sim_k_after)),
        (
            "Induced cylinder",
            format!("{:.2} D{}", o.induced_cylinder_d, at_axis(o.induced_cylinder_d, o.induced_axis_deg)),
        ),
        ("Coupling ratio", o.coupling_ratio.map_or("-".into(), |c| format!("{c:.2}"))),
        ("Astigmatism before", format!("{:.2} D{}", pre.magnitude_d, at_axis(pre.magnitude_d, pre.axis_deg))),
        ("Astigmatism after", format!("{:.2} D{}", post.magnitude_d, at_axis(post.magnitude_d, post.axis_deg))),
        ("Power vector before", pv(&o.sim_k_before)),
        ("Power vector after", pv(&o.sim_k_after)),
        (
            "Apex displacement",
            format!(
                "({:.2}, {:.2}, {:.2}) um",
                o.apex_displacement_mm[0] * 1e3,
                o.apex_displacement_mm[1] * 1e3,
                o.apex_displacement_mm[2] * 1e3
            ),
        ),
        ("Max displacement", format!("{:.2} um", o.max_displacement_mm * 1e3)),
        // The maps and powers are of the incised cornea turned back by this much (`study::Outcome`).
        ("Central tilt taken out", format!("{:.3} deg", o.induced_tilt_deg)),
        ("Max principal stress", format!("{:.3} MPa", o.max_principal_stress_mpa)),
        ("Unknowns", o.unknowns.to_string()),
        ("Worst residual", format!("{:.1e}", o.relative_residual)),
        ("Solver", solver_label(&o.computed_from.solver)),
        ("Reference", o.reference_text().unwrap_or_else(|| "as measured".into())),
        ("Solve time", format!("{:.2} s", o.timings_s.total_s)),
    ]
}

/// How the two models were solved, in a table cell's width.
pub fn solver_label(s: &keratoplan_core::study::Solvers) -> String {
    use keratoplan_core::fem::Method;
    match (s.intact, s.incised) {
        (Method::PreconditionedCg { iterations: a }, Method::PreconditionedCg { iterations: b }) => {
            format!("f32 Cholesky + CG, {a}/{b} it.")
        }
        (Method::Direct, Method::Direct) => "f64 Cholesky".to_string(),
        (a, b) => format!("intact: {a}; incised: {b}"),
    }
}

pub fn results_panel(ui: &mut egui::Ui, planner: &Planner, k: PlanId) {
    let slot = &planner.slots[k];
    ui.heading(format!("Results {}", slot.name));
    let Some(o) = slot.outcome() else {
        ui.label(slot.failure.clone().unwrap_or_else(|| "solving...".into()));
        return;
    };
    let fresh = planner.freshness(k);
    let status = match fresh {
        // A draft is solved on the preview mesh only: current, but not at the chosen accuracy yet.
        super::state::Freshness::Current if o.computed_from.resolution != planner.resolution => RichText::new(
            format!("preview mesh of the cut being drawn; {:?} mesh on release", planner.resolution).to_lowercase(),
        )
        .color(Color32::from_rgb(200, 120, 0)),
        super::state::Freshness::Current => RichText::new("up to date").color(Color32::DARK_GREEN),
        super::state::Freshness::Refining => {
            RichText::new("preview mesh; refining").color(Color32::from_rgb(200, 120, 0))
        }
        super::state::Freshness::DragPreview if planner.slots[k].draft.is_some() => {
            RichText::new("drag preview of the cut being drawn (reference carried, not recovered); final on release")
                .color(Color32::from_rgb(200, 120, 0))
        }
        super::state::Freshness::DragPreview => {
            RichText::new("drag preview (reference carried, not recovered); solving the final result")
                .color(Color32::from_rgb(200, 120, 0))
        }
        _ => RichText::new(format!("updating: shows {}", planner.stale_source(k))).color(Color32::from_rgb(200, 90, 0)),
    };
    ui.label(status);
    ui.label(RichText::new(format!("computed from: {}", o.computed_from.label())).small());
    egui::Grid::new(("numbers", k)).num_columns(2).striped(true).show(ui, |ui| {
        for (label, value) in outcome_rows(o) {
            ui.label(label);
            ui.label(value);
            ui.end_row();
        }
    });
    if let Some(f) = &slot.failure {
        ui.colored_label(Color32::RED, f);
    }
}

/// One meridian's profile for the plot: its name, its angle (0 to 180 deg) and (mm, D) points, the mm
/// positive toward the angle and negative on the opposite half-meridian.
pub struct MeridianProfile {
    pub name: String,
    pub angle_deg: f64,
    pub points: Vec<[f64; 2]>,
}

/// Refractive change along the steep and flat meridians of the result (after surgery), in D against mm; the
/// horizontal and vertical meridians where its cylinder has no axis (`AXIS_FROM_D`), so that the plot of a
/// symmetric plan does not swing between along-the-cut and between-the-cuts with the round-off.
pub fn meridian_profiles(o: &Outcome) -> [MeridianProfile; 2] {
    let map = &o.refractive_change_map;
    let k = &o.sim_k_after;
    let profile = |name: &str, deg: f64| {
        // The angle the name gives: positive mm must point at it, not at the opposite half-meridian.
        let deg = deg.rem_euclid(180.0);
        let (s, c) = deg.to_radians().sin_cos();
        let rmax = map.grid.max_radius_mm;
        // Half a step off the apex: the map's apex value belongs to meridian 0 (value_at(0, 0)), so a point
        // there would put a notch in every other meridian's curve.
        let points = (0..120)
            .filter_map(|i| {
                let t = -rmax + 2.0 * rmax * (i as f64 + 0.5) / 120.0;
                map.value_at(t * c, t * s).map(|v| [t, v])
            })
            .collect();
        MeridianProfile { name: format!("{name}{} deg", axis_text(deg)), angle_deg: deg, points }
    };
    if k.cylinder_d.abs() < AXIS_FROM_D {
        return [profile("", 0.0), profile("", 90.0)];
    }
    [profile("steep ", k.steep_axis_deg), profile("flat ", k.steep_axis_deg + 90.0)]
}

pub fn meridian_plot(ui: &mut egui::Ui, planner: &Planner, k: PlanId) {
    let Some(o) = planner.slots[k].outcome() else { return };
    ui.label(RichText::new("Refractive change along the meridians").strong());
    // Steep and flat, or 0 and 90 degrees where there is no axis.
    let [steep, flat] = meridian_profiles(o);
    // The key sits above the plot, not in it: a legend inside covers a corner of the curves, and on an RK
    // profile that corner is the periphery's return to zero. Flat is dashed so it shows where the two coincide.
    let (steep_colour, flat_colour) = (Color32::from_rgb(235, 120, 95), Color32::from_rgb(105, 165, 235));
    ui.horizontal(|ui| {
        ui.colored_label(steep_colour, format!("--- {}", steep.name));
        ui.colored_label(flat_colour, format!("- - {}", flat.name));
    });
    // Powers of two for the grid (0.5, 1, 2 mm across the map's 9 mm), and x labels allowed closer than
    // egui_plot's 60 points: with its defaults a results column 270 points wide labels only 0 mm.
    Plot::new(("meridians", k))
        .height(170.0)
        .x_grid_spacer(log_grid_spacer(2))
        .custom_x_axes(vec![AxisHints::new_x().label("mm from apex, + toward the angle").label_spacing(36.0..=50.0)])
        .y_axis_label("D")
        .show(ui, |plot| {
            plot.line(Line::new(steep.name, steep.points).color(steep_colour).width(1.5));
            plot.line(Line::new(flat.name, flat.points).color(flat_colour).width(1.5).style(LineStyle::dashed_dense()));
        });
}

/// Both plans' numbers side by side, with their difference where it is a number. Returns the width of the
/// table itself (the plan names under it wrap to whatever width it is given).
pub fn compare_table(ui: &mut egui::Ui, planner: &Planner) -> Option<f32> {
    ui.heading("Compare A and B");
    let (a, b) = (planner.slots[PlanId::A].outcome(), planner.slots[PlanId::B].outcome());
    let (Some(a), Some(b)) = (a, b) else {
        ui.label("waiting for both results...");
        return None;
    };
    let diff = |x: f64, y: f64| format!("{:+.2}", x - y);
    let extra: Vec<(&str, String)> = vec![
        ("Central change", diff(a.central_change_d, b.central_change_d)),
        ("K change 1.5 mm H", diff(a.keratometric_change_d.horizontal, b.keratometric_change_d.horizontal)),
        ("K change 1.5 mm V", diff(a.keratometric_change_d.vertical, b.keratometric_change_d.vertical)),
        ("Induced cylinder", diff(a.induced_cylinder_d, b.induced_cylinder_d)),
    ];
    // The columns are headed A and B only, and the plans are named under the table, wrapped: a plan's
    // description in the header made its column wider than the space beside the difference map, so B and
    // A - B were out of sight until scrolled to.
    let grid = egui::Grid::new("compare").num_columns(4).striped(true).show(ui, |ui| {
        ui.label("");
        ui.label(RichText::new("A").strong()).on_hover_text(&a.computed_from.plan);
        ui.label(RichText::new("B").strong()).on_hover_text(&b.computed_from.plan);
        ui.label(RichText::new("A - B").strong());
        ui.end_row();
        for ((label, va), (_, vb)) in outcome_rows(a).into_iter().zip(outcome_rows(b)) {
            ui.label(label);
            ui.label(va);
            ui.label(vb);
            ui.label(extra.iter().find(|(l, _)| *l == label).map(|(_, d)| d.clone()).unwrap_or_default());
            ui.end_row();
        }
    });
    let width = grid.response.rect.width();
    ui.set_max_width(width);
    for (name, o) in [("A", a), ("B", b)] {
        ui.add(egui::Label::new(RichText::new(format!("{name}: {}", o.computed_from.plan)).strong()).wrap());
        ui.add(egui::Label::new(RichText::new(format!("computed from: {}", o.computed_from.label())).small()).wrap());
    }
    Some(width)
}

#[cfg(test)]
mod tests {
    use super::{at_axis, axis_text, meridian_profiles};
    use keratoplan_core::cornea::Eye;
    use keratoplan_core::mesh::Resolution;
    use keratoplan_core::plan::Preset;
    use keratoplan_core::study::{SimulationOptions, simulate};

    #[test]
    fn an_axis_is_shown_only_for_a_cylinder_over_the_mesh_noise() {
        assert_eq!(at_axis(0.0499, 22.0), ", no axis");
        assert_eq!(at_axis(-0.0499, 22.0), ", no axis");
        assert_eq!(at_axis(0.05, 86.4), " @ 86 deg");
        assert_eq!(at_axis(1.25, 179.6), " @ 0 deg", "one meridian, one name");
        assert_eq!(at_axis(1.25, 0.3), " @ 0 deg");
        assert_eq!(at_axis(1.25, 179.4), " @ 179 deg");
    }

    #[test]
    fn the_meridian_plot_follows_an_astigmatic_result_and_holds_still_on_a_symmetric_one() {
        let eye = Eye::seed_linear();
        let options = SimulationOptions::new(Resolution::Preview);
        let rk4 = simulate(&eye, &Preset::Rk4.plan(), &options, None).expect("RK 4 solves");
        assert!(rk4.sim_k_after.cylinder_d < super::AXIS_FROM_D, "{:?}", rk4.sim_k_after);
        let [a, b] = meridian_profiles(&rk4);
        assert_eq!((a.name.as_str(), b.name.as_str()), ("0 deg", "90 deg"));
        // A whole diameter of the map, near the apex on both sides but never on it (its value belongs to
        // meridian 0 only), symmetric in mm.
        assert!(a.points.len() > 100 && a.points.iter().any(|p| p[0].abs() < 0.05), "{:?}", a.points);
        assert!(a.points.iter().all(|p| p[0] != 0.0));
        assert!(a.points.iter().zip(a.points.iter().rev()).all(|(p, q)| (p[0] + q[0]).abs() < 1e-12));
        // One arc at 50 deg: astigmatic, steep near 140 deg, and not symmetric under a half turn.
        let arc = r#"{"version": 1, "name": "one arc", "incisions": [{"type": "arcuate", "optical_zone_mm": 7.0,
            "arc_deg": 40, "axis_deg": 50, "paired": false, "depth_fraction": 0.9}]}"#;
        let arc = keratoplan_core::plan::parse_plan("one arc", arc).expect("a plan");
        let arcs = simulate(&eye, &arc, &options, None).expect("the arc solves");
        let k = arcs.sim_k_after;
        assert!(k.cylinder_d > 0.1 && k.steep_axis_deg > 90.0, "{k:?}");
        let [steep, flat] = meridian_profiles(&arcs);
        assert_eq!(steep.name, format!("steep {} deg", axis_text(k.steep_axis_deg)));
        assert_eq!(flat.name, format!("flat {} deg", axis_text(k.steep_axis_deg + 90.0)));
        // Positive mm lie toward the named angle (it once took steep + 90 unreduced: the half-meridian
        // opposite the label, so this arc showed at -3.5 mm on the "flat 51 deg" curve).
        let map = &arcs.refractive_change_map;
        for p in [&steep, &flat] {
            assert!(
                (0.0..180.0).contains(&p.angle_deg) && p.name.ends_with(&format!("{} deg", axis_text(p.angle_deg)))
            );
            let (s, c) = p.angle_deg.to_radians().sin_cos();
            for q in &p.points {
                assert_eq!(Some(q[1]), map.value_at(q[0] * c, q[0] * s), "{} at {} mm", p.name, q[0]);
            }
        }
    }
}
