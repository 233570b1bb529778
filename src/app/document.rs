//! A plan being edited: the plan, its undo/redo history, where it is saved and whether it has changed since;
//! and the autosave file that lets a crash lose nothing. No egui types here.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use keratoplan_core::cornea::{Boundary, Eye, Material, Reference, SchematicEye, ScleraShell};
use keratoplan_core::error::Error;
use keratoplan_core::mesh::Resolution;
use keratoplan_core::plan::{Plan, load_plan, parse_plan, plan_to_json};

/// Undo steps kept per plan.
const HISTORY_LIMIT: usize = 200;
/// Edits of the same field closer together than this are one undo step (a dragged number).
const COALESCE: Duration = Duration::from_millis(800);

/// One plan in the editor.
#[derive(Debug, Clone)]
pub struct PlanDocument {
    pub plan: Plan,
    /// Where it was loaded from or saved to.
    pub path: Option<PathBuf>,
    /// The plan as last saved or loaded, or as the document began (a built-in plan nobody changed has
    /// nothing to lose); None: work that exists nowhere else (restored from the autosave).
    saved: Option<Plan>,
    undo: Vec<Plan>,
    redo: Vec<Plan>,
    /// The field the last edit changed and when, for coalescing.
    last_edit: Option<(String, Instant)>,
}

impl PlanDocument {
    pub fn new(plan: Plan) -> Self {
        Self { saved: Some(plan.clone()), plan, path: None, undo: vec![], redo: vec![], last_edit: None }
    }

    /// Whether closing would lose work: the plan differs from what was saved, loaded or started with.
    pub fn is_dirty(&self) -> bool {
        self.saved.as_ref() != Some(&self.plan)
    }

    /// Replace the plan by an edited one, recording an undo step. `field` names what changed: consecutive
    /// edits of the same field within a short time are one step. No-op edits record nothing.
    pub fn edit(&mut self, plan: Plan, field: Option<&str>) {
        if plan == self.plan {
            return;
        }
        let now = Instant::now();
        let coalesce = match (&self.last_edit, field) {
            (Some((last, at)), Some(f)) => last == f && now.duration_since(*at) < COALESCE,
            _ => false,
        };
        if !coalesce {
            self.undo.push(std::mem::replace(&mut self.plan, plan));
            if self.undo.len() > HISTORY_LIMIT {
                self.undo.remove(0);
            }
        } else {
            self.plan = plan;
        }
        self.redo.clear();
        self.last_edit = field.map(|f| (f.to_string(), now));
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn undo(&mut self) -> bool {
        match self.undo.pop() {
            Some(previous) => {
                self.redo.push(std::mem::replace(&mut self.plan, previous));
                self.last_edit = None;
                true
            }
            None => false,
        }
    }

    pub fn redo(&mut self) -> bool {
        match self.redo.pop() {
            Some(next) => {
                self.undo.push(std::mem::replace(&mut self.plan, next));
                self.last_edit = None;
                true
            }
            None => false,
        }
    }

    /// Read a plan file; the document is replaced only if the file is valid.
    pub fn open(path: &Path) -> Result<Self, Error> {
        let plan = load_plan(path)?;
        Ok(Self { saved: Some(plan.clone()), plan, path: Some(path.to_path_buf()), ..Self::new(Plan::empty("")) })
    }

    /// Write the plan (to a temporary file first, so a failed write never truncates the old one).
    pub fn save_as(&mut self, path: &Path) -> Result<(), Error> {
        write_atomically(path, &plan_to_json(&self.plan))?;
        self.path = Some(path.to_path_buf());
        self.saved = Some(self.plan.clone());
        Ok(())
    }
}

fn read_session(path: &Path) -> Option<Result<Session, Error>> {
    let text = std::fs::read_to_string(path).ok()?;
    Some(serde_json::from_str(&text).map_err(|e| {
        Error::Input(keratoplan_core::error::InputError::new(
            path.display().to_string(),
            format!("unreadable autosave: {e}"),
        ))
    }))
}

pub fn write_atomically(path: &Path, text: &str) -> Result<(), Error> {
    let tmp = path.with_extension("tmp-keratoplan");
    std::fs::write(&tmp, text).map_err(|source| Error::Write { path: tmp.clone(), source })?;
    std::fs::rename(&tmp, path).map_err(|source| Error::Write { path: path.to_path_buf(), source })
}

/// The patient settings the planner can recreate an eye from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "EyeSettingsFile")]
pub struct EyeSettings {
    pub schematic: SchematicEye,
    /// A patient file, if one was loaded (it replaces the schematic eye).
    pub patient_file: Option<PathBuf>,
    /// A topography file applied to the anterior surface.
    pub topography_file: Option<PathBuf>,
    /// The stroma's model and its parameters.
    pub material: Material,
    pub iop_mmhg: f64,
    pub boundary: Boundary,
    /// The scleral shell, modelled when `boundary` is the sclera.
    pub sclera: ScleraShell,
    /// The geometry the models inflate from.
    pub reference: Reference,
    /// The patient's age (years); None: the calibration's reference age.
    pub age_years: Option<f64>,
}

/// `EyeSettings` as autosaves hold them: earlier ones have the linear material's `young_mpa` and `poisson`
/// instead of `material`, and no shell (the default one).
#[derive(Deserialize)]
struct EyeSettingsFile {
    schematic: SchematicEye,
    patient_file: Option<PathBuf>,
    topography_file: Option<PathBuf>,
    material: Option<Material>,
    young_mpa: Option<f64>,
    poisson: Option<f64>,
    iop_mmhg: f64,
    boundary: Boundary,
    #[serde(default)]
    sclera: ScleraShell,
    /// Absent in autosaves older than the stress-free reference, which were all from the measured shape.
    #[serde(default = "as_measured")]
    reference: Reference,
    #[serde(default)]
    age_years: Option<f64>,
}

fn as_measured() -> Reference {
    Reference::AsMeasured
}

impl From<EyeSettingsFile> for EyeSettings {
    fn from(f: EyeSettingsFile) -> Self {
        // Autosaves older than the material models were the seed's linear cornea.
        let material = f.material.unwrap_or_else(|| {
            let mut m = Material::SEED_LINEAR;
            for (name, v) in [("young_mpa", f.young_mpa), ("poisson", f.poisson)] {
                if let Some(v) = v {
                    m.set(name, v);
                }
            }
            m
        });
        EyeSettings {
            schematic: f.schematic,
            patient_file: f.patient_file,
            topography_file: f.topography_file,
            material,
            iop_mmhg: f.iop_mmhg,
            boundary: f.boundary,
            sclera: f.sclera,
            reference: f.reference,
            age_years: f.age_years,
        }
    }
}

impl EyeSettings {
    /// The default eye's settings with the seed's cornea: linear, E 3 MPa, nu 0.45, from the measured shape.
    pub fn seed_linear() -> Self {
        Self { material: Material::SEED_LINEAR, reference: Reference::AsMeasured, ..Self::default() }
    }

