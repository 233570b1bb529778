//! The input side of the window: patient, plan and incision editor (the results are `results`). Thin
//! immediate-mode code over `Planner`: every change goes through its methods.

use eframe::egui::{self, Color32, RichText};

use keratoplan_core::cornea::{
    Boundary, EXTENT_RANGE_DEG, IOP_MMHG_RANGE, LIMBUS_ZONE_RANGE_MM, Material, RADIUS_RANGE_MM, Reference,
    SchematicEye, ScleraShell, THICKNESS_RANGE_MM, material_range,
};
use keratoplan_core::mesh::Resolution;
use keratoplan_core::optics::at_axis;
use keratoplan_core::plan::{Depth, Incision, Preset};
use keratoplan_core::tissue::{AGE_RANGE_YEARS, REFERENCE_AGE_YEARS};

use super::state::{PlanId, Planner};
use super::viewport::incision_label;

/// What a panel asks the app to do that needs the window (file dialogs, prompts).
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    OpenPlan,
    SavePlan,
    SavePlanAs,
    NewPlan,
    LoadPatient,
    LoadTopography,
    LoadTypedPath(String),
    SaveTypedPath(String),
    /// Solve for a field of incision i of the active plan.
    SolveFor(usize),
    /// Write the report of the plan(s) shown.
    Report,
}

pub fn patient_panel(ui: &mut egui::Ui, planner: &mut Planner, requests: &mut Vec<Request>) {
    let mut s = planner.settings.clone();
    ui.add(egui::Label::new(RichText::new(&planner.eye.name).strong()).truncate());
    if let Some(p) = &s.patient_file {
        ui.add(egui::Label::new(format!("patient file: {}", p.display())).truncate());
    }
    if let Some(p) = &s.topography_file {
        ui.add(egui::Label::new(format!("topography: {}", p.display())).truncate());
    }
    if let Some(what) = planner.reading() {
        ui.horizontal_wrapped(|ui| {
            ui.spinner();
            ui.label(format!("reading {what}; the eye above stays until it is read"));
            if ui.button("Cancel reading").clicked() {
                planner.cancel_reading();
            }
        });
    }
    ui.horizontal(|ui| {
        let label = ui.label("Schematic eye");
        egui::ComboBox::from_id_salt("schematic")
            .selected_text(short_eye(s.schematic))
            .show_ui(ui, |ui| {
                for e in SchematicEye::ALL {
                    if ui.selectable_label(s.schematic == e && s.patient_file.is_none(), e.label()).clicked() {
                        s.schematic = e;
                        s.patient_file = None;
                        s.topography_file = None;
                    }
                }
            })
            .response
            .labelled_by(label.id);
    });
    ui.horizontal_wrapped(|ui| {
        if ui.button("Load patient...").clicked() {
            requests.push(Request::LoadPatient);
        }
        if ui.button("Load topography...").clicked() {
            requests.push(Request::LoadTopography);
        }
    });
    ui.separator();
    egui::Grid::new("material").num_columns(2).show(ui, |ui| {
        material_rows(ui, "Material", "", &mut s.material);
        let label = ui.label("IOP (mmHg)");
        number_field(ui, &mut s.iop_mmhg, IOP_MMHG_RANGE.0..=IOP_MMHG_RANGE.1, 0.1, 1, "").labelled_by(label.id);
        ui.end_row();
        let label = ui.label("Age (years)");
        ui.horizontal(|ui| {
            let mut given = s.age_years.is_some();
            ui.checkbox(&mut given, "")
                .on_hover_text(format!(
                    "the cornea stiffens with age (Knox Cartwright et al.); without an age the model takes the \
                     calibration's reference age, {REFERENCE_AGE_YEARS} years"
                ))
                .labelled_by(label.id);
            match (given, s.age_years) {
                (true, Some(mut age)) => {
                    number_field(ui, &mut age, AGE_RANGE_YEARS.0..=AGE_RANGE_YEARS.1, 1.0, 0, "").labelled_by(label.id);
                    s.age_years = Some(age);
                }
                (true, None) => s.age_years = Some(REFERENCE_AGE_YEARS),
                (false, _) => {
                    s.age_years = None;
                    ui.label(format!("reference age, {REFERENCE_AGE_YEARS}"));
                }
            }
        });
        ui.end_row();
        ui.label("Limbus");
        ui.horizontal(|ui| {
            ui.radio_value(&mut s.boundary, Boundary::Hinged, "hinged");
            ui.radio_value(&mut s.boundary, Boundary::Clamped, "clamped");
            ui.radio_value(&mut s.boundary, Boundary::Sclera, "sclera")
                .on_hover_text("the cornea continues into a scleral shell (the patient file's \"sclera\")");
        });
        ui.end_row();
        ui.label("Reference");
        ui.horizontal(|ui| {
            ui.radio_value(&mut s.reference, Reference::AsMeasured, "as measured")
                .on_hover_text("inflate from the measured cornea (already loaded by the IOP), as the seed does");
            ui.radio_value(&mut s.reference, Reference::StressFree, "stress-free")
                .on_hover_text("first recover the unloaded shape whose inflation meets the measured cornea");
        });
        ui.end_row();
    });
    if s.boundary == Boundary::Sclera {
        sclera_fields(ui, &mut s.sclera);
    }
    if s != planner.settings {
        planner.set_eye(s);
    }
    let mut res = planner.resolution;
    ui.horizontal(|ui| {
        ui.label("Mesh");
        for (r, name) in
            [(Resolution::Preview, "preview"), (Resolution::Standard, "standard"), (Resolution::Fine, "fine")]
        {
            ui.radio_value(&mut res, r, name);
        }
    });
    planner.set_resolution(res);
}

