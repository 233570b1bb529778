//! The desktop planner (eframe with the wgpu renderer): patient and plan panels, the 3D viewport with mouse
//! placement, the background worker that keeps results current, compare view and screenshots.
//!
//! `state` holds everything the planner knows and does; the other modules draw it and turn input into calls
//! on it. The worker thread owns each solve; the UI only ever reads published, immutable results.

mod blit;
mod diagnostics;
pub mod document;
mod files;
mod frame_stats;
pub mod hover;
pub mod keys;
mod palette;
pub mod panels;
pub mod pick;
mod pictures;
#[cfg(target_os = "linux")]
mod pointer;
pub mod results;
pub mod state;
pub mod study;
pub mod tools;
pub mod ui_paint;
pub mod viewport;
pub mod worker;

pub use diagnostics::{Diagnostics, SmokeResult};
pub use files::ParentWindow;
pub use frame_stats::FrameStats;

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;

use eframe::egui::{self, Color32, RichText};

use keratoplan_core::plan::Plan;
use keratoplan_core::study::SolvePhase;
use keratoplan_render::export::{compose, write_png};
use keratoplan_render::{Camera, CameraKind, Scene};

use self::document::{Autosave, EyeSettings};
use self::files::Pending;
use self::panels::Request;
use self::state::{Freshness, PerPlan, PlanId, Planner};
use self::ui_paint::UiPainter;
use self::viewport::{Drag, GpuView, VIEWS, ViewSettings};
use self::worker::SceneSpec;

/// A file dialog: (title, extensions, save, the window it belongs to) to the chosen path, None if
/// cancelled. It runs on a thread of its own.
pub type FileDialog = Arc<dyn Fn(&str, &[&str], bool, Option<ParentWindow>) -> Option<PathBuf> + Send + Sync>;

/// How the planner starts.
#[derive(Clone)]
pub struct PlannerOptions {
    pub plan: Plan,
    /// The file `plan` was read from, if any: plan A's Save writes it, as after Open.
    pub plan_file: Option<PathBuf>,
    /// The eye the planner opens on (`EyeSettings::default()`: the default eye).
    pub eye: EyeSettings,
    pub resolution: keratoplan_core::mesh::Resolution,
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
    /// Print to stderr, for every drag, when the map showed the draft of the last pointer move.
    pub drag_report: bool,
    /// Smoke test: put the pointer over this planar point (mm) before the screenshot, so the picture
    /// shows the value under it.
    pub pointer_at_mm: Option<[f64; 2]>,
    /// Start in the compare view (A | B).
    pub compare: bool,
    /// The window's inner size (points).
    pub window_size: [f32; 2],
    /// The desktop's file dialog (xdg-desktop-portal through rfd); tests give one that answers as a user
    /// would.
    pub file_dialog: FileDialog,
}

impl std::fmt::Debug for PlannerOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PlannerOptions")
            .field("plan", &self.plan.name)
            .field("plan_file", &self.plan_file)
            .field("eye", &self.eye)
            .field("resolution", &self.resolution)
            .field("autosave", &self.autosave)
            .field("screenshot_dir", &self.screenshot_dir)
            .field("screenshot_and_exit", &self.screenshot_and_exit)
            .field("smoke_timeout", &self.smoke_timeout)
            .field("frame_report", &self.frame_report)
            .field("drag_report", &self.drag_report)
            .field("pointer_at_mm", &self.pointer_at_mm)
            .field("compare", &self.compare)
            .field("window_size", &self.window_size)
            .finish_non_exhaustive()
    }
}

impl PlannerOptions {
    pub fn new(plan: Plan) -> Self {
        Self {
            plan,
            plan_file: None,
            eye: EyeSettings::default(),
            resolution: keratoplan_core::mesh::Resolution::Standard,
            autosave: Some(Autosave::default_location()),
            screenshot_dir: PathBuf::from("."),
            screenshot_and_exit: None,
            smoke_timeout: Duration::from_secs(300),
            frame_report: None,
            drag_report: false,
            pointer_at_mm: None,
            compare: false,
            window_size: [1280.0, 800.0],
            file_dialog: Arc::new(files::native_dialog),
        }
    }
}

