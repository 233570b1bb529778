//! One inflation from mesh to displacements: the unknowns ordered, the pattern and its symbolic analysis,
//! the assembly and the load, then the factorisation and the solve, with the time of each stage.

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use faer::Par;
use rayon::prelude::*;
use serde::Serialize;

use super::assembly::assemble_many;
use super::dofs::{DofMap, State};
use super::error::{FemError, check_cancel};
use super::hyperelastic::{Demiray, Exponential, Hgo, Hyperelastic, MooneyRivlin, NeoHookean};
use super::lamellar::TransverselyIsotropic;
use super::loads::pressure_forces;
use super::material::{LinearElastic, MaterialLaw, Materials};
use super::newton::{self, Laws, NewtonOptions, NewtonReport, Progress};
use super::ordering::{self, FillOrdering};
use super::pattern::{self, Pattern};
use super::problem::{Problem, RegionLaw, Support};
use super::solve::{Method, SingleTiming, SymbolicSystem};
use super::store::ElementMatrices;
use crate::mesh::Mesh;
use crate::tissue::Material;

/// Seconds spent per stage of one solve.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct SolveTimings {
    pub pattern_s: f64,
    pub symbolic_s: f64,
    /// The assembly pass, shared by the models prepared together (`prepare_many`).
    pub assemble_s: f64,
    pub factor_solve_s: f64,
}

/// Displacements of one inflation and what they were computed from.
#[derive(Debug, Clone)]
pub struct Solution {
    pub state: State,
    pub displacements: Vec<[f64; 3]>,
    pub unknowns: usize,
    pub relative_residual: f64,
    pub factor_nnz: usize,
    /// The ordering actually used (`Auto` resolved).
    pub ordering: FillOrdering,
    /// How the system was solved.
    pub method: Method,
    pub timings: SolveTimings,
    /// Each linear wedge's incompatible modes as the finite-strain solve left them (the stresses need
    /// them); empty for the linear solve and for quadratic meshes.
    pub modes: Vec<super::finite_strain::Modes>,
}

/// Validated elastic constants (E, nu) of the cornea's law, which must be linear and isotropic.
pub fn elastic_constants(problem: &Problem) -> Result<(f64, f64), FemError> {
    match problem.cornea.material {
        Material::Linear { young_mpa, poisson } => isotropic_constants(young_mpa, poisson),
        m => Err(FemError::Invalid(format!(
            "{}: the {} material has no single E and nu",
            problem.cornea.field,
            m.model_name()
        ))),
    }
}

fn isotropic_constants(young_mpa: f64, poisson: f64) -> Result<(f64, f64), FemError> {
    if !(young_mpa.is_finite() && young_mpa > 0.0) {
        return Err(FemError::Invalid(format!("Young's modulus {young_mpa} MPa must be positive")));
    }
    if !(poisson.is_finite() && (0.0..0.5).contains(&poisson)) {
        return Err(FemError::Invalid(format!("Poisson's ratio {poisson} must lie in [0, 0.5)")));
    }
    Ok((young_mpa, poisson))
}

/// The linear law of one region: isotropic, or the lamellar cornea's transversely isotropic law.
fn linear_law(law: RegionLaw) -> Result<Arc<dyn MaterialLaw>, FemError> {
    match law.material {
        Material::Linear { young_mpa, poisson } => {
            let (e, nu) = isotropic_constants(young_mpa, poisson)?;
            Ok(Arc::new(LinearElastic::new(e, nu)))
        }
        m @ Material::TransverselyIsotropic { .. } => {
            m.check().map_err(|(name, why)| FemError::Invalid(format!("{}.{name}: {why}", law.field)))?;
            let [e, nu, et, nut, gt] =
                ["young_mpa", "poisson", "young_transverse_mpa", "poisson_transverse", "shear_transverse_mpa"]
                    .map(|name| m.get(name).unwrap_or(f64::NAN));
            let l = TransverselyIsotropic::new(e, nu, et, nut, gt)
                .ok_or_else(|| FemError::Invalid(format!("{}: the law is not positive definite", law.field)))?;
            Ok(Arc::new(l))
        }
        m => Err(FemError::Invalid(format!(
            "{}: the {} material is solved by Newton's method (fem::newton), not by the linear solve",
            law.field,
            m.model_name()
        ))),
    }
}

/// The linear law of each region of the problem's mesh: the cornea's, and the limbus's and sclera's where
/// the support is the scleral shell.
pub fn materials(problem: &Problem) -> Result<Materials, FemError> {
    let cornea = linear_law(problem.cornea)?;
    let Support::Shell { limbus, sclera, .. } = &problem.support else {
        return Ok(Materials::from_laws([cornea.clone(), cornea.clone(), cornea]));
    };
    Ok(Materials::from_laws([cornea, linear_law(*limbus)?, linear_law(*sclera)?]))
}

