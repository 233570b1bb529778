//! The desktop planner driven like a user would: egui_kittest with the wgpu renderer on the software
//! adapter (lavapipe here), the real background workers, real solves on the preview mesh.

use std::time::{Duration, Instant};

use eframe::egui::{self, Key, Modifiers, Pos2, Vec2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

use keratoplan::app::document::EyeSettings;
use keratoplan::app::pick::Projection;
use keratoplan::app::state::PlanId;
use keratoplan::app::tools::polar;
use keratoplan::app::viewport::panel_point;
use keratoplan::app::{PlannerApp, PlannerOptions};
use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::{Incision, Preset};

/// The patient-file fields of the seed's linear cornea, for patient files whose tests are not about the
/// tissue (a file without a material has the default eye's calibrated finite-strain cornea).
const SEED: &str = r#""material": {"model": "linear"}, "reference": "as-measured""#;

fn harness() -> Harness<'static, PlannerApp> {
    harness_in(std::env::temp_dir())
}

fn harness_in(screenshot_dir: std::path::PathBuf) -> Harness<'static, PlannerApp> {
    harness_with(|options| options.screenshot_dir = screenshot_dir)
}

fn harness_with(adjust: impl FnOnce(&mut PlannerOptions) + 'static) -> Harness<'static, PlannerApp> {
    harness_sized(Vec2::new(1500.0, 920.0), adjust)
}

fn harness_sized(size: Vec2, adjust: impl FnOnce(&mut PlannerOptions) + 'static) -> Harness<'static, PlannerApp> {
    Harness::builder().with_size(size).with_max_steps(10_000).wgpu().build_eframe(|cc| {
        let mut options = PlannerOptions::new(Preset::Rk4.plan());
        options.resolution = Resolution::Preview;
        options.autosave = None;
        // The window's behaviour, not the tissue's: the seed's linear cornea solves in a tenth of a second
        // (the default cornea has its own, `the_default_calibrated_cornea_labels_a_dragged_cut_s_preview_...`).
        options.eye = EyeSettings::seed_linear();
        adjust(&mut options);
        PlannerApp::new(cc, options, Default::default()).expect("worker threads start")
    })
}

/// The `--drag-report` lines saying both plans settled, so far.
fn settled_reports(h: &Harness<'static, PlannerApp>) -> Vec<String> {
    h.state().diagnostics.drag_report_lines().iter().filter(|l| l.contains("plans settled")).cloned().collect()
}

/// Step the UI until both plans show results for what is being edited.
/// A settled planner on the patient file `text` (written to a temporary folder, kept alive by the caller).
fn planner_on_patient(text: &str, what: &str) -> (tempfile::TempDir, Harness<'static, PlannerApp>) {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("patient.json");
    std::fs::write(&path, text).expect("written");
    let mut h = harness();
    settle(&mut h, "start-up");
    let mut settings = h.state().planner.settings.clone();
    settings.patient_file = Some(path);
    assert!(h.state_mut().planner.set_eye(settings));
    settle(&mut h, what);
    (dir, h)
}

fn settle(h: &mut Harness<'static, PlannerApp>, what: &str) {
    let start = Instant::now();
    loop {
        h.step();
        if h.state().planner.settled() {
            h.step();
            h.step();
            return;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "{what}: results did not settle in 120 s");
        std::thread::sleep(Duration::from_millis(15));
    }
}

fn central(h: &Harness<'static, PlannerApp>, k: PlanId) -> f64 {
    h.state().planner.slots[k].outcome().expect("a result is shown").central_change_d
}

fn screen(h: &Harness<'static, PlannerApp>, k: PlanId, p: [f64; 2]) -> Pos2 {
    let app = h.state();
    let rect = app.panel_rects[k].expect("the panel was drawn");
    panel_point(rect, &app.view, &app.planner.eye, p).expect("point in front of the camera")
}

/// Step the UI, the button still down, until plan A shows the draft's (preview) result.
fn wait_for_draft(h: &mut Harness<'static, PlannerApp>, draft: &keratoplan_core::plan::Plan) {
    let start = Instant::now();
    while h.state().planner.slots[PlanId::A].shown.as_ref().is_none_or(|p| p.plan != *draft) {
        h.step();
        assert!(start.elapsed() < Duration::from_secs(60), "the draft was never solved");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Press at `from`, move in steps to `to`, release.
fn drag(h: &mut Harness<'static, PlannerApp>, from: [f64; 2], to: [f64; 2]) {
    let p0 = screen(h, PlanId::A, from);
    h.hover_at(p0);
    h.step();
    h.drag_at(p0);
    h.step();
    for s in 1..=8 {
        let t = s as f64 / 8.0;
        let p = screen(h, PlanId::A, [from[0] + t * (to[0] - from[0]), from[1] + t * (to[1] - from[1])]);
        h.hover_at(p);
        h.step();
    }
}

fn drop_at(h: &mut Harness<'static, PlannerApp>, to: [f64; 2]) {
    let p1 = screen(h, PlanId::A, to);
    h.drop_at(p1);
    h.step();
}

/// Pixels of the rendered window that differ by more than a small tolerance inside `rect`.
fn changed_pixels(a: &image::RgbaImage, b: &image::RgbaImage, rect: egui::Rect, ppp: f32) -> usize {
    let (x0, y0) = ((rect.min.x * ppp) as u32, (rect.min.y * ppp) as u32);
    let (x1, y1) = (((rect.max.x * ppp) as u32).min(a.width()), ((rect.max.y * ppp) as u32).min(a.height()));
    let mut n = 0;
    for y in y0..y1 {
        for x in x0..x1 {
            let (p, q) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
            let d: i32 = (0..3).map(|c| (p[c] as i32 - q[c] as i32).abs()).sum();
            if d > 30 {
                n += 1;
            }
        }
    }
    n
}

/// The label of the tool palette's button for `tool`: its name, then its key.
fn tool_label(tool: keratoplan::app::tools::Tool) -> String {
    format!("{} {}", tool.label(), tool.key().symbol_or_name())
}

/// Keys 1 to 5 pick the mouse tools, in the order of their buttons.
#[test]
fn number_keys_pick_the_mouse_tools() {
    use keratoplan::app::tools::Tool;
    let mut h = harness();
    h.step();
    for (key, tool) in [
        (Key::Num2, Tool::Radial),
        (Key::Num3, Tool::Arcuate),
        (Key::Num5, Tool::Polyline),
        (Key::Num4, Tool::Straight),
        (Key::Num1, Tool::Select),
    ] {
        h.key_press(key);
        h.step();
        assert_eq!(h.state().planner.tool, tool, "{key:?}");
    }
}

/// The viewport's paint callback puts the offscreen frame into the window texel for pixel, colours unchanged
/// (egui's own image path would sample and blend it).
#[test]
fn the_viewport_shows_the_rendered_frame_unchanged() {
    let mut h = harness();
    settle(&mut h, "start-up");
    let window = h.render().expect("renders");
    let app = h.state();
    let gpu = app.gpu.as_ref().expect("the wgpu renderer is in use");
    let frame = gpu.shown_frame(PlanId::A).expect("the panel has a frame");
    let frame = gpu.renderer.read_back(&gpu.gpu, frame).expect("reads back");
    let rect = app.panel_rects[PlanId::A].expect("viewport drawn");
    let ppp = h.ctx.pixels_per_point();
    let (x0, y0) = ((rect.min.x * ppp).round() as i64, (rect.min.y * ppp).round() as i64);
    // The best of the offsets within a pixel (egui rounds the callback's viewport to whole pixels).
    let mut best = 0usize;
    for (dx, dy) in (-1..=1).flat_map(|dx| (-1..=1).map(move |dy| (dx, dy))) {
        let mut same = 0;
        for (x, y, p) in frame.enumerate_pixels() {
            let (wx, wy) = (x0 + dx + x as i64, y0 + dy + y as i64);
            if wx < 0 || wy < 0 || wx >= window.width() as i64 || wy >= window.height() as i64 {
                continue;
            }
            let q = window.get_pixel(wx as u32, wy as u32);
            if (0..3).all(|c| p.0[c] == q.0[c]) {
                same += 1;
            }
        }
        best = best.max(same);
    }
    let total = (frame.width() * frame.height()) as usize;
    // Overlays (cut outlines, the optical-zone circle, the label) cover a few per cent of the panel.
    assert!(best as f64 > 0.9 * total as f64, "only {best} of {total} frame pixels appear unchanged in the window");
}

/// Once start-up is over the window's own layer (panels, text, widgets) is drawn by the planner's UI
/// pipeline (`app::ui_paint`), not egui-wgpu's, and the side panels' text still reaches the window.
#[test]
fn the_panels_are_drawn_by_the_ui_pipeline() {
    let mut h = harness();
    settle(&mut h, "start-up");
    let painter = h.state().ui_painter.as_ref().expect("the wgpu renderer is in use");
    let (here, egui) = (painter.frames_here, painter.frames_egui);
    // egui-wgpu draws only the frames where the font atlas has grown and is not uploaded yet (start-up).
    assert!(here > 10 && egui * 4 < here, "{here} frames drawn by the UI pipeline, {egui} left to egui-wgpu");
    h.step();
    assert_eq!(h.state().ui_painter.as_ref().map(|p| p.frames_here), Some(here + 1), "the next frame too");
    let window = h.render().expect("renders");
    // Bright text on the dark left panel (the patient and plan editors).
    let rect = h.state().panel_rects[PlanId::A].expect("viewport drawn");
    let left = (rect.min.x * h.ctx.pixels_per_point()) as u32;
    let bright = window.enumerate_pixels().filter(|(x, _, p)| *x < left && p.0[..3].iter().all(|&c| c > 150)).count();
    assert!(bright > 2_000, "only {bright} bright pixels in the left panel");
}

#[test]
fn drawing_a_radial_cut_updates_the_map_and_undo_restores_it() {
    // With `--drag-report` on, as `benches/window.rs` runs the window.
    let started = Instant::now();
    let mut h = harness_with(|options| options.drag_report = true);
    settle(&mut h, "start-up");
    let start_up_s = started.elapsed().as_secs_f64();
    // Settling is reported once, with where the apex is drawn and the scale, in pixels.
    let reports = settled_reports(&h);
    assert_eq!(reports.len(), 1, "{reports:?}");
    let apex = screen(&h, PlanId::A, [0.0, 0.0]);
    let per_mm = screen(&h, PlanId::A, [1.0, 0.0]).x - apex.x;
    let ppp = h.ctx.pixels_per_point();
    let expected = format!("the apex at ({:.1}, {:.1}) px", apex.x * ppp, apex.y * ppp);
    assert!(reports[0].contains(&expected), "{} should say {expected}", reports[0]);
    assert!(reports[0].contains(&format!("{:.2} px per mm", per_mm * ppp)), "{}", reports[0]);
    let before = central(&h, PlanId::A);
    assert!(before < -0.5, "RK 4 flattens the centre: {before}");
    // The progress bar of the next solve is measured against this one.
    let took = h.state().planner.slots[PlanId::A].outcome().map(|o| o.timings_s.total_s);
    assert!(took.is_some_and(|t| t > 0.0 && t < start_up_s), "{took:?} s against {start_up_s} s of start-up");
    assert_eq!(h.state().planner.expected_solve_s(PlanId::A, Resolution::Preview), took);
    assert_eq!(h.state().planner.expected_solve_s(PlanId::A, Resolution::Standard), None, "none solved on it");
    // The numbers panel shows the value.
    h.get_by_label(&format!("{before:+.2} D"));
    let image_before = h.render().expect("renders");
    let rect = h.state().panel_rects[PlanId::A].expect("viewport drawn");

    h.get_by_label(&tool_label(keratoplan::app::tools::Tool::Radial)).click();
    h.step();
    assert_eq!(h.state().planner.tool, keratoplan::app::tools::Tool::Radial);
    // A fifth cut on the 45 deg meridian from the 3 mm optical zone out to 10 mm.
    let dragged = Instant::now();
    drag(&mut h, polar(1.52, 45.0), polar(5.0, 45.0));
    let draft = h.state().planner.slots[PlanId::A].draft.clone().expect("a draft while dragging");
    let n0 = Preset::Rk4.plan().incisions.len();
    assert_eq!(draft.incisions.len(), n0 + 1);
    // While the button is still down the preview solve of the draft arrives and the map follows it.
    wait_for_draft(&mut h, &draft);
    h.step();
    let since_drag_ms = dragged.elapsed().as_secs_f64() * 1e3;
    let follow = h.state().planner.slots[PlanId::A].follow_ms.expect("the drag latency is measured");
    // From the last pointer move, which came after the drag began, to the map: within the test's own wait.
    assert!(follow > 0.0 && follow <= since_drag_ms, "{follow} ms, the drag began {since_drag_ms} ms ago");
    h.get_by_label(&format!("map followed the last drag in {follow:.0} ms"));
    h.step();
    let reports = h.state().diagnostics.drag_report_lines();
    assert!(reports.iter().any(|l| l.contains("the map showed the last pointer move's draft")), "{reports:?}");
    // When it was shown, on the clock the window bench reads too (to time it from xdotool's move).
    let shown_at = reports
        .iter()
        .find_map(|l| l.strip_suffix(" ms on the monotonic clock")?.rsplit(' ').next()?.parse::<f64>().ok())
        .unwrap_or_else(|| panic!("no monotonic time in {reports:?}"));
    // On the monotonic clock, after the drag began and not after now.
    let now_ms = keratoplan::app::monotonic_ms();
    let drag_began_ms = now_ms - dragged.elapsed().as_secs_f64() * 1e3;
    assert!(shown_at > drag_began_ms && shown_at <= now_ms, "{shown_at} outside ({drag_began_ms}, {now_ms}]");
    // How live the map stayed: the draft's own preview counts, and the pointer moved on while the map
    // still showed the plan from before the drag.
    let live = h.state().planner.slots[PlanId::A].drag_live.expect("measured with --drag-report");
    assert!(live.previews >= 1 && live.longest_wait_ms > 0.0, "{live:?}");
    let said = format!("it showed {} previews in all", live.previews);
    assert!(reports.iter().any(|l| l.contains(&said)), "{said} in {reports:?}");
    // The draft's preview is on screen, but the release still has to be solved: not settled.
    assert_eq!(settled_reports(&h).len(), 1);
    drop_at(&mut h, polar(5.0, 45.0));
    settle(&mut h, "after the drag");
    assert_eq!(settled_reports(&h).len(), 2, "the released plan's result settles once");
    let plan = h.state().planner.slots[PlanId::A].doc.plan.clone();
    assert_eq!(plan.incisions.len(), n0 + 1, "the drawn cut is part of the plan");
    match &plan.incisions[n0] {
        Incision::Radial { count: 1, optical_zone_mm, outer_diameter_mm: Some(d), axis_deg, .. } => {
            assert_eq!(*optical_zone_mm, 3.0, "snapped onto the optical-zone circle");
            assert!((d - 10.0).abs() < 0.05, "outer diameter {d}");
            assert_eq!(*axis_deg, 45.0);
        }
        other => panic!("expected a radial cut, got {other:?}"),
    }
    let after = central(&h, PlanId::A);
    assert!(after < before - 0.1, "a fifth radial cut flattens more: {before} -> {after}");
    h.get_by_label(&format!("{after:+.2} D"));
    let image_after = h.render().expect("renders");
    let changed = changed_pixels(&image_before, &image_after, rect, ppp);
    assert!(changed > 2000, "the map should change visibly; {changed} pixels changed");

    // Undo restores the plan, the numbers and the picture.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.step();
    settle(&mut h, "after undo");
    // The undone plan's result was cached: settled at once, and reported again.
    assert_eq!(settled_reports(&h).len(), 3);
    assert_eq!(h.state().planner.slots[PlanId::A].doc.plan, Preset::Rk4.plan());
    assert_eq!(central(&h, PlanId::A), before);
    h.get_by_label(&format!("{before:+.2} D"));
    let image_undone = h.render().expect("renders");
    let left = changed_pixels(&image_before, &image_undone, rect, ppp);
    assert!(left < changed / 10, "undo should restore the map: {left} pixels still differ");
    // And redo brings the cut back.
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.step();
    settle(&mut h, "after redo");
    assert_eq!(central(&h, PlanId::A), after);
}

#[test]
fn compare_view_shows_both_plans_with_one_scale_and_their_difference() {
    let shots = tempfile::tempdir().expect("tmp");
    let mut h = harness_in(shots.path().to_path_buf());
    settle(&mut h, "start-up");
    h.get_by_label("Compare A | B").click();
    h.step();
    settle(&mut h, "compare");
    let app = h.state();
    assert!(app.planner.compare);
    let (a, b) = (central(&h, PlanId::A), central(&h, PlanId::B));
    assert!((a - b).abs() > 0.1, "RK 4 and paired arcs differ centrally: {a} vs {b}");
    let (ra, rb) = (app.panel_rects[PlanId::A].expect("A drawn"), app.panel_rects[PlanId::B].expect("B drawn"));
    assert!(ra.max.x <= rb.min.x + 1.0, "side by side: {ra:?} {rb:?}");
    h.get_by_label("Compare A and B");
    h.get_by_label(&format!("{:+.2}", a - b));
    h.get_by_label_contains("A: RK 4 incisions, 3 mm optical zone: 4 radial");
    h.get_by_label_contains("B: paired 60 deg arcs at 7 mm: paired arc 60 deg");
    // The difference column is in sight without scrolling: left of the results panel.
    let (column, results) = (h.get_by_label("A - B").rect(), h.get_by_label("Results A").rect());
    assert!(column.max.x <= results.min.x, "A - B at {column:?}, the results panel from x = {}", results.min.x);
    // The A minus B map beside the table opens at full size in a window of its own.
    assert!(h.query_by_label("Refractive change, A minus B").is_none());
    h.get_by_label("Open A - B larger").click();
    h.step();
    h.step();
    assert!(h.state().difference_open);
    h.get_by_label("Refractive change, A minus B");
    // Linked cameras: zooming one panel zooms both (one camera is shared).
    let before = h.state().view.camera.half_height_mm;
    h.hover_at(rb.center());
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: Vec2::new(0.0, 200.0),
        phase: egui::TouchPhase::Move,
        modifiers: Modifiers::NONE,
        source: egui::MouseWheelSource::Wheel,
    });
    for _ in 0..20 {
        h.step();
    }
    assert!(h.state().view.camera.half_height_mm < before, "zoom applies to the shared camera");

    // The screenshot button writes both panels through the offscreen export path.
    h.get_by_label("Screenshot (F12)").click();
    h.step();
    let path = h.state().last_screenshot.clone().expect("a picture was written");
    assert!(path.starts_with(shots.path()), "{} not in {}", path.display(), shots.path().display());
    let img = image::open(&path).expect("PNG").to_rgb8();
    assert_eq!((img.width(), img.height()), (2200, 1000), "two panels side by side with the legend");
    h.get_by_label_contains("Picture written to");
}

/// In the window's own size (1280 x 800) the compare table is whole beside the A minus B thumbnail: its B
/// and A - B columns are left of the results panel, not beyond the edge of a sideways scroll.
#[test]
fn the_compare_table_is_in_sight_in_the_default_window_size() {
    let mut h = harness_sized(Vec2::new(1280.0, 800.0), |options| options.screenshot_dir = std::env::temp_dir());
    settle(&mut h, "start-up");
    h.get_by_label("Compare A | B").click();
    h.step();
    settle(&mut h, "compare");
    let results = h.get_by_label("Results A").rect();
    let thumb = h.get_by_label("Open A - B larger").rect();
    let heading = h.get_by_label("Compare A and B").rect();
    for column in ["A", "B", "A - B"] {
        // The table's header, not the plan buttons A and B of the editor (left, further down).
        let header: Vec<_> = h
            .query_all_by_label(column)
            .map(|n| n.rect())
            .filter(|r| r.min.x >= heading.min.x - 1.0 && r.min.y >= heading.max.y && r.min.y < heading.max.y + 40.0)
            .collect();
        assert_eq!(header.len(), 1, "the table's {column} header under the heading at {heading:?}: {header:?}");
        let r = header[0];
        assert!(
            r.min.x >= thumb.max.x && r.max.x <= results.min.x,
            "{column} at {r:?}: the thumbnail ends at x = {}, the results panel starts at x = {}",
            thumb.max.x,
            results.min.x
        );
    }
    let (a, b) = (central(&h, PlanId::A), central(&h, PlanId::B));
    let diff = h.get_by_label(&format!("{:+.2}", a - b)).rect();
    assert!(diff.max.x <= results.min.x, "the central difference at {diff:?}");
}

#[test]
fn impossible_cuts_and_broken_files_leave_the_plan_and_result_alone() {
    let mut h = harness();
    settle(&mut h, "start-up");
    let before = central(&h, PlanId::A);
    let plan_before = h.state().planner.slots[PlanId::A].doc.plan.clone();

    // A radial cut drawn into the optical axis: refused with a message naming the incision.
    h.get_by_label(&tool_label(keratoplan::app::tools::Tool::Radial)).click();
    h.step();
    drag(&mut h, polar(0.2, 30.0), polar(4.0, 30.0));
    drop_at(&mut h, polar(4.0, 30.0));
    settle(&mut h, "after the refused cut");
    assert_eq!(h.state().planner.slots[PlanId::A].doc.plan, plan_before);
    assert_eq!(central(&h, PlanId::A), before);
    assert!(h.query_by_label_contains("optical axis").is_some(), "a visible message says why");

    // Saving to a typed path (no file dialog needed), then a broken plan file typed into the same field.
    let dir = tempfile::tempdir().expect("tmp");
    let saved = dir.path().join("saved.json");
    h.get_by_label("File path").focus();
    h.step();
    h.get_by_label("File path").type_text(&saved.display().to_string());
    h.step();
    h.get_by_label("Save to File path").click();
    h.step();
    let text = std::fs::read_to_string(&saved).expect("the plan was written");
    assert_eq!(keratoplan_core::plan::parse_plan("saved.json", &text).expect("valid plan file"), plan_before);
    assert!(!h.state().planner.slots[PlanId::A].doc.is_dirty());
    let bad = dir.path().join("broken.json");
    std::fs::write(&bad, "{\"version\": 1, \"incisions\": [ {\"type\": \"radial\", \"count\": 4,, } ]}\n")
        .expect("write");
    h.get_by_label("File path").focus();
    h.step();
    h.key_press_modifiers(Modifiers::COMMAND, Key::A);
    h.step();
    h.get_by_label("File path").type_text(&bad.display().to_string());
    h.step();
    let typed = h.get_by_label("File path").value();
    assert_eq!(typed.as_deref(), Some(bad.display().to_string().as_str()), "the path was typed");
    h.get_by_label("Load path").click();
    h.step();
    settle(&mut h, "after the broken file");
    assert_eq!(h.state().planner.slots[PlanId::A].doc.plan, plan_before);
    assert_eq!(central(&h, PlanId::A), before);
    let messages: Vec<String> = h.state().planner.messages.iter().map(|m| m.text.clone()).collect();
    assert!(h.query_by_label_contains("broken.json").is_some(), "the message names the file: {messages:?}");
    assert!(h.query_by_label_contains("line 1").is_some(), "and the line");

    // Unsaved changes are not dropped without asking.
    h.get_by_label("RK 8").click();
    h.step();
    assert!(h.state().planner.slots[PlanId::A].doc.is_dirty());
    let edited = h.state().planner.slots[PlanId::A].doc.plan.clone();
    h.get_by_label("New").click();
    h.step();
    h.step();
    h.get_by_label("Unsaved changes");
    h.get_by_label("Cancel").click();
    h.step();
    assert_eq!(h.state().planner.slots[PlanId::A].doc.plan, edited, "cancel keeps the plan");
    h.get_by_label("New").click();
    h.step();
    h.step();
    h.get_by_label("Discard").click();
    h.step();
    assert!(h.state().planner.slots[PlanId::A].doc.plan.incisions.is_empty(), "discard starts a new plan");
    settle(&mut h, "after New");

    // Save for plan B, which has no file yet, where no file dialog can open (no xdg-desktop-portal here): the
    // plan stays, and a message says how to save it without a dialog.
    h.get_by_label("B").click();
    h.step();
    h.get_by_label("RK 8").click();
    h.step();
    let edited = h.state().planner.slots[PlanId::B].doc.plan.clone();
    assert!(h.state().planner.slots[PlanId::B].doc.is_dirty() && h.state().planner.slots[PlanId::B].doc.path.is_none());
    h.get_by_label("New").click();
    h.step();
    h.step();
    // The prompt's Save, not the plan panel's: the modal is drawn last.
    h.get_all_by_label("Save").last().expect("the prompt's Save").click();
    // The dialog runs on a thread of its own: the window goes on drawing until its answer comes.
    let start = Instant::now();
    while h.query_by_label_contains("Save plan B: no file chosen").is_none() {
        h.step();
        assert!(start.elapsed() < Duration::from_secs(30), "no answer from the file dialog's thread");
        std::thread::sleep(Duration::from_millis(5));
    }
    assert_eq!(h.state().planner.slots[PlanId::B].doc.plan, edited, "an unsaved plan is not replaced");
}

#[test]
fn in_the_3d_view_a_click_on_a_drawn_cut_selects_it() {
    let mut h = harness();
    settle(&mut h, "start-up");
    // The seed's cornea moves a fifth as much as the default's: exaggerated as the user would for it.
    h.state_mut().view.displacement_scale = 20.0;
    h.get_by_label("3D").click();
    for _ in 0..3 {
        h.step();
    }
    // RK 4's cut at 0 deg, 3 mm out (across the view, so that the lift moves it off itself on screen),
    // where the GPU draws it: on the displaced surface, exaggerated x20.
    let p = [3.0, 0.0];
    let (drawn, reference) = {
        let app = h.state_mut();
        let rect = app.panel_rects[PlanId::A].expect("panel drawn");
        let scene = app.gpu.as_mut().expect("wgpu").scene(&app.planner, PlanId::A, &app.view).expect("a scene");
        assert!(scene.displacement_scale > 1.0);
        let proj = Projection::new(&app.view.camera, rect.width(), rect.height());
        let q = proj.to_pixel(scene.displaced_point(&app.planner.eye.anterior, p[0], p[1])).expect("in front");
        (rect.min + Vec2::new(q[0], q[1]), panel_point(rect, &app.view, &app.planner.eye, p).expect("in front"))
    };
    // The exaggerated inflation moves the cut on screen: a pick on the reference surface would miss it.
    assert!(drawn.distance(reference) > 8.0, "drawn {drawn:?}, reference {reference:?}");
    h.hover_at(drawn);
    h.step();
    h.drag_at(drawn);
    h.step();
    h.drop_at(drawn);
    h.step();
    h.step();
    assert_eq!(h.state().planner.slots[PlanId::A].selected, Some(0), "the click on the drawn cut selects RK 4");
    // Clicking where the reference surface would put that point selects nothing there.
    h.hover_at(reference);
    h.step();
    h.drag_at(reference);
    h.step();
    h.drop_at(reference);
    h.step();
    h.step();
    assert_eq!(h.state().planner.slots[PlanId::A].selected, None, "the reference point's pixel is off the drawn cut");
}

/// With the radial tool, drag a cut on the 45 deg meridian from the optical zone out to 10 mm and hold the
/// button until plan A shows the draft's result.
fn drag_a_radial_cut_until_its_draft_shows(h: &mut Harness<'static, PlannerApp>) {
    h.get_by_label(&tool_label(keratoplan::app::tools::Tool::Radial)).click();
    h.step();
    drag(h, polar(1.52, 45.0), polar(5.0, 45.0));
    let draft = h.state().planner.slots[PlanId::A].draft.clone().expect("a draft while dragging");
    wait_for_draft(h, &draft);
    h.step();
    h.step();
}

/// The planner opens on the default eye's calibrated finite-strain cornea from its stress-free shape, and
/// a dragged cut's map is the drag preview (the patient's reference carried onto the draft's mesh, not
/// recovered again): the results panel says so and never calls it up to date, the planner is not settled
/// on it; the release brings the final result.
#[test]
fn the_default_calibrated_cornea_labels_a_dragged_cut_s_preview_until_the_release_is_solved() {
    use keratoplan::app::state::Freshness;
    use keratoplan_core::study::Response;
    let mut h = harness_with(|options| options.eye = EyeSettings::default());
    settle(&mut h, "the default eye");
    let from = h.state().planner.slots[PlanId::A].outcome().expect("shown").computed_from.clone();
    assert_eq!(from.material, keratoplan_core::tissue::Material::default_for("demiray").expect("a law"));
    assert_eq!(from.reference, keratoplan_core::tissue::Reference::StressFree);
    h.get_by_label_contains("demiray at finite strain");
    let response = |h: &Harness<'static, PlannerApp>| {
        h.state().planner.slots[PlanId::A].outcome().expect("shown").computed_from.response
    };
    assert_eq!(response(&h), Response::Final);
    assert!(h.query_by_label("up to date").is_some());
    drag_a_radial_cut_until_its_draft_shows(&mut h);
    assert_eq!(response(&h), Response::DragPreview);
    assert_eq!(h.state().planner.freshness(PlanId::A), Freshness::DragPreview);
    assert!(h.query_by_label_contains("drag preview of the cut being drawn").is_some(), "results panel");
    assert!(h.query_by_label("up to date").is_none(), "the preview is not called up to date");
    assert!(!h.state().planner.settled(), "a preview is not a settled result");
    drop_at(&mut h, polar(5.0, 45.0));
    settle(&mut h, "after the drag");
    assert_eq!(response(&h), Response::Final);
    assert_eq!(h.state().planner.freshness(PlanId::A), Freshness::Current);
    assert!(h.query_by_label_contains("drag preview").is_none());
    assert!(h.query_by_label("up to date").is_some());
}

/// While a cut is drawn, the result shown is the draft's preview-mesh solve: on a standard-mesh planner the
/// results panel and the map say so, and "up to date" returns once the released plan is solved on the
/// standard mesh.
#[test]
fn a_drawn_cut_s_preview_is_not_called_up_to_date() {
    let mut h = harness_with(|options| options.resolution = Resolution::Standard);
    settle(&mut h, "start-up");
    assert!(h.query_by_label("up to date").is_some());
    drag_a_radial_cut_until_its_draft_shows(&mut h);
    let shown = h.state().planner.slots[PlanId::A].outcome().expect("shown").computed_from.resolution;
    assert_eq!(shown, Resolution::Preview);
    assert!(h.query_by_label_contains("preview mesh of the cut being drawn").is_some(), "results panel");
    assert!(h.query_by_label("up to date").is_none(), "the preview is not called up to date");
    drop_at(&mut h, polar(5.0, 45.0));
    settle(&mut h, "after the drag");
    assert_eq!(
        h.state().planner.slots[PlanId::A].outcome().expect("shown").computed_from.resolution,
        Resolution::Standard
    );
    assert!(h.query_by_label_contains("preview mesh of the cut being drawn").is_none());
    assert!(h.query_by_label("up to date").is_some());
    // Without --drag-report the drag left no diagnostics behind: no liveness measured, nothing reported.
    assert!(h.state().planner.slots[PlanId::A].drag_live.is_none());
    assert!(h.state().diagnostics.drag_report_lines().is_empty());
}

#[test]
fn the_intact_cornea_s_numbers_say_when_they_are_for_the_previous_patient_settings() {
    let mut h = harness();
    settle(&mut h, "start-up");
    let stale = "updating: these are for the previous patient settings";
    assert!(h.query_by_label_contains(stale).is_none(), "a settled result is the current eye's");
    let before = h.state().planner.active_slot().outcome().expect("solved").intact.sim_k.k1_d;
    let mut settings = h.state().planner.settings.clone();
    settings.iop_mmhg = 30.0;
    assert!(h.state_mut().planner.set_eye(settings));
    // The first frame after the change still shows the 15 mmHg result (a preview takes 100 ms or more).
    h.get_by_label("Patient").click();
    h.step();
    h.get_by_label_contains(stale);
    h.get_by_label_contains("updating: shows the previous patient settings");
    h.get_by_label_contains("IOP 15 mmHg");
    settle(&mut h, "IOP 30 mmHg");
    assert!(h.query_by_label_contains(stale).is_none(), "the new result is the current eye's");
    h.get_by_label_contains("IOP 30 mmHg");
    let after = h.state().planner.active_slot().outcome().expect("solved").intact.sim_k.k1_d;
    assert!(after < before - 0.1, "twice the pressure flattens the intact cornea: {before} -> {after} D");
}

#[test]
fn a_patient_file_s_material_and_iop_are_kept_as_the_file_gives_them() {
    // Values inside the patient file's ranges but outside the panel's old ones (E 0.1-50 MPa, nu 0-0.49,
    // IOP 5-60 mmHg): the planner refused nu 0.495, and the panel's fields clamped E and IOP and re-solved.
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("stiff.json");
    let text = r#"{"version": 1, "name": "stiff", "material": {"model": "linear", "young_mpa": 80, "poisson": 0.495}, "iop_mmhg": 70}"#;
    std::fs::write(&path, text).expect("written");
    let mut h = harness();
    settle(&mut h, "start-up");
    let mut settings = h.state().planner.settings.clone();
    settings.patient_file = Some(path);
    assert!(h.state_mut().planner.set_eye(settings), "the planner takes the file's values");
    settle(&mut h, "the stiff patient");
    let app = h.state();
    let s = &app.planner.settings;
    assert_eq!(
        (s.material, s.iop_mmhg),
        (keratoplan_core::cornea::Material::Linear { young_mpa: 80.0, poisson: 0.495 }, 70.0),
        "the panel kept the file's values"
    );
    assert_eq!(
        app.planner.eye.material,
        keratoplan_core::cornea::Material::Linear { young_mpa: 80.0, poisson: 0.495 },
        "the eye solved is the file's"
    );
    assert_eq!(app.planner.eye.iop_mmhg, 70.0);
    h.get_by_label_contains("IOP 70 mmHg");
}

#[test]
fn selecting_an_incision_from_a_file_does_not_change_it() {
    // Each value lies outside its editor field's dragging range but is a valid cut: egui clamped a shown value
    // to the range and reported it as an edit, so selecting the incision rewrote the plan.
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("wide.json");
    let text = r#"{"version": 1, "name": "wide", "incisions": [
        {"type": "radial", "count": 24, "optical_zone_mm": 3.0, "outer_diameter_mm": 9.0, "axis_deg": -45, "depth_fraction": 0.9},
        {"type": "arcuate", "optical_zone_mm": 10.0, "arc_deg": 200, "axis_deg": 90, "depth_fraction": 0.5},
        {"type": "transverse", "length_mm": 2.0, "distance_mm": 3.5, "axis_deg": -10, "depth_fraction": 0.97}
    ]}"#;
    std::fs::write(&path, text).expect("written");
    let mut h = harness();
    settle(&mut h, "start-up");
    assert!(h.state_mut().planner.open_plan(PlanId::A, &path), "the plan is valid");
    settle(&mut h, "the wide plan");
    let opened = h.state().planner.slots[PlanId::A].doc.plan.clone();
    for i in 0..opened.incisions.len() {
        h.state_mut().planner.slots[PlanId::A].selected = Some(i);
        for _ in 0..3 {
            h.step();
        }
        h.get_by_label("Delete incision");
        let slot = &h.state().planner.slots[PlanId::A];
        assert_eq!(slot.doc.plan, opened, "showing incision {} in the editor changed the plan", i + 1);
        assert!(!slot.doc.is_dirty(), "showing incision {} made the plan unsaved", i + 1);
    }
}

