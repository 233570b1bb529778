//! The stress-free reference geometry: the measured cornea is already loaded by the IOP, so the unloaded
//! shape X is recovered by the backward-displacement fixed point (Bols et al. 2013),
//! X <- x_measured - u(X), u the intact model's displacement inflated from X, until X + u(X) meets the
//! measured nodes; the model then inflates from X. The same fixed point serves the linear and the
//! finite-strain models (the linear one converges in a few iterations, its u hardly depending on X).

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use serde::Serialize;

use super::assembly::assemble_many;
use super::dofs::{DofMap, State};
use super::error::{FemError, check_cancel};
use super::finite_strain::Modes;
use super::inflate::{Solution, SolveTimings, analyse, laws, materials};
use super::loads::pressure_forces;
use super::newton::{self, NewtonOptions, Progress};
use super::ordering::FillOrdering;
use super::problem::Problem;
use super::solve::{Factor, Method, SymbolicSystem};
use crate::mesh::Mesh;
use crate::tissue::Reference;
use faer::Par;

/// The anterior surface's largest distance from the measured one (mm) at which the recovery stops: a
/// tenth of a micrometre, ten times inside the micrometre a topographer resolves.
pub const SURFACE_TOLERANCE_MM: f64 = 1e-4;

/// Fixed-point iterations tried before the recovery gives up.
pub const MAX_ITERATIONS: usize = 40;

/// What the reference is and, for the stress-free one, how it was found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReferenceReport {
    pub kind: Reference,
    pub iterations: usize,
    /// max |X + u(X) - x_measured| over the anterior nodes (um) of the last iteration; 0 as measured.
    pub max_surface_error_um: f64,
}

impl ReferenceReport {
    pub fn as_measured() -> Self {
        ReferenceReport { kind: Reference::AsMeasured, iterations: 0, max_surface_error_um: 0.0 }
    }
}

/// The intact model inflated from trial reference nodes, iteration after iteration of the fixed point. The
/// nodes move by micrometres between iterations and the mesh's topology not at all, so the first
/// iteration's ordering, pattern and symbolic analysis serve every later one; the linear model also keeps
/// its single-precision factor as the preconditioner of the next solves (conjugate gradients, each checked
/// to its residual), and the finite-strain model starts Newton from the last iteration's state.
struct IntactSolves<'s> {
    first: &'s DofMap,
    system: &'s SymbolicSystem,
    factor: Option<Factor<'s>>,
    state: Option<Vec<f64>>,
    /// The last solve's incompatible modes, the next one's start (`newton::ModeStore`).
    modes: Vec<Modes>,
}

/// The first iteration's map of unknowns, in elimination order, and its symbolic analysis.
fn analysed(
    mesh: &Mesh,
    problem: &Problem,
    ordering: FillOrdering,
    cancel: Option<&AtomicBool>,
) -> Result<(DofMap, SymbolicSystem), FemError> {
    let mut first = DofMap::new(mesh, &problem.support, State::Intact);
    let (system, _) = analyse(mesh, &mut first, ordering, cancel)?;
    Ok((first, system))
}

impl<'s> IntactSolves<'s> {
    fn new(first: &'s DofMap, system: &'s SymbolicSystem) -> Self {
        IntactSolves { first, system, factor: None, state: None, modes: Vec::new() }
    }

