//! The patient's stress-free reference, recovered once per patient and mesh options and kept: in memory for
//! the process (plans A and B, drags, sweeps, fit, validate, reports) and on disk in the user's cache
//! directory. It depends on the patient and the mesh options, not on the plan, so it is recovered on the
//! patient's cut-free mesh; each plan's mesh then starts its own recovery from it, carried over node by node
//! (`mesh::transfer`), and needs a few iterations of the fixed point instead of six to eight from the
//! measured shape.
//!
//! An entry is found by everything it depends on, written out in full (`Key`): the patient as the model
//! sees it (every field but the name), the mesh options, the ordering and this build of the program. The
//! disk entry holds that text and a checksum; an entry that fails to read, whose text differs or whose
//! mesh does not match is recomputed and replaced, never used.

use std::collections::hash_map::DefaultHasher;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex, OnceLock};

use serde::Serialize;

use crate::cornea::Eye;
use crate::fem::reference::{ReferenceReport, Start, recover};
use crate::fem::{FemError, FillOrdering, Problem};
use crate::mesh::{self, Mesh, MeshError, MeshOptions};
use crate::plan::Plan;

/// Patients whose references the memory keeps (the least recently used goes first).
const MEMORY_ENTRIES: usize = 6;

/// The disk format's first bytes; a new layout takes a new one.
const MAGIC: &[u8; 8] = b"KPREF01\n";

/// Where a plan's recovery started from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CacheSource {
    /// Recovered now on the patient's cut-free mesh (and stored).
    Computed,
    /// Found in this process's memory.
    Memory,
    /// Read from the cache directory.
    Disk,
}

/// How a simulate used the patient's reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PatientReferenceUse {
    pub source: CacheSource,
    /// The recovery on the patient's cut-free mesh, when it was computed.
    pub patient: ReferenceReport,
    /// Why a disk entry was not used (it was recomputed and replaced), if one was there.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub discarded: Option<String>,
}

impl PatientReferenceUse {
    /// How the recovery started, for a result's label: ", from the patient's reference (in memory; 6 iterations)".
    pub fn describe(&self) -> String {
        let source = match self.source {
            CacheSource::Computed => "recovered now",
            CacheSource::Memory => "kept in memory",
            CacheSource::Disk => "read from the cache",
        };
        let discarded = if self.discarded.is_some() { ", an unreadable cache entry replaced" } else { "" };
        format!(
            " from the patient's reference ({source}: {} iterations on the uncut mesh{discarded})",
            self.patient.iterations
        )
    }
}

/// Everything a patient's reference depends on, as text, and its hash (the entry's file name).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Key {
    text: String,
    hash: u64,
}

impl Key {
    pub fn new(eye: &Eye, mesh: &MeshOptions, ordering: FillOrdering) -> Self {
        // The name labels results and moves nothing; every other field is the model's.
        let eye = Eye { name: String::new(), ..eye.clone() };
        let text = format!("build {}\neye {eye:?}\nmesh {mesh:?}\nordering {ordering:?}\n", build_identity());
        let mut h = DefaultHasher::new();
        text.hash(&mut h);
        Key { hash: h.finish(), text }
    }

    pub fn file_name(&self) -> String {
        format!("{:016x}.reference", self.hash)
    }
}

/// This build of the program: its version and its executable's size and time, so that an entry made by
/// another build (whose model may answer differently) is never read as this one's.
fn build_identity() -> &'static str {
    static IDENTITY: OnceLock<String> = OnceLock::new();
    IDENTITY.get_or_init(|| {
        let exe = std::env::current_exe().and_then(std::fs::metadata);
        let stamp = exe
            .ok()
            .map(|m| {
                let modified = m.modified().ok().and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok());
                format!("{} bytes, modified {:?}", m.len(), modified.map(|d| d.as_nanos()))
            })
            .unwrap_or_else(|| "executable unknown".into());
        format!("keratoplan {} ({stamp})", env!("CARGO_PKG_VERSION"))
    })
}

/// A patient's recovered reference on its cut-free mesh.
#[derive(Debug)]
pub struct PatientReference {
    key: Key,
    /// The cut-free mesh at the measured nodes.
    mesh: Mesh,
    /// Per node: the stress-free node minus the measured one.
    offsets: Vec<[f64; 3]>,
    /// Per node: the intact model's displacement from the stress-free node.
    displacements: Vec<[f64; 3]>,
    report: ReferenceReport,
}

impl PatientReference {
    pub fn report(&self) -> ReferenceReport {
        self.report
    }