#[test]
fn a_long_message_wraps_inside_the_window_with_its_dismiss_button() {
    let mut h = harness();
    settle(&mut h, "start-up");
    let long = format!("{} and the end of the message", "a long error naming a file, a field and a range; ".repeat(6));
    h.state_mut().planner.error(long.clone());
    h.step();
    h.step();
    let width = h.ctx.content_rect().width();
    let text = h.get_by_label(&long).rect();
    let button = h.get_by_label("dismiss").rect();
    assert!(text.right() <= width && button.right() <= width, "message {text:?}, button {button:?}, window {width}");
    assert!(text.height() > 2.0 * button.height() - 4.0, "the message wraps onto more lines: {text:?}");
    h.get_by_label("dismiss").click();
    h.step();
    h.step();
    assert!(h.query_by_label(&long).is_none(), "dismissed");
}

#[test]
fn undo_and_redo_keys_in_a_text_field_leave_the_plan_alone() {
    let mut h = harness();
    settle(&mut h, "start-up");
    let original = h.state().planner.slots[PlanId::A].doc.plan.clone();
    let mut more = original.clone();
    more.incisions.push(Preset::Arcs60.plan().incisions[0].clone());
    assert!(h.state_mut().planner.edit(more, None));
    h.state_mut().planner.undo();
    h.step();
    assert!(h.state().planner.slots[PlanId::A].doc.can_redo());
    h.get_by_label("File path").focus();
    h.step();
    for (modifiers, key) in
        [(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z), (Modifiers::COMMAND, Key::Y), (Modifiers::COMMAND, Key::Z)]
    {
        h.key_press_modifiers(modifiers, key);
        h.step();
        assert_eq!(
            h.state().planner.slots[PlanId::A].doc.plan,
            original,
            "{modifiers:?} {key:?} in a text field edited the plan"
        );
    }
    assert!(h.state().planner.slots[PlanId::A].doc.can_redo(), "the redo is still there for outside the field");
}

