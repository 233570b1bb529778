//! The desktop planner (eframe with the wgpu renderer): patient and plan panels, the 3D viewport with mouse
//! placement, the background worker that keeps results current, compare view and screenshots.
//!
//! `state` holds everything the planner knows and does; the other modules draw it and turn input into calls
//! on it. The worker thread owns each solve; the UI only ever reads published, immutable results.

pub mod document;
pub mod panels;
pub mod pick;
pub mod state;
pub mod tools;
pub mod viewport;
pub mod worker;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use eframe::egui::{self, Color32, RichText, Vec2};

use crate::optics::map_image::render_map;
use crate::optics::{ColourScale, Map};
use crate::plan::Plan;
use crate::render::export::{compose, write_png};
use crate::render::{Camera, CameraKind, Scene, View};

use self::document::Autosave;
use self::panels::Request;
use self::state::{Freshness, Planner};
use self::viewport::{Drag, GpuView, VIEWS, ViewSettings, show_panel};

/// How the planner starts.
#[derive(Debug, Clone)]
pub struct PlannerOptions {
    pub plan: Plan,
    pub resolution: crate::mesh::Resolution,
    /// None: no autosave (tests).
    pub autosave: Option<Autosave>,
    /// Where screenshots go.
    pub screenshot_dir: PathBuf,
    /// Smoke-test mode: once the first result is on screen, capture the window to this PNG and exit.
    pub screenshot_and_exit: Option<PathBuf>,
    /// Give up (exit with an error) if the smoke test has not finished after this long.
    pub smoke_timeout: Duration,
    /// Smoke test: after the screenshot, switch plan A to RK 8 and repaint continuously for this long while
    /// it is solved, then report the frame intervals (the window's real frame times, painting included).
    pub frame_report: Option<Duration>,
}

impl PlannerOptions {
    pub fn new(plan: Plan) -> Self {
        Self {
            plan,
            resolution: crate::mesh::Resolution::Standard,
            autosave: Some(Autosave::default_location()),
            screenshot_dir: PathBuf::from("."),
            screenshot_and_exit: None,
            smoke_timeout: Duration::from_secs(300),
            frame_report: None,
        }
    }
}

/// How long building a frame takes on the UI thread (panels, scene building, the offscreen render and
/// its hand-over to egui), over the last 120 frames; the UI must stay under 50 ms while solves run.
#[derive(Debug, Default)]
pub struct FrameStats {
    times_ms: Vec<f64>,
    started: Option<Instant>,
    /// Worst frame while a solve was running (ms), and how many such frames there were.
    pub worst_during_solve_ms: f64,
    pub frames_during_solve: usize,
}

impl FrameStats {
    fn begin(&mut self) {
        self.started = Some(Instant::now());
    }
    fn end(&mut self, solving: bool) {
        let Some(t) = self.started.take() else { return };
        let ms = t.elapsed().as_secs_f64() * 1e3;
        self.times_ms.push(ms);
        if self.times_ms.len() > 120 {
            self.times_ms.remove(0);
        }
        if solving {
            self.worst_during_solve_ms = self.worst_during_solve_ms.max(ms);
            self.frames_during_solve += 1;
        }
    }
    pub fn median_ms(&self) -> f64 {
        let mut v = self.times_ms.clone();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    }
}

/// An action waiting for the user's answer to "discard unsaved changes?".
#[derive(Debug, Clone)]
enum Pending {
    Close,
    NewPlan(usize),
    OpenPlan(usize, Box<document::PlanDocument>),
}

/// Outcome of the smoke test, read by `main` after the window closes.
pub type SmokeResult = Arc<Mutex<Option<Result<PathBuf, String>>>>;

pub struct PlannerApp {
    pub planner: Planner,
    pub gpu: Option<GpuView>,
    pub view: ViewSettings,
    drag: Option<Drag>,
    typed_path: String,
    pending: Option<Pending>,
    /// Where each panel was drawn in the last frame (tests move the mouse with it).
    pub panel_rects: [Option<egui::Rect>; 2],
    difference: Option<((usize, usize), egui::TextureHandle)>,
    intact_map: Option<(u64, egui::TextureHandle)>,
    pub frames: FrameStats,
    options: PlannerOptions,
    smoke: SmokeResult,
    smoke_started: Instant,
    smoke_requested: bool,
    close_confirmed: bool,
    /// Frame intervals measured for `frame_report` (ms), with the time the measurement began.
    frame_report: Option<(Instant, Option<Instant>, Vec<f64>)>,
    /// The last screenshot written.
    pub last_screenshot: Option<PathBuf>,
}