    /// The recovery's starting guess on `mesh` (a plan's mesh of the same patient and options): the
    /// reference and the intact state carried onto its nodes.
    pub fn start_on(&self, mesh: &Mesh) -> Result<Start, FemError> {
        let (offsets, displacements) = if mesh::transfer::same_nodes(&self.mesh, mesh) {
            (self.offsets.clone(), self.displacements.clone())
        } else {
            let mut fields = mesh::transfer::transfer(&self.mesh, &[&self.offsets, &self.displacements], mesh)
                .map_err(FemError::Invalid)?
                .into_iter();
            let mut next = || fields.next().ok_or(FemError::Internal("the transfer returned fewer fields"));
            (next()?, next()?)
        };
        let nodes = mesh.nodes.iter().zip(&offsets).map(|(x, o)| [x[0] + o[0], x[1] + o[1], x[2] + o[2]]).collect();
        Ok(Start { nodes, displacements })
    }
}

/// Why a reference could not be had.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReferenceError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error(transparent)]
    Fem(#[from] FemError),
}

/// Patients' references in memory and, where a directory is given, on disk.
#[derive(Debug, Default)]
pub struct ReferenceCache {
    memory: Mutex<Vec<Arc<PatientReference>>>,
    dir: Option<PathBuf>,
}

/// What the process's shared cache does (`configure_shared`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SharedPolicy {
    /// No cache: every simulate recovers its reference from the measured shape (`--no-cache`).
    Off,
    /// In memory only (the library's default: tests and embedders write nothing to the user's disk).
    Memory,
    /// In memory and in this directory.
    Disk(PathBuf),
}

static SHARED: OnceLock<Option<ReferenceCache>> = OnceLock::new();

/// Sets what the shared cache does; only before its first use (the command line does it at start).
/// Returns false when it was already set.
pub fn configure_shared(policy: SharedPolicy) -> bool {
    let cache = match policy {
        SharedPolicy::Off => None,
        SharedPolicy::Memory => Some(ReferenceCache::in_memory()),
        SharedPolicy::Disk(dir) => Some(ReferenceCache::with_dir(dir)),
    };
    SHARED.set(cache).is_ok()
}

/// The process's shared cache; None where it is off.
pub fn shared() -> Option<&'static ReferenceCache> {
    SHARED.get_or_init(|| Some(ReferenceCache::in_memory())).as_ref()
}

/// The user's cache directory for references: `$KERATOPLAN_CACHE_DIR`, else `$XDG_CACHE_HOME/keratoplan`,
/// else `~/.cache/keratoplan` (None where there is no home).
pub fn default_dir() -> Option<PathBuf> {
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    var("KERATOPLAN_CACHE_DIR")
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("keratoplan")))
        .or_else(|| var("HOME").map(|h| h.join(".cache").join("keratoplan")))
        .map(|d| d.join("references"))
}

impl ReferenceCache {
    pub fn in_memory() -> Self {
        ReferenceCache::default()
    }

    pub fn with_dir(dir: PathBuf) -> Self {
        ReferenceCache { memory: Mutex::default(), dir: Some(dir) }
    }

    fn remember(&self, entry: Arc<PatientReference>) {
        if let Ok(mut memory) = self.memory.lock() {
            memory.retain(|e| e.key != entry.key);
            memory.push(entry);
            let excess = memory.len().saturating_sub(MEMORY_ENTRIES);
            memory.drain(..excess);
        }
    }

    fn recall(&self, key: &Key) -> Option<Arc<PatientReference>> {
        let mut memory = self.memory.lock().ok()?;
        let at = memory.iter().position(|e| &e.key == key)?;
        let entry = memory.remove(at);
        memory.push(entry.clone());
        Some(entry)
    }

    /// The patient's reference for `problem` (built from `eye`) on the mesh options: from memory, from disk,
    /// or recovered now on the cut-free mesh and stored. Two threads asking for the same patient at once may
    /// both recover it (the answers are identical); no lock is held while a recovery runs.
    pub fn get(
        &self,
        eye: &Eye,
        problem: &Problem,
        options: &MeshOptions,
        ordering: FillOrdering,
        cancel: Option<&AtomicBool>,
        progress: &(dyn Fn(usize, crate::fem::newton::Progress) + Sync),
    ) -> Result<(Arc<PatientReference>, CacheSource, Option<String>), ReferenceError> {
        let key = Key::new(eye, options, ordering);
        if let Some(entry) = self.recall(&key) {
            return Ok((entry, CacheSource::Memory, None));
        }
        let mesh = mesh::build(eye, &Plan::empty("intact"), options)?;
        let mut discarded = None;
        if let Some(path) = self.dir.as_ref().map(|d| d.join(key.file_name())) {
            match read(&path, &key, &mesh) {
                Ok(Some((offsets, displacements, report))) => {
                    let entry = Arc::new(PatientReference { key, mesh, offsets, displacements, report });
                    self.remember(entry.clone());
                    return Ok((entry, CacheSource::Disk, None));
                }
                Ok(None) => {}
                Err(why) => discarded = Some(format!("{}: {why}", path.display())),
            }
        }
        let recovered = recover(&mesh, problem, ordering, cancel, progress)?;
        let intact = recovered.intact.ok_or_else(|| {
            FemError::Invalid("the patient's reference is the measured shape; nothing to cache".into())
        })?;
        let offsets =
            recovered.nodes.iter().zip(&mesh.nodes).map(|(r, m)| [r[0] - m[0], r[1] - m[1], r[2] - m[2]]).collect();
        let entry = Arc::new(PatientReference {
            key,
            mesh,
            offsets,
            displacements: intact.displacements,
            report: recovered.report,
        });
        if let Some(dir) = &self.dir {
            // A cache that cannot be written costs the next run its time, nothing else: the result stands.
            let _ = write(dir, &entry);
        }
        self.remember(entry.clone());
        Ok((entry, CacheSource::Computed, discarded))
    }
}

