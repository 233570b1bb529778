//! The planner's study tools, each on a thread of its own and cancellable: a one-parameter sweep of the plan
//! being edited, plotted as it comes in with the plan's own value marked; and Solve for, the inverse
//! planning of the selected incision (which value of one of its fields makes an output hit a target), whose
//! answer the user applies as an ordinary, undoable edit.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};

use eframe::egui::{self, Color32, RichText};
use egui_plot::{Line, Plot, Points, VLine};

use keratoplan_core::mesh::Resolution;
use keratoplan_core::study::fit::{Fit, FitError, FitSpec, fit};
use keratoplan_core::study::outputs::Output;
use keratoplan_core::study::params::{EyeField, PlanField, Target};
use keratoplan_core::study::sweep::{CaseRow, ParamSpec, Sweep, parse_range};

use super::state::{PlanId, Planner};

/// Outputs offered for plotting and solving (column names of a sweep's table).
/// The outputs the Sweep and Solve-for windows offer.
pub const OUTPUTS: [Output; 7] = [
    Output::CentralChange,
    Output::InducedCylinder,
    Output::KeratometricChangeHorizontal,
    Output::KeratometricChangeVertical,
    Output::CouplingRatio,
    Output::MaxDisplacement,
    Output::MaxPrincipalStress,
];

/// A sweep running on its thread: its rows arrive one by one.
struct SweepRun {
    cancel: Arc<AtomicBool>,
    rows: Receiver<CaseRow>,
    total: usize,
}

/// What a finished (or running) sweep was made of, for its plot's labels.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOf {
    pub param: String,
    pub plan: String,
    pub mesh: Resolution,
}

/// The Sweep window.
pub struct SweepPanel {
    pub open: bool,
    pub param: String,
    pub from: f64,
    pub to: f64,
    pub step: f64,
    pub output: Output,
    pub mesh: Resolution,
    run: Option<SweepRun>,
    /// The rows so far, in case order.
    pub rows: Vec<CaseRow>,
    pub of: Option<SweepOf>,
    pub message: Option<String>,
}

impl Default for SweepPanel {
    fn default() -> Self {
        Self {
            open: false,
            param: String::new(),
            from: 0.0,
            to: 0.0,
            step: 0.0,
            output: OUTPUTS[0],
            mesh: Resolution::Preview,
            run: None,
            rows: vec![],
            of: None,
            message: None,
        }
    }
}

impl SweepPanel {
    pub fn running(&self) -> bool {
        self.run.is_some()
    }

    /// Open on `planner`'s plan: a parameter it has, around its own value.
    pub fn open_for(&mut self, planner: &Planner) {
        self.open = true;
        let names = param_names(planner);
        if !names.contains(&self.param) {
            self.param = names.first().cloned().unwrap_or_default();
            self.around_current(planner);
        }
    }

    fn around_current(&mut self, planner: &Planner) {
        let Ok(target) = Target::parse(&self.param) else { return };
        let v = target.current(&planner.eye, &planner.active_slot().doc.plan).unwrap_or(1.0);
        let half = if v.abs() > 0.0 { 0.3 * v.abs() } else { 1.0 };
        (self.from, self.to, self.step) = (v - half, v + half, half / 3.0);
        if target.check(self.from).is_err() || target.check(self.to).is_err() {
            (self.from, self.to, self.step) = (v, v, 1.0);
        }
    }