/// A material's rows in a two-column grid: the model (labelled `title`) and its fields (each label with
/// `prefix`), a change of model taking the new law's calibrated defaults (`Material::switched_to`).
fn material_rows(ui: &mut egui::Ui, title: &str, prefix: &str, material: &mut Material) {
    let label = ui.label(title);
    let mut model = material.model_name();
    egui::ComboBox::from_id_salt(format!("{title} model"))
        .selected_text(model)
        .show_ui(ui, |ui| {
            for m in Material::MODELS {
                ui.selectable_value(&mut model, m, m);
            }
        })
        .response
        .labelled_by(label.id);
    if model != material.model_name()
        && let Some(next) = material.switched_to(model)
    {
        *material = next;
    }
    ui.end_row();
    for (name, value) in material.parameters() {
        let (lo, hi) = material_range(name);
        let mut v = value;
        let label = ui.label(format!("{prefix}{}", Material::label(name)));
        let speed = if hi > 100.0 { 1.0 } else { 0.002 };
        number_field(ui, &mut v, lo..=hi, speed, 4, "").labelled_by(label.id);
        if v != value {
            material.set(name, v);
        }
        ui.end_row();
    }
}

/// The scleral shell's parameters, under the boundary choice while it is the sclera: its geometry, and
/// the sclera's and the limbal zone's materials, each any model the cornea takes.
fn sclera_fields(ui: &mut egui::Ui, sc: &mut ScleraShell) {
    egui::CollapsingHeader::new("Scleral shell").default_open(true).show(ui, |ui| {
        egui::Grid::new("sclera").num_columns(2).show(ui, |ui| {
            material_rows(ui, "Sclera material", "Sclera ", &mut sc.material);
            material_rows(ui, "Limbus material", "Limbus ", &mut sc.limbus_material);
            let t = THICKNESS_RANGE_MM.0..=THICKNESS_RANGE_MM.1;
            let rows: [(&str, &mut f64, std::ops::RangeInclusive<f64>, f64, usize); 5] = [
                ("Limbal zone (mm)", &mut sc.limbus_zone_mm, LIMBUS_ZONE_RANGE_MM.0..=LIMBUS_ZONE_RANGE_MM.1, 0.05, 2),
                ("Globe radius (mm)", &mut sc.radius_mm, RADIUS_RANGE_MM.0..=RADIUS_RANGE_MM.1, 0.05, 2),
                ("Thickness at limbus (mm)", &mut sc.thickness_limbus_mm, t.clone(), 0.01, 2),
                ("Thickness at equator (mm)", &mut sc.thickness_equator_mm, t, 0.01, 2),
                ("Extent (deg)", &mut sc.extent_deg, EXTENT_RANGE_DEG.0..=EXTENT_RANGE_DEG.1, 1.0, 0),
            ];
            for (name, value, range, speed, decimals) in rows {
                let label = ui.label(name);
                number_field(ui, value, range, speed, decimals, "").labelled_by(label.id);
                ui.end_row();
            }
        });
    });
}