fn checksum(bytes: &[u8]) -> u64 {
    let mut h = DefaultHasher::new();
    bytes.hash(&mut h);
    h.finish()
}

fn put_vectors(out: &mut Vec<u8>, values: &[[f64; 3]]) {
    for v in values {
        for c in v {
            out.extend_from_slice(&c.to_le_bytes());
        }
    }
}

/// The entry's bytes, written to a temporary file and renamed, so that a reader never sees half of one.
fn write(dir: &Path, entry: &PatientReference) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut out = Vec::with_capacity(64 + entry.key.text.len() + 48 * entry.offsets.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(entry.key.text.len() as u64).to_le_bytes());
    out.extend_from_slice(entry.key.text.as_bytes());
    out.extend_from_slice(&(entry.offsets.len() as u64).to_le_bytes());
    put_vectors(&mut out, &entry.offsets);
    put_vectors(&mut out, &entry.displacements);
    out.extend_from_slice(&(entry.report.iterations as u64).to_le_bytes());
    out.extend_from_slice(&entry.report.max_surface_error_um.to_le_bytes());
    let sum = checksum(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    let path = dir.join(entry.key.file_name());
    let partial = dir.join(format!("{}.{}.partial", entry.key.file_name(), std::process::id()));
    std::fs::write(&partial, &out)?;
    std::fs::rename(&partial, &path)
}

type Fields = (Vec<[f64; 3]>, Vec<[f64; 3]>, ReferenceReport);

/// The entry at `path` for `key` on `mesh`: None where there is none, an error where one is there but
/// cannot be used (truncated, corrupt, another patient's under a colliding name, another mesh).
fn read(path: &Path, key: &Key, mesh: &Mesh) -> Result<Option<Fields>, String> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e.to_string()),
    };
    let body_len = bytes.len().checked_sub(8).ok_or("shorter than its checksum")?;
    let (body, sum) = bytes.split_at(body_len);
    if checksum(body) != u64::from_le_bytes(sum.try_into().map_err(|_| "no checksum")?) {
        return Err("its checksum does not match (a damaged or partly written file)".into());
    }
    let mut r = Reader { bytes: body, at: 0 };
    if r.take(MAGIC.len())? != MAGIC {
        return Err("not a reference entry of this format".into());
    }
    let key_len = r.word()? as usize;
    if r.take(key_len)? != key.text.as_bytes() {
        return Err("it was made for another patient, mesh or build".into());
    }
    let n = r.word()? as usize;
    if n != mesh.nodes.len() {
        return Err(format!("it has {n} nodes where the mesh has {}", mesh.nodes.len()));
    }
    let offsets = r.vectors(n)?;
    let displacements = r.vectors(n)?;
    let iterations = r.word()? as usize;
    let error_um = r.number()?;
    let report =
        ReferenceReport { kind: crate::tissue::Reference::StressFree, iterations, max_surface_error_um: error_um };
    Ok(Some((offsets, displacements, report)))
}

/// Little-endian fields off the front of an entry.
struct Reader<'b> {
    bytes: &'b [u8],
    at: usize,
}

impl<'b> Reader<'b> {
    fn take(&mut self, n: usize) -> Result<&'b [u8], String> {
        let s = self.bytes.get(self.at..self.at + n).ok_or("truncated")?;
        self.at += n;
        Ok(s)
    }

    fn eight(&mut self) -> Result<[u8; 8], String> {
        self.take(8)?.try_into().map_err(|_| "truncated".to_string())
    }

    fn word(&mut self) -> Result<u64, String> {
        self.eight().map(u64::from_le_bytes)
    }

    fn number(&mut self) -> Result<f64, String> {
        self.eight().map(f64::from_le_bytes)
    }

    fn vectors(&mut self, n: usize) -> Result<Vec<[f64; 3]>, String> {
        let v =
            (0..n).map(|_| Ok([self.number()?, self.number()?, self.number()?])).collect::<Result<Vec<_>, String>>()?;
        if v.iter().flatten().all(|x| x.is_finite()) {
            Ok(v)
        } else {
            Err("it holds a value that is not finite".into())
        }
    }
}