    /// Start the sweep of the active plan.
    pub fn start(&mut self, planner: &Planner, repaint: egui::Context) {
        self.cancel();
        let values = match parse_range(&format!("{}:{}:{}", self.from, self.to, self.step)) {
            Ok(v) => v,
            Err(e) => {
                self.message = Some(e.to_string().replace("--range ", "range "));
                return;
            }
        };
        let plan = planner.active_slot().doc.plan.clone();
        let eye = (*planner.eye).clone();
        let params = vec![ParamSpec { name: self.param.clone(), values }];
        let sweep = match Sweep::new(&eye.name.clone(), eye, plan.clone(), self.mesh, params) {
            Ok(s) => s,
            Err(e) => {
                self.message = Some(e.to_string());
                return;
            }
        };
        let cases = sweep.cases(None);
        let (send, rows) = channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&cancel);
        let total = cases.len();
        let spawned = std::thread::Builder::new().name("sweep".into()).spawn(move || {
            // One case at a time: the plans' own workers share the two cores.
            sweep.run(&cases, 1, Some(&flag), &|row, _| {
                let _ = send.send(row.clone());
                repaint.request_repaint();
            });
        });
        match spawned {
            Ok(_) => {
                self.run = Some(SweepRun { cancel, rows, total });
                self.rows.clear();
                self.of = Some(SweepOf { param: self.param.clone(), plan: plan.name, mesh: self.mesh });
                self.message = None;
            }
            Err(e) => self.message = Some(format!("cannot start the sweep: {e}")),
        }
    }

    pub fn cancel(&mut self) {
        if let Some(run) = self.run.take() {
            run.cancel.store(true, Ordering::Relaxed);
            self.message = Some(format!("cancelled after {} of {} cases", self.rows.len(), run.total));
        }
    }

    /// Take the rows that arrived.
    pub fn poll(&mut self) {
        let Some(run) = &self.run else { return };
        loop {
            match run.rows.try_recv() {
                Ok(row) => {
                    self.rows.push(row);
                    self.rows.sort_by_key(|r| r.case);
                }
                Err(TryRecvError::Empty) => return,
                Err(TryRecvError::Disconnected) => break,
            }
        }
        let failed = self.rows.iter().filter(|r| r.outputs.is_err()).count();
        self.message = Some(format!("{} cases done, {failed} failed", self.rows.len()));
        self.run = None;
    }

    /// (parameter value, output) of the rows so far.
    pub fn points(&self) -> Vec<[f64; 2]> {
        self.rows
            .iter()
            .filter_map(|r| {
                let out = r.outputs.as_ref().ok()?.iter().find(|(k, _)| *k == self.output.name())?.1.as_f64()?;
                Some([*r.values.first()?, out])
            })
            .collect()
    }
}

/// The parameters the active plan's sweep can vary.
pub fn param_names(planner: &Planner) -> Vec<String> {
    let (eye, plan) = (&planner.eye, &planner.active_slot().doc.plan);
    let mut names: Vec<String> = PlanField::ALL
        .iter()
        .filter(|f| Target::Plan { field: **f, incision: None }.check_applies(eye, plan).is_ok())
        .map(|f| f.name().to_string())
        .collect();
    // The scleral shell's parameters where the eye has one.
    names.extend(
        EyeField::ALL
            .iter()
            .filter(|f| Target::Eye(**f).check_applies(eye, plan).is_ok())
            .map(|f| f.name().to_string()),
    );
    names
}

fn combo<T: Clone + PartialEq>(
    ui: &mut egui::Ui,
    id: &str,
    label: &str,
    value: &mut T,
    options: &[T],
    name: impl Fn(&T) -> String,
) -> bool {
    let before = value.clone();
    let l = ui.label(label);
    egui::ComboBox::from_id_salt(id)
        .selected_text(name(value))
        .show_ui(ui, |ui| {
            for o in options {
                ui.selectable_value(value, o.clone(), name(o));
            }
        })
        .response
        .labelled_by(l.id);
    *value != before
}

/// A labelled number in a form's grid, one row.
fn number_row(ui: &mut egui::Ui, label: &str, v: &mut f64, speed: f64) {
    let l = ui.label(label);
    ui.add(egui::DragValue::new(v).speed(speed).max_decimals(3)).labelled_by(l.id);
    ui.end_row();
}

fn mesh_choice(ui: &mut egui::Ui, mesh: &mut Resolution) {
    ui.horizontal(|ui| {
        ui.label("mesh");
        ui.radio_value(mesh, Resolution::Preview, "preview");
        ui.radio_value(mesh, Resolution::Standard, "standard");
    });
}

