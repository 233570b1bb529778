//! Diagnostics of the real window, each on only when asked for: the smoke test (`gui
//! --screenshot-and-exit`) with its frame report, and the drag report (`gui --drag-report`). The planner's
//! product state carries none of this: `PlannerApp` holds one `Diagnostics`, empty when they are off.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use eframe::egui;

use keratoplan_core::plan::Plan;

use super::state::{Freshness, PlanId, Planner};
use super::{PlannerApp, PlannerOptions, monotonic_ms, viewport};

/// The diagnostics switched on, each with its own state.
#[derive(Default)]
pub struct Diagnostics {
    smoke: Option<SmokeTest>,
    drag: Option<DragReport>,
}

impl Diagnostics {
    pub(super) fn new(options: &PlannerOptions, result: SmokeResult) -> Self {
        let smoke = options.screenshot_and_exit.clone().map(|out| SmokeTest {
            out,
            result,
            started: Instant::now(),
            timeout: options.smoke_timeout,
            shot: Shot::Pending,
            pointer_at_mm: options.pointer_at_mm,
            hovered_frames: 0,
            frame_report: options.frame_report.map(|span| FrameReport { span, phase: Phase::Waiting }),
        });
        let drag = options.drag_report.then(DragReport::default);
        Self { smoke, drag }
    }

    /// Whether the smoke test runs: the window then closes by itself, not by the user.
    pub(super) fn smoke_test_running(&self) -> bool {
        self.smoke.is_some()
    }

    /// Every line the drag report printed, in order (empty without `--drag-report`).
    pub fn drag_report_lines(&self) -> &[String] {
        self.drag.as_ref().map_or(&[], |d| &d.lines)
    }
}

/// The smoke test: capture the window once the first result is on screen, then optionally measure the
/// frame intervals while a plan is re-solved, and close.
struct SmokeTest {
    out: PathBuf,
    result: SmokeResult,
    started: Instant,
    timeout: Duration,
    shot: Shot,
    /// Where the pointer is put before the screenshot (planar mm), so it shows the value under it.
    pointer_at_mm: Option<[f64; 2]>,
    /// Frames that began with a value under the pointer (the status bar shows the one before's).
    hovered_frames: u32,
    frame_report: Option<FrameReport>,
}

/// Whether the screenshot was asked for, and where the tool palette was in the frame it shows: the log
/// reports that place, not the palette's later one (a progress line in the top bar that comes or goes
/// between the two frames moves it).
enum Shot {
    Pending,
    Requested { palette: Option<egui::Rect> },
}

/// Frame intervals measured after the screenshot: for `span` while the pointer moves over the settled map,
/// then for `span` while plan A is re-solved as RK 8.
struct FrameReport {
    span: Duration,
    phase: Phase,
}

enum Phase {
    Waiting,
    Hovering(FrameIntervals),
    Solving(FrameIntervals),
}

struct FrameIntervals {
    began: Instant,
    last: Option<Instant>,
    intervals_ms: Vec<f64>,
    /// Frames that had a value under the pointer.
    hovered: usize,
}

impl FrameIntervals {
    fn new() -> Self {
        Self { began: Instant::now(), last: None, intervals_ms: vec![], hovered: 0 }
    }

    /// Count this frame (`hovered`: it had a value under the pointer); whether `span` is over.
    fn tick(&mut self, span: Duration, hovered: bool) -> bool {
        let now = Instant::now();
        self.hovered += usize::from(hovered);
        if let Some(l) = self.last {
            self.intervals_ms.push(now.duration_since(l).as_secs_f64() * 1e3);
        }
        self.last = Some(now);
        self.began.elapsed() >= span
    }

