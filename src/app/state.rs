//! The planner's state, apart from any widget: the patient's eye, plans A and B with their histories, one
//! background worker per plan, which result is shown and whether it is current. Every edit goes through
//! here; egui code only reads it and calls these methods.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use keratoplan_core::cornea::{
    Eye, IOP_MMHG_RANGE, Material, POISSON_RANGE, SchematicEye, YOUNG_MPA_RANGE, eye_with_topography, load_patient,
};
use keratoplan_core::error::Error;
use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::{Depth, Incision, Plan, Preset, cuts_for};
use keratoplan_core::study::{Outcome, SimulationOptions};

use super::document::{Autosave, EyeSettings, PlanDocument, Session, SessionPlan};
use super::tools::{Snap, Tool};
use super::worker::{Job, PointerProbe, Published, Worker};

/// Results kept per plan, so undo and switching back show a solved plan at once.
const CACHE_LIMIT: usize = 8;

/// A drag whose pointer has not moved for this long has come to rest (while it moves, the pointer reports
/// every 8 to 16 ms, and a drawn frame takes 20-40 ms on a software rasterizer): the drag preview still
/// running for an older position is then cancelled (the worker's `Job::rest`).
pub const DRAG_REST: Duration = Duration::from_millis(40);

/// How the shown result relates to what is being edited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Freshness {
    /// Nothing solved yet.
    None,
    /// Solved for the current plan and eye at the chosen mesh resolution.
    Current,
    /// Solved for the current plan and eye on the preview mesh; the chosen resolution is being solved.
    Refining,
    /// Solved for an earlier plan or eye: the map does not show what is being edited.
    Stale,
}

/// A message for the user, kept until dismissed.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    pub text: String,
    pub error: bool,
}

/// One of the two plans (A and B) with its worker and results.
pub struct Slot {
    pub name: &'static str,
    pub doc: PlanDocument,
    worker: Worker,
    next_job: u64,
    /// The plan being drawn with the mouse (not yet part of the document).
    pub draft: Option<Plan>,
    /// The newest successful result (perhaps for an older plan; see `freshness`).
    pub shown: Option<Arc<Published>>,
    /// The newest publication looked at.
    seen_job: u64,
    /// (eye revision, plan, resolution) of a job whose preview must be followed by the chosen resolution.
    refine: Option<(u64, Plan)>,
    cache: Vec<(u64, Arc<Published>)>,
    /// Index of the selected incision.
    pub selected: Option<usize>,
    /// The last solve failure for the current plan.
    pub failure: Option<String>,
    /// Resolution of the last non-preview job submitted.
    last_resolution: Resolution,
    /// When the current draft was made (the pointer move that made it).
    draft_at: Option<Instant>,
    /// How long the map took to show the draft of the last pointer move that it showed (ms): the
    /// drag latency, shown in the status bar.
    pub follow_ms: Option<f64>,
    /// How live the map stayed during the current or last drag.
    pub drag_live: DragLive,
}

/// How live the map stayed while a draft was drawn: how often a moving pointer saw a newer result.
#[derive(Debug, Clone, Copy, Default)]
pub struct DragLive {
    /// When the map last showed a newer result (or the drag began).
    updated: Option<Instant>,
    /// Preview results shown since the drag began.
    pub previews: usize,
    /// The oldest the map was (since the drag began or it last changed) at a pointer move (ms).
    pub longest_wait_ms: f64,
}

impl Slot {
    fn new(name: &'static str, plan: Plan, notify: impl Fn() + Send + 'static) -> std::io::Result<Self> {
        Ok(Self {
            name,
            doc: PlanDocument::new(plan),
            worker: Worker::spawn(notify)?,
            next_job: 0,
            draft: None,
            shown: None,
            seen_job: 0,
            refine: None,
            cache: vec![],
            selected: None,
            failure: None,
            last_resolution: Resolution::Standard,
            draft_at: None,
            follow_ms: None,
            drag_live: DragLive::default(),
        })
    }

