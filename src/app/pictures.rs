//! The pictures of the window: the viewport panels (one plan, or A and B on one camera and one colour
//! scale), the legend, the A minus B map and the intact cornea's map.

use std::sync::Arc;

use eframe::egui::{self, Color32, Vec2};

use super::PlannerApp;
use super::hover::{Hover, Reading};
use super::palette::palette;
use super::results;
use super::state::{Freshness, PlanId, Planner};
use super::viewport::show_panel;
use keratoplan_core::optics::render_map;
use keratoplan_core::optics::{ColourScale, Map};
use keratoplan_render::{Scene, View};

/// The narrowest the A minus B thumbnail beside the compare table gets (px).
const MIN_DIFFERENCE_THUMB_W: f32 = 120.0;

/// The colour legend beside the viewport: one box per bin, ticks where the scale puts them (as on the PNG).
/// The colour scale beside panels `panel_h` high (no taller, so the row leaves the rest of the height alone).
fn legend(ui: &mut egui::Ui, scale: &ColourScale, view: View, panel_h: f32) {
    let h = (panel_h.min(ui.available_height()) * 0.8).max(120.0);
    let (rect, _) = ui.allocate_exact_size(Vec2::new(86.0, h + 30.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    let text_colour = ui.visuals().text_color();
    painter.text(rect.left_top(), egui::Align2::LEFT_TOP, view.unit(), egui::FontId::proportional(14.0), text_colour);
    let (top, bottom) = (rect.top() + 22.0, rect.top() + 22.0 + h);
    let n = scale.colours.len().max(1);
    let bin_h = h / n as f32;
    for (b, c) in scale.colours.iter().enumerate() {
        let y1 = bottom - b as f32 * bin_h;
        let r = egui::Rect::from_min_max(egui::pos2(rect.left(), y1 - bin_h), egui::pos2(rect.left() + 20.0, y1));
        painter.rect_filled(r, 0.0, Color32::from_rgb(c[0], c[1], c[2]));
    }
    let (lo, hi) = (scale.min(), scale.max());
    for tick in &scale.ticks {
        let y = bottom - ((tick.value - lo) / (hi - lo)) as f32 * (bottom - top);
        painter.line_segment(
            [egui::pos2(rect.left() + 20.0, y), egui::pos2(rect.left() + 25.0, y)],
            egui::Stroke::new(1.0, text_colour),
        );
        painter.text(
            egui::pos2(rect.left() + 28.0, y),
            egui::Align2::LEFT_CENTER,
            &tick.label,
            egui::FontId::monospace(11.0),
            text_colour,
        );
    }
}

/// The value(s) under the pointer beside it, on a backing that keeps them readable over any colour.
fn hover_label(ui: &egui::Ui, pointer: egui::Pos2, text: &str) {
    let painter = ui.painter();
    let font = egui::FontId::proportional(13.0);
    let galley = painter.layout_no_wrap(text.to_string(), font, Color32::WHITE);
    let at = pointer + Vec2::new(14.0, 10.0);
    let rect = egui::Rect::from_min_size(at, galley.size()).expand(3.0);
    painter.rect_filled(rect, 3.0, Color32::from_black_alpha(190));
    painter.galley(at, galley, Color32::WHITE);
}

/// The shown field of every panel on screen at planar `mm` (linked cameras: the same point in each).
fn hover_at(planner: &Planner, view: View, scenes: &[(PlanId, Arc<Scene>)], mm: [f64; 2]) -> Hover {
    let values = scenes
        .iter()
        .map(|(k, scene)| Reading {
            plan: *k,
            value: scene.value_at(mm[0], mm[1]),
            stale: planner.freshness(*k) == Freshness::Stale,
        })
        .collect();
    Hover { mm, view, values }
}

impl PlannerApp {
    pub(super) fn intact_map(&mut self, ui: &mut egui::Ui) {
        let rev = self.planner.eye_revision;
        if self.intact_map.as_ref().is_none_or(|(r, _, _)| *r != rev) {
            let eye = &self.planner.eye;
            let grid = keratoplan_core::optics::PolarGrid::new(eye.limbus_radius_mm() * 0.95, 40, 72);
            let map = keratoplan_core::optics::power_map(
                &eye.anterior,
                keratoplan_core::optics::MapQuantity::AxialPower,
                &grid,
                keratoplan_core::optics::CurvatureMethod::Analytic,
                &eye.name,
            );
            let image = map.and_then(|m| {
                render_map(
                    &m,
                    &ColourScale::absolute_diopter(keratoplan_core::optics::DiopterStep::Half),
                    "Axial power (no IOP)",
                    420,
                    320,
                )
            });
            match image {
                Ok(img) => {
                    let c = egui::ColorImage::from_rgb([img.width() as usize, img.height() as usize], img.as_raw());
                    let tex = ui.ctx().load_texture("intact-map", c, egui::TextureOptions::LINEAR);
                    let k = keratoplan_core::optics::sim_k(
                        &eye.anterior,
                        3.0,
                        keratoplan_core::optics::CurvatureMethod::Analytic,
                    );
                    self.intact_map = Some((rev, tex, k));
                }
                Err(e) => {
                    self.planner.error(format!("intact map: {e}"));
                    self.intact_map = None;
                    return;
                }
            }
        }
        if let Some((_, tex, k)) = &self.intact_map {
            // Beside the inflated cornea's numbers above: the surface as loaded, which the model takes as its
            // stress-free shape.
            ui.label(format!(
                "as loaded (no IOP): Sim-K {:.2} / {:.2} D{}",
                k.k1_d,
                k.k2_d,
                keratoplan_core::optics::at_axis(k.cylinder_d, k.steep_axis_deg)
            ));
            ui.add(egui::Image::new(tex).max_width(ui.available_width().min(300.0)));
        }
    }

    pub(super) fn difference_view(&mut self, ui: &mut egui::Ui, size: Vec2) {
        let (Some(a), Some(b)) =
            (self.planner.slots[PlanId::A].shown.clone(), self.planner.slots[PlanId::B].shown.clone())
        else {
            ui.label("difference: waiting for both results");
            return;
        };
        let key = (Arc::as_ptr(&a) as usize, Arc::as_ptr(&b) as usize);
        if self.difference.as_ref().is_none_or(|(k, _)| *k != key) {
            let (Ok(oa), Ok(ob)) = (&a.result, &b.result) else { return };
            let img = Map::difference(&oa.refractive_change_map, &ob.refractive_change_map).and_then(|mut d| {
                d.source = format!("A: {} | B: {}", oa.computed_from.label(), ob.computed_from.label());
                let (lo, hi) = d.min_max();
                let scale = ColourScale::diverging(lo.abs().max(hi.abs()).max(0.05), "D");
                render_map(&d, &scale, "Refractive change, A minus B (D)", 640, 520)
            });
            match img {
                Ok(img) => {
                    let c = egui::ColorImage::from_rgb([img.width() as usize, img.height() as usize], img.as_raw());
                    self.difference = Some((key, ui.ctx().load_texture("difference", c, egui::TextureOptions::LINEAR)));
                }
                Err(e) => {
                    self.planner.error(format!("difference map: {e}"));
                    return;
                }
            }
        }
        let Some((_, tex)) = &self.difference else { return };
        let aspect = tex.aspect_ratio();
        let w = size.x.min((size.y - 24.0).max(40.0) * aspect);
        ui.vertical(|ui| {
            // The thumbnail beside the table is too small to read, so it opens at full size on request.
            let thumb =
                ui.add(egui::Image::new(tex).fit_to_exact_size(Vec2::new(w, w / aspect)).sense(egui::Sense::click()));
            let larger = ui.button("Open A - B larger");
            if thumb.on_hover_text("click for the full-size map").clicked() || larger.clicked() {
                self.difference_open = true;
            }
        });
        let mut open = self.difference_open;
        egui::Window::new("Refractive change, A minus B").open(&mut open).resizable(true).default_width(660.0).show(
            ui.ctx(),
            |ui| {
                let w = ui.available_width().max(200.0);
                ui.add(egui::Image::new(tex).fit_to_exact_size(Vec2::new(w, w / aspect)));
            },
        );
        self.difference_open = open;
    }

    pub(super) fn viewports(&mut self, ui: &mut egui::Ui) {
        self.palette_rect = Some(palette(ui, &mut self.planner));
        let Some(gpu) = self.gpu.as_mut() else {
            ui.label("No GPU device: the 3D view is unavailable.");
            return;
        };
        let avail = ui.available_size();
        let compare = self.planner.compare;
        let slots: Vec<PlanId> = if compare { PlanId::BOTH.to_vec() } else { vec![self.planner.active] };
        // One colour scale for everything shown together.
        let scenes: Vec<(PlanId, Arc<Scene>)> =
            slots.iter().filter_map(|&k| gpu.scene(&self.planner, k, &self.view).map(|s| (k, s))).collect();
        let refs: Vec<&Scene> = scenes.iter().map(|(_, s)| s.as_ref()).collect();
        let scale =
            if refs.is_empty() { ColourScale::diverging(1.0, "D") } else { Scene::scale_for(self.view.view, &refs) };
        let legend_w = 90.0;
        let (panel_w, panel_h) = if compare {
            ((avail.x - legend_w) / 2.0 - 4.0, avail.y * 0.62)
        } else {
            (avail.x - legend_w - 4.0, avail.y - 4.0)
        };
        let size = Vec2::new(panel_w.max(200.0), panel_h.max(150.0));
        let mut hover = None;
        self.viewport_hint = None;
        ui.horizontal_top(|ui| {
            for &k in &slots {
                let r = show_panel(ui, &mut self.planner, gpu, &mut self.view, k, &scale, &mut self.drag, size);
                self.panel_rects[k] = r.rect;
                self.viewport_hint = self.viewport_hint.or(r.hint);
                if let Some(mm) = r.hovered_mm {
                    hover = Some(hover_at(&self.planner, self.view.view, &scenes, mm));
                }
            }
            legend(ui, &scale, self.view.view, size.y);
        });
        if let (Some(h), Some(pos)) = (&hover, ui.ctx().pointer_hover_pos()) {
            hover_label(ui, pos, &h.label_text());
        }
        if hover != self.hover {
            // The status bar above was laid out with the last frame's reading: show this one next frame.
            ui.ctx().request_repaint();
            self.hover = hover;
        }
        if compare {
            ui.horizontal_top(|ui| {
                let h = ui.available_height();
                // The table keeps its whole width (as drawn last frame, with room for a scroll bar), so B and
                // A - B are in sight without scrolling sideways; the thumbnail, which opens at full size on
                // request, takes what is left, down to a size that still shows the map's pattern.
                let spacing = ui.spacing().item_spacing.x;
                let table_w = self.compare_table_w + ui.spacing().scroll.bar_width + 2.0 * spacing;
                let thumb_w = (ui.available_width() - table_w).clamp(MIN_DIFFERENCE_THUMB_W, h * 1.3);
                self.difference_view(ui, Vec2::new(thumb_w, h));
                ui.vertical(|ui| {
                    // Both ways still: in a window too small even for that, rows are wider and taller than the
                    // space left to them.
                    egui::ScrollArea::both().id_salt("compare-table").show(ui, |ui| {
                        if let Some(w) = results::compare_table(ui, &self.planner)
                            && (w - self.compare_table_w).abs() > 0.5
                        {
                            self.compare_table_w = w;
                            ui.ctx().request_repaint();
                        }
                    });
                });
            });
        }
    }
}