    /// "N frames, interval median M ms, p95 P ms, max X ms, K over 50 ms".
    fn summary(&self) -> String {
        let mut v = self.intervals_ms.clone();
        v.sort_by(f64::total_cmp);
        let q = |f: f64| v.get(((v.len() as f64 * f) as usize).min(v.len().saturating_sub(1))).copied();
        format!(
            "{} frames, interval median {:.1} ms, p95 {:.1} ms, max {:.1} ms, {} over 50 ms",
            v.len(),
            q(0.5).unwrap_or(f64::NAN),
            q(0.95).unwrap_or(f64::NAN),
            v.last().copied().unwrap_or(f64::NAN),
            v.iter().filter(|&&ms| ms > 50.0).count()
        )
    }
}

/// The drag report: for every drag, how long after the last pointer move the map showed its draft; and
/// once both plans' results are current, where the apex is in the window.
#[derive(Default)]
struct DragReport {
    /// The frame that shows a drag's result, until the next frame reports it.
    shown: Option<DragShown>,
    /// The eye and plans last reported settled.
    settled: Option<SettledState>,
    lines: Vec<String>,
}

/// A drag's result on screen: when the frame that shows it began, how long after the last pointer move
/// the result was taken in, and how long its simulate took.
struct DragShown {
    frame_began: Instant,
    taken_ms: f64,
    solve_ms: f64,
}

#[derive(PartialEq)]
struct SettledState {
    eye_revision: u64,
    plans: [Plan; 2],
}

impl DragReport {
    fn say(&mut self, line: String) {
        eprintln!("{line}");
        self.lines.push(line);
    }
}

/// Outcome of the smoke test, read by `main` after the window closes.
pub type SmokeResult = Arc<Mutex<Option<Result<PathBuf, String>>>>;

fn save_color_image(image: &egui::ColorImage, out: &Path) -> Result<PathBuf, String> {
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
    let img = image::RgbaImage::from_raw(w as u32, h as u32, rgba).ok_or("screenshot has the wrong size")?;
    img.save(out).map_err(|e| format!("cannot write {}: {e}", out.display()))?;
    Ok(out.to_path_buf())
}

