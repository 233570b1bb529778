//! The finite-strain inflation: Newton-Raphson on the total-Lagrangian wedges (`finite_strain`) under
//! the IOP as a follower pressure (`loads::follower_pressure`), with a line search and adaptive load
//! stepping.
//!
//! Each iteration assembles the residual and the tangent on the model's pattern (its ordering and symbolic
//! analysis made once, `analyse`). The tangent with the load stiffness is not symmetric; its symmetric part
//! is factored in single precision and preconditions GMRES on the whole tangent, so every step is an exact
//! Newton step (quadratic convergence) with its residual checked. A factor is kept as the preconditioner
//! while GMRES converges quickly with it and refactored when it does not.
//!
//! A load step converges when the residual is below `residual_tolerance` of the load and the energy norm
//! |du . R| below `energy_tolerance` of its scale (the step's first, or the load's work on the state); a step that diverges (a point inverts, the
//! residual grows, too many iterations) is cut in half from the last converged state (a given start that fails
//! before its first update is first dropped for that state at the same load), and an easy one
//! (at most `easy_iterations`) lets the next grow by half. Below `min_increment` the solve stops with the
//! load where it failed, the last converged load and why.

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use faer::Par;
use rayon::prelude::*;
use serde::Serialize;

use super::assembly::{scatter, written_zeros};
use super::dofs::DofMap;
use super::error::{FemError, MAX_RELATIVE_RESIDUAL, check_cancel};
use super::finite_strain::{ElementResponse, ModeState, Modes, element};
use super::gmres::gmres;
use super::hyperelastic::{Fibres, Hyperelastic};
use super::loads::{FaceStiffness, follower_pressure};
use super::pattern::symmetric_mul;
use super::solve::{Factor, SymbolicSystem};
use crate::mesh::{FaceRef, Mesh, Region};
use crate::units::MMHG_TO_MPA;

/// The law of each region (`Region::ALL` order).
pub type Laws = [Arc<dyn Hyperelastic>; 3];

/// How Newton's method is run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NewtonOptions {
    /// The first load increment, as a fraction of the full load.
    pub first_increment: f64,
    pub min_increment: f64,
    pub max_iterations: usize,
    /// ||R|| / ||F_ext|| at convergence.
    pub residual_tolerance: f64,
    /// |du . R| over its scale at convergence: the step's first, or the load's work on the state where that
    /// is larger. Newton converges quadratically, so an update this small (a millionth of the displacement
    /// against a millionth of the load) leaves an error of the order of its square; 1e-14 cost every warm
    /// start one more iteration than that asks.
    pub energy_tolerance: f64,
    /// Steps converging within this many iterations let the next increment grow by half.
    pub easy_iterations: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            first_increment: 1.0,
            min_increment: 1.0 / 512.0,
            max_iterations: 10,
            residual_tolerance: 1e-8,
            energy_tolerance: 1e-12,
            easy_iterations: 4,
        }
    }
}

/// One Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Iteration {
    /// ||R|| / ||F_ext|| before the iteration's update.
    pub residual: f64,
    /// |du . R| over the step's first.
    pub energy: f64,
    /// The line search's step length (1: the full Newton step).
    pub step_length: f64,
    pub gmres_iterations: usize,
    /// Whether the tangent was factored afresh for this iteration.
    pub refactored: bool,
}

/// One load step (converged or cut).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoadStep {
    pub pressure_mmhg: f64,
    pub converged: bool,
    /// Why a cut step was cut.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cut_because: Option<String>,
    pub iterations: Vec<Iteration>,
    /// The residual of the converged state.
    pub final_residual: f64,
}

/// The whole solve's history.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct NewtonReport {
    pub steps: Vec<LoadStep>,
    pub factorisations: usize,
    pub newton_iterations: usize,
    pub seconds: f64,
}

impl NewtonReport {
    pub fn converged_steps(&self) -> usize {
        self.steps.iter().filter(|s| s.converged).count()
    }

    /// Newton iterations per converged load step.
    pub fn iterations_per_step(&self) -> f64 {
        self.newton_iterations as f64 / self.converged_steps().max(1) as f64
    }
}

/// Where a running solve is, for a progress display.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub step: usize,
    pub pressure_mmhg: f64,
    pub iteration: usize,
    pub residual: f64,
}

