//! The simulate pipeline: mesh the eye with the plan's cuts, inflate the intact and the incised cornea from
//! the same reference geometry (the same mesh, its cuts tied shut for the intact model), and compare the
//! optics of the two deformed anterior surfaces.

pub mod bench;
pub mod export;
pub mod fit;
pub mod inflation;
pub mod params;
pub mod sweep;
pub mod table;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering as AtomicOrdering};
use std::time::Instant;

use serde::Serialize;

use crate::cornea::Surface;
use crate::cornea::{Anterior, Boundary, Eye, Material};
use crate::fem::newton::NewtonOptions;
use crate::fem::{self, DofMap, ElementMatrices, FemError, FillOrdering, Par, Solution, State};
use crate::mesh::{self, ElementOrder, Mesh, MeshError, MeshOptions, QualityReport, Resolution};
use crate::optics::DeformedSurface;
use crate::optics::axial_power_maps_together;
use crate::optics::{Astigmatism, Map, PolarGrid, alpins, power_from_curvature};
use crate::optics::{Keratometry, SimK, keratometry, sim_k_together};
use crate::plan::Plan;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    #[error(transparent)]
    Mesh(#[from] MeshError),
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
    pub ordering: FillOrdering,
    /// Radius (mm) of the moving-least-squares fit that smooths the deformed surface.
    pub surface_fit_radius_mm: f64,
    /// How each model's linear system was solved.
    pub solver: Solvers,
}

/// The solve method of the two models.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Solvers {
    pub intact: fem::Method,
    pub incised: fem::Method,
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
            (m, _) => format!(", {} at finite strain", m.model_name()),
        };
        let reference = match self.reference {
            crate::cornea::Reference::AsMeasured => "",
            crate::cornea::Reference::StressFree => ", from the stress-free shape",
        };
        format!(
            "{} | {} | {:?} mesh, {:?} wedges, {support}{material}{reference}",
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
}

/// Mesh unknowns above which the two models are factored one after the other, to hold one factor at a
/// time: the standard mesh (150-190k unknowns, RK 4 to RK 8) needs 240-290M factor entries for both models,
/// about 1.1 GB in single precision; the fine mesh (350k) well over twice that.
const SIDE_BY_SIDE_MAX_UNKNOWNS: usize = 250_000;

/// Largest store of element matrices (bytes) integrated once for both side-by-side models: the preview's
/// (28 MB on RK 4 with its stress maps and keys). The standard mesh's would be about 0.8 GB, so there each model integrates its own.
const SHARED_ELEMENT_MATRICES_MAX_BYTES: usize = 64 << 20;

fn check(cancel: Option<&AtomicBool>) -> Result<(), SimulationError> {
    match cancel {
        Some(c) if c.load(AtomicOrdering::Relaxed) => Err(SimulationError::Cancelled),
        _ => Ok(()),
    }
}

/// What is measured on one deformed anterior surface.
struct SurfaceOptics {
    sim_k: SimK,
    keratometry: Keratometry,
    /// The keratometer turned onto the astigmatic incisions' meridian, for the coupling ratio.
    on_axis: Option<Keratometry>,
    central_power_d: f64,
    map: Result<Map, String>,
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

/// Where a finite-strain solve is: which model, and its Newton iteration (`fem::newton::Progress`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveProgress {
    pub state: State,
    /// The stress-free fixed point's iteration while it recovers the unloaded shape (its solves are the
    /// intact model's); None once the models themselves are solved.
    pub stress_free_iteration: Option<usize>,
    pub step: usize,
    pub pressure_mmhg: f64,
    pub iteration: usize,
    pub residual: f64,
}