impl PlannerApp {
    pub(super) fn smoke_test(&mut self, ctx: &egui::Context) {
        let Some(smoke) = self.diagnostics.smoke.as_mut() else { return };
        if smoke.started.elapsed() > smoke.timeout {
            let message = format!("no result on screen after {:?}", smoke.timeout);
            self.finish_smoke(ctx, Err(message));
            return;
        }
        if self.hover.is_some() {
            smoke.hovered_frames += 1;
        }
        // With `--pointer-at`, the value under the pointer must be in the status bar too.
        let pointed = smoke.pointer_at_mm.is_none() || smoke.hovered_frames >= 2;
        let shown = self.planner.freshness(self.planner.active) == Freshness::Current
            && self.panel_rects[self.planner.active].is_some()
            && pointed;
        if shown && matches!(smoke.shot, Shot::Pending) {
            smoke.shot = Shot::Requested { palette: self.palette_rect };
            let (out, smoke) = (smoke.out.clone(), Arc::clone(&smoke.result));
            let ctx2 = ctx.clone();
            ctx.request_screenshot(move |image| {
                let result = save_color_image(&image, &out);
                if let Ok(mut s) = smoke.lock() {
                    *s = Some(result);
                }
                ctx2.request_repaint();
            });
        }
        let outcome = |smoke: &SmokeTest| smoke.result.lock().ok().and_then(|s| s.as_ref().map(|r| r.is_ok()));
        let (done, failed) = match outcome(smoke) {
            Some(ok) => (ok, !ok),
            None => (false, false),
        };
        if done && !self.close_confirmed {
            if let Some(report) = smoke.frame_report.as_mut() {
                let span = report.span;
                match &mut report.phase {
                    Phase::Waiting => {
                        report.phase = Phase::Hovering(FrameIntervals::new());
                        ctx.request_repaint();
                        return;
                    }
                    Phase::Hovering(frames) => {
                        if !frames.tick(span, self.hover.is_some()) {
                            ctx.request_repaint();
                            return;
                        }
                        eprintln!(
                            "frame report over {:.1} s with the pointer moving over the map: {}; the value under it shown in {} of {} frames",
                            span.as_secs_f64(),
                            frames.summary(),
                            frames.hovered,
                            frames.intervals_ms.len() + 1
                        );
                        report.phase = Phase::Solving(FrameIntervals::new());
                        self.planner.apply_preset(keratoplan_core::plan::Preset::Rk8);
                        ctx.request_repaint();
                        return;
                    }
                    Phase::Solving(frames) => {
                        if !frames.tick(span, self.hover.is_some()) {
                            ctx.request_repaint();
                            return;
                        }
                        let solving: Vec<String> = self
                            .planner
                            .slots
                            .iter()
                            .filter_map(|s| s.solving().map(|r| format!("{} {r:?}", s.name)))
                            .collect();
                        eprintln!(
                            "frame report over {:.1} s while plan A was re-solved (still solving: {}): {}; egui pass median {:.1} ms, worst while solving {:.1} ms; {} offscreen renders",
                            span.as_secs_f64(),
                            if solving.is_empty() { "nothing".into() } else { solving.join(", ") },
                            frames.summary(),
                            self.frames.median_ms(),
                            self.frames.worst_during_solve_ms,
                            self.gpu.as_ref().map_or(0, |g| g.renders)
                        );
                    }
                }
            }
            let theme = match (ctx.options(|o| o.theme_preference), ctx.system_theme()) {
                (egui::ThemePreference::System, Some(t)) => format!("the system's preference ({t:?})"),
                (egui::ThemePreference::System, None) => {
                    format!("the system's preference, which it does not report ({:?} meanwhile)", ctx.theme())
                }
                (fixed, _) => format!("{fixed:?}, fixed"),
            };
            eprintln!("theme: {theme}");
            let palette = match smoke.shot {
                Shot::Requested { palette } => palette,
                Shot::Pending => None,
            };
            if let Some(rect) = palette {
                let ppp = ctx.pixels_per_point();
                let window = ctx.content_rect();
                let fill = ctx.global_style().visuals.selection.bg_fill;
                eprintln!(
                    "tool palette at ({:.0}, {:.0})-({:.0}, {:.0}) px in a {:.0} x {:.0} px window; the tool in hand's button is filled with #{:02x}{:02x}{:02x}",
                    rect.min.x * ppp,
                    rect.min.y * ppp,
                    rect.max.x * ppp,
                    rect.max.y * ppp,
                    window.width() * ppp,
                    window.height() * ppp,
                    fill.r(),
                    fill.g(),
                    fill.b()
                );
            }
            // Whether a file dialog would be this window's child (`files::ParentWindow`): the unit tests
            // cover the handles, only a real window shows there is one.
            match self.parent_window {
                Some(parent) => eprintln!("file dialogs open as children of X11 window {parent}"),
                None => eprintln!("file dialogs open on their own (the window is not an X11 window)"),
            }
            if self.pointer_watched {
                eprintln!("a drag's rest is checked against where the X server has the pointer");
            } else {
                eprintln!("a drag's rest is told by the clock alone");
            }
            self.close_confirmed = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        } else if failed {
            self.close_confirmed = true;
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        ctx.request_repaint_after(Duration::from_millis(250));
    }

    /// Where the smoke test puts the pointer this frame: circling over the map while the frame report
    /// measures hovering, else at `--pointer-at`; None when it leaves the pointer alone.
    pub(super) fn diagnostics_pointer(&self) -> Option<egui::Pos2> {
        let smoke = self.diagnostics.smoke.as_ref()?;
        let rect = self.panel_rects[self.planner.active]?;
        if let Some(FrameReport { phase: Phase::Hovering(frames), .. }) = &smoke.frame_report {
            // A new point every frame, 5 deg on around a circle over the map, so every frame looks one up.
            let angle = 5f32.to_radians() * frames.intervals_ms.len() as f32;
            let r = 0.3 * rect.width().min(rect.height());
            return Some(rect.center() + r * egui::vec2(angle.cos(), angle.sin()));
        }
        let p = smoke.pointer_at_mm?;
        viewport::panel_point(rect, &self.view, &self.planner.eye, p)
    }

    pub(super) fn finish_smoke(&mut self, ctx: &egui::Context, result: Result<PathBuf, String>) {
        if let Some(smoke) = &self.diagnostics.smoke
            && let Ok(mut s) = smoke.result.lock()
        {
            *s = Some(result);
        }
        self.close_confirmed = true;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }
}

impl PlannerApp {
    /// With `--drag-report`: this frame began after the previous one was painted and presented; if that
    /// one showed a drag's draft, say how long after the last pointer move it did.
    pub(super) fn report_drag_shown(&mut self) {
        let Some(report) = self.diagnostics.drag.as_mut() else { return };
        let Some(DragShown { frame_began, taken_ms, solve_ms }) = report.shown.take() else { return };
        let shown_ms = taken_ms + frame_began.elapsed().as_secs_f64() * 1e3;
        let live = self.planner.active_slot().drag_live.unwrap_or_default();
        report.say(format!(
            "drag report: the map showed the last pointer move's draft {shown_ms:.0} ms after it (result taken in after {taken_ms:.0} ms; its simulate took {solve_ms:.0} ms); during the drag it showed {} previews in all and was at most {:.0} ms old when the pointer moved; shown at {:.1} ms on the monotonic clock",
            live.previews,
            live.longest_wait_ms,
            monotonic_ms()
        ));
    }