/// The finite-strain law of a region: linear elasticity as the neo-Hookean law with its constants (the
/// finite-strain model that agrees with it at small strain), every other model as itself; the lamellar
/// law has no finite-strain form yet, so a problem that needs one (a nonlinear region beside it) is refused.
fn law_of(law: RegionLaw) -> Result<Arc<dyn Hyperelastic>, FemError> {
    Ok(match law.material {
        Material::TransverselyIsotropic { .. } => {
            return Err(FemError::Invalid(format!(
                "{}: the transversely isotropic law is linear (small strains) and has no finite-strain form: \
                 give every region of this eye a linear law, or the cornea a finite-strain one",
                law.field
            )));
        }
        Material::Linear { young_mpa, poisson } | Material::NeoHookean { young_mpa, poisson } => {
            Arc::new(NeoHookean::from_young(young_mpa, poisson))
        }
        Material::MooneyRivlin { c10_mpa, c01_mpa, bulk_mpa } => Arc::new(MooneyRivlin { c10_mpa, c01_mpa, bulk_mpa }),
        Material::Exponential { g_mpa, k1, k2, bulk_mpa } => Arc::new(Exponential { g_mpa, k1, k2, bulk_mpa }),
        Material::Demiray { mu_mpa, gamma, bulk_mpa } => Arc::new(Demiray { mu_mpa, gamma, bulk_mpa }),
        Material::Hgo { c10_mpa, k1_mpa, k2, kappa, bulk_mpa } => {
            Arc::new(Hgo { c10_mpa, k1_mpa, k2, kappa, bulk_mpa })
        }
    })
}

/// The finite-strain law of each region of the problem's mesh (`law_of`): the cornea's, and where the
/// support is the scleral shell the limbus's and sclera's; the cornea's constants checked here.
pub fn laws(problem: &Problem) -> Result<Laws, FemError> {
    let field = problem.cornea.field;
    problem.cornea.material.check().map_err(|(name, why)| FemError::Invalid(format!("{field}.{name}: {why}")))?;
    let cornea = law_of(problem.cornea)?;
    let Support::Shell { limbus, sclera, .. } = &problem.support else {
        return Ok([cornea.clone(), cornea.clone(), cornea]);
    };
    Ok([cornea, law_of(*limbus)?, law_of(*sclera)?])
}

/// A finite-strain inflation: the final solution, the nodal displacements at each station, the history.
#[derive(Debug, Clone)]
pub struct FiniteStrainSolution {
    pub solution: Solution,
    /// Nodal displacements at each requested load fraction.
    pub stations: Vec<Vec<[f64; 3]>>,
    pub report: NewtonReport,
}