    /// The plan on screen: the draft while drawing, else the document's.
    pub fn plan(&self) -> &Plan {
        self.draft.as_ref().unwrap_or(&self.doc.plan)
    }

    pub fn outcome(&self) -> Option<&Outcome> {
        self.shown.as_ref().and_then(|p| p.result.as_ref().ok())
    }

    /// When the running solve began (None while it waits for the other plan's standard or fine solve).
    pub fn solving_since(&self) -> Option<Instant> {
        self.worker.solving_since()
    }

    /// Whether a solve for this plan is running.
    pub fn solving(&self) -> Option<Resolution> {
        self.worker.running().map(|_| self.running_resolution())
    }

    fn running_resolution(&self) -> Resolution {
        // The worker runs the newest job it was given unless a preview is left to finish; the preview is
        // what is running while a refinement is pending.
        if self.refine.is_some() || self.draft.is_some() { Resolution::Preview } else { self.last_resolution }
    }

    /// Whether the worker has nothing running or queued.
    pub fn idle(&self) -> bool {
        self.worker.idle()
    }

    pub fn cancel(&mut self) {
        self.worker.cancel();
        self.refine = None;
    }
}

/// The whole planner.
pub struct Planner {
    pub settings: EyeSettings,
    pub eye: Arc<Eye>,
    /// Grows with every change of the eye (material, IOP, boundary, patient).
    pub eye_revision: u64,
    /// The mesh resolution a settled plan is solved on (drags are always previewed on the preview mesh).
    pub resolution: Resolution,
    pub slots: [Slot; 2],
    /// Which plan the editor and the mouse act on (0 = A, 1 = B).
    pub active: usize,
    pub compare: bool,
    pub tool: Tool,
    pub snap: Snap,
    /// Depth of newly drawn incisions.
    pub new_depth: Depth,
    pub messages: Vec<Message>,
    pub autosave: Option<Autosave>,
    /// An autosave left by a run that did not exit cleanly, offered back to the user.
    pub recovered: Option<Session>,
    /// View and displacement scale the workers build scenes for (the viewport's current ones).
    pub scene_hint: Option<(keratoplan_render::View, f64)>,
    /// The eye as read from its schematic, patient file and topography, before the panel's material, IOP
    /// and boundary: changing those does not read the files again (a file moved or deleted since it was
    /// loaded would otherwise refuse an IOP change, and one edited since would change the cornea unasked).
    loaded: Option<(EyeSource, Arc<Eye>)>,
    /// Files being read for the next eye (a 1440-meridian topography takes most of a second).
    reading: Option<Reading>,
    /// Asks the UI to repaint (a reader thread finished).
    notify: Arc<dyn Fn() + Send + Sync>,
}

/// An eye being read on a thread of its own.
struct Reading {
    source: EyeSource,
    /// What was asked for, and the settings on screen when it was.
    settings: EyeSettings,
    values: FileValues,
    before: EyeSettings,
    result: std::sync::mpsc::Receiver<Result<Eye, Error>>,
}

/// Where an eye's geometry comes from.
#[derive(Debug, Clone, PartialEq)]
struct EyeSource {
    schematic: SchematicEye,
    patient_file: Option<PathBuf>,
    topography_file: Option<PathBuf>,
}

impl EyeSource {
    fn of(s: &EyeSettings) -> Self {
        Self {
            schematic: s.schematic,
            patient_file: s.patient_file.clone(),
            topography_file: s.topography_file.clone(),
        }
    }

    fn has_files(&self) -> bool {
        self.patient_file.is_some() || self.topography_file.is_some()
    }

    fn describe(&self) -> String {
        let files: Vec<String> = [("patient", &self.patient_file), ("topography", &self.topography_file)]
            .into_iter()
            .filter_map(|(what, p)| p.as_ref().map(|p| format!("{what} {}", p.display())))
            .collect();
        if files.is_empty() { self.schematic.label().to_string() } else { files.join(", ") }
    }