/// A model of one mesh ready for Newton's method.
pub struct Problem<'a> {
    pub mesh: &'a Mesh,
    pub dofs: &'a DofMap,
    pub system: &'a SymbolicSystem,
    pub laws: &'a Laws,
    /// Fibre directions per element (empty when no law has fibres).
    pub fibres: &'a [Fibres],
    pub faces: Vec<FaceRef>,
    /// The full pressure (MPa).
    pub pressure_mpa: f64,
    /// Each linear wedge's incompatible modes as last solved: `ModeStore::for_mesh`.
    pub modes: ModeStore,
}

/// The incompatible modes' amplitudes of each linear wedge as its last evaluation solved them, the start of
/// its next (near convergence the modes then need no local iteration); empty for quadratic meshes.
pub struct ModeStore(Vec<Mutex<ModeState>>);

impl ModeStore {
    pub fn for_mesh(mesh: &Mesh) -> Self {
        let count = if mesh.order == crate::mesh::wedge::ElementOrder::Linear { mesh.element_count() } else { 0 };
        ModeStore((0..count).map(|_| Mutex::new(ModeState::default())).collect())
    }

    /// `for_mesh`, each element starting from `start`'s modes where it has one per element (a solve of
    /// the same elements nearby: the stress-free fixed point's last iteration).
    pub fn starting_from(mesh: &Mesh, start: &[Modes]) -> Self {
        let store = ModeStore::for_mesh(mesh);
        if start.len() == store.0.len() {
            return ModeStore(start.iter().map(|m| Mutex::new(ModeState::from_modes(*m))).collect());
        }
        store
    }

    /// The kept modes, element by element.
    pub fn into_vec(self) -> Vec<Modes> {
        self.0.into_iter().map(|m| m.into_inner().unwrap_or_else(|p| p.into_inner()).modes).collect()
    }

    fn start(&self, e: usize) -> ModeState {
        self.0.get(e).map(|m| *m.lock().unwrap_or_else(|p| p.into_inner())).unwrap_or_default()
    }

    fn keep(&self, e: usize, modes: ModeState) {
        if let Some(m) = self.0.get(e) {
            *m.lock().unwrap_or_else(|p| p.into_inner()) = modes;
        }
    }
}

/// What one assembly gives.
struct Assembled {
    residual: Vec<f64>,
    load_norm: f64,
    /// |F_ext . q|: the load's work on the state, the scale of the energy norm.
    load_work: f64,
    /// Symmetric part of the tangent on the pattern.
    values: Option<Vec<f64>>,
    faces: Vec<FaceStiffness>,
}

/// Why an assembly had no answer.
enum Failure {
    Inverted(usize),
    Fem(FemError),
}

const BATCH: usize = 256;

/// One batch's element forces and (when the tangent is asked for) element matrices.
struct Batch {
    forces: Vec<f64>,
    matrices: Vec<f64>,
}

