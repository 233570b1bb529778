//! Editing the plans: edits and undo, the mouse's drafts, incisions and presets. Every edit is checked
//! against the eye first; a refused one leaves the plan as it was and says why.

use std::time::Instant;

use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::{Incision, Plan, Preset};

use super::{DragLive, PlanId, Planner};

impl Planner {
    /// Apply an edit to the active plan if it is valid; otherwise say why and keep the plan as it was.
    pub fn edit(&mut self, plan: Plan, field: Option<&str>) -> bool {
        self.edit_slot(self.active, plan, field)
    }

    pub fn edit_slot(&mut self, k: PlanId, mut plan: Plan, field: Option<&str>) -> bool {
        if plan == self.slots[k].doc.plan {
            return true;
        }
        plan.name = Preset::name_after_edit(&self.slots[k].doc.plan, &plan);
        if let Err(e) = self.validate(&plan) {
            self.error(format!("Plan {}: {e}. The plan was left as it was.", self.slots[k].name));
            return false;
        }
        self.slots[k].doc.edit(plan, field);
        let n = self.slots[k].doc.plan.incisions.len();
        if self.slots[k].selected.is_some_and(|s| s >= n) {
            self.slots[k].selected = n.checked_sub(1);
        }
        self.request(k);
        self.write_autosave();
        true
    }

    pub fn undo(&mut self) {
        let k = self.active;
        if self.slots[k].doc.undo() {
            self.after_history(k);
        }
    }
    pub fn redo(&mut self) {
        let k = self.active;
        if self.slots[k].doc.redo() {
            self.after_history(k);
        }
    }
    fn after_history(&mut self, k: PlanId) {
        let n = self.slots[k].doc.plan.incisions.len();
        if self.slots[k].selected.is_some_and(|s| s >= n) {
            self.slots[k].selected = None;
        }
        self.request(k);
        self.write_autosave();
    }

    /// Start or update a mouse-drawn draft of the active plan: solved on the preview mesh, jobs left to
    /// finish so the map keeps following the pointer. An invalid draft is shown but not solved.
    pub fn set_draft(&mut self, mut plan: Plan) -> Result<(), String> {
        let k = self.active;
        plan.name = Preset::name_after_edit(&self.slots[k].doc.plan, &plan);
        let check = self.validate(&plan);
        if self.slots[k].draft.as_ref() == Some(&plan) {
            return check;
        }
        let now = Instant::now();
        let slot = &mut self.slots[k];
        if self.measure_drag_liveness {
            match (&slot.draft, slot.drag_live.as_mut()) {
                (Some(_), Some(live)) => live.moved(now),
                _ => slot.drag_live = Some(DragLive::began(now)),
            }
        }
        slot.draft = Some(plan.clone());
        slot.draft_at = Some(now);
        if check.is_ok() {
            self.submit(k, plan, Resolution::Preview, true);
        }
        check
    }

    /// End the drag: keep the draft as an edit if it is valid (each drag is one undo step).
    pub fn commit_draft(&mut self) {
        let k = self.active;
        if let Some(plan) = self.slots[k].draft.take()
            && !self.edit_slot(k, plan, None)
        {
            // The previous plan and result stay; make sure the worker is back on them.
            self.request(k);
        }
    }

    pub fn discard_draft(&mut self) {
        let k = self.active;
        if self.slots[k].draft.take().is_some() {
            self.request(k);
        }
    }

    /// Add an incision to the active plan and select it.
    pub fn add_incision(&mut self, incision: Incision) {
        let mut plan = self.slots[self.active].doc.plan.clone();
        plan.incisions.push(incision);
        let n = plan.incisions.len();
        if self.edit(plan, None) {
            self.slots[self.active].selected = Some(n - 1);
        }
    }

    pub fn delete_selected(&mut self) {
        let k = self.active;
        if let Some(i) = self.slots[k].selected {
            let mut plan = self.slots[k].doc.plan.clone();
            if i < plan.incisions.len() {
                plan.incisions.remove(i);
                if self.edit(plan, None) {
                    self.slots[k].selected = None;
                }
            }
        }
    }

    /// Replace the active plan by a preset (one undo step; the preset's name comes with it).
    pub fn apply_preset(&mut self, preset: Preset) {
        self.edit(preset.plan(), None);
    }
}