    fn read(&self) -> Result<Eye, Error> {
        let eye = match &self.patient_file {
            Some(p) => load_patient(p)?,
            None => self.schematic.eye(),
        };
        match &self.topography_file {
            Some(t) => eye_with_topography(&eye, t),
            None => Ok(eye),
        }
    }
}

/// How a change of the eye treats a patient file's material, IOP and boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum FileValues {
    /// A newly chosen patient file sets them (the panel's values then follow the file).
    Adopt,
    /// The settings' values stand as given (a restored session, whose values the user may have edited).
    Keep,
}

impl Planner {
    /// A planner on the default eye with plan A = `plan` and plan B = paired 60 deg arcs. `notify` asks the
    /// UI to repaint (called from the worker threads).
    pub fn new(
        plan: Plan,
        resolution: Resolution,
        autosave: Option<Autosave>,
        notify: impl Fn() + Send + Sync + Clone + 'static,
    ) -> std::io::Result<Self> {
        let settings = EyeSettings::default();
        let (recovered, unreadable) = match autosave.as_ref().and_then(|a| a.take_previous()) {
            Some(Ok(session)) => (Some(session), None),
            Some(Err(e)) => (None, Some(e)),
            None => (None, None),
        };
        let mut planner = Self {
            eye: Arc::new(SchematicEye::Default.eye()),
            settings,
            eye_revision: 1,
            resolution,
            slots: [Slot::new("A", plan, notify.clone())?, Slot::new("B", Preset::Arcs60.plan(), notify.clone())?],
            active: 0,
            compare: false,
            tool: Tool::Select,
            snap: Snap::default(),
            new_depth: Depth::fraction(0.9),
            messages: vec![],
            autosave,
            recovered,
            scene_hint: None,
            loaded: Some((EyeSource::of(&EyeSettings::default()), Arc::new(SchematicEye::Default.eye()))),
            reading: None,
            notify: Arc::new(notify),
        };
        if let Some(e) = unreadable {
            planner.error(format!("The last session's autosave could not be read: {e}"));
        }
        planner.resubmit_all();
        Ok(planner)
    }

    pub fn active_slot(&self) -> &Slot {
        &self.slots[self.active]
    }

    pub fn info(&mut self, text: impl Into<String>) {
        self.messages.push(Message { text: text.into(), error: false });
    }
    pub fn error(&mut self, text: impl Into<String>) {
        self.messages.push(Message { text: text.into(), error: true });
    }

    fn options(&self, resolution: Resolution) -> SimulationOptions {
        SimulationOptions::new(resolution)
    }

    /// Check a plan against the eye (the message names the incision and why).
    pub fn validate(&self, plan: &Plan) -> Result<(), String> {
        cuts_for(plan, &self.eye).map(|_| ()).map_err(|e| e.to_string())
    }

    /// Apply an edit to the active plan if it is valid; otherwise say why and keep the plan as it was.
    pub fn edit(&mut self, plan: Plan, field: Option<&str>) -> bool {
        self.edit_slot(self.active, plan, field)
    }

