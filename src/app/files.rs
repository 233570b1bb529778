//! Files and prompts: plan and patient files through the file dialog or a typed path, the unsaved-changes
//! question before anything replaces a plan or closes the window, and the crashed-session banner.

use std::path::{Path, PathBuf};

use eframe::egui::{self, Color32, RichText};

use super::panels::Request;
use super::{PlannerApp, document};

/// An action waiting for the user's answer to "discard unsaved changes?".
#[derive(Debug, Clone)]
pub(super) enum Pending {
    Close,
    NewPlan(usize),
    OpenPlan(usize, Box<document::PlanDocument>),
}

fn is_plan_file(p: &Path) -> bool {
    std::fs::read_to_string(p).is_ok_and(|t| t.contains("\"incisions\""))
}

/// A native file dialog (xdg-desktop-portal); None if cancelled or no portal is running.
fn pick_file(title: &str, extensions: &[&str], save: bool) -> Option<PathBuf> {
    let dialog = rfd::FileDialog::new().set_title(title).add_filter(extensions.join(", "), extensions);
    if save { dialog.save_file() } else { dialog.pick_file() }
}

impl PlannerApp {
    pub(super) fn handle_request(&mut self, r: Request) {
        let k = self.planner.active;
        match r {
            Request::NewPlan => self.guard(Pending::NewPlan(k)),
            Request::OpenPlan => {
                if let Some(p) = self.pick_file("Open plan", &["json"], false) {
                    self.open_plan(k, &p);
                }
            }
            Request::SavePlan => {
                if self.planner.slots[k].doc.path.is_some() {
                    self.planner.save_plan(k, None);
                } else if let Some(p) = self.pick_file("Save plan", &["json"], true) {
                    self.planner.save_plan(k, Some(p));
                }
            }
            Request::SavePlanAs => {
                if let Some(p) = self.pick_file("Save plan as", &["json"], true) {
                    self.planner.save_plan(k, Some(p));
                }
            }
            Request::LoadPatient => {
                if let Some(p) = self.pick_file("Load patient", &["json"], false) {
                    self.load_patient(p);
                }
            }
            Request::LoadTopography => {
                if let Some(p) = self.pick_file("Load topography", &["csv"], false) {
                    self.load_topography(p);
                }
            }
            Request::SaveTypedPath(text) => {
                self.planner.save_plan(k, Some(PathBuf::from(text)));
            }
            Request::LoadTypedPath(text) => {
                let p = PathBuf::from(text);
                if p.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")) {
                    self.load_topography(p);
                } else if is_plan_file(&p) {
                    self.open_plan(k, &p);
                } else {
                    self.load_patient(p);
                }
            }
        }
    }

    /// A native file dialog (xdg-desktop-portal). rfd cannot tell a cancelled dialog from a desktop without
    /// a portal, so an empty answer says how to go on without one.
    pub(super) fn pick_file(&mut self, title: &str, extensions: &[&str], save: bool) -> Option<PathBuf> {
        let chosen = pick_file(title, extensions, save);
        if chosen.is_none() {
            self.planner.info(format!(
                "{title}: no file chosen. If no dialog appeared, this desktop has no xdg-desktop-portal: type the path into File path and press {}.",
                if save { "Save to File path" } else { "Load path" }
            ));
        }
        chosen
    }

    /// Read the file first (a broken one is reported and changes nothing), then ask before replacing
    /// unsaved work.
    pub(super) fn open_plan(&mut self, k: usize, p: &Path) {
        if let Some(doc) = self.planner.read_plan(p) {
            self.guard(Pending::OpenPlan(k, Box::new(doc)));
        }
    }

    pub(super) fn load_patient(&mut self, p: PathBuf) {
        let mut s = self.planner.settings.clone();
        s.patient_file = Some(p);
        s.topography_file = None;
        self.planner.reload_eye(s);
    }

    pub(super) fn load_topography(&mut self, p: PathBuf) {
        let mut s = self.planner.settings.clone();
        s.topography_file = Some(p);
        self.planner.reload_eye(s);
    }

    /// Run an action that would drop unsaved changes only after asking.
    pub(super) fn guard(&mut self, action: Pending) {
        let dirty = match &action {
            Pending::Close => self.planner.any_dirty(),
            Pending::NewPlan(k) | Pending::OpenPlan(k, _) => self.planner.slots[*k].doc.is_dirty(),
        };
        if dirty { self.pending = Some(action) } else { self.perform(action) }
    }

    pub(super) fn perform(&mut self, action: Pending) {
        match action {
            Pending::Close => self.close_confirmed = true,
            Pending::NewPlan(k) => self.planner.new_plan(k),
            Pending::OpenPlan(k, doc) => self.planner.install_plan(k, *doc),
        }
    }

    pub(super) fn prompt(&mut self, ctx: &egui::Context) {
        let Some(action) = self.pending.clone() else { return };
        let mut answer = None;
        egui::Modal::new(egui::Id::unique("unsaved")).show(ctx, |ui| {
            ui.heading("Unsaved changes");
            let which: Vec<&str> = match &action {
                Pending::Close => self.planner.slots.iter().filter(|s| s.doc.is_dirty()).map(|s| s.name).collect(),
                Pending::NewPlan(k) | Pending::OpenPlan(k, _) => vec![self.planner.slots[*k].name],
            };
            ui.label(format!("Plan {} has changes that are not saved to a file.", which.join(" and ")));
            ui.horizontal(|ui| {
                if ui.button("Save").clicked() {
                    answer = Some("save");
                }
                if ui.button("Discard").clicked() {
                    answer = Some("discard");
                }
                if ui.button("Cancel").clicked() {
                    answer = Some("cancel");
                }
            });
        });
        match answer {
            Some("save") => {
                let ks: Vec<usize> = match &action {
                    Pending::Close => (0..2).filter(|&k| self.planner.slots[k].doc.is_dirty()).collect(),
                    Pending::NewPlan(k) | Pending::OpenPlan(k, _) => vec![*k],
                };
                let mut all_saved = true;
                for k in ks {
                    // Through the method, so that a dialog that cannot open says how to save without one.
                    let path = match self.planner.slots[k].doc.path.clone() {
                        Some(p) => Some(p),
                        None => self.pick_file(&format!("Save plan {}", self.planner.slots[k].name), &["json"], true),
                    };
                    all_saved &= path.is_some() && self.planner.save_plan(k, path);
                }
                self.pending = None;
                if all_saved {
                    self.perform(action);
                }
            }
            Some("discard") => {
                self.pending = None;
                self.perform(action);
            }
            Some(_) => self.pending = None,
            None => {}
        }
    }

    pub(super) fn recovered_banner(&mut self, ui: &mut egui::Ui) {
        if self.planner.recovered.is_none() {
            return;
        }
        ui.horizontal(|ui| {
            ui.label(
                RichText::new("The last session did not exit cleanly; its plans were autosaved.")
                    .color(Color32::from_rgb(160, 80, 0)),
            );
            if ui.button("Restore them").clicked() {
                self.planner.restore_recovered();
            }
            if ui.button("Discard them").clicked() {
                self.planner.discard_recovered();
            }
        });
    }
}
