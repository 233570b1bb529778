//! Keeping results current: requests to the workers, the result cache, what is shown and whether it is
//! current, cancelling.

use std::sync::Arc;
use std::time::Instant;

use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::Plan;
use keratoplan_core::study::{Response, Solve};

use super::super::worker::{Job, PointerProbe, Published};
use super::{CACHE_LIMIT, DRAG_REST, Freshness, PlanId, Planner, Refinement};

impl Planner {
    /// Ask for a result of slot k's current plan: from the cache if there is one, else a preview solve
    /// followed by the chosen resolution.
    pub fn request(&mut self, k: PlanId) {
        let plan = self.slots[k].plan().clone();
        self.slots[k].failure = None;
        if let Err(e) = self.validate(&plan) {
            self.slots[k].failure = Some(e);
            return;
        }
        if let Some(hit) = self.cached(k, &plan, self.resolution) {
            self.slots[k].shown = Some(hit);
            self.slots[k].refine = None;
            self.cancel_outdated(k);
            return;
        }
        if self.resolution == Resolution::Preview {
            self.submit(k, plan, Resolution::Preview, false);
            return;
        }
        if let Some(preview) = self.cached(k, &plan, Resolution::Preview) {
            self.slots[k].shown = Some(preview);
            self.submit(k, plan, self.resolution, false);
        } else {
            self.slots[k].refine = Some(Refinement { eye_revision: self.eye_revision, plan: plan.clone() });
            self.submit(k, plan, Resolution::Preview, false);
        }
    }

    /// A newer request made the running job pointless (its result is cached): cancel it.
    fn cancel_outdated(&mut self, k: PlanId) {
        if self.slots[k].worker.running().is_some() {
            self.slots[k].worker.cancel();
        }
    }

    fn cached(&self, k: PlanId, plan: &Plan, resolution: Resolution) -> Option<Arc<Published>> {
        self.slots[k]
            .cache
            .iter()
            .rev()
            .find(|p| {
                // A drag's preview is never the result a request asks for.
                let last = p.result.as_ref().is_ok_and(|o| o.computed_from.response == Response::Final);
                p.tag == self.eye_revision && p.plan == *plan && p.options.mesh.resolution == resolution && last
            })
            .map(Arc::clone)
    }

    /// Give each plan's worker a probe of the pointer from `probe` (`Worker::watch_pointer`); whether
    /// both got one.
    pub fn watch_pointer(&self, probe: impl Fn() -> Option<PointerProbe>) -> bool {
        self.slots.iter().all(|slot| probe().map(|p| slot.worker.watch_pointer(p)).is_some())
    }

    /// Queue a job for slot k. A `drag` job (a draft's preview) is not cancelled by the next position, so
    /// the map keeps following a moving pointer, but is cancelled once the pointer has rested for
    /// `DRAG_REST` on a newer position; any other job is cancelled by the next one.
    pub(super) fn submit(&mut self, k: PlanId, plan: Plan, resolution: Resolution, drag: bool) {
        let mut options = self.options(resolution);
        if drag {
            // A dragged cut's map: from the patient's kept reference, not recovered again on each mesh.
            options.solve = Solve::DragPreview;
        }
        let slot = &mut self.slots[k];
        slot.next_job += 1;
        if resolution != Resolution::Preview {
            slot.last_resolution = resolution;
        }
        let mut job = Job::new(slot.next_job, Arc::clone(&self.eye), plan, options);
        job.tag = self.eye_revision;
        job.preemptible = !drag;
        job.rest = drag.then_some(DRAG_REST);
        job.scene = self.scene_hint;
        slot.worker.submit(job);
    }

    pub(super) fn resubmit_all(&mut self) {
        for k in PlanId::BOTH {
            self.slots[k].refine = None;
            self.request(k);
        }
    }

