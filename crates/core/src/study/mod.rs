//! Studies of a plan on an eye: simulate (the staged pipeline in `pipeline`: mesh the eye with the plan's cuts,
//! inflate the intact and the incised cornea from the same reference geometry, compare the optics of the two
//! deformed anterior surfaces), sweeps, fit, benchmarks and exports.

pub mod bench;
pub mod calibrate;
pub mod export;
pub mod fit;
pub mod inflation;
pub mod outputs;
pub mod params;
pub mod pipeline;
pub mod references;
pub mod sweep;
pub mod table;
pub mod validate;

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use serde::Serialize;

use crate::cornea::Anterior;
use crate::cornea::{Boundary, Eye, Material};
use crate::fem::{self, ElementMatrices, FemError, FillOrdering, Solution, State};
use crate::mesh::{ElementOrder, Mesh, MeshError, MeshOptions, QualityReport, Resolution};
use crate::optics::{DeformedSurface, Keratometry, Map, SimK, SurfaceQuantity, surface_values};
use crate::plan::Plan;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// The eye cannot be made a model (`crate::model`): a bad pressure, shell or law.
    #[error("model: {0}")]
    Model(FemError),
    #[error("{state:?} model: {source}")]
    Fem { state: State, source: FemError },
    #[error("cancelled")]
    Cancelled,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationOptions {
    pub mesh: MeshOptions,
    pub ordering: FillOrdering,
    /// Rings and meridians of the refractive-change map (over the central `map_radius_mm`).
    pub map_rings: usize,
    pub map_meridians: usize,
    pub map_radius_mm: f64,
    /// Radius of the moving-least-squares fit of the deformed surface (mm); None: by element order
    /// (0.75 mm for quadratic wedges, like the keratometer's 1.5 mm ring; 3 x the far mesh size for linear).
    pub surface_fit_radius_mm: Option<f64>,
    /// Which reference a stress-free model inflates from.
    pub solve: Solve,
}

/// Which stress-free reference a simulate inflates from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solve {
    /// The stress-free shape recovered on the plan's own mesh, to the surface tolerance.
    #[default]
    Final,
    /// A dragged cut's map: the patient's kept stress-free shape and intact state carried onto the plan's
    /// mesh and not recovered again; both models still solved to equilibrium from the carried state. Only
    /// a stress-free model with a reference cache has a kept shape; every other simulate is `Final`, and
    /// the result says which it is (`Response`).
    DragPreview,
}

/// Whether a result is final or a dragged cut's preview (`Solve`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Response {
    Final,
    /// From the patient's reference carried onto this mesh (its surface error is `reference`'s).
    DragPreview,
}

impl SimulationOptions {
    pub fn new(resolution: Resolution) -> Self {
        let order = match resolution {
            Resolution::Preview => ElementOrder::Linear,
            _ => ElementOrder::Quadratic,
        };
        Self {
            mesh: MeshOptions::new(resolution, order),
            ordering: FillOrdering::Auto,
            map_rings: 46,
            map_meridians: 72,
            map_radius_mm: 4.5,
            surface_fit_radius_mm: None,
            solve: Solve::Final,
        }
    }
}

/// Keratometric change along the horizontal and vertical meridians (D).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MeridianChange {
    pub horizontal: f64,
    pub vertical: f64,
}

