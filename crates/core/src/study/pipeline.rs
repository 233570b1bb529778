//! The simulate pipeline as named stages over one context: mesh -> model -> reference -> solve (intact and
//! incised) -> optics -> outcome. Each stage takes the previous one's output and gives its own; the context carries
//! what every stage shares (the options, the cancel flag, where Newton's progress goes).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering as AtomicOrdering};
use std::time::Instant;

use super::references::{CacheSource, PatientReference, PatientReferenceUse, ReferenceCache, ReferenceError};
use super::{
    AnteriorSurfaces, ComputedFrom, Fields, IntactSummary, MeridianChange, Outcome, Response, SimulationError,
    SimulationOptions, Solve, SolvePhase, SolveProgress, Solvers, Timings,
};
use crate::cornea::{Anterior, Eye, Surface};
use crate::fem::newton::NewtonOptions;
use crate::fem::{self, DofMap, ElementMatrices, FemError, Par, Problem, Solution, State};
use crate::mesh::{self, ElementOrder, Mesh};
use crate::model;
use crate::optics::{
    Astigmatism, DeformedSurface, Keratometry, Map, PolarGrid, SimK, alpins, axial_power_maps_together, keratometry,
    power_from_curvature, sim_k_together,
};
use crate::plan::Plan;

/// Mesh unknowns above which the two models are factored one after the other, to hold one factor at a
/// time: the standard mesh (150-190k unknowns, RK 4 to RK 8) needs 240-290M factor entries for both models,
/// about 1.1 GB in single precision; the fine mesh (350k) well over twice that.
const SIDE_BY_SIDE_MAX_UNKNOWNS: usize = 250_000;

/// Largest store of element matrices (bytes) integrated once for both side-by-side models: the preview's
/// (28 MB on RK 4 with its stress maps and keys). The standard mesh's would be about 0.8 GB, so there each model integrates its own.
const SHARED_ELEMENT_MATRICES_MAX_BYTES: usize = 64 << 20;

/// What every stage of one simulate shares.
pub struct Context<'a> {
    pub options: &'a SimulationOptions,
    pub cancel: Option<&'a AtomicBool>,
    /// Told of every Newton iteration of a finite-strain model (and of the stress-free recovery's).
    pub progress: &'a (dyn Fn(SolveProgress) + Sync),
    /// Where patients' stress-free references are kept (`references`); None: each simulate recovers its
    /// own from the measured shape.
    pub references: Option<&'a ReferenceCache>,
}

impl Context<'_> {
    fn check(&self) -> Result<(), SimulationError> {
        match self.cancel {
            Some(c) if c.load(AtomicOrdering::Relaxed) => Err(SimulationError::Cancelled),
            _ => Ok(()),
        }
    }

    fn report(&self, state: State, phase: SolvePhase, p: fem::newton::Progress) {
        (self.progress)(SolveProgress {
            state,
            phase,
            step: p.step,
            pressure_mmhg: p.pressure_mmhg,
            iteration: p.iteration,
            residual: p.residual,
        })
    }
}

/// A finite-element error of one model as a simulation error (a cancel stays a cancel).
fn fem_err(state: State) -> impl Fn(FemError) -> SimulationError {
    move |source| match source {
        FemError::Cancelled => SimulationError::Cancelled,
        source => SimulationError::Fem { state, source },
    }
}

/// The reference stage's output: the mesh at the geometry the models inflate from, each node's offset from
/// the measured one (which the optics add back, so that surfaces are measured where they are), and, for a
/// stress-free reference, the fixed point's last solve, which is the intact model.
struct Referenced {
    mesh: Mesh,
    offsets: Vec<[f64; 3]>,
    report: fem::reference::ReferenceReport,
    intact: Option<Solution>,
    /// How the patient's kept reference started the recovery, where one did.
    cache: Option<PatientReferenceUse>,
}

