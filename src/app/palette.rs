//! The tool palette along the viewport's top edge: the five mouse tools, each with its key, then the depth
//! of new cuts and snapping. It sits on the viewport, not in a side panel, so it is in sight at any window
//! size without scrolling.

use eframe::egui::{self, RichText};

use keratoplan_core::plan::Depth;

use super::state::Planner;
use super::tools::Tool;

/// Draw the palette; returns where it was drawn (tests check it lies inside the window).
pub fn palette(ui: &mut egui::Ui, planner: &mut Planner) -> egui::Rect {
    let response = ui.horizontal_wrapped(|ui| {
        // Closer than egui's 8 px: the whole row fits the viewport's width at 1280 x 800.
        ui.spacing_mut().item_spacing.x = 4.0;
        for t in Tool::ALL {
            let key = t.key().symbol_or_name();
            let button =
                egui::Button::selectable(planner.tool == t, t.label()).shortcut_text(RichText::new(key).weak());
            if ui.add(button).on_hover_text(format!("{} (key {key})", t.hint())).clicked() {
                planner.tool = t;
            }
        }
        ui.separator();
        let mut pct = match planner.new_depth {
            Depth::Fraction(f) => f * 100.0,
            // New cuts are drawn as a fraction of the local thickness; a micrometre depth is set per incision.
            Depth::Micrometres(_) => 90.0,
        };
        // The field names itself ("depth 90 %"): a label beside it would push the row onto two lines at
        // 1280 x 800.
        let depth =
            egui::DragValue::new(&mut pct).range(5.0..=99.0).speed(0.5).max_decimals(1).prefix("depth ").suffix(" %");
        if ui.add(depth).on_hover_text("Depth of new cuts, of the local thickness").changed() {
            planner.new_depth = Depth::fraction(pct / 100.0);
        }
        ui.separator();
        ui.checkbox(&mut planner.snap.enabled, "Snap")
            .on_hover_text("Snap to 5 deg meridians and onto the optical-zone circle");
        let oz = egui::DragValue::new(&mut planner.snap.optical_zone_mm)
            .range(1.0..=11.0)
            .speed(0.05)
            .prefix("OZ ")
            .suffix(" mm");
        ui.add(oz).on_hover_text("Diameter of the optical-zone circle cuts snap to");
    });
    response.response.rect
}