    /// The intact model inflated from `mesh`'s nodes (the trial reference).
    fn solve(
        &mut self,
        mesh: &Mesh,
        problem: &Problem,
        cancel: Option<&AtomicBool>,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<Solution, FemError> {
        let t0 = Instant::now();
        let mut dofs = DofMap::new(mesh, &problem.support, State::Intact);
        if !dofs.renumber_like(self.first) {
            return Err(FemError::Invalid("the trial reference changed the mesh's unknowns".into()));
        }
        let (q, relative_residual, method, assemble_s, modes) = if problem.is_linear() {
            let materials = materials(problem)?;
            let values = assemble_many(mesh, &[(&dofs, &self.system.pattern)], &materials, None, cancel)?
                .pop()
                .ok_or(FemError::Internal("assembly returned no model"))?;
            let rhs = dofs.gather(&pressure_forces(mesh, &mesh.posterior_faces(), problem.iop_mpa()));
            let assemble_s = t0.elapsed().as_secs_f64();
            let (x, residual, method) =
                self.system.solve_reusing(&values, &rhs, &mut self.factor, Par::rayon(0), cancel)?;
            (x, residual, method, assemble_s, Vec::new())
        } else {
            let laws = laws(problem)?;
            let fibres = newton::element_fibres(mesh, &laws, problem.limbus_radius_mm());
            let problem = newton::Problem {
                mesh,
                dofs: &dofs,
                system: self.system,
                laws: &laws,
                fibres: &fibres,
                faces: mesh.posterior_faces(),
                pressure_mpa: problem.iop_mpa(),
                modes: newton::ModeStore::starting_from(mesh, &self.modes),
            };
            let options = NewtonOptions::default();
            let (mut states, report) =
                newton::solve_from(&problem, self.state.as_deref(), &[1.0], &options, Par::rayon(0), cancel, progress)
                    .map_err(|f| f.error)?;
            let q = states.pop().ok_or_else(|| FemError::Invalid("no load station".into()))?;
            self.state = Some(q.clone());
            let modes = problem.modes.into_vec();
            self.modes.clone_from(&modes);
            let residual = report.steps.iter().rev().find(|s| s.converged).map_or(f64::NAN, |s| s.final_residual);
            let method = Method::Newton {
                load_steps: report.converged_steps(),
                iterations: report.newton_iterations,
                factorisations: report.factorisations,
            };
            (q, residual, method, 0.0, modes)
        };
        let timings = SolveTimings {
            assemble_s,
            factor_solve_s: t0.elapsed().as_secs_f64() - assemble_s,
            ..SolveTimings::default()
        };
        Ok(Solution {
            state: State::Intact,
            displacements: dofs.expand(&q),
            unknowns: dofs.unknowns,
            relative_residual,
            factor_nnz: self.system.factor_nnz(),
            ordering: self.system.ordering,
            method,
            timings,
            modes,
        })
    }
}

/// The recovered reference: its nodes, how they were found, and the intact model inflated from them (the
/// fixed point's last solve, which is that model; None as measured, where nothing was solved).
pub struct Recovered {
    pub nodes: Vec<[f64; 3]>,
    pub report: ReferenceReport,
    pub intact: Option<Solution>,
}

/// The stress-free nodes of `mesh` (built on the measured eye) for the problem's model, and how they were found.
/// The measured nodes come back where the problem's reference is `as-measured`.
pub fn reference_nodes(
    mesh: &Mesh,
    problem: &Problem,
    ordering: FillOrdering,
    cancel: Option<&AtomicBool>,
) -> Result<(Vec<[f64; 3]>, ReferenceReport), FemError> {
    recover(mesh, problem, ordering, cancel, &|_, _| {}).map(|r| (r.nodes, r.report))
}

/// A guess at the stress-free reference of a mesh, from which the recovery starts instead of the measured
/// nodes: the nodes and the intact displacement from them, both per node of that mesh (the patient's
/// reference carried onto a plan's mesh, `mesh::transfer`).
#[derive(Debug, Clone)]
pub struct Start {
    pub nodes: Vec<[f64; 3]>,
    pub displacements: Vec<[f64; 3]>,
}

/// `reference_nodes`, with the intact model solved at the last iteration; `progress` hears of every Newton
/// iteration of a finite-strain model with the fixed point's iteration (from 1).
pub fn recover(
    mesh: &Mesh,
    problem: &Problem,
    ordering: FillOrdering,
    cancel: Option<&AtomicBool>,
    progress: &(dyn Fn(usize, Progress) + Sync),
) -> Result<Recovered, FemError> {
    recover_from(mesh, problem, None, ordering, cancel, progress)
}

/// Relaxation factors outside which Aitken's estimate is not trusted: the fixed point's own step (1) is a
/// contraction here, so the estimate is bounded to a tenth of it below and twice it above.
const RELAXATION_RANGE: (f64, f64) = (0.1, 2.0);

/// `recover` from `start` (None: the measured nodes, the intact model from rest). Each iteration moves the
/// trial nodes along the fixed point's residual r = x_measured - u(X) - X by Aitken's dynamic relaxation
/// (Irons & Tuck 1969; Kuttler & Wall 2008): w_k = -w_(k-1) r_(k-1).(r_k - r_(k-1)) / |r_k - r_(k-1)|^2, which
/// measured 6 iterations on the calibrated Demiray law (preview, RK 4) where the plain fixed point took 8.
pub fn recover_from(
    mesh: &Mesh,
    problem: &Problem,
    start: Option<&Start>,
    ordering: FillOrdering,
    cancel: Option<&AtomicBool>,
    progress: &(dyn Fn(usize, Progress) + Sync),
) -> Result<Recovered, FemError> {
    if problem.reference == Reference::AsMeasured {
        return Ok(Recovered { nodes: mesh.nodes.clone(), report: ReferenceReport::as_measured(), intact: None });
    }
    let measured = &mesh.nodes;
    let anterior: Vec<usize> = (0..measured.len()).filter(|&v| mesh.node_info[v].fraction == 0.0).collect();
    let mut trial = mesh.clone();
    let (first, system) = analysed(&trial, problem, ordering, cancel)?;
    let mut solves = IntactSolves::new(&first, &system);
    if let Some(start) = start {
        if start.nodes.len() != measured.len() || start.displacements.len() != measured.len() {
            return Err(FemError::Invalid(format!(
                "the reference's starting guess has {} nodes for a mesh of {}",
                start.nodes.len(),
                measured.len()
            )));
        }
        trial.nodes.clone_from(&start.nodes);
        if !problem.is_linear() {
            solves.state = Some(first.restrict(&start.displacements));
        }
    }
    let mut error = f64::INFINITY;
    let mut previous: Option<(Vec<f64>, f64)> = None;
    for iteration in 1..=MAX_ITERATIONS {
        check_cancel(cancel)?;
        let intact = solves.solve(&trial, problem, cancel, &|p| progress(iteration, p))?;
        let u = &intact.displacements;
        let residual: Vec<f64> = trial
            .nodes
            .iter()
            .zip(measured.iter().zip(u))
            .flat_map(|(x, (m, d))| (0..3).map(move |c| m[c] - d[c] - x[c]))
            .collect();
        error = anterior
            .iter()
            .map(|&v| (0..3).map(|c| residual[3 * v + c].powi(2)).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        if error <= SURFACE_TOLERANCE_MM {
            let report = ReferenceReport {
                kind: Reference::StressFree,
                iterations: iteration,
                max_surface_error_um: error * 1e3,
            };
            return Ok(Recovered { nodes: trial.nodes, report, intact: Some(intact) });
        }
        if !error.is_finite() {
            break;
        }
        let omega = match &previous {
            None => 1.0,
            Some((last, omega)) => {
                let change: Vec<f64> = residual.iter().zip(last).map(|(r, l)| r - l).collect();
                let squared: f64 = change.iter().map(|d| d * d).sum();
                let along: f64 = last.iter().zip(&change).map(|(l, d)| l * d).sum();
                if squared > 0.0 {
                    (-omega * along / squared).clamp(RELAXATION_RANGE.0, RELAXATION_RANGE.1)
                } else {
                    *omega
                }
            }
        };
        for (v, x) in trial.nodes.iter_mut().enumerate() {
            for c in 0..3 {
                x[c] += omega * residual[3 * v + c];
            }
        }
        previous = Some((residual, omega));
    }
    Err(FemError::NotConverged {
        at_mmhg: problem.iop_mmhg(),
        last_converged_mmhg: 0.0,
        reason: format!(
            "the stress-free geometry was not found in {MAX_ITERATIONS} iterations (the inflated surface stays {:.3} um from the measured one)",
            error * 1e3
        ),
    })
}
