//! The planner as a newcomer finds it: the tools on the viewport, the incision editor in sight without
//! scrolling, the value under the pointer, a layout that stays put, a hint on an empty plan, every key
//! listed, and a viewport in keeping with the theme.

use egui_kittest::kittest::Queryable;

use keratoplan::app::keys::{BINDINGS, MOUSE, key_text};
use keratoplan::app::tools::Tool;
use keratoplan_render::{Scene, View};

use super::*;

/// The status bar's reading of the value under the pointer ("refractive change ... at (x, y) mm, ...").
fn status_reading(h: &Harness<'static, PlannerApp>) -> String {
    // A label's text is its accesskit value.
    h.get_by_label_contains(" mm, r ").value().expect("the status line has text")
}

/// The numbers in `text`, signs kept ("A -0.76 D, B +0.26 D" gives -0.76, 0.26).
fn numbers_in(text: &str) -> Vec<f64> {
    text.split(|c: char| c.is_whitespace() || c == ',' || c == '(' || c == ')')
        .filter_map(|t| t.trim_start_matches('+').parse::<f64>().ok())
        .collect()
}

/// The colour scale's step of the map plan `k` shows (one bin of its legend).
fn scale_step(h: &Harness<'static, PlannerApp>, k: PlanId) -> f64 {
    let app = h.state();
    let outcome = app.planner.slots[k].outcome().expect("solved");
    let scene = Scene::new(outcome, &app.planner.eye.anterior, "step", View::Refraction, app.view.displacement_scale);
    let scale = Scene::scale_for(View::Refraction, &[&scene]);
    scale.edges[1] - scale.edges[0]
}

/// At 1024 x 768 and at 1280 x 800 the tool palette, the incision list and the selected incision's fields
/// lie inside the window, and the Radial tool picked from the palette (not by key) draws a cut.
#[test]
fn the_tools_and_the_incision_editor_are_in_sight_and_the_palette_draws_cuts() {
    for size in [Vec2::new(1024.0, 768.0), Vec2::new(1280.0, 800.0)] {
        let mut h = harness_sized(size, |_| {});
        settle(&mut h, "start-up");
        let window = h.ctx.content_rect();
        let inside = |what: &str, r: egui::Rect| {
            assert!(window.contains_rect(r), "{size:?}: {what} at {r:?} is outside the window {window:?}");
        };
        for t in Tool::ALL {
            inside(&format!("the {} tool", t.label()), h.get_by_label(&tool_label(t)).rect());
        }
        let palette = h.state().palette_rect.expect("the palette was drawn");
        inside("the palette", palette);
        let entry = h.get_by_label_contains("1. 4 radial OZ 3 mm");
        inside("the incision list", entry.rect());
        entry.click();
        h.step();
        h.step();
        assert_eq!(h.state().planner.slots[PlanId::A].selected, Some(0), "{size:?}: a click on the list selects");
        for field in ["count", "optical zone (mm)", "outer diameter (mm)", "axis (deg)", "depth", "Delete incision"] {
            inside(&format!("the selected incision's {field:?}"), h.get_by_label(field).rect());
        }
        h.get_by_label(&tool_label(Tool::Radial)).click();
        h.step();
        assert_eq!(h.state().planner.tool, Tool::Radial, "{size:?}: picked from the palette");
        drag(&mut h, polar(1.52, 45.0), polar(4.5, 45.0));
        drop_at(&mut h, polar(4.5, 45.0));
        settle(&mut h, "after the drag");
        let plan = &h.state().planner.slots[PlanId::A].doc.plan;
        assert_eq!(plan.incisions.len(), 2, "{size:?}: the drawn cut was added");
        assert!(matches!(plan.incisions[1], Incision::Radial { axis_deg: 45.0, .. }), "{:?}", plan.incisions[1]);
    }
}