impl Problem<'_> {
    fn law(&self, e: usize) -> &dyn Hyperelastic {
        self.laws[self.mesh.element_region[e].index()].as_ref()
    }

    /// Residual (internal minus external forces, in the unknowns) at `q` under `lambda` of the load, and the
    /// tangent's symmetric part and load stiffness when asked.
    fn assemble(
        &self,
        q: &[f64],
        lambda: f64,
        tangent: bool,
        cancel: Option<&AtomicBool>,
    ) -> Result<Assembled, Failure> {
        let mesh = self.mesh;
        let u = self.dofs.expand(q);
        let ne = mesh.element_count();
        let npe = mesh.order.nodes_per_element();
        let ndof = 3 * npe;
        let mut nodal = vec![[0.0; 3]; mesh.nodes.len()];
        let mut values = if tangent { Some(written_zeros(self.system.pattern.nnz())) } else { None };
        let default_fibres = Fibres::default();
        // Two batches in flight: while one thread scatters a batch into the matrix (one writer), the
        // next batch's elements are integrated on the other cores, so the scatter no longer leaves them idle.
        let buffer = || Batch {
            forces: vec![0.0; BATCH * ndof],
            matrices: if tangent { vec![0.0; BATCH * ndof * ndof] } else { Vec::new() },
        };
        let (mut ready, mut next) = (buffer(), buffer());
        let batches: Vec<(usize, usize)> =
            (0..ne).step_by(BATCH).map(|first| (first, (first + BATCH).min(ne))).collect();
        let integrate = |batch: &mut Batch, (first, last): (usize, usize)| -> Result<(), usize> {
            let count = last - first;
            let results: Vec<Result<(), usize>> = if tangent {
                batch.forces[..count * ndof]
                    .par_chunks_mut(ndof)
                    .zip(batch.matrices[..count * ndof * ndof].par_chunks_mut(ndof * ndof))
                    .enumerate()
                    .map(|(i, (f, k))| self.element(first + i, &u, &default_fibres, f, Some(k)))
                    .collect()
            } else {
                batch.forces[..count * ndof]
                    .par_chunks_mut(ndof)
                    .enumerate()
                    .map(|(i, f)| self.element(first + i, &u, &default_fibres, f, None))
                    .collect()
            };
            results.into_iter().find(|r| r.is_err()).unwrap_or(Ok(()))
        };
        let scatter_batch =
            |batch: &Batch, (first, last): (usize, usize), nodal: &mut [[f64; 3]], values: Option<&mut Vec<f64>>| {
                let mut values = values;
                for e in first..last {
                    let el = mesh.element(e);
                    let f = &batch.forces[(e - first) * ndof..(e - first + 1) * ndof];
                    for (a, &v) in el.iter().enumerate() {
                        for c in 0..3 {
                            nodal[v][c] += f[3 * a + c];
                        }
                    }
                    if let Some(values) = values.as_deref_mut() {
                        let k = &batch.matrices[(e - first) * ndof * ndof..(e - first + 1) * ndof * ndof];
                        scatter(el, k, self.dofs, &self.system.pattern, values);
                    }
                }
            };
        if let Some(&first) = batches.first() {
            integrate(&mut ready, first).map_err(Failure::Inverted)?;
        }
        for (i, &range) in batches.iter().enumerate() {
            check_cancel(cancel).map_err(Failure::Fem)?;
            let following = batches.get(i + 1).copied();
            let (_, integrated) = rayon::join(
                || scatter_batch(&ready, range, &mut nodal, values.as_mut()),
                || following.map_or(Ok(()), |r| integrate(&mut next, r)),
            );
            integrated.map_err(Failure::Inverted)?;
            std::mem::swap(&mut ready, &mut next);
        }
        let (external, faces) = follower_pressure(mesh, &self.faces, lambda * self.pressure_mpa, &u, tangent);
        let fext = self.dofs.gather(&external);
        let fint = self.dofs.gather(&nodal);
        let residual: Vec<f64> = fint.iter().zip(&fext).map(|(i, e)| i - e).collect();
        let load_norm = fext.iter().map(|v| v * v).sum::<f64>().sqrt();
        let load_work = dot(&fext, q).abs();
        if let Some(values) = values.as_mut() {
            // The tangent is K_int - dF_ext/du: the load stiffness's symmetric part goes into the matrix.
            for face in &faces {
                let m = 3 * face.nodes.len();
                let sym: Vec<f64> =
                    (0..m * m).map(|i| -0.5 * (face.matrix[i] + face.matrix[(i % m) * m + i / m])).collect();
                scatter(&face.nodes, &sym, self.dofs, &self.system.pattern, values);
            }
        }
        Ok(Assembled { residual, load_norm, load_work, values, faces })
    }

    fn element(
        &self,
        e: usize,
        u: &[[f64; 3]],
        default: &Fibres,
        f: &mut [f64],
        k: Option<&mut [f64]>,
    ) -> Result<(), usize> {
        let (coords, n) = self.mesh.element_coords(e);
        let el = self.mesh.element(e);
        let mut ue = [[0.0; 3]; crate::mesh::wedge::MAX_NODES];
        for (a, &v) in el.iter().enumerate() {
            ue[a] = u[v];
        }
        let fibres = self.fibres.get(e).unwrap_or(default);
        let mut modes = self.modes.start(e);
        element(
            self.mesh.order,
            &coords[..n],
            &ue[..n],
            self.law(e),
            fibres,
            &mut modes,
            ElementResponse { force: f, tangent: k, energy: false },
        )
        .map_err(|_| e)?;
        self.modes.keep(e, modes);
        Ok(())
    }

    /// y = K_t v: the symmetric part on the pattern, minus the load stiffness's skew part face by face.
    fn apply_tangent(&self, values: &[f64], faces: &[FaceStiffness], v: &[f64], y: &mut [f64]) {
        let sym = symmetric_mul(&self.system.pattern, values, v);
        let nodal_v = self.dofs.expand(v);
        let mut nodal = vec![[0.0; 3]; self.mesh.nodes.len()];
        for face in faces {
            let m = 3 * face.nodes.len();
            for (a, &va) in face.nodes.iter().enumerate() {
                for i in 0..3 {
                    let r = 3 * a + i;
                    let mut s = 0.0;
                    for (b, &vb) in face.nodes.iter().enumerate() {
                        for j in 0..3 {
                            let c = 3 * b + j;
                            s += 0.5 * (face.matrix[r * m + c] - face.matrix[c * m + r]) * nodal_v[vb][j];
                        }
                    }
                    nodal[va][i] -= s;
                }
            }
        }
        let skew = self.dofs.gather(&nodal);
        for ((yi, s), k) in y.iter_mut().zip(&sym).zip(&skew) {
            *yi = s + k;
        }
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// An energy norm this far below the step's first is round-off: the step has converged as far as it can.
const ROUND_OFF_ENERGY: f64 = 1e-22;

/// GMRES iterations a kept factor may need before it is refactored.
const REUSE_GMRES_LIMIT: usize = 12;
const GMRES_TOLERANCE: f64 = 1e-10;

/// Inflate `problem` from rest through the load fractions `stations` (increasing, the last normally 1),
/// returning the unknowns at each station and the history. `progress` hears of every iteration; `cancel`
/// is checked before each. On failure the error names the pressure where it failed and the last converged
/// one; the states reached so far are in `reached` (the last converged state is kept).
pub fn solve(
    problem: &Problem<'_>,
    stations: &[f64],
    options: &NewtonOptions,
    par: Par,
    cancel: Option<&AtomicBool>,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Vec<Vec<f64>>, NewtonReport), NewtonFailure> {
    solve_from(problem, None, stations, options, par, cancel, progress)
}

/// `solve`, the first load step predicted by `start` (unknowns of this problem's map) instead of rest: a
/// state near the answer, such as the previous stress-free iteration's, starts Newton near convergence.
#[allow(clippy::too_many_arguments)]
pub fn solve_from(
    problem: &Problem<'_>,
    start: Option<&[f64]>,
    stations: &[f64],
    options: &NewtonOptions,
    par: Par,
    cancel: Option<&AtomicBool>,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Vec<Vec<f64>>, NewtonReport), NewtonFailure> {
    let t0 = Instant::now();
    let n = problem.dofs.unknowns;
    let mut report = NewtonReport::default();
    let mut reached = Vec::with_capacity(stations.len());
    let mut q = vec![0.0; n];
    let mut start = start.filter(|s| s.len() == n);
    let mut previous: Option<(Vec<f64>, f64)> = None;
    let mut lambda = 0.0;
    let mut increment =
        options.first_increment.min(stations.first().copied().unwrap_or(1.0)).max(options.min_increment);
    let mut factor: Option<Factor<'_>> = None;
    let mmhg = |l: f64| l * problem.pressure_mpa / MMHG_TO_MPA;
    let fail = |report: &NewtonReport, reached: Vec<Vec<f64>>, at: f64, last: f64, reason: String| NewtonFailure {
        error: FemError::NotConverged { at_mmhg: mmhg(at), last_converged_mmhg: mmhg(last), reason },
        reached,
        report: report.clone(),
    };
    for &station in stations {
        while lambda < station - 1e-12 {
            let target = (lambda + increment).min(station);
            // Predictor: the given start for the first step, then extrapolation along the last converged
            // increment.
            let started = start.is_some();
            let mut trial = start.take().map_or_else(|| q.clone(), <[f64]>::to_vec);
            if let Some((q_prev, l_prev)) = &previous
                && lambda > *l_prev
            {
                let s = (target - lambda) / (lambda - l_prev);
                for ((t, a), b) in trial.iter_mut().zip(&q).zip(q_prev) {
                    *t += s * (a - b);
                }
            }
            let step_number = report.converged_steps() + 1;
            let outcome =
                iterate(problem, &mut trial, target, options, &mut factor, par, cancel, &mut report, |it, r| {
                    progress(Progress { step: step_number, pressure_mmhg: mmhg(target), iteration: it, residual: r })
                });
            match outcome {
                Ok(step) => {
                    let easy = step.iterations.len() <= options.easy_iterations;
                    report.newton_iterations += step.iterations.len();
                    report.steps.push(step);
                    previous = Some((std::mem::replace(&mut q, trial), lambda));
                    lambda = target;
                    if easy {
                        increment *= 1.5;
                    }
                }
                Err(StepError::Cancelled) => {
                    return Err(NewtonFailure { error: FemError::Cancelled, reached, report });
                }
                Err(StepError::Fatal(e)) => return Err(NewtonFailure { error: e, reached, report }),
                Err(StepError::Diverged(step)) => {
                    report.newton_iterations += step.iterations.len();
                    let why = step.cut_because.clone().unwrap_or_default();
                    let at_the_start = started && step.iterations.is_empty();
                    report.steps.push(step);
                    factor = None;
                    // A given start that fails before its first update (an element inverted there, a
                    // tangent that is not definite) says nothing about the increment: the same step again
                    // from the last converged state.
                    if at_the_start {
                        continue;
                    }
                    increment *= 0.5;
                    if increment < options.min_increment {
                        return Err(fail(&report, reached, target, lambda, why));
                    }
                }
            }
        }
        reached.push(q.clone());
    }
    report.seconds = t0.elapsed().as_secs_f64();
    Ok((reached, report))
}

/// A failed solve: why, the states of the stations reached before it, and the history.
#[derive(Debug, Clone)]
pub struct NewtonFailure {
    pub error: FemError,
    pub reached: Vec<Vec<f64>>,
    pub report: NewtonReport,
}

enum StepError {
    Cancelled,
    Fatal(FemError),
    Diverged(LoadStep),
}

/// Newton iterations of one load step from `q` (the predictor) at load fraction `lambda`.
#[allow(clippy::too_many_arguments)]
fn iterate<'a>(
    problem: &Problem<'a>,
    q: &mut [f64],
    lambda: f64,
    options: &NewtonOptions,
    factor: &mut Option<Factor<'a>>,
    par: Par,
    cancel: Option<&AtomicBool>,
    report: &mut NewtonReport,
    progress: impl Fn(usize, f64),
) -> Result<LoadStep, StepError> {
    let pressure_mmhg = lambda * problem.pressure_mpa / MMHG_TO_MPA;
    let mut step = LoadStep {
        pressure_mmhg,
        converged: false,
        cut_because: None,
        iterations: Vec::new(),
        final_residual: f64::NAN,
    };
    let diverged = |mut step: LoadStep, why: String| {
        step.cut_because = Some(why);
        Err(StepError::Diverged(step))
    };
    let mut state = match problem.assemble(q, lambda, true, cancel) {
        Ok(a) => a,
        Err(Failure::Fem(FemError::Cancelled)) => return Err(StepError::Cancelled),
        Err(Failure::Fem(e)) => return Err(StepError::Fatal(e)),
        Err(Failure::Inverted(e)) => return diverged(step, format!("element {e} inverts at the predicted state")),
    };
    let mut first_energy = None;
    let mut last_energy = f64::INFINITY;
    let mut last_gmres = usize::MAX;
    let mut first_residual = None;
    for k in 0..=options.max_iterations {
        if check_cancel(cancel).is_err() {
            return Err(StepError::Cancelled);
        }
        let scale = state.load_norm.max(f64::MIN_POSITIVE);
        let residual = norm(&state.residual) / scale;
        progress(k, residual);
        if !residual.is_finite() {
            return diverged(step, "the residual is not finite".into());
        }
        // Converged, or the update has reached round-off (the residual's floor is the strains' cancellation
        // in C = F^T F, relatively larger the smaller the load).
        if (residual <= options.residual_tolerance && last_energy <= options.energy_tolerance)
            || last_energy <= ROUND_OFF_ENERGY
        {
            step.converged = true;
            step.final_residual = residual;
            return Ok(step);
        }
        if k == options.max_iterations {
            return diverged(
                step,
                format!("no convergence in {} iterations (residual {residual:.1e})", options.max_iterations),
            );
        }
        let r0 = *first_residual.get_or_insert(residual);
        if residual > 1e3 * r0.max(1e-3) {
            return diverged(step, format!("the residual grew to {residual:.1e}"));
        }
        // The Newton step: K_t du = -R.
        let values = state.values.as_ref().ok_or_else(|| StepError::Fatal(FemError::Invalid("no tangent".into())))?;
        let b: Vec<f64> = state.residual.iter().map(|r| -r).collect();
        let mut refactored = false;
        if factor.is_none() || last_gmres > REUSE_GMRES_LIMIT {
            *factor = Some(match problem.system.factor_single(values, par, cancel) {
                Ok(f) => f,
                Err(FemError::Cancelled) => return Err(StepError::Cancelled),
                Err(e) => return diverged(step, e.to_string()),
            });
            report.factorisations += 1;
            refactored = true;
        }
        let solve_with = |f: &Factor| {
            gmres(
                &b,
                |v, y| problem.apply_tangent(values, &state.faces, v, y),
                |r, z| f.apply(r, z),
                GMRES_TOLERANCE,
                60,
                30,
            )
        };
        let Some(f) = factor.as_ref() else {
            return Err(StepError::Fatal(FemError::Internal("Newton step without a factor")));
        };
        let (mut du, mut out) = solve_with(f);
        if out.relative_residual > MAX_RELATIVE_RESIDUAL && !refactored {
            *factor = Some(match problem.system.factor_single(values, par, cancel) {
                Ok(f) => f,
                Err(FemError::Cancelled) => return Err(StepError::Cancelled),
                Err(e) => return diverged(step, e.to_string()),
            });
            report.factorisations += 1;
            refactored = true;
            let Some(f) = factor.as_ref() else {
                return Err(StepError::Fatal(FemError::Internal("Newton step without a factor")));
            };
            (du, out) = solve_with(f);
        }
        if !(out.relative_residual <= MAX_RELATIVE_RESIDUAL) {
            return diverged(step, FemError::Residual(out.relative_residual).to_string());
        }
        last_gmres = out.iterations;
        let g0 = dot(&du, &state.residual);
        // The energy norm's scale: the first update's, or the load's work on the state where that is
        // larger, so a start near the answer (the intact state for the incised model) is not asked to
        // shrink an already small update by many orders more.
        let e0 = *first_energy.get_or_insert(g0.abs().max(state.load_work).max(f64::MIN_POSITIVE));
        let energy = g0.abs() / e0;
        // Line search on g(s) = du . R(q + s du): accept when |g(s)| <= 0.9 |g(0)|, else the secant root.
        let mut s = 1.0;
        let mut accepted = None;
        for _ in 0..6 {
            let trial: Vec<f64> = q.iter().zip(&du).map(|(a, d)| a + s * d).collect();
            match problem.assemble(&trial, lambda, true, cancel) {
                Ok(next) => {
                    let g = dot(&du, &next.residual);
                    if g.abs() <= 0.9 * g0.abs() || s < 0.05 {
                        accepted = Some((trial, next));
                        break;
                    }
                    let secant = if g0 - g != 0.0 { s * g0 / (g0 - g) } else { 0.5 * s };
                    s = secant.clamp(0.1 * s, 0.9 * s);
                }
                Err(Failure::Fem(FemError::Cancelled)) => return Err(StepError::Cancelled),
                Err(Failure::Fem(e)) => return Err(StepError::Fatal(e)),
                Err(Failure::Inverted(_)) => s *= 0.5,
            }
        }
        step.iterations.push(Iteration {
            residual,
            energy,
            step_length: s,
            gmres_iterations: out.iterations,
            refactored,
        });
        let Some((trial, next)) = accepted else {
            return diverged(
                step,
                "the line search found no state that lowers the residual without inverting an element".into(),
            );
        };
        q.copy_from_slice(&trial);
        state = next;
        last_energy = energy;
    }
    diverged(step, "no convergence".into())
}

/// Fibre directions per element of `mesh` (empty when no law of `laws` reads them): see `fibres`.
pub fn element_fibres(mesh: &Mesh, laws: &Laws, limbus_radius_mm: f64) -> Vec<Fibres> {
    if !Region::ALL.iter().any(|r| laws[r.index()].has_fibres()) {
        return Vec::new();
    }
    super::fibres::per_element(mesh, limbus_radius_mm)
}