    pub fn edit_slot(&mut self, k: usize, mut plan: Plan, field: Option<&str>) -> bool {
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
    fn after_history(&mut self, k: usize) {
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
        match (&slot.draft, slot.drag_live.updated) {
            (Some(_), Some(updated)) => {
                let wait_ms = (now - updated).as_secs_f64() * 1e3;
                slot.drag_live.longest_wait_ms = slot.drag_live.longest_wait_ms.max(wait_ms);
            }
            _ => slot.drag_live = DragLive { updated: Some(now), ..DragLive::default() },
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
        if let Some(plan) = self.slots[k].draft.take() {
            if !self.edit_slot(k, plan, None) {
                // The previous plan and result stay; make sure the worker is back on them.
                self.request(k);
            }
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

    /// Ask for a result of slot k's current plan: from the cache if there is one, else a preview solve
    /// followed by the chosen resolution.
    pub fn request(&mut self, k: usize) {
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
            self.slots[k].refine = Some((self.eye_revision, plan.clone()));
            self.submit(k, plan, Resolution::Preview, false);
        }
    }

    /// A newer request made the running job pointless (its result is cached): cancel it.
    fn cancel_outdated(&mut self, k: usize) {
        if self.slots[k].worker.running().is_some() {
            self.slots[k].worker.cancel();
        }
    }

    fn cached(&self, k: usize, plan: &Plan, resolution: Resolution) -> Option<Arc<Published>> {
        self.slots[k]
            .cache
            .iter()
            .rev()
            .find(|(eye, p)| *eye == self.eye_revision && p.plan == *plan && p.options.mesh.resolution == resolution)
            .map(|(_, p)| Arc::clone(p))
    }

    /// Give each plan's worker a probe of the pointer from `probe` (`Worker::watch_pointer`); whether
    /// both got one.
    pub fn watch_pointer(&self, probe: impl Fn() -> Option<PointerProbe>) -> bool {
        self.slots.iter().all(|slot| probe().map(|p| slot.worker.watch_pointer(p)).is_some())
    }

    /// Queue a job for slot k. A `drag` job (a draft's preview) is not cancelled by the next position, so
    /// the map keeps following a moving pointer, but is cancelled once the pointer has rested for
    /// `DRAG_REST` on a newer position; any other job is cancelled by the next one.
    fn submit(&mut self, k: usize, plan: Plan, resolution: Resolution, drag: bool) {
        let options = self.options(resolution);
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

    fn resubmit_all(&mut self) {
        for k in 0..2 {
            self.slots[k].refine = None;
            self.request(k);
        }
    }

    /// Take in whatever the workers published since the last frame. Returns true if anything changed.
    pub fn poll(&mut self) -> bool {
        let mut changed = self.take_read_eye();
        for k in 0..2 {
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
                    slot.cache.push((p.tag, Arc::clone(&p)));
                    if slot.cache.len() > CACHE_LIMIT {
                        slot.cache.remove(0);
                    }
                    slot.shown = Some(Arc::clone(&p));
                    if current {
                        slot.failure = None;
                    }
                    if slot.draft.is_some() && p.options.mesh.resolution == Resolution::Preview {
                        slot.drag_live.previews += 1;
                        slot.drag_live.updated = Some(Instant::now());
                    }
                    if slot.draft.as_ref() == Some(&p.plan) {
                        slot.follow_ms = slot.draft_at.map(|t| t.elapsed().as_secs_f64() * 1e3);
                    }
                    let refine = slot.refine.as_ref().is_some_and(|(eye, plan)| {
                        *eye == p.tag && *plan == p.plan && p.options.mesh.resolution == Resolution::Preview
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
    pub fn expected_solve_s(&self, k: usize, resolution: Resolution) -> Option<f64> {
        [k, 1 - k].into_iter().find_map(|j| {
            self.slots[j].cache.iter().rev().find_map(|(_, p)| {
                let ok = p.options.mesh.resolution == resolution;
                ok.then(|| p.result.as_ref().ok().map(|o| o.timings_s.total_s)).flatten()
            })
        })
    }

    pub fn freshness(&self, k: usize) -> Freshness {
        let slot = &self.slots[k];
        let Some(p) = &slot.shown else { return Freshness::None };
        if p.tag != self.eye_revision || p.plan != *slot.plan() {
            return Freshness::Stale;
        }
        let res = p.options.mesh.resolution;
        if slot.draft.is_some() || res == self.resolution { Freshness::Current } else { Freshness::Refining }
    }

    /// What a stale result (`Freshness::Stale`) shows, for the "updating" labels: the patient settings
    /// before the last change of the eye, or an earlier plan.
    pub fn stale_source(&self, k: usize) -> &'static str {
        match &self.slots[k].shown {
            Some(p) if p.tag != self.eye_revision => "the previous patient settings",
            _ => "an earlier plan",
        }
    }

    /// Whether either worker still has work for the plans on screen.
    pub fn settled(&self) -> bool {
        self.reading.is_none()
            && (0..2).all(|k| {
                let s = &self.slots[k];
                s.idle() && (s.failure.is_some() || self.freshness(k) == Freshness::Current)
            })
    }

    pub fn cancel(&mut self, k: usize) {
        self.slots[k].cancel();
        self.info(format!("Plan {}: solve cancelled; the map shows the last finished result.", self.slots[k].name));
    }

    /// Re-solve slot k's plan (after a cancel).
    pub fn resolve(&mut self, k: usize) {
        self.slots[k].refine = None;
        self.request(k);
    }

    // ---- the eye -------------------------------------------------------------------------------------

    /// Install the eye `base` (read from `source`) with `settings`' material, IOP and boundary.
    fn rebuild_eye(&mut self, source: EyeSource, base: Arc<Eye>, settings: EyeSettings) -> Result<(), Error> {
        check_range("Young's modulus E", settings.young_mpa, YOUNG_MPA_RANGE, "MPa")?;
        check_range("Poisson's ratio", settings.poisson, POISSON_RANGE, "")?;
        check_range("IOP", settings.iop_mmhg, IOP_MMHG_RANGE, "mmHg")?;
        let mut eye = Eye::clone(&base);
        eye.material = Material::Linear { young_mpa: settings.young_mpa, poisson: settings.poisson };
        eye.iop_mmhg = settings.iop_mmhg;
        eye.boundary = settings.boundary;
        self.loaded = Some((source, base));
        self.eye = Arc::new(eye);
        self.settings = settings;
        self.eye_revision += 1;
        for k in 0..2 {
            if let Err(e) = self.validate(&self.slots[k].doc.plan.clone()) {
                let msg = format!("Plan {} does not fit this eye: {e}", self.slots[k].name);
                self.error(msg);
            }
        }
        self.resubmit_all();
        self.write_autosave();
        Ok(())
    }

    /// Change the eye; on an error (a broken file, a value out of range) say so and keep the eye as it was.
    /// Files already read are not read again unless their paths change; files not yet read are read on a
    /// thread of their own (see `reading`), and the eye on screen stays until they are.
    pub fn set_eye(&mut self, settings: EyeSettings) -> bool {
        if settings == self.settings {
            return true;
        }
        // A patient file newly chosen sets the material, IOP and boundary (the panel then follows it).
        let values = if settings.patient_file.is_some() && settings.patient_file != self.settings.patient_file {
            FileValues::Adopt
        } else {
            FileValues::Keep
        };
        self.apply_eye(settings, values)
    }

    /// Read the eye's files again, as when the user loads a file anew (it may have been edited since), and
    /// apply `settings`; a patient file's values are taken again, as when it was first chosen.
    pub fn reload_eye(&mut self, settings: EyeSettings) -> bool {
        self.loaded = None;
        let values = if settings.patient_file.is_some() { FileValues::Adopt } else { FileValues::Keep };
        self.apply_eye(settings, values)
    }

    fn apply_eye(&mut self, settings: EyeSettings, values: FileValues) -> bool {
        let source = EyeSource::of(&settings);
        let base = match &self.loaded {
            Some((s, base)) if *s == source => Arc::clone(base),
            // A schematic eye is a formula: nothing to wait for. Chosen while files are read, it is the
            // later choice.
            _ if !source.has_files() => {
                self.reading = None;
                Arc::new(source.schematic.eye())
            }
            _ => return self.start_reading(source, settings, values),
        };
        self.install_eye(source, base, settings)
    }

    fn install_eye(&mut self, source: EyeSource, base: Arc<Eye>, settings: EyeSettings) -> bool {
        match self.rebuild_eye(source, base, settings) {
            Ok(()) => true,
            Err(e) => {
                self.error(format!("{e}. The eye was left as it was."));
                false
            }
        }
    }

    fn start_reading(&mut self, source: EyeSource, settings: EyeSettings, values: FileValues) -> bool {
        let (send, result) = std::sync::mpsc::channel();
        let (reader, notify) = (source.clone(), Arc::clone(&self.notify));
        let spawned = std::thread::Builder::new().name("eye reader".into()).spawn(move || {
            // Nobody is waiting if the read was superseded or cancelled: then there is nothing to do.
            let _ = send.send(reader.read());
            notify();
        });
        if let Err(e) = spawned {
            self.error(format!("Cannot start reading {}: {e}. The eye was left as it was.", source.describe()));
            return false;
        }
        // A newer read replaces an older one, whose result is then dropped.
        self.reading = Some(Reading { source, settings, values, before: self.settings.clone(), result });
        true
    }

    /// The files being read for the next eye, as "patient p.json, topography t.csv".
    pub fn reading(&self) -> Option<String> {
        self.reading.as_ref().map(|r| r.source.describe())
    }

    /// Stop waiting for the files being read; the eye stays as it is.
    pub fn cancel_reading(&mut self) {
        if let Some(r) = self.reading.take() {
            self.info(format!("Stopped reading {}; the eye was left as it was.", r.source.describe()));
        }
    }

    /// Install the eye a reader thread finished, if it has. Returns true if anything changed.
    fn take_read_eye(&mut self) -> bool {
        let Some(r) = &self.reading else { return false };
        let read = match r.result.try_recv() {
            Err(std::sync::mpsc::TryRecvError::Empty) => return false,
            Ok(read) => read,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                Err(Error::Invalid(format!("reading {} stopped without a result", r.source.describe())))
            }
        };
        let Some(r) = self.reading.take() else { return false };
        let eye = match read {
            Ok(eye) => eye,
            Err(e) => {
                self.error(format!("{e}. The eye was left as it was."));
                return true;
            }
        };
        let mut settings = r.settings;
        if r.values == FileValues::Adopt {
            let Material::Linear { young_mpa, poisson } = eye.material;
            (settings.young_mpa, settings.poisson) = (young_mpa, poisson);
            settings.iop_mmhg = eye.iop_mmhg;
            settings.boundary = eye.boundary;
        }
        // A value changed while the files were read is later than both the request and the file: it stands.
        let (before, now) = (&r.before, &self.settings);
        if now.young_mpa != before.young_mpa {
            settings.young_mpa = now.young_mpa;
        }
        if now.poisson != before.poisson {
            settings.poisson = now.poisson;
        }
        if now.iop_mmhg != before.iop_mmhg {
            settings.iop_mmhg = now.iop_mmhg;
        }
        if now.boundary != before.boundary {
            settings.boundary = now.boundary;
        }
        self.install_eye(r.source, Arc::new(eye), settings);
        true
    }

    pub fn set_resolution(&mut self, resolution: Resolution) {
        if resolution != self.resolution {
            self.resolution = resolution;
            self.resubmit_all();
            self.write_autosave();
        }
    }

    // ---- files ---------------------------------------------------------------------------------------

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
    pub fn install_plan(&mut self, k: usize, doc: PlanDocument) {
        self.slots[k].doc = doc;
        self.slots[k].selected = None;
        self.slots[k].draft = None;
        self.request(k);
        self.write_autosave();
    }

    pub fn open_plan(&mut self, k: usize, path: &Path) -> bool {
        match self.read_plan(path) {
            Some(doc) => {
                self.install_plan(k, doc);
                true
            }
            None => false,
        }
    }

    pub fn save_plan(&mut self, k: usize, path: Option<PathBuf>) -> bool {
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

    pub fn new_plan(&mut self, k: usize) {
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
        for (k, sp) in session.plans.iter().enumerate().take(2) {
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

fn check_range(what: &str, v: f64, (lo, hi): (f64, f64), unit: &str) -> Result<(), Error> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Error::Invalid(format!(
            "{what} = {} {unit} is outside {lo}..{hi} {unit}",
            keratoplan_core::error::shown(v)
        )))
    }
}