/// The status bar reads the map under the pointer: the result's own refractive-change map there, within
/// one step of the colour scale; in compare mode both plans and their difference.
#[test]
fn the_value_under_the_pointer_is_the_map_s_value_there() {
    let mut h = harness();
    settle(&mut h, "start-up");
    let step = scale_step(&h, PlanId::A);
    for p in [polar(0.8, 30.0), polar(2.2, 10.0), polar(3.5, 135.0)] {
        h.hover_at(screen(&h, PlanId::A, p));
        h.step();
        h.step();
        let text = status_reading(&h);
        assert!(text.starts_with("refractive change "), "{text}");
        let shown = numbers_in(&text)[0];
        let map =
            h.state().planner.slots[PlanId::A].outcome().expect("solved").refractive_change_map.value_at(p[0], p[1]);
        let map = map.expect("the point is on the map");
        assert!((shown - map).abs() <= step, "at {p:?}: the status bar says {shown} D, the map {map} D (step {step})");
        assert!(text.contains(&format!("at ({:.2}, {:.2}) mm", p[0], p[1])), "{text} should name {p:?}");
    }
    h.get_by_label("Compare A | B").click();
    settle(&mut h, "compare");
    let p = polar(2.0, 80.0);
    h.hover_at(screen(&h, PlanId::A, p));
    h.step();
    h.step();
    let text = status_reading(&h);
    let n = numbers_in(&text);
    assert!(text.contains(" A ") && text.contains(", B ") && text.contains(", A - B "), "{text}");
    let (a, b, d) = (n[0], n[1], n[2]);
    assert!((a - b - d).abs() <= 0.0151, "A - B is the difference of the two readings: {text}");
    for (k, v) in [(PlanId::A, a), (PlanId::B, b)] {
        let map = h.state().planner.slots[k].outcome().expect("solved").refractive_change_map.value_at(p[0], p[1]);
        let step = scale_step(&h, k);
        assert!((v - map.expect("on the map")).abs() <= step, "{k:?}: {v} D against the map's {map:?} D");
    }
}