/// The solve stage's output: both models, and the element matrices they shared (kept for the next simulate).
struct Solved {
    intact: Solution,
    incised: Solution,
    integrated: Option<ElementMatrices>,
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

/// The optics stage's output.
struct Measured {
    before: SurfaceOptics,
    after: SurfaceOptics,
    /// The incised central cornea's tilt against the intact one (slopes), taken out before measuring.
    tilt: [f64; 2],
    /// Max principal stress per element of the incised model (MPa).
    stress: Vec<f64>,
    fit_radius_mm: f64,
    anterior_nodes: Vec<usize>,
    surfaces: AnteriorSurfaces,
}

/// What the models inflated from, for the outcome's labels: the reference's report, how the patient's kept
/// reference was used, and whether the result is final or a drag's preview.
struct InflatedFrom {
    report: fem::reference::ReferenceReport,
    cache: Option<PatientReferenceUse>,
    response: Response,
}

/// When the mesh, solve and optics stages began, for the outcome's timings.
struct StageStarts {
    mesh: Instant,
    solve: Instant,
    optics: Instant,
}

/// The whole pipeline (`super::simulate_reporting`).
pub fn run(
    ctx: &Context,
    eye: &Eye,
    plan: &Plan,
    reuse: &mut Option<ElementMatrices>,
) -> Result<Outcome, SimulationError> {
    let t0 = Instant::now();
    let mesh = mesh::build(eye, plan, &ctx.options.mesh)?;
    let problem = model::problem(eye).map_err(SimulationError::Model)?;
    ctx.check()?;
    let t1 = Instant::now();
    let preview = ctx.options.solve == Solve::DragPreview && problem.reference == crate::tissue::Reference::StressFree;
    let (mut referenced, solved, response) = match ctx.references {
        Some(references) if preview => drag_preview(ctx, eye, &problem, mesh, references)?,
        _ => {
            let mut referenced = reference(ctx, eye, &problem, mesh)?;
            let intact = referenced.intact.take();
            let solved = solve(ctx, &problem, &referenced.mesh, intact, reuse)?;
            (referenced, solved, Response::Final)
        }
    };
    ctx.check()?;
    let t2 = Instant::now();
    let measured = optics(ctx, &problem, eye, plan, &referenced.mesh, &referenced.offsets, &solved)?;
    if let Some(mut integrated) = solved.integrated {
        if let Some(older) = reuse.take() {
            integrated.recycle(older);
        }
        *reuse = Some(integrated);
    }
    let started = StageStarts { mesh: t0, solve: t1, optics: t2 };
    let from = InflatedFrom { report: referenced.report, cache: referenced.cache.take(), response };
    outcome(ctx, eye, plan, referenced.mesh, from, solved.intact, solved.incised, measured, started)
}

/// The patient's kept reference (`references`), errors as simulate's.
fn kept_reference(
    ctx: &Context,
    eye: &Eye,
    problem: &Problem,
    references: &ReferenceCache,
) -> Result<(Arc<PatientReference>, CacheSource, Option<String>), SimulationError> {
    let progress = |iteration, p| ctx.report(State::Intact, SolvePhase::PatientReference { iteration }, p);
    let kept =
        references.get(eye, problem, &ctx.options.mesh, ctx.options.ordering, ctx.cancel, &progress).map_err(|e| {
            match e {
                ReferenceError::Mesh(m) => SimulationError::Mesh(m),
                ReferenceError::Fem(f) => fem_err(State::Intact)(f),
            }
        })?;
    ctx.check()?;
    Ok(kept)
}

/// The reference and solve stages of a dragged cut's preview (`Solve::DragPreview`): the patient's kept
/// reference and intact state carried onto the plan's mesh and not recovered again, then both models
/// solved from the carried state, side by side (the intact one is all but in equilibrium there, the
/// incised one opens its cuts from it). What the carried reference leaves out is its surface error on
/// this mesh, reported as the recovery's is.
fn drag_preview(
    ctx: &Context,
    eye: &Eye,
    problem: &Problem,
    mesh: Mesh,
    references: &ReferenceCache,
) -> Result<(Referenced, Solved, Response), SimulationError> {
    let (patient, source, discarded) = kept_reference(ctx, eye, problem, references)?;
    let start = patient.start_on(&mesh).map_err(fem_err(State::Intact))?;
    let offsets: Vec<[f64; 3]> =
        start.nodes.iter().zip(&mesh.nodes).map(|(r, m)| [r[0] - m[0], r[1] - m[1], r[2] - m[2]]).collect();
    let mesh = Mesh { nodes: start.nodes, ..mesh };
    let (mut intact_dofs, mut incised_dofs) = rayon::join(
        || DofMap::new(&mesh, &problem.support, State::Intact),
        || DofMap::new(&mesh, &problem.support, State::Incised),
    );
    let solved = if problem.is_linear() {
        let side_by_side = [&mut intact_dofs, &mut incised_dofs];
        solve_linear_side_by_side(ctx, problem, &mesh, None, side_by_side, &mut None)?
    } else {
        let newton = NewtonOptions::default();
        let run = |dofs: &mut DofMap, state: State| {
            let report = |p| ctx.report(state, SolvePhase::Models, p);
            let (ordering, start) = (ctx.options.ordering, Some(start.displacements.as_slice()));
            fem::inflate_finite_strain(
                &mesh,
                problem,
                dofs,
                start,
                ordering,
                &newton,
                &[1.0],
                Par::Seq,
                ctx.cancel,
                &report,
            )
            .map(|s| s.solution)
            .map_err(fem_err(state))
        };
        let (a, b) = rayon::join(|| run(&mut intact_dofs, State::Intact), || run(&mut incised_dofs, State::Incised));
        Solved { intact: a?, incised: b?, integrated: None }
    };
    let intact = &solved.intact;
    // How far the carried reference, inflated, is from the measured surface (the recovery's measure).
    let error = (0..mesh.nodes.len())
        .filter(|&v| mesh.node_info[v].fraction == 0.0)
        .map(|v| {
            let (o, u) = (offsets[v], intact.displacements[v]);
            (0..3).map(|c| (o[c] + u[c]).powi(2)).sum::<f64>().sqrt()
        })
        .fold(0.0, f64::max);
    let report = fem::reference::ReferenceReport {
        kind: crate::tissue::Reference::StressFree,
        iterations: 0,
        max_surface_error_um: error * 1e3,
    };
    let cache = Some(PatientReferenceUse { source, patient: patient.report(), discarded });
    let referenced = Referenced { mesh, offsets, report, intact: None, cache };
    Ok((referenced, solved, Response::DragPreview))
}

/// The reference stage: the stress-free shape where the eye asks for it (`fem::reference::recover_from`,
/// started from the patient's kept reference where there is a cache), else the measured mesh itself.
fn reference(ctx: &Context, eye: &Eye, problem: &Problem, mesh: Mesh) -> Result<Referenced, SimulationError> {
    let progress = |iteration, p| ctx.report(State::Intact, SolvePhase::Reference { iteration }, p);
    let (start, cache) = match ctx.references {
        Some(references) if problem.reference == crate::tissue::Reference::StressFree => {
            let (patient, source, discarded) = kept_reference(ctx, eye, problem, references)?;
            let start = patient.start_on(&mesh).map_err(fem_err(State::Intact))?;
            (Some(start), Some(PatientReferenceUse { source, patient: patient.report(), discarded }))
        }
        _ => (None, None),
    };
    let fem::reference::Recovered { nodes, report, intact } =
        fem::reference::recover_from(&mesh, problem, start.as_ref(), ctx.options.ordering, ctx.cancel, &progress)
            .map_err(fem_err(State::Intact))?;
    let offsets: Vec<[f64; 3]> =
        nodes.iter().zip(&mesh.nodes).map(|(r, m)| [r[0] - m[0], r[1] - m[1], r[2] - m[2]]).collect();
    Ok(Referenced { mesh: Mesh { nodes, ..mesh }, offsets, report, intact, cache })
}

/// The solve stage: the intact and the incised model on the same mesh. `recovered` is the intact model
/// the reference stage solved already; then only the incised one is solved, on all cores.
fn solve(
    ctx: &Context,
    problem: &Problem,
    mesh: &Mesh,
    recovered: Option<Solution>,
    reuse: &mut Option<ElementMatrices>,
) -> Result<Solved, SimulationError> {
    let (mut intact_dofs, mut incised_dofs) = rayon::join(
        || DofMap::new(mesh, &problem.support, State::Intact),
        || DofMap::new(mesh, &problem.support, State::Incised),
    );
    let side_by_side = 3 * mesh.nodes.len() <= SIDE_BY_SIDE_MAX_UNKNOWNS;
    if !problem.is_linear() {
        return solve_finite_strain(ctx, problem, mesh, recovered, [&mut intact_dofs, &mut incised_dofs], side_by_side);
    }
    if side_by_side {
        return solve_linear_side_by_side(ctx, problem, mesh, recovered, [&mut intact_dofs, &mut incised_dofs], reuse);
    }
    solve_linear_in_turn(ctx, problem, mesh, recovered, [&mut intact_dofs, &mut incised_dofs])
}

/// Newton's method on each model, side by side where both fit.
fn solve_finite_strain(
    ctx: &Context,
    problem: &Problem,
    mesh: &Mesh,
    recovered: Option<Solution>,
    [intact_dofs, incised_dofs]: [&mut DofMap; 2],
    side_by_side: bool,
) -> Result<Solved, SimulationError> {
    let newton = NewtonOptions::default();
    let run = |dofs: &mut DofMap, state: State, start: Option<&[[f64; 3]]>, par: Par| {
        let report = |p| ctx.report(state, SolvePhase::Models, p);
        let ordering = ctx.options.ordering;
        fem::inflate_finite_strain(mesh, problem, dofs, start, ordering, &newton, &[1.0], par, ctx.cancel, &report)
            .map(|s| s.solution)
            .map_err(fem_err(state))
    };
    let (a, b) = match recovered {
        // The incised model starts from the intact state (each copy of a cut's node from its twin's
        // displacement): only the wound's neighbourhood is out of equilibrium there.
        Some(intact) => {
            let incised = run(incised_dofs, State::Incised, Some(&intact.displacements), Par::rayon(0));
            (Ok(intact), incised)
        }
        None if side_by_side => rayon::join(
            || run(intact_dofs, State::Intact, None, Par::Seq),
            || run(incised_dofs, State::Incised, None, Par::Seq),
        ),
        None => {
            let intact = run(intact_dofs, State::Intact, None, Par::rayon(0));
            let start = intact.as_ref().ok().map(|s| s.displacements.as_slice());
            let incised = run(incised_dofs, State::Incised, start, Par::rayon(0));
            (intact, incised)
        }
    };
    Ok(Solved { intact: a?, incised: b?, integrated: None })
}

/// The linear models side by side, each from its ordering to its solution, so that while one waits for
/// METIS (one ordering at a time, see `solver::nested_dissection`) the other core goes on with the first;
/// their factorisation subtrees are rayon tasks, so a core that is done takes up the other model's. Each
/// element is integrated once for both, where the matrices are small enough to hold.
fn solve_linear_side_by_side(
    ctx: &Context,
    problem: &Problem,
    mesh: &Mesh,
    recovered: Option<Solution>,
    [intact_dofs, incised_dofs]: [&mut DofMap; 2],
    reuse: &mut Option<ElementMatrices>,
) -> Result<Solved, SimulationError> {
    let t = Instant::now();
    let integrated = if ElementMatrices::bytes(mesh) <= SHARED_ELEMENT_MATRICES_MAX_BYTES {
        let materials = fem::materials(problem).map_err(fem_err(State::Intact))?;
        Some(ElementMatrices::new_reusing(mesh, &materials, reuse.as_mut()).map_err(fem_err(State::Intact))?)
    } else {
        None
    };
    let integrate_s = t.elapsed().as_secs_f64();
    ctx.check()?;
    let pipeline = |dofs: &mut DofMap, state: State, par: Par| {
        let p = fem::prepare_one(mesh, problem, dofs, ctx.options.ordering, integrated.as_ref(), ctx.cancel)
            .map_err(fem_err(state))?;
        ctx.check()?;
        p.factor_and_solve(dofs, par, ctx.cancel).map_err(fem_err(state)).map(|mut s| {
            // The shared integration is part of each model's assembly.
            s.timings.assemble_s += integrate_s;
            s
        })
    };
    let (a, b) = match recovered {
        Some(intact) => (Ok(intact), pipeline(incised_dofs, State::Incised, Par::rayon(0))),
        None => rayon::join(
            || pipeline(intact_dofs, State::Intact, Par::Seq),
            || pipeline(incised_dofs, State::Incised, Par::Seq),
        ),
    };
    Ok(Solved { intact: a?, incised: b?, integrated })
}

/// Linear models too large to hold two factors at once: prepared together (one assembly pass for both) and
/// factored one after the other, each on all cores.
fn solve_linear_in_turn(
    ctx: &Context,
    problem: &Problem,
    mesh: &Mesh,
    recovered: Option<Solution>,
    [intact_dofs, incised_dofs]: [&mut DofMap; 2],
) -> Result<Solved, SimulationError> {
    if let Some(intact) = recovered {
        let p = fem::prepare_one(mesh, problem, incised_dofs, ctx.options.ordering, None, ctx.cancel)
            .map_err(fem_err(State::Incised))?;
        ctx.check()?;
        let incised = p.factor_and_solve(incised_dofs, Par::rayon(0), ctx.cancel).map_err(fem_err(State::Incised))?;
        return Ok(Solved { intact, incised, integrated: None });
    }
    let mut prepared = fem::prepare_many(
        mesh,
        problem,
        &mut [&mut *intact_dofs, &mut *incised_dofs],
        ctx.options.ordering,
        None,
        ctx.cancel,
    )
    .into_iter();
    let mut next = |state| {
        prepared
            .next()
            .unwrap_or(Err(FemError::Internal("preparation returned fewer models than it was given")))
            .map_err(fem_err(state))
    };
    let (a, b) = (next(State::Intact)?, next(State::Incised)?);
    ctx.check()?;
    let intact = a.factor_and_solve(intact_dofs, Par::rayon(0), ctx.cancel).map_err(fem_err(State::Intact))?;
    ctx.check()?;
    let incised = b.factor_and_solve(incised_dofs, Par::rayon(0), ctx.cancel).map_err(fem_err(State::Incised))?;
    Ok(Solved { intact, incised, integrated: None })
}

/// The optics stage: both deformed anterior surfaces fitted and measured (maps, Sim-K, keratometry, the
/// central power), beside the incised model's stresses.
fn optics(
    ctx: &Context,
    problem: &Problem,
    eye: &Eye,
    plan: &Plan,
    mesh: &Mesh,
    offsets: &[[f64; 3]],
    solved: &Solved,
) -> Result<Measured, SimulationError> {
    let options = ctx.options;
    // A fixed physical smoothing radius for quadratic meshes, so refining the mesh converges the FE answer
    // instead of changing what is measured; linear wedges need more nodes under the fit.
    let fit_radius_mm = options.surface_fit_radius_mm.unwrap_or(match options.mesh.order {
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
            &displacements(&solved.intact),
            fit_radius_mm,
            eye.limbus_radius_mm(),
        );
        let (after, tilt) = before.sibling(&displacements(&solved.incised)).aligned_to(&before);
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
        let measured = (optics(&before, sim_ks[0], map_before), optics(&after, sim_ks[1], map_after), tilt);
        (measured, AnteriorSurfaces { intact: before, incised: after })
    };
    let (((before, after, tilt), surfaces), stress) = rayon::join(measure, || {
        fem::max_principal_stress(
            mesh,
            problem,
            &solved.incised.displacements,
            &solved.incised.modes,
            solved.integrated.as_ref(),
        )
    });
    let stress = stress.map_err(fem_err(State::Incised))?;
    Ok(Measured { before, after, tilt, stress, fit_radius_mm, anterior_nodes, surfaces })
}

/// The outcome stage: the surgical effect (incised minus intact), labelled with what it was computed from.
#[allow(clippy::too_many_arguments)]
fn outcome(
    ctx: &Context,
    eye: &Eye,
    plan: &Plan,
    mesh: Mesh,
    from: InflatedFrom,
    intact: Solution,
    incised: Solution,
    measured: Measured,
    started: StageStarts,
) -> Result<Outcome, SimulationError> {
    let Measured { before, after, tilt, stress, fit_radius_mm, anterior_nodes, surfaces } = measured;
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
    let options = ctx.options;
    Ok(Outcome {
        computed_from: ComputedFrom {
            patient: eye.name.clone(),
            eye: eye.describe(),
            plan: plan.describe(),
            resolution: options.mesh.resolution,
            element_order: options.mesh.order,
            boundary: eye.boundary,
            material: eye.material,
            reference: eye.reference,
            age: super::Age::of(eye),
            solved_material: eye.aged_material(),
            ordering: incised.ordering,
            surface_fit_radius_mm: fit_radius_mm,
            solver: Solvers { intact: intact.method, incised: incised.method },
            response: from.response,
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
            mesh_s: (started.solve - started.mesh).as_secs_f64(),
            solve_s: (started.optics - started.solve).as_secs_f64(),
            intact_factor_solve_s: intact.timings.factor_solve_s,
            incised_factor_solve_s: incised.timings.factor_solve_s,
            intact: intact.timings,
            incised: incised.timings,
            optics_s: (t3 - started.optics).as_secs_f64(),
            total_s: (Instant::now() - started.mesh).as_secs_f64(),
        },
        intact: IntactSummary {
            apex_displacement_mm: intact.displacements[apex],
            sim_k: k_before,
            keratometry: kt_before,
            central_power_d: c_before,
            unknowns: intact.unknowns,
            relative_residual: intact.relative_residual,
        },
        mesh: mesh.quality(),
        reference: from.report,
        reference_cache: from.cache,
        refractive_change_map,
        fields: Arc::new(Fields { mesh, intact, incised, incised_stress: stress, anterior_nodes, surfaces }),
    })
}