    /// With `--drag-report`: after the workers' results were taken in, note a draft that is now shown, to be
    /// reported by the next frame (the one after the frame that paints it).
    pub(super) fn note_drag_followed(&mut self, ctx: &egui::Context, follow_before: Option<f64>) {
        let Some(report) = self.diagnostics.drag.as_mut() else { return };
        let slot = self.planner.active_slot();
        if let Some(taken_ms) = slot.follow_ms.filter(|_| slot.follow_ms != follow_before) {
            let solve_ms = slot.outcome().map_or(f64::NAN, |o| o.timings_s.total_s * 1e3);
            report.shown = Some(DragShown { frame_began: Instant::now(), taken_ms, solve_ms });
            ctx.request_repaint();
        }
    }

    /// With `--drag-report`: once every plan's result is current, say so, with where the active panel shows
    /// the apex and how many pixels a millimetre takes, so a driver of the real window (`benches/window.rs`)
    /// knows when to drag next and where to put the pointer.
    pub(super) fn report_settled(&mut self, pixels_per_point: f32) {
        let Some(report) = self.diagnostics.drag.as_mut() else { return };
        let Some(rect) = self.panel_rects[self.planner.active] else { return };
        let planner: &Planner = &self.planner;
        // A draft being drawn is not settled: its release starts the chosen resolution's solve.
        if !planner.settled() || planner.slots.iter().any(|s| s.draft.is_some()) {
            return;
        }
        // Once for every state settled: an undo to a plan whose result is cached settles at once.
        let state = SettledState {
            eye_revision: planner.eye_revision,
            plans: PlanId::BOTH.map(|k| planner.slots[k].plan().clone()),
        };
        if report.settled.as_ref() == Some(&state) {
            return;
        }
        let at = |p| viewport::panel_point(rect, &self.view, &planner.eye, p).map(|q| q * pixels_per_point);
        if let (Some(o), Some(x), Some(y)) = (at([0.0, 0.0]), at([1.0, 0.0]), at([0.0, 1.0])) {
            report.settled = Some(state);
            report.say(format!(
                "drag report: plans settled; the apex at ({:.1}, {:.1}) px in the window, {:.2} px per mm along x, {:.2} along y",
                o.x,
                o.y,
                x.x - o.x,
                o.y - y.y
            ));
        }
    }
}
