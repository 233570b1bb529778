//! Planner responsiveness on this machine (`cargo bench --bench planner`): the real app in egui_kittest
//! with the wgpu renderer on the software adapter, the real workers and solves. A radial cut is dragged out
//! with the mouse; the table gives how long after the last mouse move the map showed the dragged cut, and
//! how long UI frames took (each frame = egui pass + our offscreen render + egui's wgpu render) while solves
//! ran: during the drag (preview mesh) and after the release (standard mesh).

use std::sync::Arc;
use std::time::{Duration, Instant};

use eframe::egui::Vec2;
use egui_kittest::Harness;

use keratoplan::app::tools::{Tool, polar};
use keratoplan::app::viewport::panel_point;
use keratoplan::app::{PlannerApp, PlannerOptions};
use keratoplan::mesh::Resolution;
use keratoplan::plan::Preset;
use keratoplan::study::bench::peak_rss_mib;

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

/// Drag a radial cut out from the optical zone and sweep its outer end round: `moves` pointer moves 33 ms
/// apart (30 Hz), the button kept down at the end until the map shows the last draft. Returns the time from
/// the last move to that frame, and how long the shown preview's simulate took (ms).
fn drag(h: &mut Harness<'static, PlannerApp>, axis: f64, moves: usize, render: bool, f: &mut Frames) -> (f64, f64) {
    let rect = h.state().panel_rects[0].expect("viewport");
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
    let draft = h.state().planner.slots[0].draft.clone().expect("drafting");
    // Once the pointer rests, a real window draws a frame only when something changes: when the worker
    // publishes (it requests a repaint) and at the 2 Hz tick while a solve runs. Render the same frames
    // here; drawing continuously would take the cores the solve needs.
    let shown = |h: &Harness<'static, PlannerApp>| h.state().planner.slots[0].shown.as_ref().map(Arc::as_ptr);
    let (mut last_shown, mut last_render) = (shown(h), Instant::now());
    while h.state().planner.slots[0].shown.as_ref().is_none_or(|p| p.plan != draft) {
        let t = Instant::now();
        h.step();
        f.pass.push(t.elapsed().as_secs_f64() * 1e3);
        if render && (shown(h) != last_shown || last_render.elapsed() >= Duration::from_millis(500)) {
            let _ = h.render();
            f.whole.push(t.elapsed().as_secs_f64() * 1e3);
            (last_shown, last_render) = (shown(h), Instant::now());
        }
        std::thread::sleep(Duration::from_millis(2));
        assert!(last_move.elapsed() < Duration::from_secs(60), "the draft was never shown");
    }
    if render {
        // The frame that shows it.
        frame(h, f);
    }
    let solve_s = h.state().planner.slots[0].outcome().map_or(f64::NAN, |o| o.timings_s.total_s);
    let follow_ms = last_move.elapsed().as_secs_f64() * 1e3;
    h.drop_at(at(h, polar(5.0, axis + 10.0)));
    frame_maybe_render(h, f, render);
    (follow_ms, solve_s * 1e3)
}

/// Step until both plans are settled, rendering every 500 ms (the window's repaint rate while solving).
fn settle(h: &mut Harness<'static, PlannerApp>, f: &mut Frames) -> f64 {
    let start = Instant::now();
    let mut last_render = Instant::now();
    frame(h, f);
    while !h.state().planner.settled() {
        let render = last_render.elapsed() >= Duration::from_millis(500);
        if render {
            last_render = Instant::now();
        }
        frame_maybe_render(h, f, render);
        std::thread::sleep(Duration::from_millis(10));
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
    let mut startup = Frames::default();
    let startup_s = settle(&mut h, &mut startup);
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
            let (ms, solve_ms) = drag(&mut h, axis + if render { 180.0 } else { 0.0 }, 40, render, frames);
            follow.push(ms);
            preview_ms.push(solve_ms);
            standard.push(settle(&mut h, &mut after));
            // Back to RK 4, so every drag adds its cut to the same plan (the undone plan's result is cached).
            h.state_mut().planner.undo();
            settle(&mut h, &mut after);
        }
    }

    let label = h.state().planner.slots[0].outcome().map(|o| o.computed_from.label()).unwrap_or_default();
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
