//! Planner responsiveness on this machine (`cargo bench --bench planner`): the real app in egui_kittest
//! with the wgpu renderer on the software adapter, the real workers and solves. A radial cut is dragged out
//! with the mouse; the table gives how long after the last mouse move the map showed the dragged cut, and
//! how long UI frames took (each frame = egui pass + our offscreen render + egui's wgpu render) while solves
//! ran: during the drag (preview mesh) and after the release (standard mesh).

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use eframe::egui::Vec2;
use egui_kittest::Harness;

use keratoplan::app::state::PlanId;
use keratoplan::app::tools::{Tool, polar};
use keratoplan::app::viewport::panel_point;
use keratoplan::app::{PlannerApp, PlannerOptions};
use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::Preset;
use keratoplan_core::study::bench::peak_rss_mib;

/// Frame times (ms): the egui pass (panels, scene upload, our offscreen render), and the whole frame with
/// egui's own wgpu render of the window and its read-back (a real window presents instead of reading back).
#[derive(Default)]
struct Frames {
    pass: Vec<f64>,
    whole: Vec<f64>,
}

fn frame(h: &mut Harness<'static, PlannerApp>, f: &mut Frames) {
    let t = Instant::now();
    h.step();
    f.pass.push(t.elapsed().as_secs_f64() * 1e3);
    let _ = h.render();
    f.whole.push(t.elapsed().as_secs_f64() * 1e3);
}

fn stats(v: &[f64]) -> (f64, f64, f64) {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    if s.is_empty() {
        return (0.0, 0.0, 0.0);
    }
    (s[s.len() / 2], s[(s.len() * 95 / 100).min(s.len() - 1)], s[s.len() - 1])
}

fn frame_maybe_render(h: &mut Harness<'static, PlannerApp>, f: &mut Frames, render: bool) {
    if render {
        frame(h, f);
    } else {
        let t = Instant::now();
        h.step();
        f.pass.push(t.elapsed().as_secs_f64() * 1e3);
    }
}

/// When the app next wants a frame: eframe runs one as soon as a repaint is requested (at once, or after
/// the delay asked for), and otherwise sleeps. The bench does the same, so between pointer moves it takes
/// no more of the cores from the solves than a real window does.
#[derive(Clone, Default)]
struct RepaintDue(Arc<Mutex<Option<Instant>>>);

impl RepaintDue {
    fn install(h: &Harness<'static, PlannerApp>) -> Self {
        let due = Self::default();
        let slot = Arc::clone(&due.0);
        h.ctx.set_request_repaint_callback(move |info| {
            let at = Instant::now() + info.delay;
            if let Ok(mut d) = slot.lock()
                && d.is_none_or(|t| at < t)
            {
                *d = Some(at);
            }
        });
        due
    }

    /// Sleep until a frame is due (at most `cap` from now), then forget the request: the frame about to
    /// run makes new ones.
    fn wait(&self, cap: Duration) {
        let limit = Instant::now() + cap;
        loop {
            let now = Instant::now();
            let due = self.0.lock().map(|d| *d).unwrap_or(None);
            if due.is_some_and(|t| t <= now) || now >= limit {
                if let Ok(mut d) = self.0.lock() {
                    *d = None;
                }
                return;
            }
            let until = due.map_or(limit, |t| t.min(limit));
            std::thread::sleep(until.saturating_duration_since(now).min(Duration::from_millis(1)));
        }
    }
}

/// Drag a radial cut out from the optical zone and sweep its outer end round: `moves` pointer moves 33 ms
/// apart (30 Hz), the button kept down at the end until the map shows the last draft. Returns the time from
/// the last move to that frame, and how long the shown preview's simulate took (ms).
fn drag(
    h: &mut Harness<'static, PlannerApp>,
    due: &RepaintDue,
    axis: f64,
    moves: usize,
    render: bool,
    f: &mut Frames,
) -> (f64, f64) {
    let rect = h.state().panel_rects[PlanId::A].expect("viewport");
    let at = |h: &Harness<'static, PlannerApp>, p: [f64; 2]| {
        let app = h.state();
        panel_point(rect, &app.view, &app.planner.eye, p).expect("on screen")
    };
    let p0 = at(h, polar(1.5, axis));
    h.hover_at(p0);
    frame_maybe_render(h, f, render);
    h.drag_at(p0);
    frame_maybe_render(h, f, render);
    let mut last_move = Instant::now();
    for i in 0..=moves {
        let t = i as f64 / moves as f64;
        h.hover_at(at(h, polar(3.0 + 2.0 * t, axis + 10.0 * t)));
        last_move = Instant::now();
        frame_maybe_render(h, f, render);
        std::thread::sleep(Duration::from_millis(33).saturating_sub(last_move.elapsed()));
    }
    let draft = h.state().planner.slots[PlanId::A].draft.clone().expect("drafting");
    // Once the pointer rests, a real window draws a frame only when something changes: when the worker
    // publishes (it requests a repaint) and at the 2 Hz tick while a solve runs. Render the same frames
    // here; drawing continuously would take the cores the solve needs.
    let shown = |h: &Harness<'static, PlannerApp>| h.state().planner.slots[PlanId::A].shown.as_ref().map(Arc::as_ptr);
    // The frame whose egui pass takes up the result also paints it (`PlannerApp::ui` polls the workers
    // before it lays out the panels), so the map shows the draft once that frame is done: its pass, and
    // with `render` its wgpu render too.
    let (mut last_shown, mut last_render) = (shown(h), Instant::now());
    loop {
        let t = Instant::now();
        h.step();
        f.pass.push(t.elapsed().as_secs_f64() * 1e3);
        let showing = h.state().planner.slots[PlanId::A].shown.as_ref().is_some_and(|p| p.plan == draft);
        if render && (showing || shown(h) != last_shown || last_render.elapsed() >= Duration::from_millis(500)) {
            let _ = h.render();
            f.whole.push(t.elapsed().as_secs_f64() * 1e3);
            (last_shown, last_render) = (shown(h), Instant::now());
        }
        if showing {
            break;
        }
        due.wait(Duration::from_millis(500));
        assert!(last_move.elapsed() < Duration::from_secs(60), "the draft was never shown");
    }
    let solve_s = h.state().planner.slots[PlanId::A].outcome().map_or(f64::NAN, |o| o.timings_s.total_s);
    let follow_ms = last_move.elapsed().as_secs_f64() * 1e3;
    h.drop_at(at(h, polar(5.0, axis + 10.0)));
    frame_maybe_render(h, f, render);
    (follow_ms, solve_s * 1e3)
}

