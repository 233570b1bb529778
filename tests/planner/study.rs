//! The planner's study tools: the Sweep window, Solve for on the selected incision, and Report...

use egui_kittest::kittest::Queryable;

use keratoplan_core::cornea::Eye;
use keratoplan_core::study::{SimulationOptions, simulate};

use super::*;

/// Step until `done` or `secs` pass.
fn until(h: &mut Harness<'static, PlannerApp>, secs: u64, what: &str, done: impl Fn(&PlannerApp) -> bool) {
    let start = Instant::now();
    while !done(h.state()) {
        h.step();
        assert!(start.elapsed() < Duration::from_secs(secs), "{what}: not done in {secs} s");
        std::thread::sleep(Duration::from_millis(10));
    }
    h.step();
}

#[test]
fn the_sweep_window_runs_the_plan_s_sweep_in_the_background_and_can_be_cancelled() {
    let mut h = harness();
    settle(&mut h, "start-up");
    h.get_by_label("Sweep...").click();
    h.step();
    h.step();
    {
        let app = h.state_mut();
        assert!(app.sweep.open);
        assert_eq!(app.sweep.param, "optical_zone_mm", "RK 4's first parameter");
        (app.sweep.from, app.sweep.to, app.sweep.step) = (2.5, 4.0, 0.5);
    }
    h.step();
    h.get_by_label("Run sweep").click();
    h.step();
    h.step();
    assert!(h.state().sweep.running(), "it runs on its own thread; the window goes on");
    h.get_by_label("Cancel sweep");
    until(&mut h, 120, "the sweep", |app| !app.sweep.running());
    let points = h.state().sweep.points();
    assert_eq!(points.iter().map(|p| p[0]).collect::<Vec<_>>(), [2.5, 3.0, 3.5, 4.0]);
    // Each point is the simulate of that case (the preview mesh).
    let mut plan = Preset::Rk4.plan();
    if let Incision::Radial { optical_zone_mm, .. } = &mut plan.incisions[0] {
        *optical_zone_mm = 3.5;
    }
    let o = simulate(&Eye::seed_linear(), &plan, &SimulationOptions::new(Resolution::Preview), None).expect("solves");
    assert_eq!(points[2][1], o.central_change_d);
    assert!(points.windows(2).all(|w| w[1][1] > w[0][1]), "a larger optical zone flattens less: {points:?}");
    h.get_by_label_contains("4 cases done, 0 failed");
    // A longer one, cancelled: it stops early and says after how many.
    h.state_mut().sweep.step = 0.05;
    h.get_by_label("Run sweep").click();
    h.step();
    h.step();
    h.get_by_label("Cancel sweep").click();
    h.step();
    assert!(!h.state().sweep.running());
    let done = h.state().sweep.rows.len();
    assert!(done < 31, "cancelled after {done} of 31 cases");
    h.get_by_label_contains("cancelled after");
}

#[test]
fn solve_for_finds_the_arc_for_a_target_cylinder_and_applies_it_as_an_undoable_edit() {
    let mut h = harness();
    settle(&mut h, "start-up");
    h.state_mut().planner.apply_preset(Preset::Arcs60);
    settle(&mut h, "the arcs");
    h.state_mut().planner.slots[PlanId::A].selected = Some(0);
    h.step();
    h.get_by_label("Solve for...").click();
    h.step();
    h.step();
    {
        let s = &mut h.state_mut().solve_for;
        assert!(s.open);
        assert_eq!((s.field.as_str(), s.output.name()), ("arc_deg", "induced_cylinder_d"), "an arc's field and output");
        (s.lo, s.hi, s.target) = (20.0, 90.0, 1.5);
    }
    h.step();
    h.get_by_label("Solve").click();
    h.step();
    until(&mut h, 120, "the fit", |app| !app.solve_for.running());
    let found = h.state().solve_for.answer.clone().expect("an answer").expect("the target is in reach");
    assert!((found.reached - 1.5).abs() <= 0.01, "{found:?}");
    assert!(found.value > 30.0 && found.value < 90.0, "{found:?}");
    h.get_by_label("Apply to the plan").click();
    settle(&mut h, "the applied arc");
    let plan = h.state().planner.slots[PlanId::A].doc.plan.clone();
    assert!(matches!(plan.incisions[0], Incision::Arcuate { arc_deg, .. } if arc_deg == found.value), "{plan:?}");
    assert!((h.state().planner.slots[PlanId::A].outcome().expect("solved").induced_cylinder_d - 1.5).abs() <= 0.01);
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.step();
    assert_eq!(h.state().planner.slots[PlanId::A].doc.plan, Preset::Arcs60.plan(), "one undo takes it back");
}

#[test]
fn report_writes_the_plans_on_screen_and_refuses_a_result_that_is_not_up_to_date() {
    let dir = tempfile::tempdir().expect("temporary directory");
    let out = dir.path().join("report.html");
    let answer = out.clone();
    let mut h = harness_with(move |o| {
        o.file_dialog = std::sync::Arc::new(move |_: &str, extensions: &[&str], save: bool, _| {
            assert_eq!((extensions, save), (&["html"][..], true));
            Some(answer.clone())
        });
    });
    settle(&mut h, "start-up");
    h.get_by_label("Compare A | B").click();
    settle(&mut h, "compare");
    h.get_by_label("Report...").click();
    until(&mut h, 30, "the report", |app| app.planner.messages.iter().any(|m| m.text.contains("Report written")));
    let html = std::fs::read_to_string(&out).expect("written");
    let (a, b) = (central(&h, PlanId::A), central(&h, PlanId::B));
    assert!(html.contains("RK 4 incisions, 3 mm optical zone compared with paired 60 deg arcs at 7 mm"), "both plans");
    for v in [a, b] {
        assert!(html.contains(&format!("<td>central_change_d</td><td>{}</td>", serde_json::Value::from(v))), "{v}");
    }
    // While plan A is being re-solved its result is not the plan's: no report.
    std::fs::remove_file(&out).expect("removed");
    h.state_mut().planner.apply_preset(Preset::Rk8);
    h.step();
    h.get_by_label("Report...").click();
    until(&mut h, 10, "the refusal", |app| app.planner.messages.iter().any(|m| m.text.contains("not up to date yet")));
    assert!(!out.exists(), "nothing written");
}