pub struct PlannerApp {
    pub planner: Planner,
    pub gpu: Option<GpuView>,
    /// Draws the window's own egui layer with a cheaper shader: on a software adapter only (None on a GPU
    /// or without the wgpu renderer).
    pub ui_painter: Option<UiPainter>,
    pub view: ViewSettings,
    drag: Option<Drag>,
    typed_path: String,
    pending: Option<Pending>,
    /// The file dialog open, if one is.
    chooser: Option<files::Chooser>,
    /// The window's X11 id, which a file dialog is made a child of (None on Wayland or without a window).
    parent_window: Option<ParentWindow>,
    /// Whether the workers ask the X server where the pointer is before they take a drag as resting.
    pointer_watched: bool,
    /// Asks for a repaint from other threads (a file dialog's answer).
    repaint: egui::Context,
    /// Where each panel was drawn in the last frame (tests move the mouse with it).
    pub panel_rects: PerPlan<Option<egui::Rect>>,
    difference: Option<((usize, usize), egui::TextureHandle)>,
    /// Whether the A minus B map is also shown at full size, in a window of its own.
    pub difference_open: bool,
    /// The compare table's own width when last drawn: the A minus B thumbnail beside it gets what is left.
    compare_table_w: f32,
    /// The loaded eye's axial map and Sim-K, for the eye revision they were made for.
    intact_map: Option<(u64, egui::TextureHandle, keratoplan_core::optics::SimK)>,
    pub frames: FrameStats,
    options: PlannerOptions,
    close_confirmed: bool,
    /// The smoke test and the drag report, where switched on.
    pub diagnostics: Diagnostics,
    /// The last screenshot written.
    pub last_screenshot: Option<PathBuf>,
    /// The left panel's page.
    pub side_page: SidePage,
    /// Where the tool palette was drawn in the last frame.
    pub palette_rect: Option<egui::Rect>,
    /// The shown field under the pointer, as the last frame found it.
    pub hover: Option<hover::Hover>,
    /// Whether Help > Shortcuts is open.
    pub shortcuts_open: bool,
    /// The hint the viewport showed in the last frame (an empty plan's), if any.
    pub viewport_hint: Option<&'static str>,
    /// The Sweep window and its running sweep.
    pub sweep: study::SweepPanel,
    /// The Solve for window and its running fit.
    pub solve_for: study::SolveFor,
}

/// The left panel's two pages: the plan being edited (first: it is what the window is for) and the eye it is
/// planned on. One page at a time keeps the incision list and the selected incision's fields in sight.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SidePage {
    Plan,
    Patient,
}