impl PlannerApp {
    pub fn new(cc: &eframe::CreationContext<'_>, options: PlannerOptions, smoke: SmokeResult) -> std::io::Result<Self> {
        let ctx = cc.egui_ctx.clone();
        let notify = move || ctx.request_repaint();
        let planner = Planner::new(options.plan.clone(), options.resolution, options.autosave.clone(), notify)?;
        let gpu = cc.wgpu_render_state.as_ref().map(GpuView::new);
        let mut app = Self {
            planner,
            gpu,
            view: ViewSettings::default(),
            drag: None,
            typed_path: String::new(),
            pending: None,
            panel_rects: [None, None],
            difference: None,
            intact_map: None,
            frames: FrameStats::default(),
            options,
            smoke,
            smoke_started: Instant::now(),
            smoke_requested: false,
            close_confirmed: false,
            frame_report: None,
            last_screenshot: None,
        };
        if app.gpu.is_none() {
            app.planner.error("No wgpu device: the 3D view is unavailable (run with the wgpu renderer; install mesa-vulkan-drivers and libvulkan1 for a software adapter).");
        }
        app.planner.write_autosave();
        Ok(app)
    }

    /// Write a PNG of what the viewport shows through the same offscreen path as `keratoplan render`.
    pub fn screenshot(&mut self) -> Option<PathBuf> {
        let Some(gpu) = self.gpu.as_mut() else {
            self.planner.error("No GPU device: cannot export a picture.");
            return None;
        };
        let slots: Vec<usize> = if self.planner.compare { vec![0, 1] } else { vec![self.planner.active] };
        let scenes: Vec<Arc<Scene>> = slots.iter().filter_map(|&k| gpu.scene(&self.planner, k, &self.view)).collect();
        if scenes.len() != slots.len() {
            self.planner.error("Nothing solved yet to export.");
            return None;
        }
        let stale: Vec<&str> = slots
            .iter()
            .filter(|&&k| self.planner.freshness(k) == Freshness::Stale)
            .map(|&k| self.planner.slots[k].name)
            .collect();
        let refs: Vec<&Scene> = scenes.iter().map(|s| s.as_ref()).collect();
        let width = if refs.len() > 1 { 2200 } else { 1400 };
        let name = self.planner.slots[slots[0]].plan().name.replace(|c: char| !c.is_ascii_alphanumeric(), "-");
        let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
        let path = self.options.screenshot_dir.join(format!("keratoplan-{name}-{secs}.png"));
        let result = compose(&gpu.gpu, &gpu.renderer, &refs, &self.view.camera, width, 1000)
            .and_then(|img| write_png(&img, &path));
        match result {
            Ok(()) => {
                let note = if stale.is_empty() {
                    String::new()
                } else {
                    format!(" (plan {} shows its last finished result, not the plan being edited)", stale.join(", "))
                };
                self.planner.info(format!("Picture written to {}{note}", path.display()));
                self.last_screenshot = Some(path.clone());
                Some(path)
            }
            Err(e) => {
                self.planner.error(format!("Picture export failed: {e}"));
                None
            }
        }
    }