fn short_eye(e: SchematicEye) -> &'static str {
    match e {
        SchematicEye::Default => "default",
        SchematicEye::Steep => "steep",
        SchematicEye::Flat => "flat",
        SchematicEye::WithTheRule => "with-the-rule",
        SchematicEye::Thin => "thin",
    }
}

/// The eye being planned on, in one line above the plan (its page is a tab away).
pub fn eye_line(ui: &mut egui::Ui, planner: &Planner) {
    let s = &planner.settings;
    let boundary = s.boundary.name();
    let text = format!(
        // The values as given (a patient file's 0.495 is not rounded to 0.50).
        "Eye: {}, {}, IOP {} mmHg, limbus {boundary}{}",
        planner.eye.name,
        match s.material {
            Material::Linear { young_mpa, poisson } => format!("E {young_mpa} MPa, nu {poisson}"),
            m => m.describe(),
        },
        s.iop_mmhg,
        s.age_years.map(|a| format!(", age {a}")).unwrap_or_default()
    );
    ui.add(egui::Label::new(RichText::new(text).small()).truncate());
}

/// The typed path: read a plan, patient or topography file, or save the plan to it (on either page).
pub fn file_path_row(ui: &mut egui::Ui, typed_path: &mut String, requests: &mut Vec<Request>) {
    ui.separator();
    ui.horizontal(|ui| {
        let label = ui.label("File path");
        // Its own id: where it sits changes with the page and with what the page shows above it, and the
        // field must keep its focus and text through that.
        let field = egui::TextEdit::singleline(typed_path)
            .id_salt("typed-path")
            .hint_text(".json plan/patient or .csv")
            .desired_width(150.0);
        ui.add(field).labelled_by(label.id);
    });
    ui.horizontal(|ui| {
        let path = typed_path.trim();
        if ui.add_enabled(!path.is_empty(), egui::Button::new("Load path")).clicked() {
            requests.push(Request::LoadTypedPath(path.to_string()));
        }
        if ui.add_enabled(!path.is_empty(), egui::Button::new("Save to File path")).clicked() {
            requests.push(Request::SaveTypedPath(path.to_string()));
        }
    });
}

/// Sim-K of the intact cornea at IOP, from the result shown; marked as updating while that result was
/// computed for other patient settings (the IOP, material or eye just changed), so an old number is never
/// shown as the current eye's.
pub fn intact_summary(ui: &mut egui::Ui, planner: &Planner) {
    ui.label(RichText::new("Intact cornea at IOP").strong());
    let slot = planner.active_slot();
    match slot.outcome() {
        Some(o) => {
            if slot.shown.as_ref().is_some_and(|p| p.tag != planner.eye_revision) {
                ui.label(
                    RichText::new("updating: these are for the previous patient settings")
                        .color(Color32::from_rgb(200, 90, 0)),
                );
            }
            let k = &o.intact.sim_k;
            ui.label(format!(
                "Sim-K {:.2} / {:.2} D{} (cyl {:.2} D)",
                k.k1_d,
                k.k2_d,
                at_axis(k.cylinder_d, k.steep_axis_deg),
                k.cylinder_d
            ));
            ui.label(format!(
                "central power {:.2} D, apex uz {:.2} um",
                o.intact.central_power_d,
                o.intact.apex_displacement_mm[2] * 1e3
            ));
            let from = &o.computed_from;
            let text = format!("computed from: {}; {} mesh", from.eye, format!("{:?}", from.resolution).to_lowercase());
            ui.add(egui::Label::new(RichText::new(text).small()).wrap());
        }
        None => {
            ui.label("solving...");
        }
    }
}