impl PlannerApp {
    pub fn new(cc: &eframe::CreationContext<'_>, options: PlannerOptions, smoke: SmokeResult) -> std::io::Result<Self> {
        let ctx = cc.egui_ctx.clone();
        let repaint = ctx.clone();
        let notify = move || ctx.request_repaint();
        let mut planner = Planner::new(
            options.plan.clone(),
            options.eye.clone(),
            options.resolution,
            options.autosave.clone(),
            notify,
        )?;
        planner.measure_drag_liveness = options.drag_report;
        planner.compare = options.compare;
        planner.slots[PlanId::A].doc.path = options.plan_file.clone();
        let gpu = cc.wgpu_render_state.as_ref().map(GpuView::new);
        // The cheaper UI pipeline pays off on a software rasterizer alone (`ui_paint`); a GPU keeps egui-wgpu's.
        let software =
            |rs: &&eframe::egui_wgpu::RenderState| rs.adapter.get_info().device_type == wgpu::DeviceType::Cpu;
        let ui_painter = cc.wgpu_render_state.as_ref().filter(software).map(|rs| UiPainter::new(rs.target_format));
        let mut app = Self {
            planner,
            gpu,
            ui_painter,
            view: ViewSettings::default(),
            drag: None,
            typed_path: String::new(),
            pending: None,
            chooser: None,
            // The window stays the same for the app's life.
            parent_window: ParentWindow::of(cc),
            pointer_watched: false,
            repaint,
            panel_rects: PerPlan::default(),
            difference: None,
            difference_open: false,
            compare_table_w: 0.0,
            intact_map: None,
            frames: FrameStats::default(),
            diagnostics: Diagnostics::new(&options, smoke),
            options,
            close_confirmed: false,
            last_screenshot: None,
            side_page: SidePage::Plan,
            palette_rect: None,
            hover: None,
            shortcuts_open: false,
            viewport_hint: None,
            sweep: study::SweepPanel::default(),
            solve_for: study::SolveFor::default(),
        };
        // Only where the window is an X11 window is the X server's pointer the one that drags in it.
        #[cfg(target_os = "linux")]
        if app.parent_window.is_some() {
            app.pointer_watched = app.planner.watch_pointer(pointer::x11_probe);
        }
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
        let slots: Vec<PlanId> = if self.planner.compare { PlanId::BOTH.to_vec() } else { vec![self.planner.active] };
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

    fn shortcuts(&mut self, ctx: &egui::Context) {
        use keys::Action;
        for action in keys::pressed(ctx, ctx.egui_wants_keyboard_input()) {
            match action {
                Action::Undo => self.planner.undo(),
                Action::Redo => self.planner.redo(),
                Action::SavePlan => self.handle_request(Request::SavePlan),
                Action::OpenPlan => self.handle_request(Request::OpenPlan),
                Action::Screenshot => {
                    self.screenshot();
                }
                Action::DeleteSelected => self.planner.delete_selected(),
                Action::CancelDrag => {
                    if self.drag.take().is_some() {
                        self.planner.discard_draft();
                    }
                }
                // Not in the middle of a drag: the drag keeps its tool.
                Action::PickTool(t) if self.drag.is_none() => self.planner.tool = t,
                Action::PickTool(_) => {}
            }
        }
    }

    /// Help > Shortcuts: every key (from the table the handler reads) and the mouse's gestures.
    fn shortcuts_window(&mut self, ctx: &egui::Context) {
        let mut open = self.shortcuts_open;
        egui::Window::new("Shortcuts").open(&mut open).resizable(false).collapsible(false).show(ctx, |ui| {
            egui::Grid::new("shortcut-list").num_columns(2).striped(true).show(ui, |ui| {
                for b in &keys::BINDINGS {
                    ui.label(RichText::new(keys::key_text(ctx, b)).monospace());
                    ui.label(b.action.describe());
                    ui.end_row();
                }
                for (gesture, what) in keys::MOUSE {
                    ui.label(gesture);
                    ui.label(what);
                    ui.end_row();
                }
            });
        });
        self.shortcuts_open = open;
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
            if ui.button("Sweep...").on_hover_text("Vary one parameter of the plan and plot an output").clicked() {
                self.sweep.open_for(&self.planner);
            }
            if ui.button("Report...").on_hover_text("An HTML page of the plan(s) shown, for the record").clicked() {
                self.handle_request(Request::Report);
            }
            ui.menu_button("Help", |ui| {
                if ui.button("Shortcuts").clicked() {
                    self.shortcuts_open = true;
                }
            });
            ui.separator();
            for k in PlanId::BOTH {
                let slot = &self.planner.slots[k];
                if let Some(res) = slot.solving() {
                    // No spinner: its animation repaints every frame, and on a software rasterizer those
                    // frames take the CPU the solver needs. The elapsed time ticks twice a second instead.
                    let mut what = format!("{} solving {:?} mesh", slot.name, res).to_lowercase();
                    if let Some(p) = slot.newton_progress() {
                        match p.phase {
                            SolvePhase::PatientReference { iteration } => what.push_str(&format!(
                                ", the patient's stress-free shape (once per patient): iteration {iteration}"
                            )),
                            SolvePhase::Reference { iteration } => {
                                what.push_str(&format!(", stress-free shape: iteration {iteration}"))
                            }
                            SolvePhase::Models => {}
                        }
                        what.push_str(&format!(
                            ", {:?} model at {:.1} mmHg, Newton iteration {} (residual {:.0e})",
                            p.state, p.pressure_mmhg, p.iteration, p.residual
                        ));
                    }
                    let since = slot.solving_since();
                    let secs = since.map(|t| t.elapsed().as_secs_f64()).unwrap_or(0.0);
                    match self.planner.expected_solve_s(k, res) {
                        // One standard or fine solve runs at a time: the other plan's goes first.
                        _ if since.is_none() => {
                            let other = self.planner.slots[k.other()].name;
                            ui.label(format!("{} waits for {other}'s {res:?} solve", slot.name).to_lowercase());
                        }
                        // Measured against the last solve at this resolution; not animated, for the same reason.
                        Some(expected) if expected > 0.0 => {
                            let text = if secs <= expected {
                                format!("{what}: {secs:.0} of ~{expected:.0} s")
                            } else {
                                format!("{what}: {secs:.0} s (last {expected:.0} s)")
                            };
                            let fraction = (secs / expected).min(0.99) as f32;
                            ui.add(egui::ProgressBar::new(fraction).desired_width(230.0).text(text));
                        }
                        _ => {
                            ui.label(format!("{what} {secs:.0} s"));
                        }
                    }
                    if ui.button(format!("Cancel {}", slot.name)).clicked() {
                        self.planner.cancel(k);
                    }
                } else if self.planner.freshness(k) == Freshness::Stale
                    && slot.failure.is_none()
                    && slot.idle()
                    && ui.button(format!("Re-solve {}", slot.name)).clicked()
                {
                    self.planner.resolve(k);
                }
            }
        });
    }

    fn messages(&mut self, ui: &mut egui::Ui) {
        let mut dismiss = None;
        let n = self.planner.messages.len();
        for (i, m) in self.planner.messages.iter().enumerate().skip(n.saturating_sub(3)) {
            // The button first and the text wrapped in what is left: an error naming a file, a field and the
            // allowed range runs past the window's width, and on one line its end and the button were cut off.
            ui.horizontal(|ui| {
                let colour = if m.error { Color32::from_rgb(190, 0, 0) } else { Color32::from_rgb(0, 90, 0) };
                if ui.small_button("dismiss").clicked() {
                    dismiss = Some(i);
                }
                ui.add(egui::Label::new(RichText::new(&m.text).color(colour)).wrap());
            });
        }
        if let Some(i) = dismiss {
            self.planner.messages.remove(i);
        }
    }
}