    fn handle_request(&mut self, r: Request) {
        let k = self.planner.active;
        match r {
            Request::NewPlan => self.guard(Pending::NewPlan(k)),
            Request::OpenPlan => {
                if let Some(p) = self.pick_file("Open plan", &["json"], false) {
                    self.open_plan(k, &p);
                }
            }
            Request::SavePlan => {
                if self.planner.slots[k].doc.path.is_some() {
                    self.planner.save_plan(k, None);
                } else if let Some(p) = self.pick_file("Save plan", &["json"], true) {
                    self.planner.save_plan(k, Some(p));
                }
            }
            Request::SavePlanAs => {
                if let Some(p) = self.pick_file("Save plan as", &["json"], true) {
                    self.planner.save_plan(k, Some(p));
                }
            }
            Request::LoadPatient => {
                if let Some(p) = self.pick_file("Load patient", &["json"], false) {
                    self.load_patient(p);
                }
            }
            Request::LoadTopography => {
                if let Some(p) = self.pick_file("Load topography", &["csv"], false) {
                    self.load_topography(p);
                }
            }
            Request::SaveTypedPath(text) => {
                self.planner.save_plan(k, Some(PathBuf::from(text)));
            }
            Request::LoadTypedPath(text) => {
                let p = PathBuf::from(text);
                if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
                    self.load_topography(p);
                } else if is_plan_file(&p) {
                    self.open_plan(k, &p);
                } else {
                    self.load_patient(p);
                }
            }
        }
    }

    /// A native file dialog (xdg-desktop-portal). rfd cannot tell a cancelled dialog from a desktop without
    /// a portal, so an empty answer says how to go on without one.
    fn pick_file(&mut self, title: &str, extensions: &[&str], save: bool) -> Option<PathBuf> {
        let chosen = pick_file(title, extensions, save);
        if chosen.is_none() {
            self.planner.info(format!(
                "{title}: no file chosen. If no dialog appeared, this desktop has no xdg-desktop-portal: type the path into File path and press {}.",
                if save { "Save to File path" } else { "Load path" }
            ));
        }
        chosen
    }

    /// Read the file first (a broken one is reported and changes nothing), then ask before replacing
    /// unsaved work.
    fn open_plan(&mut self, k: usize, p: &Path) {
        if let Some(doc) = self.planner.read_plan(p) {
            self.guard(Pending::OpenPlan(k, Box::new(doc)));
        }
    }

    fn load_patient(&mut self, p: PathBuf) {
        let mut s = self.planner.settings.clone();
        s.patient_file = Some(p);
        s.topography_file = None;
        self.planner.set_eye(s);
    }

    fn load_topography(&mut self, p: PathBuf) {
        let mut s = self.planner.settings.clone();
        s.topography_file = Some(p);
        self.planner.set_eye(s);
    }

    /// Run an action that would drop unsaved changes only after asking.
    fn guard(&mut self, action: Pending) {
        let dirty = match &action {
            Pending::Close => self.planner.any_dirty(),
            Pending::NewPlan(k) | Pending::OpenPlan(k, _) => self.planner.slots[*k].doc.is_dirty(),
        };
        if dirty { self.pending = Some(action) } else { self.perform(action) }
    }

    fn perform(&mut self, action: Pending) {
        match action {
            Pending::Close => self.close_confirmed = true,
            Pending::NewPlan(k) => self.planner.new_plan(k),
            Pending::OpenPlan(k, doc) => self.planner.install_plan(k, *doc),
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let sc = |m, k| KeyboardShortcut::new(m, k);
        let typing = ctx.egui_wants_keyboard_input();
        // Ctrl+Shift+Z is consumed before Ctrl+Z, which would otherwise match it too.
        let (redo, undo, redo2, save, open, shot, shot2, del, esc) = ctx.input_mut(|i| {
            (
                i.consume_shortcut(&sc(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z)),
                i.consume_shortcut(&sc(Modifiers::COMMAND, Key::Z)),
                i.consume_shortcut(&sc(Modifiers::COMMAND, Key::Y)),
                i.consume_shortcut(&sc(Modifiers::COMMAND, Key::S)),
                i.consume_shortcut(&sc(Modifiers::COMMAND, Key::O)),
                i.consume_shortcut(&sc(Modifiers::NONE, Key::F12)),
                i.consume_shortcut(&sc(Modifiers::COMMAND, Key::P)),
                !typing && i.key_pressed(Key::Delete),
                i.key_pressed(Key::Escape),
            )
        });
        if redo || redo2 {
            self.planner.redo();
        } else if undo && !typing {
            self.planner.undo();
        }
        if save {
            self.handle_request(Request::SavePlan);
        }
        if open {
            self.handle_request(Request::OpenPlan);
        }
        if shot || shot2 {
            self.screenshot();
        }
        if del {
            self.planner.delete_selected();
        }
        if esc && self.drag.take().is_some() {
            self.planner.discard_draft();
        }
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            let label = ui.label("View");
            egui::ComboBox::from_id_salt("view")
                .selected_text(self.view.view.title())
                .show_ui(ui, |ui| {
                    for v in VIEWS {
                        ui.selectable_value(&mut self.view.view, v, v.title());
                    }
                })
                .response
                .labelled_by(label.id);
            let label = ui.label("Displacement x");
            ui.add(egui::DragValue::new(&mut self.view.displacement_scale).range(0.0..=200.0).speed(0.5))
                .labelled_by(label.id);
            let top = self.view.camera.kind == CameraKind::Top;
            if ui.selectable_label(top, "Top").clicked() {
                self.view.camera = Camera::top(self.view.camera.half_height_mm);
            }
            if ui.selectable_label(!top, "3D").clicked() {
                self.view.camera = Camera::orbit(self.view.camera.half_height_mm);
            }
            ui.separator();
            ui.checkbox(&mut self.planner.compare, "Compare A | B");
            if ui.button("Screenshot (F12)").clicked() {
                self.screenshot();
            }
            ui.separator();
            for k in 0..2 {
                let slot = &self.planner.slots[k];
                if let Some(res) = slot.solving() {
                    // No spinner: its animation repaints every frame, and on a software rasterizer those
                    // frames take the CPU the solver needs. The elapsed time ticks twice a second instead.
                    let secs = slot.submitted_at.map(|t| t.elapsed().as_secs_f64()).unwrap_or(0.0);
                    ui.label(format!("{} solving {:?} mesh {:.0} s", slot.name, res, secs).to_lowercase());
                    if ui.button(format!("Cancel {}", slot.name)).clicked() {
                        self.planner.cancel(k);
                    }
                } else if self.planner.freshness(k) == Freshness::Stale && slot.failure.is_none() && slot.idle() {
                    if ui.button(format!("Re-solve {}", slot.name)).clicked() {
                        self.planner.resolve(k);
                    }
                }
            }
        });
    }

    fn messages(&mut self, ui: &mut egui::Ui) {
        let mut dismiss = None;
        let n = self.planner.messages.len();
        for (i, m) in self.planner.messages.iter().enumerate().skip(n.saturating_sub(3)) {
            ui.horizontal(|ui| {
                let colour = if m.error { Color32::from_rgb(190, 0, 0) } else { Color32::from_rgb(0, 90, 0) };
                ui.label(RichText::new(&m.text).color(colour));
                if ui.small_button("dismiss").clicked() {
                    dismiss = Some(i);
                }
            });
        }
        if let Some(i) = dismiss {
            self.planner.messages.remove(i);
        }
    }

    fn intact_map(&mut self, ui: &mut egui::Ui) {
        let rev = self.planner.eye_revision;
        if self.intact_map.as_ref().is_none_or(|(r, _)| *r != rev) {
            let eye = &self.planner.eye;
            let grid = crate::optics::PolarGrid::new(eye.limbus_radius_mm() * 0.95, 40, 72);
            let map = crate::optics::map::power_map(
                &eye.anterior,
                crate::optics::MapQuantity::AxialPower,
                &grid,
                crate::optics::CurvatureMethod::Analytic,
                &eye.name,
            );
            let image = map.and_then(|m| {
                render_map(
                    &m,
                    &ColourScale::absolute_diopter(crate::optics::DiopterStep::Half),
                    "Axial power (no IOP)",
                    420,
                    320,
                )
            });
            match image {
                Ok(img) => {
                    let c = egui::ColorImage::from_rgb([img.width() as usize, img.height() as usize], img.as_raw());
                    let tex = ui.ctx().load_texture("intact-map", c, egui::TextureOptions::LINEAR);
                    self.intact_map = Some((rev, tex));
                }
                Err(e) => {
                    self.planner.error(format!("intact map: {e}"));
                    self.intact_map = None;
                    return;
                }
            }
        }
        if let Some((_, tex)) = &self.intact_map {
            ui.add(egui::Image::new(tex).max_width(ui.available_width().min(300.0)));
        }
    }

    fn difference_view(&mut self, ui: &mut egui::Ui, size: Vec2) {
        let (Some(a), Some(b)) = (self.planner.slots[0].shown.clone(), self.planner.slots[1].shown.clone()) else {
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
        if let Some((_, tex)) = &self.difference {
            let aspect = tex.aspect_ratio();
            let w = size.x.min(size.y * aspect);
            ui.add(egui::Image::new(tex).fit_to_exact_size(Vec2::new(w, w / aspect)));
        }
    }

    fn viewports(&mut self, ui: &mut egui::Ui) {
        let Some(gpu) = self.gpu.as_mut() else {
            ui.label("No GPU device: the 3D view is unavailable.");
            return;
        };
        let avail = ui.available_size();
        let compare = self.planner.compare;
        let slots: Vec<usize> = if compare { vec![0, 1] } else { vec![self.planner.active] };
        // One colour scale for everything shown together.
        let scenes: Vec<Arc<Scene>> = slots.iter().filter_map(|&k| gpu.scene(&self.planner, k, &self.view)).collect();
        let refs: Vec<&Scene> = scenes.iter().map(|s| s.as_ref()).collect();
        let scale =
            if refs.is_empty() { ColourScale::diverging(1.0, "D") } else { Scene::scale_for(self.view.view, &refs) };
        let legend_w = 90.0;
        let (panel_w, panel_h) = if compare {
            ((avail.x - legend_w) / 2.0 - 4.0, avail.y * 0.62)
        } else {
            (avail.x - legend_w - 4.0, avail.y - 4.0)
        };
        let size = Vec2::new(panel_w.max(200.0), panel_h.max(150.0));
        ui.horizontal_top(|ui| {
            for &k in &slots {
                let r = show_panel(ui, &mut self.planner, gpu, &mut self.view, k, &scale, &mut self.drag, size);
                self.panel_rects[k] = r.rect;
                if let Some(p) = r.hovered_mm {
                    ui.ctx().data_mut(|d| d.insert_temp(egui::Id::unique("hover-mm"), p));
                }
            }
            legend(ui, &scale, self.view.view);
        });
        if compare {
            ui.horizontal_top(|ui| {
                let h = ui.available_height();
                self.difference_view(ui, Vec2::new(h * 1.3, h));
                ui.vertical(|ui| {
                    egui::ScrollArea::vertical().id_salt("compare-table").show(ui, |ui| {
                        panels::compare_table(ui, &self.planner);
                    });
                });
            });
        }
    }

    fn prompt(&mut self, ctx: &egui::Context) {
        let Some(action) = self.pending.clone() else { return };
        let mut answer = None;
        egui::Modal::new(egui::Id::unique("unsaved")).show(ctx, |ui| {
            ui.heading("Unsaved changes");
            let which: Vec<&str> = match &action {
                Pending::Close => self.planner.slots.iter().filter(|s| s.doc.is_dirty()).map(|s| s.name).collect(),
                Pending::NewPlan(k) | Pending::OpenPlan(k, _) => vec![self.planner.slots[*k].name],
            };
            ui.label(format!("Plan {} has changes that are not saved to a file.", which.join(" and ")));
            ui.horizontal(|ui| {
                if ui.button("Save").clicked() {
                    answer = Some("save");
                }
                if ui.button("Discard").clicked() {
                    answer = Some("discard");
                }
                if ui.button("Cancel").clicked() {
                    answer = Some("cancel");
                }
            });
        });
        match answer {
            Some("save") => {
                let ks: Vec<usize> = match &action {
                    Pending::Close => (0..2).filter(|&k| self.planner.slots[k].doc.is_dirty()).collect(),
                    Pending::NewPlan(k) | Pending::OpenPlan(k, _) => vec![*k],
                };
                let mut all_saved = true;
                for k in ks {
                    let path =
                        self.planner.slots[k].doc.path.clone().or_else(|| pick_file("Save plan", &["json"], true));
                    all_saved &= path.is_some() && self.planner.save_plan(k, path);
                }
                self.pending = None;
                if all_saved {
                    self.perform(action);
                }
            }
            Some("discard") => {
                self.pending = None;
                self.perform(action);
            }
            Some(_) => self.pending = None,
            None => {}
        }
    }

    fn recovered_banner(&mut self, ui: &mut egui::Ui) {
        if self.planner.recovered.is_none() {
            return;
        }
        ui.horizontal(|ui| {
            ui.label(
                RichText::new("The last session did not exit cleanly; its plans were autosaved.")
                    .color(Color32::from_rgb(160, 80, 0)),
            );
            if ui.button("Restore them").clicked() {
                self.planner.restore_recovered();
            }
            if ui.button("Discard them").clicked() {
                self.planner.discard_recovered();
            }
        });
    }

    fn smoke_test(&mut self, ctx: &egui::Context) {
        let Some(out) = self.options.screenshot_and_exit.clone() else { return };
        if self.smoke_started.elapsed() > self.options.smoke_timeout {
            self.finish_smoke(ctx, Err(format!("no result on screen after {:?}", self.options.smoke_timeout)));
            return;
        }
        let shown = self.planner.freshness(self.planner.active) == Freshness::Current
            && self.panel_rects[self.planner.active].is_some();
        if shown && !self.smoke_requested {
            self.smoke_requested = true;
            let smoke = Arc::clone(&self.smoke);
            let ctx2 = ctx.clone();
            ctx.request_screenshot(move |image| {
                let result = save_color_image(&image, &out);
                if let Ok(mut s) = smoke.lock() {
                    *s = Some(result);
                }
                ctx2.request_repaint();
            });
        }
        let done = self.smoke.lock().ok().is_some_and(|s| s.as_ref().is_some_and(|r| r.is_ok()));
        let failed = self.smoke.lock().ok().is_some_and(|s| s.as_ref().is_some_and(|r| r.is_err()));
        if done && !failed {
            if let Some(span) = self.options.frame_report {
                if self.frame_report.is_none() {
                    self.planner.apply_preset(crate::plan::Preset::Rk8);
                    self.frame_report = Some((Instant::now(), None, vec![]));
                }
                if let Some((began, last, intervals)) = self.frame_report.as_mut() {
                    let now = Instant::now();
                    if let Some(l) = last {
                        intervals.push(now.duration_since(*l).as_secs_f64() * 1e3);
                    }
                    *last = Some(now);
                    if began.elapsed() < span {
                        ctx.request_repaint();
                        return;
                    }
                    if self.close_confirmed {
                        return;
                    }
                    let mut v = intervals.clone();
                    v.sort_by(f64::total_cmp);
                    let q = |f: f64| v.get(((v.len() as f64 * f) as usize).min(v.len().saturating_sub(1))).copied();
                    let solving: Vec<String> = self
                        .planner
                        .slots
                        .iter()
                        .filter_map(|s| s.solving().map(|r| format!("{} {r:?}", s.name)))
                        .collect();
                    eprintln!(
                        "frame report over {:.1} s while plan A was re-solved (still solving: {}): {} frames, interval median {:.1} ms, p95 {:.1} ms, max {:.1} ms; egui pass median {:.1} ms",
                        span.as_secs_f64(),
                        if solving.is_empty() { "nothing".into() } else { solving.join(", ") },
                        v.len(),
                        q(0.5).unwrap_or(f64::NAN),
                        q(0.95).unwrap_or(f64::NAN),
                        v.last().copied().unwrap_or(f64::NAN),
                        self.frames.median_ms()
                    );
                }
            }
            self.close_confirmed = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        } else if failed {
            self.close_confirmed = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        ctx.request_repaint_after(Duration::from_millis(250));
    }

    fn finish_smoke(&mut self, ctx: &egui::Context, result: Result<PathBuf, String>) {
        if let Ok(mut s) = self.smoke.lock() {
            *s = Some(result);
        }
        self.close_confirmed = true;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }
}

fn save_color_image(image: &egui::ColorImage, out: &Path) -> Result<PathBuf, String> {
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    let img = image::RgbaImage::from_raw(w as u32, h as u32, rgba).ok_or("screenshot has the wrong size")?;
    img.save(out).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    Ok(out.to_path_buf())
}

fn is_plan_file(p: &Path) -> bool {
    std::fs::read_to_string(p).is_ok_and(|t| t.contains("\"incisions\""))
}

/// A native file dialog (xdg-desktop-portal); None if cancelled or no portal is running.
fn pick_file(title: &str, extensions: &[&str], save: bool) -> Option<PathBuf> {
    let dialog = rfd::FileDialog::new().set_title(title).add_filter(extensions.join(", "), extensions);
    if save { dialog.save_file() } else { dialog.pick_file() }
}

/// The colour legend beside the viewport: one box per bin, ticks where the scale puts them (as on the PNG).
fn legend(ui: &mut egui::Ui, scale: &ColourScale, view: View) {
    let h = (ui.available_height() * 0.8).max(120.0);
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

impl eframe::App for PlannerApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.frames.begin();
        self.planner.scene_hint = Some((self.view.view, self.view.displacement_scale));
        self.planner.poll();
        self.shortcuts(&ctx);
        if ctx.input(|i| i.viewport().close_requested()) && !self.close_confirmed {
            if self.planner.any_dirty() {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.guard(Pending::Close);
            } else {
                self.close_confirmed = true;
            }
        }
        if self.close_confirmed && self.pending.is_none() && self.options.screenshot_and_exit.is_none() {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }

        let mut requests = Vec::new();
        // Panels are not filled: the window is cleared to the panel colour instead (`clear_color`), which
        // costs nothing, while every filled pixel costs shader time on a software rasterizer.
        let panel_frame = egui::Frame::side_top_panel(ui.style()).fill(Color32::TRANSPARENT);
        egui::Panel::top("toolbar").frame(panel_frame.clone()).show(ui, |ui| {
            self.recovered_banner(ui);
            self.toolbar(ui);
        });
        egui::Panel::bottom("status").frame(panel_frame.clone()).show(ui, |ui| {
            self.messages(ui);
            ui.horizontal(|ui| {
                let hover: Option<[f64; 2]> = ctx.data(|d| d.get_temp(egui::Id::unique("hover-mm")));
                if let Some(p) = hover {
                    ui.label(format!(
                        "pointer ({:.2}, {:.2}) mm, r {:.2} mm, {:.0} deg",
                        p[0],
                        p[1],
                        p[0].hypot(p[1]),
                        tools::angle_deg(p)
                    ));
                }
                ui.label(format!("UI frame {:.1} ms", self.frames.median_ms()));
                if let Some(ms) = self.planner.active_slot().follow_ms {
                    ui.label(format!("map followed the last drag in {ms:.0} ms"));
                }
                if let Some(g) = &self.gpu {
                    ui.label(format!("render {:.1} ms on {}", g.last_render_ms, g.gpu.adapter));
                }
            });
        });
        egui::Panel::left("editor").frame(panel_frame.clone()).default_size(330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().id_salt("left").show(ui, |ui| {
                panels::patient_panel(ui, &mut self.planner, &mut self.typed_path, &mut requests);
                panels::intact_summary(ui, &self.planner);
                self.intact_map(ui);
                ui.separator();
                panels::plan_panel(ui, &mut self.planner, &self.typed_path, &mut requests);
            });
        });
        egui::Panel::right("results").frame(panel_frame.clone()).default_size(330.0).show(ui, |ui| {
            egui::ScrollArea::vertical().id_salt("right").show(ui, |ui| {
                let slots: Vec<usize> = if self.planner.compare { vec![0, 1] } else { vec![self.planner.active] };
                for k in slots {
                    panels::results_panel(ui, &self.planner, k);
                    panels::meridian_plot(ui, &self.planner, k);
                    ui.separator();
                }
            });
        });
        // No panel fill under the viewport: the rendered frame covers it (fill rate is what a software
        // rasterizer is short of).
        let central = egui::Frame::NONE.inner_margin(4.0);
        egui::CentralPanel::default().frame(central).show(ui, |ui| self.viewports(ui));
        for r in requests {
            self.handle_request(r);
        }
        self.prompt(&ctx);
        self.smoke_test(&ctx);
        let busy = self.planner.slots.iter().any(|s| !s.idle());
        if busy {
            // Keep the elapsed time moving; results themselves arrive with a repaint request.
            ctx.request_repaint_after(Duration::from_millis(500));
        }
        self.frames.end(busy);
    }

    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn on_exit(&mut self) {
        // A clean exit: the user saved or chose to discard, so nothing is left to recover.
        self.planner.exit_cleanly();
    }
}

/// Open the planner window. `smoke` receives the smoke test's outcome when `screenshot_and_exit` is set.
pub fn run(options: PlannerOptions, smoke: SmokeResult) -> Result<(), eframe::Error> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_title("keratoplan").with_inner_size([1500.0, 920.0]),
        renderer: eframe::Renderer::Wgpu,
        // The maps are binned colours (nothing to band); dithering only costs per-pixel work, which a
        // software rasterizer has little of.
        dithering: false,
        ..Default::default()
    };
    eframe::run_native(
        "keratoplan",
        native,
        Box::new(move |cc| {
            let app = PlannerApp::new(cc, options, smoke)
                .map_err(|e| Box::new(e) as Box<dyn std::error::Error + Send + Sync>)?;
            Ok(Box::new(app))
        }),
    )
}
