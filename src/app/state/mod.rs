//! The planner's state, apart from any widget: the patient's eye, plans A and B with their histories, one
//! background worker per plan, which result is shown and whether it is current. Every edit goes through
//! here; egui code only reads it and calls these methods.

use std::sync::Arc;
use std::time::{Duration, Instant};

use keratoplan_core::cornea::{Eye, SchematicEye};
use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::{Depth, Plan, Preset, cuts_for};
use keratoplan_core::study::{Outcome, SimulationOptions};

mod editing;
mod eye;
mod files;
mod solving;

use self::eye::{EyeSource, Reading};
use super::document::{Autosave, EyeSettings, PlanDocument, Session};
use super::tools::{Snap, Tool};
use super::worker::{Published, SceneSpec, Worker};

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
    /// A dragged cut's preview for the current plan and eye, from the patient's stress-free reference
    /// carried onto its mesh (`study::Solve::DragPreview`): never shown as final; the final solve follows
    /// the release.
    DragPreview,
    /// Solved for an earlier plan or eye: the map does not show what is being edited.
    Stale,
}

/// A message for the user, kept until dismissed.
#[derive(Debug, Clone, PartialEq)]
pub struct Message {
    pub text: String,
    pub error: bool,
}

/// Plan A or plan B.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PlanId {
    A,
    B,
}

impl PlanId {
    pub const BOTH: [PlanId; 2] = [PlanId::A, PlanId::B];

    /// The plan beside this one.
    pub fn other(self) -> PlanId {
        match self {
            PlanId::A => PlanId::B,
            PlanId::B => PlanId::A,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            PlanId::A => "A",
            PlanId::B => "B",
        }
    }

    /// 0 for A, 1 for B: the order of the session file's plans and of the compare view's panels.
    pub fn index(self) -> usize {
        match self {
            PlanId::A => 0,
            PlanId::B => 1,
        }
    }
}

/// One value for each of plans A and B.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PerPlan<T>(pub [T; 2]);

impl<T> PerPlan<T> {
    pub fn iter(&self) -> impl Iterator<Item = &T> {
        self.0.iter()
    }
}

impl<T> std::ops::Index<PlanId> for PerPlan<T> {
    type Output = T;
    fn index(&self, id: PlanId) -> &T {
        &self.0[id.index()]
    }
}

impl<T> std::ops::IndexMut<PlanId> for PerPlan<T> {
    fn index_mut(&mut self, id: PlanId) -> &mut T {
        &mut self.0[id.index()]
    }
}

/// One of the two plans with its worker and results.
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
    /// A plan whose preview must be followed by the chosen resolution.
    refine: Option<Refinement>,
    /// The last results, newest last; each knows the eye revision it was computed for (its tag).
    cache: Vec<Arc<Published>>,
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
    /// How live the map stayed during the current or last drag, where measured (`--drag-report`).
    pub drag_live: Option<DragLive>,
}

/// A plan (for the eye of `eye_revision`) whose preview, once published, is to be refined on the chosen
/// mesh.
#[derive(Debug, Clone, PartialEq)]
struct Refinement {
    eye_revision: u64,
    plan: Plan,
}

/// The eye as read from its files, with where it was read from.
struct LoadedEye {
    source: EyeSource,
    eye: Arc<Eye>,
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

impl DragLive {
    fn began(now: Instant) -> Self {
        Self { updated: Some(now), ..Self::default() }
    }

    /// The pointer moved: how old the map is now counts.
    fn moved(&mut self, now: Instant) {
        if let Some(updated) = self.updated {
            self.longest_wait_ms = self.longest_wait_ms.max((now - updated).as_secs_f64() * 1e3);
        }
    }

    /// The map showed a newer preview.
    fn shown_newer(&mut self, now: Instant) {
        self.previews += 1;
        self.updated = Some(now);
    }
}

impl Slot {
    fn new(id: PlanId, plan: Plan, notify: impl Fn() + Send + 'static) -> std::io::Result<Self> {
        Ok(Self {
            name: id.name(),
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
            drag_live: None,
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

    /// Where a running finite-strain solve's Newton iterations are.
    pub fn newton_progress(&self) -> Option<keratoplan_core::study::SolveProgress> {
        self.worker.newton_progress()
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
    pub slots: PerPlan<Slot>,
    /// Which plan the editor and the mouse act on.
    pub active: PlanId,
    pub compare: bool,
    pub tool: Tool,
    pub snap: Snap,
    /// Depth of newly drawn incisions.
    pub new_depth: Depth,
    pub messages: Vec<Message>,
    pub autosave: Option<Autosave>,
    /// An autosave left by a run that did not exit cleanly, offered back to the user.
    pub recovered: Option<Session>,
    /// Whether drags measure how live the map stays (`Slot::drag_live`), for the drag report.
    pub measure_drag_liveness: bool,
    /// View and displacement scale the workers build scenes for (the viewport's current ones).
    pub scene_hint: Option<SceneSpec>,
    /// The eye as read from its schematic, patient file and topography, before the panel's material, IOP
    /// and boundary: changing those does not read the files again (a file moved or deleted since it was
    /// loaded would otherwise refuse an IOP change, and one edited since would change the cornea unasked).
    loaded: Option<LoadedEye>,
    /// Files being read for the next eye (a 1440-meridian topography takes most of a second).
    reading: Option<Reading>,
    /// Asks the UI to repaint (a reader thread finished).
    notify: Arc<dyn Fn() + Send + Sync>,
}

impl Planner {
    /// A planner on the eye of `eye` (`EyeSettings::default()`: the default eye; a patient file is read and
    /// its values taken as when the Patient page loads it, and a value the page would refuse is refused
    /// with a message, the default eye kept) with plan A = `plan` and plan B = paired 60 deg arcs. `notify` asks the UI to repaint
    /// (called from the worker threads).
    pub fn new(
        plan: Plan,
        eye: EyeSettings,
        resolution: Resolution,
        autosave: Option<Autosave>,
        notify: impl Fn() + Send + Sync + Clone + 'static,
    ) -> std::io::Result<Self> {
        let settings = EyeSettings::default();
        let base = Arc::new(SchematicEye::Default.eye());
        let (recovered, unreadable) = match autosave.as_ref().and_then(|a| a.take_previous()) {
            Some(Ok(session)) => (Some(session), None),
            Some(Err(e)) => (None, Some(e)),
            None => (None, None),
        };
        let mut planner = Self {
            eye: Arc::clone(&base),
            loaded: Some(LoadedEye { source: EyeSource::of(&settings), eye: base }),
            settings,
            eye_revision: 1,
            resolution,
            slots: PerPlan([
                Slot::new(PlanId::A, plan, notify.clone())?,
                Slot::new(PlanId::B, Preset::Arcs60.plan(), notify.clone())?,
            ]),
            active: PlanId::A,
            compare: false,
            tool: Tool::Select,
            snap: Snap::default(),
            new_depth: Depth::fraction(0.9),
            messages: vec![],
            autosave,
            recovered,
            scene_hint: None,
            measure_drag_liveness: false,
            reading: None,
            notify: Arc::new(notify),
        };
        if let Some(e) = unreadable {
            planner.error(format!("The last session's autosave could not be read: {e}"));
        }
        if eye == planner.settings || !planner.set_eye(eye) {
            planner.resubmit_all();
        }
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
}