impl eframe::App for PlannerApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.frames.begin();
        self.report_drag_shown();
        self.planner.scene_hint =
            Some(SceneSpec { view: self.view.view, displacement_scale: self.view.displacement_scale });
        let follow_before = self.planner.active_slot().follow_ms;
        self.planner.poll();
        self.note_drag_followed(&ctx, follow_before);
        self.shortcuts(&ctx);
        if ctx.input(|i| i.viewport().close_requested()) && !self.close_confirmed {
            if self.planner.any_dirty() {
                ctx.send_viewport_cmd(egui::ViewportCommand::CancelClose);
                self.guard(Pending::Close);
            } else {
                self.close_confirmed = true;
            }
        }
        if self.close_confirmed && self.pending.is_none() && !self.diagnostics.smoke_test_running() {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }

        let mut requests = Vec::new();
        // Panels are not filled: the window is cleared to the panel colour instead (`clear_color`), which
        // costs nothing, while every filled pixel costs shader time on a software rasterizer.
        let panel_frame = egui::Frame::side_top_panel(ui.style()).fill(Color32::TRANSPARENT);
        egui::Panel::top("toolbar").frame(panel_frame).show(ui, |ui| {
            self.recovered_banner(ui);
            self.toolbar(ui);
        });
        egui::Panel::bottom("status").frame(panel_frame).show(ui, |ui| {
            self.messages(ui);
            ui.horizontal(|ui| {
                if let Some(c) = self.chooser() {
                    ui.label(RichText::new(format!("file dialog open: {}", c.title())).strong());
                }
                // First: what a reader of the map looks for.
                if let Some(h) = &self.hover {
                    ui.label(h.status_text());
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
        // Side panels about a quarter of the window each (the results' table needs 300 px), so the viewport
        // keeps half of a 1024 px window. Their content scrolls both ways rather than widening them: a longer
        // name or label would otherwise move the viewport.
        let window_w = ctx.content_rect().width();
        let (left_w, right_w) = ((window_w * 0.23).clamp(240.0, 340.0), (window_w * 0.25).clamp(300.0, 360.0));
        egui::Panel::left("editor").frame(panel_frame).default_size(left_w).show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.side_page, SidePage::Plan, RichText::new("Plan").heading());
                ui.selectable_value(&mut self.side_page, SidePage::Patient, RichText::new("Patient").heading());
            });
            ui.separator();
            egui::ScrollArea::both().id_salt("left").auto_shrink([false, false]).show(ui, |ui| match self.side_page {
                SidePage::Plan => {
                    panels::eye_line(ui, &self.planner);
                    panels::plan_panel(ui, &mut self.planner, &mut requests);
                    panels::file_path_row(ui, &mut self.typed_path, &mut requests);
                }
                SidePage::Patient => {
                    panels::patient_panel(ui, &mut self.planner, &mut requests);
                    panels::intact_summary(ui, &self.planner);
                    self.intact_map(ui);
                    panels::file_path_row(ui, &mut self.typed_path, &mut requests);
                }
            });
        });
        egui::Panel::right("results").frame(panel_frame).default_size(right_w).show(ui, |ui| {
            egui::ScrollArea::both().id_salt("right").auto_shrink([false, false]).show(ui, |ui| {
                let slots: Vec<PlanId> =
                    if self.planner.compare { PlanId::BOTH.to_vec() } else { vec![self.planner.active] };
                for k in slots {
                    results::results_panel(ui, &self.planner, k);
                    results::meridian_plot(ui, &self.planner, k);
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
        self.take_choice();
        self.prompt(&ctx);
        self.shortcuts_window(&ctx);
        study::sweep_window(&ctx, &mut self.sweep, &self.planner);
        study::solve_for_window(&ctx, &mut self.solve_for, &mut self.planner);
        self.smoke_test(&ctx);
        self.report_settled(ctx.pixels_per_point());
        let busy = self.planner.slots.iter().any(|s| !s.idle()) || self.sweep.running() || self.solve_for.running();
        if busy {
            // Keep the elapsed time moving; results themselves arrive with a repaint request.
            ctx.request_repaint_after(Duration::from_millis(500));
        }
        // Last, once the whole layer is laid out: its shapes go to the cheaper pipeline (`ui_paint`).
        if let (Some(painter), Some(render_state)) = (self.ui_painter.as_mut(), frame.wgpu_render_state()) {
            painter.take_layer(&ctx, ui.layer_id(), render_state);
        }
        self.frames.end(busy);
    }

    fn raw_input_hook(&mut self, _ctx: &egui::Context, raw_input: &mut egui::RawInput) {
        // The frame report's hovering and `--pointer-at` move a pointer of their own over the map.
        if let Some(pos) = self.diagnostics_pointer() {
            raw_input.events.push(egui::Event::PointerMoved(pos));
        }
    }

    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
    }

    fn on_exit(&mut self) {
        // A clean exit: the user saved or chose to discard, so nothing is left to recover.
        self.planner.exit_cleanly();
    }
}

/// The system's monotonic clock (ms), which other processes read too: the window bench compares it with
/// when its xdotool made the drag's last move, which the window handles only at its next frame. NaN where
/// it cannot be read.
pub fn monotonic_ms() -> f64 {
    #[cfg(target_os = "linux")]
    {
        let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
        // SAFETY: clock_gettime only writes the timespec it is given.
        if unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) } == 0 {
            return t.tv_sec as f64 * 1e3 + t.tv_nsec as f64 * 1e-6;
        }
    }
    f64::NAN
}

/// Open the planner window. `smoke` receives the smoke test's outcome when `screenshot_and_exit` is set.
pub fn run(options: PlannerOptions, smoke: SmokeResult) -> Result<(), eframe::Error> {
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_title("keratoplan").with_inner_size(options.window_size),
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