pub fn plan_panel(ui: &mut egui::Ui, planner: &mut Planner, requests: &mut Vec<Request>) {
    ui.horizontal(|ui| {
        ui.label("Editing");
        for k in PlanId::BOTH {
            let dirty = if planner.slots[k].doc.is_dirty() { " *" } else { "" };
            let name = format!("{}{dirty}", planner.slots[k].name);
            if ui.selectable_label(planner.active == k, name).clicked() {
                planner.active = k;
            }
        }
    });
    let k = planner.active;
    let mut name = planner.slots[k].doc.plan.name.clone();
    ui.horizontal(|ui| {
        let label = ui.label("Name");
        // As wide as the panel allows and no wider: a long name scrolls inside the field.
        let field = egui::TextEdit::singleline(&mut name).desired_width(ui.available_width());
        if ui.add(field).labelled_by(label.id).changed() {
            let mut plan = planner.slots[k].doc.plan.clone();
            plan.name = name.clone();
            planner.edit(plan, Some("name"));
        }
    });
    if let Some(p) = &planner.slots[k].doc.path {
        ui.add(egui::Label::new(RichText::new(p.display().to_string()).small()).truncate());
    }
    ui.horizontal_wrapped(|ui| {
        for (label, r) in [
            ("New", Request::NewPlan),
            ("Open...", Request::OpenPlan),
            ("Save", Request::SavePlan),
            ("Save as...", Request::SavePlanAs),
        ] {
            if ui.button(label).clicked() {
                requests.push(r);
            }
        }
        let undo = ui.add_enabled(planner.slots[k].doc.can_undo(), egui::Button::new("Undo"));
        if undo.clicked() {
            planner.undo();
        }
        let redo = ui.add_enabled(planner.slots[k].doc.can_redo(), egui::Button::new("Redo"));
        if redo.clicked() {
            planner.redo();
        }
    });
    ui.separator();
    ui.label(RichText::new(format!("Incisions ({})", planner.slots[k].doc.plan.incisions.len())).strong());
    let labels: Vec<String> =
        planner.slots[k].doc.plan.incisions.iter().enumerate().map(|(i, inc)| incision_label(i, inc)).collect();
    if labels.is_empty() {
        ui.label(RichText::new("none yet: draw one with a tool above the viewport, or add one below").weak());
    }
    // A long plan scrolls in its own list, so the selected incision's fields below stay in sight.
    egui::ScrollArea::vertical().id_salt("incision-list").max_height(150.0).show(ui, |ui| {
        for (i, label) in labels.iter().enumerate() {
            let selected = planner.slots[k].selected == Some(i);
            if ui.add(egui::Button::selectable(selected, label.as_str()).truncate()).clicked() {
                planner.slots[k].selected = if selected { None } else { Some(i) };
            }
        }
    });
    if let Some(i) = planner.slots[k].selected
        && let Some(inc) = planner.slots[k].doc.plan.incisions.get(i).cloned()
    {
        ui.separator();
        ui.label(RichText::new(format!("Incision {} ({})", i + 1, inc.kind_name())).strong());
        let mut edited = inc.clone();
        let field = incision_editor(ui, &mut edited);
        if edited != inc {
            let mut plan = planner.slots[k].doc.plan.clone();
            plan.incisions[i] = edited;
            planner.edit(plan, Some(&format!("{i}.{}", field.unwrap_or("value"))));
        }
        ui.horizontal(|ui| {
            if ui.button("Delete incision").clicked() {
                planner.delete_selected();
            }
            let solve = ui.button("Solve for...");
            if solve.on_hover_text("Find the value of one of its fields that gives a target output").clicked() {
                requests.push(Request::SolveFor(i));
            }
        });
    }
    ui.separator();
    ui.label("Add");
    ui.horizontal_wrapped(|ui| {
        let d = planner.new_depth;
        let oz = planner.snap.optical_zone_mm;
        if ui.button("+ Radial").clicked() {
            planner.add_incision(Incision::Radial {
                count: 1,
                optical_zone_mm: oz,
                outer_diameter_mm: Some(10.0),
                length_mm: None,
                axis_deg: 0.0,
                depth: d,
            });
        }
        if ui.button("+ Arcuate").clicked() {
            planner.add_incision(Incision::Arcuate {
                optical_zone_mm: 7.0,
                arc_deg: 45.0,
                axis_deg: 90.0,
                paired: false,
                depth: d,
            });
        }
        if ui.button("+ Transverse").clicked() {
            planner.add_incision(Incision::Transverse {
                length_mm: 3.0,
                distance_mm: 3.5,
                axis_deg: 90.0,
                paired: false,
                depth: d,
            });
        }
        if ui.button("+ Polyline").clicked() {
            planner.add_incision(Incision::Polyline { points_mm: vec![[2.0, 2.0], [3.0, 2.5], [4.0, 2.5]], depth: d });
        }
    });
    ui.label("Presets");
    ui.horizontal_wrapped(|ui| {
        for (label, p) in [
            ("RK 4", Preset::Rk4),
            ("RK 8", Preset::Rk8),
            ("Arcs 45", Preset::Arcs45),
            ("Arcs 60", Preset::Arcs60),
            ("Arcs 90", Preset::Arcs90),
            ("T-cuts", Preset::TCuts),
            ("Ruiz", Preset::RuizTrapezoid),
            ("Hexagonal", Preset::Hexagonal),
            ("Empty", Preset::Empty),
        ] {
            if ui.button(label).clicked() {
                planner.apply_preset(p);
            }
        }
    });
}

