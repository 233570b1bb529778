//! The patient's eye: where its geometry comes from, reading its files on a thread of their own, and
//! the panel's material, IOP and boundary on top.

use std::path::PathBuf;
use std::sync::Arc;

use keratoplan_core::cornea::{Eye, IOP_MMHG_RANGE, SchematicEye, eye_with_topography, load_patient};
use keratoplan_core::error::Error;
use keratoplan_core::tissue::AGE_RANGE_YEARS;

use super::super::document::EyeSettings;
use super::{LoadedEye, PlanId, Planner};

impl Planner {
    /// Install the eye `base` (read from `source`) with `settings`' material, IOP and boundary.
    fn rebuild_eye(&mut self, source: EyeSource, base: Arc<Eye>, settings: EyeSettings) -> Result<(), Error> {
        let eye = eye_of(&base, &settings)?;
        self.loaded = Some(LoadedEye { source, eye: base });
        self.eye = Arc::new(eye);
        self.settings = settings;
        self.eye_revision += 1;
        for k in PlanId::BOTH {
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

    pub(super) fn apply_eye(&mut self, settings: EyeSettings, values: FileValues) -> bool {
        let source = EyeSource::of(&settings);
        let base = match &self.loaded {
            Some(loaded) if loaded.source == source => Arc::clone(&loaded.eye),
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
    pub(super) fn take_read_eye(&mut self) -> bool {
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
            settings.take_values_of(&eye);
        }
        // A value changed while the files were read is later than both the request and the file: it stands.
        let (before, now) = (&r.before, &self.settings);
        if now.material != before.material {
            settings.material = now.material;
        }
        if now.iop_mmhg != before.iop_mmhg {
            settings.iop_mmhg = now.iop_mmhg;
        }
        if now.boundary != before.boundary {
            settings.boundary = now.boundary;
        }
        if now.sclera != before.sclera {
            settings.sclera = now.sclera;
        }
        if now.reference != before.reference {
            settings.reference = now.reference;
        }
        if now.age_years != before.age_years {
            settings.age_years = now.age_years;
        }
        self.install_eye(r.source, Arc::new(eye), settings);
        true
    }
}

/// An eye being read on a thread of its own.
pub(super) struct Reading {
    source: EyeSource,
    /// What was asked for, and the settings on screen when it was.
    settings: EyeSettings,
    values: FileValues,
    before: EyeSettings,
    result: std::sync::mpsc::Receiver<Result<Eye, Error>>,
}

/// Where an eye's geometry comes from.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct EyeSource {
    schematic: SchematicEye,
    patient_file: Option<PathBuf>,
    topography_file: Option<PathBuf>,
}

impl EyeSource {
    pub(super) fn of(s: &EyeSettings) -> Self {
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

/// The eye `base` with `settings`' material, IOP, boundary, shell, reference and age, each checked.
fn eye_of(base: &Eye, settings: &EyeSettings) -> Result<Eye, Error> {
    settings.material.check().map_err(|(field, why)| Error::Invalid(format!("material.{field}: {why}")))?;
    check_range("IOP", settings.iop_mmhg, IOP_MMHG_RANGE, "mmHg")?;
    if let Some(age) = settings.age_years {
        check_range("Age", age, AGE_RANGE_YEARS, "years")?;
    }
    settings.sclera.check(base.limbus_radius_mm()).map_err(|(field, why)| Error::Invalid(format!("{field}: {why}")))?;
    let mut eye = base.clone();
    settings.apply_values_to(&mut eye);
    Ok(eye)
}

/// How a change of the eye treats a patient file's material, IOP and boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum FileValues {
    /// A newly chosen patient file sets them (the panel's values then follow the file).
    Adopt,
    /// The settings' values stand as given (a restored session, whose values the user may have edited).
    Keep,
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