/// The Sweep window: parameter, range, output, Run / Cancel, progress and the plot.
pub fn sweep_window(ctx: &egui::Context, panel: &mut SweepPanel, planner: &Planner) {
    panel.poll();
    let mut open = panel.open;
    egui::Window::new("Sweep").open(&mut open).default_width(440.0).show(ctx, |ui| {
        let k = planner.active;
        ui.label(format!("Plan {}: {}", planner.slots[k].name, planner.slots[k].doc.plan.name));
        egui::Grid::new("sweep-form").num_columns(2).show(ui, |ui| {
            if combo(ui, "sweep-param", "parameter", &mut panel.param, &param_names(planner), String::clone) {
                panel.around_current(planner);
            }
            ui.end_row();
            for (label, v) in [("from", &mut panel.from), ("to", &mut panel.to), ("step", &mut panel.step)] {
                number_row(ui, label, v, 0.01);
            }
            combo(ui, "sweep-output", "output", &mut panel.output, &OUTPUTS, |o| o.name().to_string());
            ui.end_row();
        });
        mesh_choice(ui, &mut panel.mesh);
        ui.horizontal(|ui| {
            if panel.running() {
                if ui.button("Cancel sweep").clicked() {
                    panel.cancel();
                }
                if let Some(run) = &panel.run {
                    let f = panel.rows.len() as f32 / run.total.max(1) as f32;
                    ui.add(egui::ProgressBar::new(f).text(format!("{} of {} cases", panel.rows.len(), run.total)));
                }
            } else if ui.button("Run sweep").clicked() {
                panel.start(planner, ctx.clone());
            }
        });
        if let Some(m) = &panel.message {
            ui.add(egui::Label::new(RichText::new(m).color(Color32::from_rgb(200, 120, 0))).wrap());
        }
        for r in panel.rows.iter().filter(|r| r.outputs.is_err()) {
            if let Err(e) = &r.outputs {
                ui.add(egui::Label::new(format!("{} = {}: {e}", panel.param, r.values[0])).wrap());
            }
        }
        let points = panel.points();
        let current =
            Target::parse(&panel.param).ok().and_then(|t| t.current(&planner.eye, &planner.slots[k].doc.plan));
        let of = panel.of.clone();
        if let Some(of) = &of {
            ui.label(
                RichText::new(format!(
                    "{} against {} on {} ({} mesh)",
                    panel.output,
                    of.param,
                    of.plan,
                    format!("{:?}", of.mesh).to_lowercase()
                ))
                .small(),
            );
        }
        Plot::new("sweep-plot").height(220.0).x_axis_label(panel.param.clone()).y_axis_label(panel.output.name()).show(
            ui,
            |plot| {
                plot.line(Line::new(panel.output.name(), points.clone()).width(1.5));
                plot.points(Points::new("cases", points).radius(3.0));
                if let Some(v) = current {
                    plot.vline(VLine::new("the plan's value", v).color(Color32::from_rgb(220, 60, 60)));
                }
            },
        );
    });
    if !open {
        panel.cancel();
    }
    panel.open = open;
}

/// A fit running on its thread.
struct FitRun {
    cancel: Arc<AtomicBool>,
    answer: Receiver<Result<Fit, FitError>>,
    started: std::time::Instant,
}

/// The Solve for window of the selected incision.
pub struct SolveFor {
    pub open: bool,
    pub plan: PlanId,
    pub incision: usize,
    pub field: String,
    pub lo: f64,
    pub hi: f64,
    pub output: Output,
    pub target: f64,
    run: Option<FitRun>,
    pub answer: Option<Result<Fit, FitError>>,
}

impl Default for SolveFor {
    fn default() -> Self {
        Self {
            open: false,
            plan: PlanId::A,
            incision: 0,
            field: String::new(),
            lo: 0.0,
            hi: 0.0,
            output: Output::InducedCylinder,
            target: 1.0,
            run: None,
            answer: None,
        }
    }
}

/// The fields of incision `i` a fit can solve for.
fn incision_fields(planner: &Planner, k: PlanId, i: usize) -> Vec<String> {
    let plan = &planner.slots[k].doc.plan;
    PlanField::ALL
        .iter()
        .filter(|f| {
            **f != PlanField::Count
                && Target::Plan { field: **f, incision: Some(i) }.check_applies(&planner.eye, plan).is_ok()
        })
        .map(|f| f.name().to_string())
        .collect()
}

impl SolveFor {
    pub fn running(&self) -> bool {
        self.run.is_some()
    }

    /// Open on incision `i` of plan `k`: its first field, a range around its value, an output that suits it.
    pub fn open_for(&mut self, planner: &Planner, k: PlanId, i: usize) {
        self.cancel();
        let fields = incision_fields(planner, k, i);
        let inc = planner.slots[k].doc.plan.incisions.get(i);
        let astigmatic = inc.is_some_and(|inc| matches!(inc.kind_name(), "arcuate" | "transverse"));
        (self.open, self.plan, self.incision, self.answer) = (true, k, i, None);
        // The field a surgeon titrates: an arc's length, else the optical zone, else the first there is.
        let preferred = ["arc_deg", "length_mm", "optical_zone_mm"].iter().find_map(|p| fields.iter().find(|f| f == p));
        self.field = preferred.or(fields.first()).cloned().unwrap_or_default();
        self.output = if astigmatic { Output::InducedCylinder } else { Output::CentralChange };
        self.around_current(planner);
    }

    fn param(&self) -> String {
        format!("incisions[{}].{}", self.incision, self.field)
    }

    fn around_current(&mut self, planner: &Planner) {
        let Ok(t) = Target::parse(&self.param()) else { return };
        let v = t.current(&planner.eye, &planner.slots[self.plan].doc.plan).unwrap_or(1.0);
        (self.lo, self.hi) = (0.5 * v, 1.5 * v);
        if self.field == "depth_fraction" {
            (self.lo, self.hi) = (0.5, 0.95);
        }
        if self.field == "axis_deg" {
            (self.lo, self.hi) = (v - 45.0, v + 45.0);
        }
    }