/// Step until both plans are settled, with a rendered frame whenever the app asks for one (a result, the
/// 500 ms tick while solving), as the window draws.
fn settle(h: &mut Harness<'static, PlannerApp>, due: &RepaintDue, f: &mut Frames) -> f64 {
    let start = Instant::now();
    frame(h, f);
    while !h.state().planner.settled() {
        due.wait(Duration::from_millis(500));
        frame(h, f);
        assert!(start.elapsed() < Duration::from_secs(400), "solves did not finish");
    }
    start.elapsed().as_secs_f64()
}

/// Drags of each kind.
const DRAGS: usize = 6;

fn main() {
    let mut h = Harness::builder().with_size(Vec2::new(1500.0, 920.0)).with_max_steps(4).wgpu().build_eframe(|cc| {
        let mut options = PlannerOptions::new(Preset::Rk4.plan());
        options.resolution = Resolution::Standard;
        options.autosave = None;
        PlannerApp::new(cc, options, Default::default()).expect("workers start")
    });
    let due = RepaintDue::install(&h);
    let mut startup = Frames::default();
    let startup_s = settle(&mut h, &due, &mut startup);
    let mut idle = Frames::default();
    for _ in 0..20 {
        frame(&mut h, &mut idle);
    }
    h.state_mut().planner.tool = Tool::Radial;
    // Two drags: the UI thread's own work only, then with egui's window rendered (and read back) at every
    // pointer move; each followed by the standard solve of the released plan.
    // Several drags of each kind (the follow time depends on where in a running solve the last move
    // falls), each released and its standard solve awaited before the next.
    let (mut drag_plain, mut drag_rendered, mut after) = (Frames::default(), Frames::default(), Frames::default());
    let (mut follow_plain, mut follow_rendered, mut standard) = (Vec::new(), Vec::new(), Vec::new());
    let mut preview_ms = Vec::new();
    for k in 0..DRAGS {
        let axis = 20.0 + 30.0 * k as f64;
        for (render, follow, frames) in
            [(false, &mut follow_plain, &mut drag_plain), (true, &mut follow_rendered, &mut drag_rendered)]
        {
            let (ms, solve_ms) = drag(&mut h, &due, axis + if render { 180.0 } else { 0.0 }, 40, render, frames);
            follow.push(ms);
            preview_ms.push(solve_ms);
            standard.push(settle(&mut h, &due, &mut after));
            // Back to RK 4, so every drag adds its cut to the same plan (the undone plan's result is cached).
            h.state_mut().planner.undo();
            settle(&mut h, &due, &mut after);
        }
    }

    let label = h.state().planner.slots[PlanId::A].outcome().map(|o| o.computed_from.label()).unwrap_or_default();
    println!("planner responsiveness, standard resolution, 1500x920 window, software adapter (lavapipe)");
    println!("last result: {label}");
    println!("{:<62} {:>7} {:>8} {:>8} {:>8}", "frame time (ms)", "frames", "median", "p95", "max");
    for (name, f) in [
        ("idle", &idle),
        ("start-up solves (A then B, standard)", &startup),
        ("dragging, preview solves (UI work only)", &drag_plain),
        ("dragging, preview solves (rendered every move)", &drag_rendered),
        ("after release (standard solves)", &after),
    ] {
        for (part, v) in [("egui pass", &f.pass), ("whole frame incl. read-back", &f.whole)] {
            if v.is_empty() {
                continue;
            }
            let (m, p95, max) = stats(v);
            println!("{:<62} {:>7} {m:>8.1} {p95:>8.1} {max:>8.1}", format!("{name}: {part}"), v.len());
        }
    }
    println!("{:<62} {:>7} {:>8} {:>8} {:>8}", "after the last mouse move (ms)", "drags", "median", "p95", "max");
    for (name, v) in [
        ("map shows the dragged cut (UI work only)", &follow_plain),
        ("map shows the dragged cut (window rendered)", &follow_rendered),
    ] {
        let (m, p95, max) = stats(v);
        println!("{name:<62} {:>7} {m:>8.0} {p95:>8.0} {max:>8.0}", v.len());
    }
    let (m, p95, max) = stats(&preview_ms);
    println!(
        "{:<62} {:>7} {m:>8.0} {p95:>8.0} {max:>8.0}",
        "  the shown preview's simulate (inside the window)",
        preview_ms.len()
    );
    let (standard_s, _, standard_max) = stats(&standard);
    println!("{:<62} {standard_s:>9.1} s (max {standard_max:.1} s)", "release to standard result on screen");
    println!("{:<62} {startup_s:>9.1} s", "start-up to both standard results");
    println!("{:<62} {:>9.0} MiB", "peak memory (VmHWM)", peak_rss_mib().unwrap_or(f64::NAN));
}
