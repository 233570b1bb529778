//! Plan files and the autosave: opening, saving, a new plan, the session written after every change and
//! offered back after a crash.

use std::path::{Path, PathBuf};

use keratoplan_core::plan::Plan;

use super::super::document::{PlanDocument, Session, SessionPlan};
use super::eye::FileValues;
use super::{PlanId, Planner};

impl Planner {
    /// Read and check a plan file; on an error say what and where, and return None (nothing changes).
    pub fn read_plan(&mut self, path: &Path) -> Option<PlanDocument> {
        match PlanDocument::open(path) {
            Ok(doc) => match self.validate(&doc.plan) {
                Ok(()) => Some(doc),
                Err(e) => {
                    self.error(format!("{}: {e}. The plan on screen was left as it was.", path.display()));
                    None
                }
            },
            Err(e) => {
                self.error(format!("{e}. The plan on screen was left as it was."));
                None
            }
        }
    }

    /// Put a read plan into slot k.
    pub fn install_plan(&mut self, k: PlanId, doc: PlanDocument) {
        self.slots[k].doc = doc;
        self.slots[k].selected = None;
        self.slots[k].draft = None;
        self.request(k);
        self.write_autosave();
    }

    pub fn open_plan(&mut self, k: PlanId, path: &Path) -> bool {
        match self.read_plan(path) {
            Some(doc) => {
                self.install_plan(k, doc);
                true
            }
            None => false,
        }
    }

    pub fn save_plan(&mut self, k: PlanId, path: Option<PathBuf>) -> bool {
        let Some(path) = path.or_else(|| self.slots[k].doc.path.clone()) else {
            self.error(format!("Plan {} has no file yet: use Save as.", self.slots[k].name));
            return false;
        };
        match self.slots[k].doc.save_as(&path) {
            Ok(()) => {
                self.info(format!("Saved plan {} to {}", self.slots[k].name, path.display()));
                self.write_autosave();
                true
            }
            Err(e) => {
                self.error(e.to_string());
                false
            }
        }
    }

    pub fn new_plan(&mut self, k: PlanId) {
        self.slots[k].doc = PlanDocument::new(Plan::empty("untitled"));
        self.slots[k].selected = None;
        self.request(k);
        self.write_autosave();
    }

    pub fn any_dirty(&self) -> bool {
        self.slots.iter().any(|s| s.doc.is_dirty())
    }

    pub fn session(&self) -> Session {
        Session {
            version: 1,
            eye: self.settings.clone(),
            resolution: self.resolution,
            plans: self.slots.iter().map(|s| SessionPlan::of(&s.doc)).collect(),
        }
    }

    pub fn write_autosave(&mut self) {
        let Some(a) = &self.autosave else { return };
        if let Err(e) = a.write(&self.session()) {
            let msg = format!("autosave failed: {e}");
            if !self.messages.iter().any(|m| m.text == msg) {
                self.error(msg);
            }
        }
    }

    /// Bring back the session a crashed run left.
    pub fn restore_recovered(&mut self) {
        let Some(session) = self.recovered.take() else { return };
        if let Some(a) = &self.autosave {
            a.forget_previous();
        }
        for (k, sp) in PlanId::BOTH.into_iter().zip(&session.plans) {
            match sp.restore("autosave") {
                Ok(doc) => {
                    self.slots[k].doc = doc;
                    self.slots[k].selected = None;
                }
                Err(e) => self.error(format!("autosaved plan {}: {e}", self.slots[k].name)),
            }
        }
        self.resolution = session.resolution;
        // The session's material and IOP are kept as saved, not taken from its patient file. Changing the eye
        // resubmits; resubmit anyway for the restored plans.
        if session.eye != self.settings {
            self.apply_eye(session.eye, FileValues::Keep);
        }
        self.resubmit_all();
        self.info("Restored the plans of the last session from the autosave.");
        self.write_autosave();
    }

    pub fn discard_recovered(&mut self) {
        self.recovered = None;
        if let Some(a) = &self.autosave {
            a.forget_previous();
        }
    }

    /// A clean exit: nothing to recover next time.
    pub fn exit_cleanly(&mut self) {
        if let Some(a) = &self.autosave {
            a.remove();
        }
    }
}