    /// Take the values the panel holds over the eye's geometry (material, IOP, boundary, shell, reference,
    /// age) from `eye`, as a newly loaded patient file sets them.
    pub fn take_values_of(&mut self, eye: &Eye) {
        self.material = eye.material;
        self.iop_mmhg = eye.iop_mmhg;
        self.boundary = eye.boundary;
        self.sclera = eye.sclera;
        self.reference = eye.reference;
        self.age_years = eye.age_years;
    }

    /// Set those values of `eye` (its geometry stays).
    pub fn apply_values_to(&self, eye: &mut Eye) {
        eye.material = self.material;
        eye.iop_mmhg = self.iop_mmhg;
        eye.boundary = self.boundary;
        eye.sclera = self.sclera;
        eye.reference = self.reference;
        eye.age_years = self.age_years;
    }
}

impl Default for EyeSettings {
    /// The built-in default eye's values.
    fn default() -> Self {
        let eye = SchematicEye::Default.eye();
        Self {
            schematic: SchematicEye::Default,
            patient_file: None,
            topography_file: None,
            material: eye.material,
            iop_mmhg: eye.iop_mmhg,
            boundary: eye.boundary,
            sclera: eye.sclera,
            reference: eye.reference,
            age_years: eye.age_years,
        }
    }
}

/// What the autosave file holds: everything needed to rebuild the session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Session {
    pub version: u32,
    pub eye: EyeSettings,
    pub resolution: Resolution,
    /// Plans A and B, each as plan-file JSON, with the file each belongs to.
    pub plans: Vec<SessionPlan>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionPlan {
    pub path: Option<PathBuf>,
    pub plan_json: String,
}

impl SessionPlan {
    pub fn of(doc: &PlanDocument) -> Self {
        Self { path: doc.path.clone(), plan_json: plan_to_json(&doc.plan) }
    }
    /// A document holding the autosaved plan, marked as changed (it was not saved by the user).
    pub fn restore(&self, file: &str) -> Result<PlanDocument, Error> {
        let plan = parse_plan(file, &self.plan_json)?;
        let mut doc = PlanDocument::new(plan);
        doc.path = self.path.clone();
        // Compare against the file on disk if it is still there, so an unchanged plan is not dirty.
        doc.saved = self.path.as_deref().and_then(|p| load_plan(p).ok());
        Ok(doc)
    }
}

/// The autosave file: written after every change, removed on a clean exit, offered back at the next start
/// if it is still there (the program did not exit cleanly).
#[derive(Debug, Clone)]
pub struct Autosave {
    pub path: PathBuf,
}

impl Autosave {
    /// `KERATOPLAN_AUTOSAVE_DIR`, else `$XDG_STATE_HOME/keratoplan`, else `~/.local/state/keratoplan`, else
    /// the working directory.
    pub fn default_location() -> Self {
        let dir = std::env::var_os("KERATOPLAN_AUTOSAVE_DIR")
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("XDG_STATE_HOME").map(|d| PathBuf::from(d).join("keratoplan")))
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/state/keratoplan")))
            .unwrap_or_else(|| PathBuf::from("."));
        Self { path: dir.join("autosave.json") }
    }