/// Inflate the mesh with the eye's finite-strain laws (`laws`) by Newton's method through the load fractions
/// `stations` (the last normally 1: the eye's IOP), with `dofs` renumbered in elimination order, Newton's
/// first step predicted by the nodal displacements `start` (None: from rest), such as the intact state for
/// the incised model: the cuts then open from equilibrium elsewhere.
/// Fails with `FemError::NotConverged` naming the load where it stopped and the last converged one.
#[allow(clippy::too_many_arguments)]
pub fn inflate_finite_strain(
    mesh: &Mesh,
    problem: &Problem,
    dofs: &mut DofMap,
    start: Option<&[[f64; 3]]>,
    ordering: FillOrdering,
    options: &NewtonOptions,
    stations: &[f64],
    par: Par,
    cancel: Option<&AtomicBool>,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<FiniteStrainSolution, FemError> {
    let laws = laws(problem)?;
    let (system, mut timings) = analyse(mesh, dofs, ordering, cancel)?;
    let fibres = newton::element_fibres(mesh, &laws, problem.limbus_radius_mm());
    let problem = newton::Problem {
        mesh,
        dofs,
        system: &system,
        laws: &laws,
        fibres: &fibres,
        faces: mesh.posterior_faces(),
        pressure_mpa: problem.iop_mpa(),
        modes: newton::ModeStore::for_mesh(mesh),
    };
    let start = start.map(|u| dofs.restrict(u));
    let (states, report) = newton::solve_from(&problem, start.as_deref(), stations, options, par, cancel, progress)
        .map_err(|f| f.error)?;
    timings.factor_solve_s = report.seconds;
    let last = states.last().ok_or_else(|| FemError::Invalid("no load station".into()))?;
    let final_residual = report.steps.iter().rev().find(|s| s.converged).map_or(f64::NAN, |s| s.final_residual);
    let solution = Solution {
        state: dofs.state,
        displacements: dofs.expand(last),
        unknowns: dofs.unknowns,
        relative_residual: final_residual,
        factor_nnz: system.factor_nnz(),
        ordering: system.ordering,
        method: Method::Newton {
            load_steps: report.converged_steps(),
            iterations: report.newton_iterations,
            factorisations: report.factorisations,
        },
        timings,
        modes: problem.modes.into_vec(),
    };
    let stations = states.iter().map(|q| dofs.expand(q)).collect();
    Ok(FiniteStrainSolution { solution, stations, report })
}

/// Inflate the mesh (intact or incised) to the eye's IOP with its finite-strain laws, as
/// `inflate_finite_strain` with the default Newton options, one station at the IOP, on all cores.
pub fn inflate_nonlinear(mesh: &Mesh, problem: &Problem, state: State) -> Result<FiniteStrainSolution, FemError> {
    let mut dofs = DofMap::new(mesh, &problem.support, state);
    let options = NewtonOptions::default();
    inflate_finite_strain(
        mesh,
        problem,
        &mut dofs,
        None,
        FillOrdering::Auto,
        &options,
        &[1.0],
        Par::rayon(0),
        None,
        &|_| {},
    )
}

/// Inflate the mesh (intact or incised) by the eye's IOP, on all cores: the factorisation's subtrees side by
/// side, then its top with parallel dense kernels (`numeric`).
pub fn inflate(mesh: &Mesh, problem: &Problem, state: State, ordering: FillOrdering) -> Result<Solution, FemError> {
    let mut dofs = DofMap::new(mesh, &problem.support, state);
    inflate_with(mesh, problem, &mut dofs, ordering, Par::rayon(0))
}

/// Inflate with a given map of unknowns (boundary conditions and ties; renumbered in elimination order);
/// `par` is the factorisation's parallelism (sequential when two inflations run side by side).
pub fn inflate_with(
    mesh: &Mesh,
    problem: &Problem,
    dofs: &mut DofMap,
    ordering: FillOrdering,
    par: Par,
) -> Result<Solution, FemError> {
    prepare(mesh, problem, dofs, ordering)?.factor_and_solve(dofs, par, None)
}

/// An assembled linear system waiting for its factorisation: pattern, symbolic analysis, stiffness values
/// and load. Preparing is light on memory, factoring is not, so two models can be prepared side by side
/// and factored one after the other.
pub struct Prepared {
    system: SymbolicSystem,
    values: Vec<f64>,
    rhs: Vec<f64>,
    timings: SolveTimings,
}

/// Pattern, symbolic analysis, assembly and load of one inflation (`dofs` renumbered in elimination order).
pub fn prepare(
    mesh: &Mesh,
    problem: &Problem,
    dofs: &mut DofMap,
    ordering: FillOrdering,
) -> Result<Prepared, FemError> {
    prepare_one(mesh, problem, dofs, ordering, None, None)
}

/// `prepare_many` for one model.
pub fn prepare_one(
    mesh: &Mesh,
    problem: &Problem,
    dofs: &mut DofMap,
    ordering: FillOrdering,
    integrated: Option<&ElementMatrices>,
    cancel: Option<&AtomicBool>,
) -> Result<Prepared, FemError> {
    let mut prepared = prepare_many(mesh, problem, &mut [dofs], ordering, integrated, cancel);
    prepared.pop().unwrap_or_else(|| Err(FemError::Invalid("preparing lost the model".into())))
}

/// Order the unknowns of `dofs` for the factorisation (`ordering` resolved by size), renumber them in that
/// order, and build the pattern and its symbolic factorisation, with the time of each part.
///
/// `cancel` is checked between these steps, so a model nobody waits for stops within one of them.
pub fn analyse(
    mesh: &Mesh,
    dofs: &mut DofMap,
    ordering: FillOrdering,
    cancel: Option<&AtomicBool>,
) -> Result<(SymbolicSystem, SolveTimings), FemError> {
    let t0 = Instant::now();
    let graph = pattern::group_adjacency(mesh, dofs);
    check_cancel(cancel)?;
    let t1 = Instant::now();
    let ordering = ordering.resolve(dofs.unknowns);
    // Only nested dissection reads the columns.
    let columns = if ordering == FillOrdering::NestedDissection { dofs.group_columns(mesh) } else { Vec::new() };
    let order = ordering::order_groups(&graph, &dofs.group_size, &columns, ordering)?;
    dofs.renumber(&order);
    check_cancel(cancel)?;
    let t2 = Instant::now();
    let pattern = Pattern::from_groups(pattern::relabel_groups(graph, &order), dofs);
    check_cancel(cancel)?;
    let t3 = Instant::now();
    let system = SymbolicSystem::new(pattern, &dofs.group_offset, &dofs.group_size, ordering)?;
    let timings = SolveTimings {
        pattern_s: (t1 - t0).as_secs_f64() + (t3 - t2).as_secs_f64(),
        symbolic_s: (t2 - t1).as_secs_f64() + t3.elapsed().as_secs_f64(),
        ..SolveTimings::default()
    };
    Ok((system, timings))
}

/// `prepare` for several models of one mesh (the intact and the incised cornea): orderings, patterns and
/// symbolic analyses side by side, then one assembly pass that integrates each element once for all of
/// them (or reads its matrix from `integrated`, made for this mesh and the eye's material). Each model's unknowns are renumbered in its elimination order, so the factorisation reads the
/// matrix as assembled. One result per model, in order.
///
/// `cancel` is checked inside the analyses, between them and the assembly, and between assembly batches.
pub fn prepare_many(
    mesh: &Mesh,
    problem: &Problem,
    dofs: &mut [&mut DofMap],
    ordering: FillOrdering,
    integrated: Option<&ElementMatrices>,
    cancel: Option<&AtomicBool>,
) -> Vec<Result<Prepared, FemError>> {
    let materials = match materials(problem) {
        Ok(m) => m,
        Err(err) => return dofs.iter().map(|_| Err(err.clone())).collect(),
    };
    let analysed: Vec<Result<(SymbolicSystem, SolveTimings), FemError>> =
        dofs.par_iter_mut().map(|dofs| analyse(mesh, dofs, ordering, cancel)).collect();
    if let Err(err) = check_cancel(cancel) {
        return dofs.iter().map(|_| Err(err.clone())).collect();
    }
    let t2 = Instant::now();
    let ready: Vec<(&DofMap, &SymbolicSystem)> =
        dofs.iter().zip(&analysed).filter_map(|(d, a)| a.as_ref().ok().map(|(s, _)| (&**d, s))).collect();
    let pairs: Vec<(&DofMap, &Pattern)> = ready.iter().map(|(d, s)| (*d, &s.pattern)).collect();
    let mut values = match assemble_many(mesh, &pairs, &materials, integrated, cancel) {
        Ok(values) => values.into_iter(),
        Err(err) => return dofs.iter().map(|_| Err(err.clone())).collect(),
    };
    let forces = pressure_forces(mesh, &mesh.posterior_faces(), problem.iop_mpa());
    let assemble_s = t2.elapsed().as_secs_f64();
    dofs.iter()
        .zip(analysed)
        .map(|(dofs, analysed)| {
            let (mut system, mut timings) = analysed?;
            system.pattern.release_assembly_index();
            timings.assemble_s = assemble_s;
            let values = values.next().ok_or(FemError::Internal("assembly returned fewer models than it was given"))?;
            Ok(Prepared { system, values, rhs: dofs.gather(&forces), timings })
        })
        .collect()
}

impl Prepared {
    /// Non-zeros its Cholesky factor will have.
    pub fn factor_nnz(&self) -> usize {
        self.system.factor_nnz()
    }

    /// Floating-point operations of its numeric factorisation.
    pub fn factor_flops(&self) -> f64 {
        self.system.factor_flops()
    }

    /// Its single-precision factorisation and one triangular solve, timed alone (`keratoplan bench`).
    pub fn time_single_factor_and_solve(&self, par: Par) -> Result<SingleTiming, FemError> {
        self.system.time_single_factor_and_solve(&self.values, par)
    }

    /// Factor, solve, check the residual and expand to nodal displacements.
    pub fn factor_and_solve(self, dofs: &DofMap, par: Par, cancel: Option<&AtomicBool>) -> Result<Solution, FemError> {
        let t3 = Instant::now();
        let (mut x, residual, method) = self.system.solve(&self.values, &[self.rhs], par, cancel)?;
        let mut timings = self.timings;
        timings.factor_solve_s = t3.elapsed().as_secs_f64();
        Ok(Solution {
            state: dofs.state,
            displacements: dofs.expand(&x.remove(0)),
            unknowns: dofs.unknowns,
            relative_residual: residual,
            factor_nnz: self.system.factor_nnz(),
            ordering: self.system.ordering,
            method,
            timings,
            modes: Vec::new(),
        })
    }
}
