//! How long the UI thread takes to build a frame, shown in the status bar.

use std::time::Instant;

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