/// Type `text` into the number field labelled `label` and press Enter.
fn type_into(h: &mut Harness<'static, PlannerApp>, label: &str, text: &str) {
    // Scrolling into view animates over a few frames; the click must land where the field ends up.
    h.get_by_label(label).scroll_to_me();
    for _ in 0..20 {
        h.step();
    }
    h.get_by_label(label).click();
    h.step();
    h.key_press_modifiers(Modifiers::COMMAND, Key::A);
    h.step();
    h.get_by_label(label).type_text(text);
    h.step();
    h.key_press(Key::Enter);
    h.step();
    h.step();
}

#[test]
fn a_number_typed_out_of_range_is_refused_by_name_not_clamped() {
    let mut h = harness();
    settle(&mut h, "start-up");
    // egui's field clamped a typed 150 mmHg to 80 and solved that without a word.
    h.get_by_label("Patient").click();
    h.step();
    type_into(&mut h, "IOP (mmHg)", "150");
    assert_eq!(h.state().planner.eye.iop_mmhg, 15.0, "the eye was kept");
    h.get_by_label_contains("IOP = 150 mmHg is outside 1..80 mmHg");
    // A number in range is taken when Enter is pressed, not digit by digit (typing 30 solved 3 mmHg first).
    let submitted = h.state().planner.eye_revision;
    type_into(&mut h, "IOP (mmHg)", "30");
    assert_eq!(h.state().planner.eye.iop_mmhg, 30.0);
    assert_eq!(h.state().planner.eye_revision, submitted + 1, "one new eye, not one per digit");
    settle(&mut h, "IOP 30");
    // An incision field: a typed count beyond the dragging range (16) but valid is taken as typed.
    h.state_mut().planner.slots[PlanId::A].selected = Some(0);
    h.get_by_label("Plan").click();
    h.step();
    type_into(&mut h, "count", "24");
    assert!(
        matches!(h.state().planner.slots[PlanId::A].doc.plan.incisions[0], Incision::Radial { count: 24, .. }),
        "{:?}; messages {:?}",
        h.state().planner.slots[PlanId::A].doc.plan.incisions[0],
        h.state().planner.messages.iter().map(|m| m.text.clone()).collect::<Vec<_>>()
    );
    // One the plan check refuses is refused by name, and the plan kept.
    let kept = h.state().planner.slots[PlanId::A].doc.plan.clone();
    type_into(&mut h, "optical zone (mm)", "14");
    assert_eq!(h.state().planner.slots[PlanId::A].doc.plan, kept);
    h.get_by_label_contains("incision 1 (radial): the cut would have zero or negative length");
    h.get_by_label_contains("The plan was left as it was");
}