/// A number field. Dragging keeps to `range`; a typed number is taken as typed, even outside it (egui's own
/// field clamps a typed value into its range without a word: an IOP typed as 150 became 80 mmHg), and is
/// applied when the field is left or Enter pressed, not at every keystroke (typing 30 solved 3 first). The
/// checks downstream (the eye's ranges, the plan check) then refuse an impossible value with a message and
/// keep what was there. A value from a file outside `range` is shown as it is, not clamped into an edit.
pub fn number_field(
    ui: &mut egui::Ui,
    v: &mut f64,
    range: std::ops::RangeInclusive<f64>,
    speed: f64,
    decimals: usize,
    suffix: &str,
) -> egui::Response {
    let typed = std::cell::Cell::new(None);
    let field = egui::DragValue::new(v)
        .range(range)
        .clamp_existing_to_range(false)
        .update_while_editing(false)
        .speed(speed)
        .max_decimals(decimals)
        .suffix(suffix)
        .custom_parser(|text| {
            let value = parse_typed(text)?;
            typed.set(Some(value));
            Some(value)
        });
    let mut response = ui.add(field);
    if let Some(value) = typed.get().filter(|&value| value != *v) {
        *v = value;
        response.mark_changed();
    }
    response
}

/// A number as typed into a field, a unit after it allowed ("95 %", "3.5 mm"); None if it is not one.
fn parse_typed(text: &str) -> Option<f64> {
    let number = text.trim().trim_end_matches(|c: char| c.is_alphabetic() || c == '%' || c.is_whitespace());
    number.replace('\u{2212}', "-").parse::<f64>().ok()
}