/// The intact cornea at IOP.
#[derive(Debug, Clone, Serialize)]
pub struct IntactSummary {
    pub apex_displacement_mm: [f64; 3],
    pub sim_k: SimK,
    pub keratometry: Keratometry,
    pub central_power_d: f64,
    pub unknowns: usize,
    pub relative_residual: f64,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Timings {
    pub mesh_s: f64,
    pub solve_s: f64,
    pub intact_factor_solve_s: f64,
    pub incised_factor_solve_s: f64,
    /// Per stage of each inflation: pattern, symbolic analysis, assembly, factorisation and solve.
    pub intact: fem::SolveTimings,
    pub incised: fem::SolveTimings,
    pub optics_s: f64,
    pub total_s: f64,
}

/// What every result was computed from.
#[derive(Debug, Clone, Serialize)]
pub struct ComputedFrom {
    pub patient: String,
    pub eye: String,
    pub plan: String,
    pub resolution: Resolution,
    pub element_order: ElementOrder,
    /// What carries the cornea's edge.
    pub boundary: Boundary,
    /// The stroma's model and parameters (every model but linear solved at finite strain).
    pub material: Material,
    /// The geometry inflated from: the measured cornea or its recovered stress-free shape.
    pub reference: crate::cornea::Reference,
    /// The age the cornea's law was taken at (`Material::at_age`).
    pub age: Age,
    /// The cornea's law at that age, as solved (`material` is the patient's, at the reference age).
    pub solved_material: Material,
    pub ordering: FillOrdering,
    /// Radius (mm) of the moving-least-squares fit that smooths the deformed surface.
    pub surface_fit_radius_mm: f64,
    /// How each model's linear system was solved.
    pub solver: Solvers,
    /// Whether the result is final or a dragged cut's preview on the carried reference.
    pub response: Response,
}

/// The solve method of the two models.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Solvers {
    pub intact: fem::Method,
    pub incised: fem::Method,
}

/// Where the age a model takes comes from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum AgeSource {
    /// The patient's `age_years`.
    Patient,
    /// None given: the calibration's reference age (`tissue::REFERENCE_AGE_YEARS`).
    ReferenceAge,
}

/// The age a model takes and where it came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Age {
    pub years: f64,
    pub from: AgeSource,
}

impl Age {
    pub fn of(eye: &Eye) -> Self {
        let from = if eye.age_years.is_some() { AgeSource::Patient } else { AgeSource::ReferenceAge };
        Age { years: eye.age(), from }
    }
}

impl ComputedFrom {
    pub fn label(&self) -> String {
        let support = match self.boundary {
            Boundary::Sclera => "on the scleral shell".to_string(),
            b => format!("{} limbus", b.name()),
        };
        // A linear cornea is solved at finite strain too where the shell's limbus or sclera is not linear.
        let material = match (self.material, self.solver.incised) {
            (Material::Linear { .. }, fem::Method::Newton { .. }) => ", at finite strain".to_string(),
            (Material::Linear { .. }, _) => String::new(),
            (Material::TransverselyIsotropic { .. }, _) => ", transversely isotropic (small strains)".to_string(),
            (m, _) => format!(", {} at finite strain", m.model_name()),
        };
        let reference = match self.reference {
            crate::cornea::Reference::AsMeasured => "",
            crate::cornea::Reference::StressFree => ", from the stress-free shape",
        };
        let age = match self.age.from {
            AgeSource::Patient => format!(", age {}", self.age.years),
            AgeSource::ReferenceAge => String::new(),
        };
        let response = match self.response {
            Response::Final => "",
            Response::DragPreview => ", drag preview (the reference carried, not recovered)",
        };
        format!(
            "{} | {} | {:?} mesh, {:?} wedges, {support}{material}{reference}{age}{response}",
            self.patient, self.plan, self.resolution, self.element_order
        )
    }
}