fn planner(autosave: Option<keratoplan::app::document::Autosave>) -> keratoplan::app::state::Planner {
    keratoplan::app::state::Planner::new(
        Preset::Rk4.plan(),
        EyeSettings::seed_linear(),
        Resolution::Preview,
        autosave,
        || {},
    )
    .expect("worker threads start")
}

/// Poll until the files being read for the next eye are read (or refused).
fn read_eye(p: &mut keratoplan::app::state::Planner) {
    let start = Instant::now();
    while p.reading().is_some() {
        p.poll();
        assert!(start.elapsed() < Duration::from_secs(60), "reading {:?} did not finish", p.reading());
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_patient_file_is_read_once_so_moving_it_away_does_not_block_an_iop_change() {
    // The eye was rebuilt from its files on every change of E, nu, IOP or limbus: with the file gone, an IOP
    // change was refused ("cannot read ..."), and a file edited on disk changed the cornea unasked.
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("patient.json");
    let file =
        |r: f64| format!(r#"{{"version": 1, "name": "p", {SEED}, "anterior": {{"type": "conic", "radius_mm": {r}}}}}"#);
    std::fs::write(&path, file(7.5)).expect("written");
    let mut p = planner(None);
    let mut s = p.settings.clone();
    s.patient_file = Some(path.clone());
    assert!(p.set_eye(s), "the patient loads");
    read_eye(&mut p);
    let cornea = p.eye.anterior.clone();
    std::fs::write(&path, file(8.2)).expect("edited on disk");
    let mut s = p.settings.clone();
    s.iop_mmhg = 20.0;
    assert!(p.set_eye(s), "an IOP change with the file edited on disk");
    std::fs::remove_file(&path).expect("removed");
    let mut s = p.settings.clone();
    assert!(s.material.set("young_mpa", 2.0));
    assert!(p.set_eye(s), "an E change with the file gone: {:?}", p.messages.last().map(|m| &m.text));
    assert_eq!(
        (p.eye.iop_mmhg, p.eye.material),
        (20.0, keratoplan_core::cornea::Material::Linear { young_mpa: 2.0, poisson: 0.45 })
    );
    assert_eq!(format!("{:?}", p.eye.anterior), format!("{cornea:?}"), "the cornea is the one first read");
    assert!(p.messages.iter().all(|m| !m.error), "no errors: {:?}", p.messages);
    // Loading the file again (the panel's Load buttons) reads it anew, and takes its values again.
    std::fs::write(&path, file(8.2)).expect("written again");
    assert!(p.reload_eye(p.settings.clone()), "reloads");
    read_eye(&mut p);
    assert_ne!(format!("{:?}", p.eye.anterior), format!("{cornea:?}"), "the edited file's cornea");
    assert_eq!(p.eye.material, keratoplan_core::cornea::Material::Linear { young_mpa: 3.0, poisson: 0.45 });
}

/// A planner autosaving into `dir`, on the patient file `json` written there (read to the end).
fn autosaving_planner_on(
    dir: &tempfile::TempDir,
    json: &str,
) -> (keratoplan::app::state::Planner, keratoplan::app::document::Autosave) {
    let path = dir.path().join("patient.json");
    std::fs::write(&path, json).expect("written");
    let autosave = keratoplan::app::document::Autosave { path: dir.path().join("autosave.json") };
    let mut first = planner(Some(autosave.clone()));
    let mut s = first.settings.clone();
    s.patient_file = Some(path);
    assert!(first.set_eye(s));
    read_eye(&mut first);
    (first, autosave)
}

#[test]
fn a_restored_session_keeps_its_edited_iop_over_its_patient_file_s() {
    // Restoring took the patient file's material and IOP, so an IOP the user had typed was lost.
    let dir = tempfile::tempdir().expect("temporary directory");
    let (mut first, autosave) = autosaving_planner_on(
        &dir,
        &format!(r#"{{"version": 1, "name": "restored-patient", {SEED}, "iop_mmhg": 15}}"#),
    );
    let mut s = first.settings.clone();
    s.iop_mmhg = 30.0;
    assert!(s.material.set("young_mpa", 1.5));
    assert!(first.set_eye(s));
    // The first run "crashes": its autosave stays.
    drop(first);
    let mut second = planner(Some(autosave));
    assert!(second.recovered.is_some(), "the crashed session is offered");
    second.restore_recovered();
    read_eye(&mut second);
    assert_eq!(
        (second.settings.iop_mmhg, second.settings.material.parameters()[0]),
        (30.0, ("young_mpa", 1.5)),
        "{:?}",
        second.messages
    );
    assert_eq!(second.eye.iop_mmhg, 30.0);
    assert!(second.eye.name.contains("restored-patient"), "the patient's eye: {}", second.eye.name);
}

#[test]
fn an_edited_preset_is_no_longer_called_by_the_preset_s_name() {
    // "RK 4 incisions, 3 mm optical zone" stayed on the viewport, the exports and the computed-from lines of
    // a plan edited to 5 radials; the empty preset stayed "empty plan" with cuts drawn into it.
    let mut p = planner(None);
    let mut plan = Preset::Rk4.plan();
    let Incision::Radial { count, .. } = &mut plan.incisions[0] else { panic!("RK 4 is radial") };
    *count = 5;
    assert!(p.edit(plan, Some("count")));
    assert_eq!(p.active_slot().doc.plan.name, "RK 4 incisions, 3 mm optical zone (edited)");
    let mut more = p.active_slot().doc.plan.clone();
    more.incisions.push(Preset::Arcs45.plan().incisions[0].clone());
    assert!(p.edit(more, None));
    assert_eq!(p.active_slot().doc.plan.name, "RK 4 incisions, 3 mm optical zone (edited)", "marked once");
    p.undo();
    p.undo();
    assert_eq!(p.active_slot().doc.plan, Preset::Rk4.plan(), "undo gives the preset back, name and all");
    // A name typed in the same edit is the user's.
    let mut named = Preset::Rk8.plan();
    named.name = "Mrs K, left eye".into();
    assert!(p.edit(named, Some("name")));
    assert_eq!(p.active_slot().doc.plan.name, "Mrs K, left eye");
    // Cuts drawn into the empty preset, while drawing (the draft) and once drawn.
    assert!(p.edit(Preset::Empty.plan(), None));
    let mut drawn = Preset::Empty.plan();
    drawn.incisions = Preset::TCuts.plan().incisions;
    p.set_draft(drawn).expect("valid cut");
    assert_eq!(p.active_slot().plan().name, "untitled", "the draft");
    p.commit_draft();
    assert_eq!(p.active_slot().doc.plan.name, "untitled");
}

#[test]
fn files_are_read_off_the_ui_thread_and_the_eye_on_screen_stays_until_they_are() {
    // A 1440-meridian topography took 0.8 s to read on the UI thread, the window frozen meanwhile.
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("soft.json");
    std::fs::write(
        &path,
        r#"{"version": 1, "name": "soft", "material": {"model": "linear", "young_mpa": 1.0}, "iop_mmhg": 18}"#,
    )
    .expect("written");
    let mut p = planner(None);
    let (eye, revision) = (p.eye.clone(), p.eye_revision);
    let mut s = p.settings.clone();
    s.patient_file = Some(path.clone());
    assert!(p.set_eye(s.clone()), "the read is started");
    let what = p.reading().expect("being read");
    assert!(what.contains("soft.json"), "{what}");
    assert!(!p.settled(), "a planner reading an eye has not settled");
    assert_eq!((p.eye.name.as_str(), p.eye_revision), (eye.name.as_str(), revision), "the eye on screen stays");
    // An edit made meanwhile applies to the eye on screen at once, and stands over the file's value.
    let mut edit = p.settings.clone();
    edit.iop_mmhg = 25.0;
    assert!(p.set_eye(edit));
    assert_eq!(p.eye.iop_mmhg, 25.0);
    assert!(p.reading().is_some(), "the edit does not stop the read");
    read_eye(&mut p);
    assert!(p.eye.name.contains("soft"), "{}", p.eye.name);
    assert_eq!(
        (p.settings.material.parameters()[0], p.settings.iop_mmhg),
        (("young_mpa", 1.0), 25.0),
        "the file's E, the later IOP"
    );
    // Cancelled: the eye stays, and the finished read is not installed later.
    let other = dir.path().join("other.json");
    std::fs::write(&other, format!(r#"{{"version": 1, "name": "other", {SEED}}}"#)).expect("written");
    let mut s = p.settings.clone();
    s.patient_file = Some(other);
    assert!(p.set_eye(s));
    p.cancel_reading();
    assert!(p.reading().is_none());
    std::thread::sleep(Duration::from_millis(200));
    p.poll();
    assert!(p.eye.name.contains("soft"), "still the soft patient: {}", p.eye.name);
    // A broken file: refused by name once read, the eye as it was.
    let broken = dir.path().join("broken.json");
    std::fs::write(&broken, "{ not json").expect("written");
    let mut s = p.settings.clone();
    s.patient_file = Some(broken);
    assert!(p.set_eye(s), "the read is started");
    read_eye(&mut p);
    let last = p.messages.last().expect("a message");
    assert!(last.error && last.text.contains("broken.json") && last.text.contains("left as it was"), "{}", last.text);
    assert!(p.eye.name.contains("soft"), "{}", p.eye.name);
    assert_eq!(p.settings.patient_file.as_deref(), Some(path.as_path()), "the panel shows the eye on screen");
}

#[test]
fn the_window_goes_on_while_a_file_dialog_is_open_and_then_takes_its_answer() {
    // The dialog ran on the UI thread: the window stopped drawing (and answering the desktop) until it closed.
    let dir = tempfile::tempdir().expect("temporary directory");
    let file = dir.path().join("rk8.json");
    keratoplan::app::document::PlanDocument::new(Preset::Rk8.plan()).save_as(&file).expect("written");
    let (answer, answers) = std::sync::mpsc::channel::<Option<std::path::PathBuf>>();
    let answers = std::sync::Mutex::new(answers);
    let asked = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
    let log = std::sync::Arc::clone(&asked);
    let mut h = harness_with(move |o| {
        o.file_dialog = std::sync::Arc::new(move |title: &str, extensions: &[&str], save: bool, _| {
            log.lock().expect("log").push(format!("{title} {extensions:?} save {save}"));
            // A user who takes a while; never longer than the test waits, should the window be the one waiting.
            answers.lock().expect("answers").recv_timeout(Duration::from_secs(20)).ok().flatten()
        });
    });
    settle(&mut h, "start-up");
    h.get_by_label("Open...").click();
    for _ in 0..5 {
        h.step();
    }
    h.get_by_label("file dialog open: Open plan");
    h.get_by_label("Open...").click();
    h.step();
    h.step();
    h.get_by_label_contains("the file dialog \"Open plan\" is still open");
    assert_eq!(h.state().planner.slots[PlanId::A].doc.plan, Preset::Rk4.plan(), "nothing changes before the answer");
    answer.send(Some(file)).expect("the dialog is waiting");
    let start = Instant::now();
    while h.state().planner.slots[PlanId::A].doc.plan != Preset::Rk8.plan() {
        h.step();
        assert!(start.elapsed() < Duration::from_secs(30), "the chosen plan was not opened");
        std::thread::sleep(Duration::from_millis(5));
    }
    h.step();
    assert!(h.query_by_label_contains("file dialog open:").is_none(), "the status line no longer says so");
    assert_eq!(*asked.lock().expect("log"), ["Open plan [\"json\"] save false"], "one dialog, for a plan file");
}

#[test]
fn a_plan_the_window_was_opened_with_is_saved_back_to_its_file() {
    // `gui --plan FILE` opened the plan without its file: Save asked for one, as for a new plan.
    let dir = tempfile::tempdir().expect("temporary directory");
    let file = dir.path().join("mine.json");
    keratoplan::app::document::PlanDocument::new(Preset::Arcs45.plan()).save_as(&file).expect("written");
    let path = file.clone();
    let mut h = harness_with(move |o| {
        o.plan = Preset::Arcs45.plan();
        o.plan_file = Some(path);
        // Any dialog is a failure here: the plan has its file.
        o.file_dialog =
            std::sync::Arc::new(|title: &str, _: &[&str], _: bool, _| panic!("a file dialog opened: {title}"));
    });
    settle(&mut h, "start-up");
    assert!(!h.state().planner.slots[PlanId::A].doc.is_dirty());
    h.get_by_label("RK 8").click();
    h.step();
    h.get_by_label("Save").click();
    h.step();
    let text = std::fs::read_to_string(&file).expect("still there");
    assert_eq!(
        keratoplan_core::plan::parse_plan("mine.json", &text).expect("a plan"),
        Preset::Rk8.plan(),
        "written back"
    );
    assert!(!h.state().planner.slots[PlanId::A].doc.is_dirty());
    assert!(
        h.state().planner.messages.iter().any(|m| m.text.contains("mine.json")),
        "{:?}",
        h.state().planner.messages
    );
}

/// The polyline tool drawn round and released on its start closes into a ring, which is solved.
#[test]
fn a_polyline_released_on_its_start_is_a_closed_ring() {
    let mut h = harness();
    settle(&mut h, "start-up");
    h.state_mut().planner.apply_preset(Preset::Empty);
    settle(&mut h, "the empty plan");
    h.get_by_label(&tool_label(keratoplan::app::tools::Tool::Polyline)).click();
    h.step();
    let corners = [[2.0, -1.5], [3.2, -1.5], [3.2, 1.5], [2.0, 1.5], [2.0, -1.5]];
    let start = screen(&h, PlanId::A, corners[0]);
    h.hover_at(start);
    h.step();
    h.drag_at(start);
    h.step();
    for w in corners.windows(2) {
        for s in 1..=8 {
            let t = s as f64 / 8.0;
            let p = [w[0][0] + t * (w[1][0] - w[0][0]), w[0][1] + t * (w[1][1] - w[0][1])];
            h.hover_at(screen(&h, PlanId::A, p));
            h.step();
        }
    }
    drop_at(&mut h, corners[0]);
    settle(&mut h, "the ring");
    let plan = h.state().planner.slots[PlanId::A].doc.plan.clone();
    let Some(Incision::Polyline { points_mm, .. }) = plan.incisions.first() else { panic!("{plan:?}") };
    assert_eq!(points_mm.first(), points_mm.last(), "closed on its start");
    assert!(plan.incisions[0].paths().expect("valid")[0].is_closed());
    let outcome = h.state().planner.slots[PlanId::A].outcome().expect("the ring is solved");
    assert_eq!(outcome.computed_from.plan, plan.describe());
}

mod newcomer;
mod study;

#[test]
fn the_limbus_choice_includes_the_sclera_and_a_patient_file_s_shell_is_kept() {
    use keratoplan_core::cornea::Material;
    let (_dir, mut h) = planner_on_patient(
        &format!(
            r#"{{"version": 1, "name": "shell", {SEED}, "boundary": "hinged", "sclera": {{"young_mpa": 20, "extent_deg": 100}}}}"#
        ),
        "the patient with a shell",
    );
    h.get_by_label("Patient").click();
    h.step();
    h.get_by_label("sclera").click();
    settle(&mut h, "on the sclera");
    let app = h.state();
    assert_eq!(app.planner.eye.boundary, keratoplan_core::cornea::Boundary::Sclera);
    let e = |m: Material| m.parameters()[0].1;
    assert_eq!((e(app.planner.eye.sclera.material), app.planner.eye.sclera.extent_deg), (20.0, 100.0));
    let outcome = app.planner.active_slot().outcome().expect("solved");
    assert!(outcome.computed_from.eye.contains("sclera R 12 mm"), "{}", outcome.computed_from.eye);
    assert!(outcome.fields.mesh.has_shell(), "the result was computed on the shell");
    // The result says what carried the cornea, and the Plan page's eye line names the boundary.
    h.get_by_label_contains("on the scleral shell");
    // The shell's fields show under the choice, and a change re-solves; an impossible shell is refused by
    // name and leaves the eye as it was.
    h.get_by_label("Sclera E (MPa)");
    assert_eq!(e(h.state().planner.settings.sclera.material), 20.0, "the panel shows the file's shell");
    let mut settings = h.state().planner.settings.clone();
    settings.sclera.material.set("young_mpa", 30.0);
    assert!(h.state_mut().planner.set_eye(settings.clone()));
    settle(&mut h, "a stiffer sclera");
    assert_eq!(e(h.state().planner.eye.sclera.material), 30.0);
    // Each shell region takes any model: a fibred limbus is kept, solved at finite strain and said so.
    h.get_by_label("Limbus material");
    settings.sclera.limbus_material = Material::published_hgo();
    assert!(h.state_mut().planner.set_eye(settings.clone()));
    settle(&mut h, "a fibred limbus");
    let outcome = h.state().planner.active_slot().outcome().expect("solved");
    assert!(outcome.computed_from.label().contains("at finite strain"), "{}", outcome.computed_from.label());
    assert!(outcome.computed_from.eye.contains("limbus hgo"), "{}", outcome.computed_from.eye);
    h.get_by_label("Limbus k1 (MPa)");
    settings.sclera.extent_deg = 40.0;
    assert!(!h.state_mut().planner.set_eye(settings), "an extent of 40 deg is refused");
    h.step();
    h.get_by_label_contains("sclera.extent_deg");
    assert_eq!(h.state().planner.eye.sclera.extent_deg, 100.0, "the eye stays as it was");
    h.get_by_label("Plan").click();
    h.step();
    h.get_by_label_contains("limbus sclera");
}

#[test]
fn a_finite_strain_material_and_the_stress_free_reference_are_kept_shown_and_solved() {
    use keratoplan_core::cornea::{Material, Reference};
    let (_dir, mut h) = planner_on_patient(
        // The published HGO set (`Material::published_hgo`) with dispersion: the calibrated default is softer and
        // slower to solve, and this test is about keeping and showing the law, not its constants.
        r#"{"version": 1, "name": "fibres", "material": {"model": "hgo", "c10_mpa": 0.08, "k1_mpa": 0.055, "k2": 750,
            "kappa": 0.1, "bulk_mpa": 5.5}, "reference": "stress-free"}"#,
        "the HGO patient",
    );
    let app = h.state();
    assert!(
        matches!(app.planner.settings.material, Material::Hgo { kappa, .. } if kappa == 0.1),
        "the panel kept the file's law"
    );
    assert_eq!(app.planner.settings.reference, Reference::StressFree);
    let outcome = app.planner.active_slot().outcome().expect("solved");
    assert!(matches!(outcome.computed_from.material, Material::Hgo { .. }), "solved with the file's law");
    assert!(matches!(outcome.computed_from.solver.incised, keratoplan_core::fem::Method::Newton { .. }));
    assert!(
        outcome.reference.max_surface_error_um < 1.0 && outcome.reference.iterations >= 2,
        "{:?}",
        outcome.reference
    );
    // The label says what it was computed from, and the Patient page shows the model's own fields.
    h.get_by_label_contains("hgo at finite strain");
    h.get_by_label("Patient").click();
    h.step();
    h.get_by_label("kappa (dispersion)");
    h.get_by_label("stress-free");
    // Switching the model takes its defaults and re-solves with it.
    let mut settings = h.state().planner.settings.clone();
    settings.material = Material::default_for("neo-hookean").expect("model");
    settings.reference = Reference::AsMeasured;
    assert!(h.state_mut().planner.set_eye(settings));
    settle(&mut h, "neo-Hookean");
    let app = h.state();
    assert_eq!(app.planner.eye.material, Material::default_for("neo-hookean").expect("model"));
    let outcome = app.planner.active_slot().outcome().expect("solved");
    assert_eq!(outcome.computed_from.reference, Reference::AsMeasured);
    assert!(matches!(outcome.computed_from.material, Material::NeoHookean { .. }));
}

#[test]
fn the_patient_s_age_is_read_shown_solved_and_restored() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let (mut first, autosave) = autosaving_planner_on(&dir, r#"{"version": 1, "name": "aged", "age_years": 70}"#);
    assert_eq!((first.settings.age_years, first.eye.age_years), (Some(70.0), Some(70.0)), "the file's age is taken");
    // An age out of range is refused by name and the eye stays.
    let mut s = first.settings.clone();
    s.age_years = Some(5.0);
    assert!(!first.set_eye(s));
    assert!(first.messages.iter().any(|m| m.text.contains("Age = 5 years")), "{:?}", first.messages);
    assert_eq!(first.eye.age_years, Some(70.0));
    let mut s = first.settings.clone();
    s.age_years = Some(80.0);
    assert!(first.set_eye(s));
    drop(first);
    let mut second = planner(Some(autosave));
    second.restore_recovered();
    read_eye(&mut second);
    assert_eq!((second.settings.age_years, second.eye.age_years), (Some(80.0), Some(80.0)), "{:?}", second.messages);
}

/// `keratoplan gui --patient F` opens the planner on a patient file: its values are taken, as when the
/// Patient page loads it.
#[test]
fn a_planner_opened_on_a_patient_file_takes_its_values() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("opened.json");
    std::fs::write(&path, format!(r#"{{"version": 1, "name": "opened", {SEED}, "iop_mmhg": 21}}"#)).expect("written");
    let settings = EyeSettings { patient_file: Some(path), ..EyeSettings::default() };
    let mut p = keratoplan::app::state::Planner::new(Preset::Rk4.plan(), settings, Resolution::Preview, None, || {})
        .expect("worker threads start");
    read_eye(&mut p);
    assert_eq!((p.eye.name.as_str(), p.settings.iop_mmhg), ("opened", 21.0));
    assert_eq!(p.eye.material, keratoplan_core::tissue::Material::SEED_LINEAR);
    assert!(p.messages.iter().all(|m| !m.error), "{:?}", p.messages);
}