/// Numeric fields of one incision; returns the name of the field changed.
fn incision_editor(ui: &mut egui::Ui, inc: &mut Incision) -> Option<&'static str> {
    let mut changed = None;
    let num = |ui: &mut egui::Ui,
               changed: &mut Option<&'static str>,
               label: &'static str,
               v: &mut f64,
               range: std::ops::RangeInclusive<f64>,
               speed: f64| {
        let l = ui.label(label);
        if number_field(ui, v, range, speed, 2, "").labelled_by(l.id).changed() {
            *changed = Some(label);
        }
        ui.end_row();
    };
    egui::Grid::new("incision").num_columns(2).show(ui, |ui| match inc {
        Incision::Radial { count, optical_zone_mm, outer_diameter_mm, length_mm, axis_deg, depth } => {
            let l = ui.label("count");
            let mut c = f64::from(*count);
            if number_field(ui, &mut c, 1.0..=16.0, 0.05, 0, "").labelled_by(l.id).changed() {
                // Out of 1..=64 stays out (0 or 4294967295 at worst), for the plan check to refuse by name.
                *count = c.round() as u32;
                changed = Some("count");
            }
            ui.end_row();
            num(ui, &mut changed, "optical zone (mm)", optical_zone_mm, 1.0..=10.0, 0.02);
            if let Some(d) = outer_diameter_mm {
                num(ui, &mut changed, "outer diameter (mm)", d, 1.2..=11.5, 0.02);
            } else if let Some(l) = length_mm {
                num(ui, &mut changed, "length (mm)", l, 0.1..=5.0, 0.02);
            }
            num(ui, &mut changed, "axis (deg)", axis_deg, 0.0..=360.0, 0.5);
            depth_editor(ui, depth, &mut changed);
        }
        Incision::Arcuate { optical_zone_mm, arc_deg, axis_deg, paired, depth } => {
            num(ui, &mut changed, "diameter (mm)", optical_zone_mm, 1.0..=11.0, 0.02);
            num(ui, &mut changed, "arc (deg)", arc_deg, 1.0..=179.0, 0.5);
            num(ui, &mut changed, "axis (deg)", axis_deg, 0.0..=360.0, 0.5);
            paired_row(ui, paired, &mut changed);
            depth_editor(ui, depth, &mut changed);
        }
        Incision::Transverse { length_mm, distance_mm, axis_deg, paired, depth } => {
            num(ui, &mut changed, "length (mm)", length_mm, 0.1..=8.0, 0.02);
            num(ui, &mut changed, "distance (mm)", distance_mm, 0.0..=5.5, 0.02);
            num(ui, &mut changed, "axis (deg)", axis_deg, 0.0..=360.0, 0.5);
            paired_row(ui, paired, &mut changed);
            depth_editor(ui, depth, &mut changed);
        }
        Incision::Polyline { points_mm, depth } => {
            for (j, p) in points_mm.iter_mut().enumerate() {
                ui.label(format!("point {}", j + 1));
                ui.horizontal(|ui| {
                    let lx = ui.label("x");
                    let a = ui.add(egui::DragValue::new(&mut p[0]).speed(0.02).max_decimals(2)).labelled_by(lx.id);
                    let ly = ui.label("y");
                    let b = ui.add(egui::DragValue::new(&mut p[1]).speed(0.02).max_decimals(2)).labelled_by(ly.id);
                    if a.changed() || b.changed() {
                        changed = Some("point");
                    }
                });
                ui.end_row();
            }
            depth_editor(ui, depth, &mut changed);
        }
    });
    changed
}

fn paired_row(ui: &mut egui::Ui, paired: &mut bool, changed: &mut Option<&'static str>) {
    ui.label("");
    if ui.checkbox(paired, "paired (a second cut 180 deg away)").changed() {
        *changed = Some("paired");
    }
    ui.end_row();
}

fn depth_editor(ui: &mut egui::Ui, depth: &mut Depth, changed: &mut Option<&'static str>) {
    let label = ui.label("depth");
    ui.horizontal(|ui| {
        let mut um = matches!(depth, Depth::Micrometres(_));
        if ui.checkbox(&mut um, "in um").changed() {
            *depth = if um { Depth::Micrometres(500.0) } else { Depth::fraction(0.9) };
            *changed = Some("depth unit");
        }
        match depth {
            Depth::Fraction(f) => {
                let mut pct = *f * 100.0;
                if number_field(ui, &mut pct, 5.0..=99.0, 0.5, 1, " %").labelled_by(label.id).changed() {
                    *f = pct / 100.0;
                    *changed = Some("depth");
                }
            }
            Depth::Micrometres(um) => {
                if number_field(ui, um, 20.0..=900.0, 2.0, 0, " um").labelled_by(label.id).changed() {
                    *changed = Some("depth");
                }
            }
        }
    });
    ui.end_row();
}