/// Everything a simulation produces.
#[derive(Debug, Clone, Serialize)]
pub struct Outcome {
    pub computed_from: ComputedFrom,
    /// Refractive change at the apex (D): incised minus intact apical mean power.
    pub central_change_d: f64,
    /// Keratometer change at 1.5 mm diameter.
    pub keratometric_change_d: MeridianChange,
    pub sim_k_before: SimK,
    pub sim_k_after: SimK,
    pub keratometry_before: Keratometry,
    pub keratometry_after: Keratometry,
    /// Surgically induced astigmatism (Alpins SIA of Sim-K).
    pub induced_cylinder_d: f64,
    pub induced_axis_deg: f64,
    /// Keratometric (1.5 mm) flattening in the incised meridian (`Plan::astigmatic_meridian_deg`) over the
    /// steepening 90 deg away; null without arcuate or transverse incisions, or where they incise no one
    /// meridian.
    pub coupling_ratio: Option<f64>,
    pub apex_displacement_mm: [f64; 3],
    /// Tilt of the incised central cornea against the intact one (deg), taken out before its powers, maps
    /// and Sim-K are measured, as a topographer aligned on the cornea would (`DeformedSurface::aligned_to`).
    pub induced_tilt_deg: f64,
    pub max_displacement_mm: f64,
    pub max_principal_stress_mpa: f64,
    pub unknowns: usize,
    /// The worst relative residual of the solves.
    pub relative_residual: f64,
    pub timings_s: Timings,
    pub intact: IntactSummary,
    pub mesh: QualityReport,
    /// The geometry the models inflated from (`fem::reference`).
    pub reference: fem::reference::ReferenceReport,
    /// Where the stress-free recovery started: the patient's kept reference and where it came from (None:
    /// from the measured shape, or no recovery).
    pub reference_cache: Option<references::PatientReferenceUse>,
    /// Axial refractive change, incised minus intact (D).
    pub refractive_change_map: Map,
    #[serde(skip)]
    pub fields: Arc<Fields>,
}

/// The full fields, for pictures and exports.
#[derive(Debug)]
pub struct Fields {
    pub mesh: Mesh,
    pub intact: Solution,
    pub incised: Solution,
    /// Max principal stress per element of the incised model (MPa).
    pub incised_stress: Vec<f64>,
    pub anterior_nodes: Vec<usize>,
    /// The deformed anterior surfaces the optics were measured on.
    pub surfaces: AnteriorSurfaces,
}

/// The intact and the incised anterior surface at IOP as the optics stage fitted them: from the measured
/// cornea (a stress-free reference's offsets added back), the incised one aligned to the intact one.
#[derive(Debug, Clone)]
pub struct AnteriorSurfaces {
    pub intact: DeformedSurface<Anterior>,
    pub incised: DeformedSurface<Anterior>,
}

impl Fields {
    /// `quantity` at each of `points` (planar mm), on the surfaces the numbers were measured on: what the
    /// pictures colour.
    pub fn surface_values(&self, points: &[[f64; 2]], quantity: SurfaceQuantity) -> Vec<f64> {
        surface_values(&self.surfaces.intact, &self.surfaces.incised, points, quantity)
    }
}

pub fn simulate(
    eye: &Eye,
    plan: &Plan,
    options: &SimulationOptions,
    cancel: Option<&AtomicBool>,
) -> Result<Outcome, SimulationError> {
    simulate_reusing(eye, plan, options, cancel, &mut None)
}

/// `simulate`, taking over from `reuse` (the element store of an earlier simulate of the same eye, such
/// as the previous preview of a drag) the matrices of the elements that did not move, and leaving this
/// simulate's store there for the next (`ElementMatrices::new_reusing`; only meshes small enough to share
/// their element matrices keep a store). The results are those of `simulate`, bit for bit.
pub fn simulate_reusing(
    eye: &Eye,
    plan: &Plan,
    options: &SimulationOptions,
    cancel: Option<&AtomicBool>,
    reuse: &mut Option<ElementMatrices>,
) -> Result<Outcome, SimulationError> {
    simulate_reporting(eye, plan, options, cancel, reuse, &|_| {})
}

/// `simulate`, the patients' stress-free references kept in `references` instead of the process's shared
/// cache (`references::shared`); None: each recovery starts from the measured shape.
pub fn simulate_with_references(
    eye: &Eye,
    plan: &Plan,
    options: &SimulationOptions,
    references: Option<&references::ReferenceCache>,
    cancel: Option<&AtomicBool>,
) -> Result<Outcome, SimulationError> {
    pipeline::run(&pipeline::Context { options, cancel, progress: &|_| {}, references }, eye, plan, &mut None)
}