/// Growing the plan's name and the "computed from" line leaves the viewport where it was.
#[test]
fn longer_names_and_labels_leave_the_viewport_where_it_was() {
    let mut h = harness_sized(Vec2::new(1280.0, 800.0), |_| {});
    settle(&mut h, "start-up");
    let before = h.state().panel_rects[PlanId::A].expect("viewport drawn");
    let palette = h.state().palette_rect.expect("palette drawn");
    let mut plan = h.state().planner.slots[PlanId::A].doc.plan.clone();
    plan.name = format!("{} for the left eye of a patient whose plan needs a very long name", plan.name);
    assert!(h.state_mut().planner.edit(plan, Some("name")));
    // A patient whose name (and so the computed-from line of every result) is long.
    let dir = tempfile::tempdir().expect("temporary directory");
    let path = dir.path().join("long.json");
    let name = "a patient seen at the clinic with a name longer than any panel is wide, and more besides";
    std::fs::write(&path, format!(r#"{{"version": 1, "name": "{name}", {SEED}, "iop_mmhg": 16}}"#)).expect("written");
    let mut settings = h.state().planner.settings.clone();
    settings.patient_file = Some(path);
    assert!(h.state_mut().planner.set_eye(settings));
    settle(&mut h, "the long names");
    assert!(h.query_all_by_label_contains(name).next().is_some(), "the long name is on screen");
    for page in ["Patient", "Plan"] {
        h.get_by_label(page).click();
        for _ in 0..3 {
            h.step();
        }
        let after = h.state().panel_rects[PlanId::A].expect("viewport drawn");
        assert_eq!(after, before, "the {page} page moved the viewport");
        assert_eq!(h.state().palette_rect, Some(palette), "the {page} page moved the palette");
    }
}

/// An empty plan says what a drag does with the tool in hand, and the hint goes once there is a cut.
#[test]
fn an_empty_plan_shows_what_a_drag_does_with_the_tool_in_hand() {
    let mut h = harness();
    settle(&mut h, "start-up");
    assert_eq!(h.state().viewport_hint, None, "RK 4 needs no hint");
    h.get_by_label("Empty").click();
    settle(&mut h, "the empty plan");
    assert_eq!(h.state().viewport_hint, Some(Tool::Select.hint()));
    assert!(Tool::Select.hint().contains("press 2"), "the hint names the key");
    let with_hint = h.render().expect("renders");
    for t in [Tool::Radial, Tool::Polyline] {
        h.get_by_label(&tool_label(t)).click();
        h.step();
        assert_eq!(h.state().viewport_hint, Some(t.hint()), "the hint follows the tool in hand");
    }
    h.get_by_label(&tool_label(Tool::Radial)).click();
    h.step();
    drag(&mut h, polar(1.52, 0.0), polar(4.5, 0.0));
    drop_at(&mut h, polar(4.5, 0.0));
    settle(&mut h, "the first cut");
    assert_eq!(h.state().viewport_hint, None, "no hint once the plan has a cut");
    // The hint was drawn where it says: its dark backing across the top of the viewport is gone now.
    let without = h.render().expect("renders");
    let rect = h.state().panel_rects[PlanId::A].expect("viewport drawn");
    let band =
        egui::Rect::from_min_size(rect.min + Vec2::new(rect.width() * 0.3, 46.0), Vec2::new(rect.width() * 0.4, 16.0));
    let changed = changed_pixels(&with_hint, &without, band, h.ctx.pixels_per_point());
    assert!(changed > 500, "the hint's band should differ once it is gone: {changed} pixels changed");
}

/// Help > Shortcuts lists every key the window answers to (from the table its handler reads) and the mouse.
#[test]
fn help_lists_every_shortcut() {
    let mut h = harness();
    h.step();
    h.get_by_label("Help").click();
    h.step();
    h.step();
    h.get_by_label("Shortcuts").click();
    h.step();
    h.step();
    for b in &BINDINGS {
        let key = key_text(&h.ctx, b);
        assert!(h.query_all_by_label(&key).next().is_some(), "{key} is not listed");
        let what = b.action.describe();
        assert!(h.query_all_by_label(&what).next().is_some(), "{what:?} is not listed");
    }
    for (gesture, _) in MOUSE {
        h.get_by_label(gesture);
    }
    // And the tool keys it lists are the ones that work.
    h.key_press(Key::Num4);
    h.step();
    assert_eq!(h.state().planner.tool, Tool::Straight);
}

/// The viewport's background is a neutral dark grey on the dark theme and white on the light one, and the
/// plan's label over it is drawn in a colour that reads on each.
#[test]
fn the_viewport_background_follows_the_theme() {
    let mut h = harness();
    settle(&mut h, "start-up");
    let corner = |h: &mut Harness<'static, PlannerApp>| {
        let img = h.render().expect("renders");
        let rect = h.state().panel_rects[PlanId::A].expect("viewport drawn");
        let ppp = h.ctx.pixels_per_point();
        // Bottom-left corner: outside the cornea, away from the labels.
        let (x, y) = (((rect.min.x + 6.0) * ppp) as u32, ((rect.max.y - 6.0) * ppp) as u32);
        img.get_pixel(x, y).0
    };
    // (The harness fixes the dark theme; that the real window follows the system's is `gui_smoke`'s to show.)
    assert!(h.ctx.global_style().visuals.dark_mode, "the harness starts dark");
    let dark = corner(&mut h);
    assert!(dark[..3].iter().all(|&c| (40..=60).contains(&c)), "dark theme: a neutral dark grey, not {dark:?}");
    h.ctx.set_theme(egui::Theme::Light);
    for _ in 0..3 {
        h.step();
    }
    let light = corner(&mut h);
    assert!(light[..3].iter().all(|&c| c >= 245), "light theme: white, not {light:?}");
}