/// `simulate_reusing`, telling `progress` of every Newton iteration of a finite-strain model.
pub fn simulate_reporting(
    eye: &Eye,
    plan: &Plan,
    options: &SimulationOptions,
    cancel: Option<&AtomicBool>,
    reuse: &mut Option<ElementMatrices>,
    progress: &(dyn Fn(SolveProgress) + Sync),
) -> Result<Outcome, SimulationError> {
    let t0 = Instant::now();
    let mesh = mesh::build(eye, plan, &options.mesh)?;
    check(cancel)?;
    let t1 = Instant::now();
    let fem_err = |state| {
        move |source| match source {
            FemError::Cancelled => SimulationError::Cancelled,
            source => SimulationError::Fem { state, source },
        }
    };
    // The stress-free reference (where asked for): the mesh moved to the unloaded shape, and each node's
    // offset from the measured one, which the optics add back so that surfaces are measured where they are.
    // The fixed point's last solve is the intact model inflated from that reference, so only the incised
    // model is left to solve, on all cores.
    let fem::reference::Recovered { nodes: reference_nodes, report: reference, intact: recovered } =
        fem::reference::recover(&mesh, eye, options.ordering, cancel, &|k, p: fem::newton::Progress| {
            progress(SolveProgress {
                state: State::Intact,
                stress_free_iteration: Some(k),
                step: p.step,
                pressure_mmhg: p.pressure_mmhg,
                iteration: p.iteration,
                residual: p.residual,
            })
        })
        .map_err(fem_err(State::Intact))?;
    let offsets: Vec<[f64; 3]> =
        reference_nodes.iter().zip(&mesh.nodes).map(|(r, m)| [r[0] - m[0], r[1] - m[1], r[2] - m[2]]).collect();
    let mesh = Mesh { nodes: reference_nodes, ..mesh };
    let (mut intact_dofs, mut incised_dofs) =
        rayon::join(|| DofMap::new(&mesh, eye, State::Intact), || DofMap::new(&mesh, eye, State::Incised));
    // The two models share the mesh and are solved side by side, each from its ordering to its solution,
    // so that while one waits for METIS (one ordering at a time, see `solver::nested_dissection`) the other
    // core goes on with the first; their factorisation subtrees are rayon tasks, so a core that is done
    // takes up the other model's. Models too large to hold two factors at once are prepared together (one
    // assembly pass for both) and factored one after the other, each on all cores.
    let (intact, incised, integrated) = if !eye.is_linear() {
        // The finite-strain models: Newton's method on each model, side by side where both fit.
        let side_by_side = 3 * mesh.nodes.len() <= SIDE_BY_SIDE_MAX_UNKNOWNS;
        let newton = NewtonOptions::default();
        let run = |dofs: &mut DofMap, state: State, par: Par| {
            let report = |p: fem::newton::Progress| {
                progress(SolveProgress {
                    state,
                    stress_free_iteration: None,
                    step: p.step,
                    pressure_mmhg: p.pressure_mmhg,
                    iteration: p.iteration,
                    residual: p.residual,
                })
            };
            fem::inflate_finite_strain(&mesh, eye, dofs, options.ordering, &newton, &[1.0], par, cancel, &report)
                .map(|s| s.solution)
                .map_err(fem_err(state))
        };
        let (a, b) = match recovered {
            Some(intact) => (Ok(intact), run(&mut incised_dofs, State::Incised, Par::rayon(0))),
            None if side_by_side => rayon::join(
                || run(&mut intact_dofs, State::Intact, Par::Seq),
                || run(&mut incised_dofs, State::Incised, Par::Seq),
            ),
            None => (
                run(&mut intact_dofs, State::Intact, Par::rayon(0)),
                run(&mut incised_dofs, State::Incised, Par::rayon(0)),
            ),
        };
        (a?, b?, None)
    } else if 3 * mesh.nodes.len() <= SIDE_BY_SIDE_MAX_UNKNOWNS {
        // Each element integrated once for both pipelines, where the matrices are small enough to hold.
        let t = Instant::now();
        let integrated = if ElementMatrices::bytes(&mesh) <= SHARED_ELEMENT_MATRICES_MAX_BYTES {
            let materials = fem::materials(eye).map_err(fem_err(State::Intact))?;
            Some(ElementMatrices::new_reusing(&mesh, &materials, reuse.as_mut()).map_err(fem_err(State::Intact))?)
        } else {
            None
        };
        let integrate_s = t.elapsed().as_secs_f64();
        check(cancel)?;
        let pipeline = |dofs: &mut DofMap, state: State, par: Par| {
            let p = fem::prepare_one(&mesh, eye, dofs, options.ordering, integrated.as_ref(), cancel)
                .map_err(fem_err(state))?;
            check(cancel)?;
            p.factor_and_solve(dofs, par, cancel).map_err(fem_err(state)).map(|mut s| {
                // The shared integration is part of each model's assembly.
                s.timings.assemble_s += integrate_s;
                s
            })
        };
        let (a, b) = match recovered {
            Some(intact) => (Ok(intact), pipeline(&mut incised_dofs, State::Incised, Par::rayon(0))),
            None => rayon::join(
                || pipeline(&mut intact_dofs, State::Intact, Par::Seq),
                || pipeline(&mut incised_dofs, State::Incised, Par::Seq),
            ),
        };
        (a?, b?, integrated)
    } else {
        let solve = |dofs: &mut DofMap, state: State| {
            let p = fem::prepare_one(&mesh, eye, dofs, options.ordering, None, cancel).map_err(fem_err(state))?;
            check(cancel)?;
            p.factor_and_solve(dofs, Par::rayon(0), cancel).map_err(fem_err(state))
        };
        match recovered {
            Some(intact) => (intact, solve(&mut incised_dofs, State::Incised)?, None),
            None => {
                let mut prepared = fem::prepare_many(
                    &mesh,
                    eye,
                    &mut [&mut intact_dofs, &mut incised_dofs],
                    options.ordering,
                    None,
                    cancel,
                )
                .into_iter();
                let mut next = |state| {
                    prepared.next().unwrap_or(Err(FemError::Invalid("missing model".into()))).map_err(fem_err(state))
                };
                let (a, b) = (next(State::Intact)?, next(State::Incised)?);
                check(cancel)?;
                let a = a.factor_and_solve(&intact_dofs, Par::rayon(0), cancel).map_err(fem_err(State::Intact))?;
                check(cancel)?;
                (a, b.factor_and_solve(&incised_dofs, Par::rayon(0), cancel).map_err(fem_err(State::Incised))?, None)
            }
        }
    };
    check(cancel)?;
    let t2 = Instant::now();
    // A fixed physical smoothing radius for quadratic meshes, so refining the mesh converges the FE answer
    // instead of changing what is measured; linear wedges need more nodes under the fit.
    let fit_radius = options.surface_fit_radius_mm.unwrap_or(match options.mesh.order {
        ElementOrder::Quadratic => 0.75,
        ElementOrder::Linear => 3.0 * options.mesh.size_field().far_mm,
    });
    // The optics are the cornea's: a scleral shell's anterior nodes are not part of the fitted surface.
    let anterior_nodes: Vec<usize> =
        (0..mesh.nodes.len()).filter(|&v| mesh.node_info[v].fraction == 0.0 && mesh.is_corneal(v)).collect();
    let points: Vec<[f64; 2]> = anterior_nodes.iter().map(|&v| mesh.node_info[v].planar).collect();
    // From the measured surface: the displacement plus the reference's offset from it.
    let displacements = |s: &Solution| -> Vec<[f64; 3]> {
        anterior_nodes
            .iter()
            .map(|&v| {
                let (u, o) = (s.displacements[v], offsets[v]);
                [u[0] + o[0], u[1] + o[1], u[2] + o[2]]
            })
            .collect()
    };
    let axis = plan.astigmatic_meridian_deg();
    let source = format!("{}; {}", eye.name, plan.name);
    let grid = PolarGrid::new(
        options.map_radius_mm.min(eye.limbus_radius_mm() - 0.3),
        options.map_rings,
        options.map_meridians,
    );
    // The two deformed surfaces share their points, so each fit serves both (`sag_together`): the map and
    // the Sim-K ring, most of the optics' fits, cost little more than for one surface.
    let measure = || {
        let before = DeformedSurface::<Anterior>::new(
            eye.anterior.clone(),
            points.clone(),
            &displacements(&intact),
            fit_radius,
            eye.limbus_radius_mm(),
        );
        let (after, tilt) = before.sibling(&displacements(&incised)).aligned_to(&before);
        let maps = axial_power_maps_together(
            &before,
            &after,
            &grid,
            [&format!("intact: {source}"), &format!("incised: {source}")],
        )
        .map_err(|e| e.to_string());
        let sim_ks = sim_k_together(&before, &after, 3.0);
        let optics = |surface: &DeformedSurface<Anterior>, sim_k: SimK, map: Result<Map, String>| SurfaceOptics {
            sim_k,
            keratometry: keratometry(surface, 1.5, 0.0),
            on_axis: axis.map(|axis| keratometry(surface, 1.5, axis)),
            central_power_d: power_from_curvature(surface.principal_curvatures(0.0, 0.0).mean()),
            map,
        };
        let (map_before, map_after) = match maps {
            Ok([b, a]) => (Ok(b), Ok(a)),
            Err(e) => (Err(e.clone()), Err(e)),
        };
        (optics(&before, sim_ks[0], map_before), optics(&after, sim_ks[1], map_after), tilt)
    };
    let ((before, after, tilt), stress) =
        rayon::join(measure, || fem::max_principal_stress(&mesh, eye, &incised.displacements, integrated.as_ref()));
    let stress = stress.map_err(fem_err(State::Incised))?;
    if let Some(mut integrated) = integrated {
        if let Some(older) = reuse.take() {
            integrated.recycle(older);
        }
        *reuse = Some(integrated);
    }
    let (k_before, k_after) = (before.sim_k, after.sim_k);
    let (kt_before, kt_after) = (before.keratometry, after.keratometry);
    let (c_before, c_after) = (before.central_power_d, after.central_power_d);
    let sia =
        alpins(Astigmatism::from_sim_k(&k_before), Astigmatism::from_sim_k(&k_after), Astigmatism::new(0.0, 0.0)).sia;
    // Coupling ratio from the keratometer at 1.5 mm (the seed's measure) turned onto the incised meridian.
    let coupling_ratio = before.on_axis.zip(after.on_axis).and_then(|(b, a)| {
        let flattening = a.horizontal.power_d - b.horizontal.power_d;
        let steepening = a.vertical.power_d - b.vertical.power_d;
        (steepening.abs() > 1e-3).then(|| -flattening / steepening)
    });
    let refractive_change_map = match (before.map, after.map) {
        (Ok(b), Ok(a)) => Map::difference(&a, &b)
            .map_err(|e| SimulationError::Fem { state: State::Incised, source: FemError::Invalid(e.to_string()) })?,
        (Err(e), _) | (_, Err(e)) => {
            return Err(SimulationError::Fem { state: State::Incised, source: FemError::Invalid(e) });
        }
    };
    let t3 = Instant::now();
    let apex = mesh.apex_node();
    // The cornea's numbers: a scleral shell's nodes and elements are left out.
    let max_displacement_mm = (0..mesh.nodes.len())
        .filter(|&v| mesh.is_corneal(v))
        .map(|v| incised.displacements[v])
        .map(|u| (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt())
        .fold(0.0, f64::max);
    let quality = mesh.quality();
    let outcome = Outcome {
        computed_from: ComputedFrom {
            patient: eye.name.clone(),
            eye: eye.describe(),
            plan: plan.describe(),
            resolution: options.mesh.resolution,
            element_order: options.mesh.order,
            boundary: eye.boundary,
            material: eye.material,
            reference: eye.reference,
            ordering: incised.ordering,
            surface_fit_radius_mm: fit_radius,
            solver: Solvers { intact: intact.method, incised: incised.method },
        },
        central_change_d: c_after - c_before,
        keratometric_change_d: MeridianChange {
            horizontal: kt_after.horizontal.power_d - kt_before.horizontal.power_d,
            vertical: kt_after.vertical.power_d - kt_before.vertical.power_d,
        },
        sim_k_before: k_before,
        sim_k_after: k_after,
        keratometry_before: kt_before,
        keratometry_after: kt_after,
        induced_cylinder_d: sia.magnitude_d,
        induced_axis_deg: sia.axis_deg,
        coupling_ratio,
        apex_displacement_mm: incised.displacements[apex],
        induced_tilt_deg: tilt[0].hypot(tilt[1]).atan().to_degrees(),
        max_displacement_mm,
        max_principal_stress_mpa: stress
            .iter()
            .zip(&mesh.element_region)
            .filter(|(_, r)| **r == mesh::Region::Cornea)
            .map(|(s, _)| *s)
            .fold(f64::NEG_INFINITY, f64::max),
        unknowns: incised.unknowns,
        relative_residual: intact.relative_residual.max(incised.relative_residual),
        timings_s: Timings {
            mesh_s: (t1 - t0).as_secs_f64(),
            solve_s: (t2 - t1).as_secs_f64(),
            intact_factor_solve_s: intact.timings.factor_solve_s,
            incised_factor_solve_s: incised.timings.factor_solve_s,
            intact: intact.timings,
            incised: incised.timings,
            optics_s: (t3 - t2).as_secs_f64(),
            total_s: (Instant::now() - t0).as_secs_f64(),
        },
        intact: IntactSummary {
            apex_displacement_mm: intact.displacements[apex],
            sim_k: k_before,
            keratometry: kt_before,
            central_power_d: c_before,
            unknowns: intact.unknowns,
            relative_residual: intact.relative_residual,
        },
        mesh: quality,
        reference,
        refractive_change_map,
        fields: Arc::new(Fields { mesh, intact, incised, incised_stress: stress, anterior_nodes }),
    };
    Ok(outcome)
}

impl Outcome {
    pub fn to_text(&self) -> String {
        let (b, a) = (&self.sim_k_before, &self.sim_k_after);
        let t = &self.timings_s;
        let reference = match self.reference.kind {
            crate::cornea::Reference::AsMeasured => String::new(),
            crate::cornea::Reference::StressFree => format!(
                "reference       stress-free shape, {} iterations, inflated surface within {:.3} um of the measured\n",
                self.reference.iterations, self.reference.max_surface_error_um
            ),
        };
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
