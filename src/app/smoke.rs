//! The smoke test of the real window (`gui --screenshot-and-exit`): capture the window once the first
//! result is on screen, optionally measure frame intervals while a plan is re-solved, and exit; plus the
//! UI-thread frame statistics shown in the status bar.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use eframe::egui;

use super::PlannerApp;
use super::state::Freshness;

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
    pub(super) fn begin(&mut self) {
        self.started = Some(Instant::now());
    }
    pub(super) fn end(&mut self, solving: bool) {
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
                    self.planner.apply_preset(keratoplan_core::plan::Preset::Rk8);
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
                        "frame report over {:.1} s while plan A was re-solved (still solving: {}): {} frames, interval median {:.1} ms, p95 {:.1} ms, max {:.1} ms, {} over 50 ms; egui pass median {:.1} ms, worst while solving {:.1} ms; {} offscreen renders",
                        span.as_secs_f64(),
                        if solving.is_empty() { "nothing".into() } else { solving.join(", ") },
                        v.len(),
                        q(0.5).unwrap_or(f64::NAN),
                        q(0.95).unwrap_or(f64::NAN),
                        v.last().copied().unwrap_or(f64::NAN),
                        v.iter().filter(|&&ms| ms > 50.0).count(),
                        self.frames.median_ms(),
                        self.frames.worst_during_solve_ms,
                        self.gpu.as_ref().map_or(0, |g| g.renders)
                    );
                }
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

    pub(super) fn finish_smoke(&mut self, ctx: &egui::Context, result: Result<PathBuf, String>) {
        if let Ok(mut s) = self.smoke.lock() {
            *s = Some(result);
        }
        self.close_confirmed = true;
        ctx.send_viewport_cmd(egui::ViewportCommand::Close);
    }
}