    pub fn start(&mut self, planner: &Planner, repaint: egui::Context) {
        self.cancel();
        let param = match Target::parse(&self.param()) {
            Ok(p) => p,
            Err(message) => {
                self.answer = Some(Err(FitError { message: message.to_string(), evaluations: vec![] }));
                return;
            }
        };
        let spec = FitSpec {
            param,
            lo: self.lo,
            hi: self.hi,
            output: self.output,
            target: self.target,
            tolerance: 0.01,
            mesh: planner.resolution,
        };
        let (eye, plan) = ((*planner.eye).clone(), planner.slots[self.plan].doc.plan.clone());
        let (send, answer) = channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&cancel);
        let spawned = std::thread::Builder::new().name("solve for".into()).spawn(move || {
            let _ = send.send(fit(&eye, &plan, &spec, Some(&flag)));
            repaint.request_repaint();
        });
        match spawned {
            Ok(_) => {
                self.run = Some(FitRun { cancel, answer, started: std::time::Instant::now() });
                self.answer = None;
            }
            Err(e) => self.answer = Some(Err(FitError { message: format!("cannot start: {e}"), evaluations: vec![] })),
        }
    }

    pub fn cancel(&mut self) {
        if let Some(run) = self.run.take() {
            run.cancel.store(true, Ordering::Relaxed);
        }
    }

    pub fn poll(&mut self) {
        let Some(run) = &self.run else { return };
        match run.answer.try_recv() {
            Ok(a) => {
                self.answer = Some(a);
                self.run = None;
            }
            Err(TryRecvError::Empty) => {}
            Err(TryRecvError::Disconnected) => self.run = None,
        }
    }
}

/// The Solve for window; Apply edits the plan (one undoable step).
pub fn solve_for_window(ctx: &egui::Context, s: &mut SolveFor, planner: &mut Planner) {
    s.poll();
    let mut open = s.open;
    egui::Window::new("Solve for").open(&mut open).default_width(380.0).show(ctx, |ui| {
        let (k, i) = (s.plan, s.incision);
        let Some(inc) = planner.slots[k].doc.plan.incisions.get(i) else {
            ui.label("That incision is no longer in the plan.");
            return;
        };
        ui.label(format!("Plan {}, incision {} ({})", planner.slots[k].name, i + 1, inc.kind_name()));
        egui::Grid::new("fit-form").num_columns(2).show(ui, |ui| {
            if combo(ui, "fit-field", "field", &mut s.field, &incision_fields(planner, k, i), String::clone) {
                s.around_current(planner);
            }
            ui.end_row();
            for (label, v) in [("from", &mut s.lo), ("to", &mut s.hi)] {
                number_row(ui, label, v, 0.05);
            }
            combo(ui, "fit-output", "output", &mut s.output, &OUTPUTS, |o| o.name().to_string());
            ui.end_row();
            number_row(ui, "target", &mut s.target, 0.01);
        });
        ui.label(
            RichText::new(
                format!("brackets on the preview mesh, finishes on the {:?} mesh", planner.resolution).to_lowercase(),
            )
            .small(),
        );
        if let Some(run) = &s.run {
            let secs = run.started.elapsed().as_secs_f64();
            ui.horizontal(|ui| {
                ui.label(format!("solving... {secs:.0} s"));
                if ui.button("Cancel solve").clicked() {
                    s.cancel();
                }
            });
            ctx.request_repaint_after(std::time::Duration::from_millis(500));
        } else if ui.button("Solve").clicked() {
            s.start(planner, ctx.clone());
        }
        match &s.answer {
            Some(Ok(f)) => {
                ui.label(
                    RichText::new(format!(
                        "{} = {:.3} gives {} = {:.3} (target {}), {} solves",
                        s.field,
                        f.value,
                        f.output,
                        f.reached,
                        f.target,
                        f.evaluations.len()
                    ))
                    .strong(),
                );
                if ui.button("Apply to the plan").clicked() {
                    let mut plan = planner.slots[k].doc.plan.clone();
                    let mut eye = (*planner.eye).clone();
                    let applied = Target::parse(&f.param).and_then(|t| t.apply(&mut eye, &mut plan, f.value));
                    match applied {
                        Ok(()) => {
                            planner.active = k;
                            planner.edit(plan, Some(&format!("{i}.{}", s.field)));
                        }
                        Err(e) => planner.error(format!("Solve for: {e}")),
                    }
                }
            }
            Some(Err(e)) => {
                ui.add(egui::Label::new(RichText::new(&e.message).color(Color32::from_rgb(200, 60, 60))).wrap());
            }
            None => {}
        }
    });
    if !open {
        s.cancel();
    }
    s.open = open;
}