    /// Take in whatever the workers published since the last frame. Returns true if anything changed.
    pub fn poll(&mut self) -> bool {
        let mut changed = self.take_read_eye();
        for k in PlanId::BOTH {
            let Some(p) = self.slots[k].worker.latest() else { continue };
            if p.revision <= self.slots[k].seen_job {
                continue;
            }
            self.slots[k].seen_job = p.revision;
            changed = true;
            let current = p.tag == self.eye_revision && p.plan == *self.slots[k].plan();
            match &p.result {
                Ok(_) => {
                    let slot = &mut self.slots[k];
                    slot.cache.push(Arc::clone(&p));
                    if slot.cache.len() > CACHE_LIMIT {
                        slot.cache.remove(0);
                    }
                    slot.shown = Some(Arc::clone(&p));
                    if current {
                        slot.failure = None;
                    }
                    if slot.draft.is_some()
                        && p.options.mesh.resolution == Resolution::Preview
                        && let Some(live) = slot.drag_live.as_mut()
                    {
                        live.shown_newer(Instant::now());
                    }
                    if slot.draft.as_ref() == Some(&p.plan) {
                        slot.follow_ms = slot.draft_at.map(|t| t.elapsed().as_secs_f64() * 1e3);
                    }
                    let last = p.result.as_ref().is_ok_and(|o| o.computed_from.response == Response::Final);
                    let refine = slot.refine.as_ref().is_some_and(|r| {
                        r.eye_revision == p.tag
                            && r.plan == p.plan
                            && p.options.mesh.resolution == Resolution::Preview
                            && last
                    });
                    if refine && current && slot.draft.is_none() {
                        slot.refine = None;
                        let plan = p.plan.clone();
                        self.submit(k, plan, self.resolution, false);
                    }
                }
                Err(e) => {
                    if current {
                        let msg = format!(
                            "Plan {}: the solve failed: {e}. The last valid result is kept.",
                            self.slots[k].name
                        );
                        self.slots[k].failure = Some(e.to_string());
                        self.slots[k].refine = None;
                        self.error(msg);
                    }
                }
            }
        }
        changed
    }

    /// How long the last finished solve at `resolution` took (s): plan k's own, else the other plan's (for
    /// any eye: the time follows the mesh resolution far more than the eye or plan). What the progress bar
    /// measures a running solve against.
    pub fn expected_solve_s(&self, k: PlanId, resolution: Resolution) -> Option<f64> {
        [k, k.other()].into_iter().find_map(|j| {
            self.slots[j].cache.iter().rev().find_map(|p| {
                let ok = p.options.mesh.resolution == resolution;
                ok.then(|| p.result.as_ref().ok().map(|o| o.timings_s.total_s)).flatten()
            })
        })
    }

    pub fn freshness(&self, k: PlanId) -> Freshness {
        let slot = &self.slots[k];
        let Some(p) = &slot.shown else { return Freshness::None };
        if p.tag != self.eye_revision || p.plan != *slot.plan() {
            return Freshness::Stale;
        }
        if p.result.as_ref().is_ok_and(|o| o.computed_from.response == Response::DragPreview) {
            return Freshness::DragPreview;
        }
        let res = p.options.mesh.resolution;
        if slot.draft.is_some() || res == self.resolution { Freshness::Current } else { Freshness::Refining }
    }

    /// What a stale result (`Freshness::Stale`) shows, for the "updating" labels: the patient settings
    /// before the last change of the eye, or an earlier plan.
    pub fn stale_source(&self, k: PlanId) -> &'static str {
        match &self.slots[k].shown {
            Some(p) if p.tag != self.eye_revision => "the previous patient settings",
            _ => "an earlier plan",
        }
    }

    /// Whether either worker still has work for the plans on screen.
    pub fn settled(&self) -> bool {
        self.reading.is_none()
            && PlanId::BOTH.into_iter().all(|k| {
                let s = &self.slots[k];
                s.idle() && (s.failure.is_some() || self.freshness(k) == Freshness::Current)
            })
    }

    pub fn cancel(&mut self, k: PlanId) {
        self.slots[k].cancel();
        self.info(format!("Plan {}: solve cancelled; the map shows the last finished result.", self.slots[k].name));
    }

    /// Re-solve slot k's plan (after a cancel).
    pub fn resolve(&mut self, k: PlanId) {
        self.slots[k].refine = None;
        self.request(k);
    }

    pub fn set_resolution(&mut self, resolution: Resolution) {
        if resolution != self.resolution {
            self.resolution = resolution;
            self.resubmit_all();
            self.write_autosave();
        }
    }
}