/// Which solve a progress report is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolvePhase {
    /// The patient's stress-free shape on its uncut mesh, once per patient (`references`): the fixed
    /// point's iteration, from 1.
    PatientReference { iteration: usize },
    /// The stress-free shape on the plan's mesh (its solves are the intact model's): the fixed point's
    /// iteration, from 1.
    Reference { iteration: usize },
    /// The models themselves.
    Models,
}

/// Where a finite-strain solve is: which model, and its Newton iteration (`fem::newton::Progress`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveProgress {
    pub state: State,
    pub phase: SolvePhase,
    pub step: usize,
    pub pressure_mmhg: f64,
    pub iteration: usize,
    pub residual: f64,
}

/// `simulate_reusing`, telling `progress` of every Newton iteration of a finite-strain model: the staged
/// pipeline (`pipeline`: mesh -> reference -> solve -> optics -> outcome).
pub fn simulate_reporting(
    eye: &Eye,
    plan: &Plan,
    options: &SimulationOptions,
    cancel: Option<&AtomicBool>,
    reuse: &mut Option<ElementMatrices>,
    progress: &(dyn Fn(SolveProgress) + Sync),
) -> Result<Outcome, SimulationError> {
    let references = references::shared();
    pipeline::run(&pipeline::Context { options, cancel, progress, references }, eye, plan, reuse)
}

impl Outcome {
    /// The stress-free reference the models inflated from and how it was found, in words; None as measured.
    pub fn reference_text(&self) -> Option<String> {
        (self.reference.kind == crate::cornea::Reference::StressFree).then(|| {
            if self.computed_from.response == Response::DragPreview {
                return format!(
                    "the patient's stress-free shape carried onto this mesh, not recovered again{}; inflated surface within {:.3} um of the measured",
                    self.reference_cache.as_ref().map(references::PatientReferenceUse::describe).unwrap_or_default(),
                    self.reference.max_surface_error_um
                );
            }
            format!(
                "stress-free shape, {} iterations{}, inflated surface within {:.3} um of the measured",
                self.reference.iterations,
                self.reference_cache.as_ref().map(references::PatientReferenceUse::describe).unwrap_or_default(),
                self.reference.max_surface_error_um
            )
        })
    }

    pub fn to_text(&self) -> String {
        let (b, a) = (&self.sim_k_before, &self.sim_k_after);
        let t = &self.timings_s;
        let reference = self.reference_text().map(|r| format!("reference       {r}\n")).unwrap_or_default();
        format!(
            "computed from   {}\n{reference}central change  {:+.3} D\nkeratometric    {:+.3} D horizontal, {:+.3} D vertical (1.5 mm)\nSim-K before    {}\nSim-K after     {}\ninduced         {:.3} D{}{}\napex            u = ({:.2}, {:.2}, {:.2}) um incised, ({:.2}, {:.2}, {:.2}) um intact\nmax |u|         {:.2} um; max principal stress {:.4} MPa\nsolve           {} unknowns, residual {:.1e}\ntime            {:.2} s (mesh {:.2}, solve {:.2}, optics {:.2})\n",
            self.computed_from.label(),
            self.central_change_d,
            self.keratometric_change_d.horizontal,
            self.keratometric_change_d.vertical,
            b.text(),
            a.text(),
            self.induced_cylinder_d,
            crate::optics::at_axis(self.induced_cylinder_d, self.induced_axis_deg),
            self.coupling_ratio.map(|c| format!("; coupling ratio {c:.2}")).unwrap_or_default(),
            self.apex_displacement_mm[0] * 1e3,
            self.apex_displacement_mm[1] * 1e3,
            self.apex_displacement_mm[2] * 1e3,
            self.intact.apex_displacement_mm[0] * 1e3,
            self.intact.apex_displacement_mm[1] * 1e3,
            self.intact.apex_displacement_mm[2] * 1e3,
            self.max_displacement_mm * 1e3,
            self.max_principal_stress_mpa,
            self.unknowns,
            self.relative_residual,
            t.total_s,
            t.mesh_s,
            t.solve_s,
            t.optics_s
        )
    }
}