    pub fn write(&self, session: &Session) -> Result<(), Error> {
        if let Some(dir) = self.path.parent() {
            std::fs::create_dir_all(dir).map_err(|source| Error::Write { path: dir.to_path_buf(), source })?;
        }
        let text = serde_json::to_string_pretty(session).map_err(|e| Error::Invalid(e.to_string()))?;
        write_atomically(&self.path, &text)
    }

    /// The session left by a run that did not exit cleanly (the file as it is, without moving it).
    pub fn read(&self) -> Option<Result<Session, Error>> {
        read_session(&self.path)
    }

    /// Where a crashed run's session is kept while the user decides: this run writes its own autosave
    /// from the first edit, so the old one is moved aside rather than overwritten.
    pub fn previous_path(&self) -> PathBuf {
        self.path.with_file_name("autosave-previous.json")
    }

    /// Move a crashed run's autosave aside and return it (also one already moved aside by a run that
    /// crashed before the user decided).
    pub fn take_previous(&self) -> Option<Result<Session, Error>> {
        let previous = self.previous_path();
        if self.path.exists()
            && let Err(source) = std::fs::rename(&self.path, &previous)
        {
            return Some(Err(Error::Write { path: previous, source }));
        }
        read_session(&previous)
    }

    /// The user restored or discarded the previous session.
    pub fn forget_previous(&self) {
        // Nothing to do if it is already gone.
        let _ = std::fs::remove_file(self.previous_path());
    }

    pub fn remove(&self) {
        // Nothing to do if it is already gone.
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use keratoplan_core::plan::Preset;

    #[test]
    fn undo_redo_and_coalescing() {
        let mut doc = PlanDocument::new(Preset::Rk4.plan());
        assert!(!doc.can_undo());
        doc.edit(Preset::Rk8.plan(), None);
        doc.edit(Preset::Arcs45.plan(), Some("axis"));
        // Same field right away: one step.
        doc.edit(Preset::Arcs60.plan(), Some("axis"));
        assert!(doc.undo());
        assert_eq!(doc.plan, Preset::Rk8.plan());
        assert!(doc.undo());
        assert_eq!(doc.plan, Preset::Rk4.plan());
        assert!(!doc.undo());
        assert!(doc.redo());
        assert!(doc.redo());
        assert_eq!(doc.plan, Preset::Arcs60.plan());
        doc.undo();
        doc.edit(Preset::TCuts.plan(), None);
        assert!(!doc.can_redo(), "a new edit drops the redo branch");
    }

    #[test]
    fn save_marks_clean_and_autosave_round_trips() {
        let dir = tempfile::tempdir().expect("tmp");
        let mut doc = PlanDocument::new(Preset::Rk4.plan());
        assert!(!doc.is_dirty(), "an untouched built-in plan has nothing to lose");
        doc.edit(Preset::Rk8.plan(), None);
        assert!(doc.is_dirty());
        doc.edit(Preset::Rk4.plan(), None);
        let file = dir.path().join("rk4.json");
        doc.save_as(&file).expect("saves");
        assert!(!doc.is_dirty());
        doc.edit(Preset::Rk8.plan(), None);
        assert!(doc.is_dirty());
        let reopened = PlanDocument::open(&file).expect("reads");
        assert_eq!(reopened.plan, Preset::Rk4.plan());
        assert!(!reopened.is_dirty());

        let autosave = Autosave { path: dir.path().join("state/autosave.json") };
        assert!(autosave.read().is_none());
        let session = Session {
            version: 1,
            eye: EyeSettings {
                material: Material::Linear { young_mpa: 2.5, poisson: 0.45 },
                boundary: Boundary::Clamped,
                ..EyeSettings::default()
            },
            resolution: Resolution::Standard,
            plans: vec![SessionPlan::of(&doc), SessionPlan::of(&PlanDocument::new(Preset::Arcs60.plan()))],
        };
        autosave.write(&session).expect("writes");
        let back = autosave.read().expect("present").expect("parses");
        assert_eq!(back, session);
        let restored = back.plans[0].restore("autosave").expect("plan parses");
        assert_eq!(restored.plan, Preset::Rk8.plan());
        assert!(restored.is_dirty(), "differs from the saved file");
        // A new run moves the crashed run's file aside, so its own autosaves cannot overwrite it.
        let previous = autosave.take_previous().expect("present").expect("parses");
        assert_eq!(previous, session);
        assert!(autosave.read().is_none());
        autosave.write(&Session { plans: vec![], ..session.clone() }).expect("writes");
        assert_eq!(autosave.take_previous().expect("still offered").expect("parses").plans.len(), 0);
        autosave.forget_previous();
        autosave.remove();
        assert!(autosave.read().is_none() && autosave.take_previous().is_none());
    }
}
