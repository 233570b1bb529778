//! `keratoplan bench`: the speed and memory figures the issues ask for, as a table.

use std::time::Instant;

use crate::cornea::{Boundary, Eye};
use crate::fem::{self, FillOrdering, State};
use crate::mesh::{self, ElementOrder, MeshOptions, Resolution};
use crate::model;
use crate::plan::Preset;

use super::{SimulationError, SimulationOptions, simulate};

/// Why a benchmark case could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Mesh(#[from] mesh::MeshError),
    #[error(transparent)]
    Fem(#[from] fem::FemError),
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    #[error("the timed f32 factor does not solve its matrix: relative residual {0:.2e}")]
    Factor(f64),
    #[error("{0}")]
    Calculix(String),
    #[error(transparent)]
    Literature(#[from] crate::error::InputError),
    #[error(transparent)]
    Validate(#[from] super::validate::ValidateError),
    #[error(transparent)]
    Reference(#[from] super::references::ReferenceError),
}

/// One row of the table.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchRow {
    pub case: String,
    pub unknowns: usize,
    pub runs: usize,
    pub median_s: f64,
    pub min_s: f64,
    /// Peak resident memory of the process after this case (MiB); cases run smallest first, so this is
    /// the peak of this case or an earlier, smaller one.
    pub peak_rss_mib: Option<f64>,
}

/// Peak resident set size so far (Linux /proc), MiB.
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// Unknowns, median and minimum time (s) of one case.
type Timed = (usize, f64, f64);

fn time_runs<E: Into<BenchError>>(runs: usize, mut f: impl FnMut() -> Result<usize, E>) -> Result<Timed, BenchError> {
    let mut times = Vec::with_capacity(runs);
    let mut unknowns = 0;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        unknowns = f().map_err(Into::into)?;
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    Ok((unknowns, times[times.len() / 2], times[0]))
}

/// Median and minimum of each stage of a simulate over runs; stages the two inflations run side by side
/// report the slower of the two.
fn stage_rows(runs: &[super::Timings]) -> Vec<(&'static str, (f64, f64))> {
    let stat = |f: &dyn Fn(&super::Timings) -> f64| {
        let mut v: Vec<f64> = runs.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        (v.get(v.len() / 2).copied().unwrap_or(0.0), v.first().copied().unwrap_or(0.0))
    };
    vec![
        ("mesh", stat(&|t| t.mesh_s)),
        ("pattern", stat(&|t| t.intact.pattern_s.max(t.incised.pattern_s))),
        ("symbolic analysis", stat(&|t| t.intact.symbolic_s.max(t.incised.symbolic_s))),
        ("assembly (both models)", stat(&|t| t.intact.assemble_s)),
        ("factor + solve", stat(&|t| t.intact.factor_solve_s.max(t.incised.factor_solve_s))),
        ("optics", stat(&|t| t.optics_s)),
    ]
}

/// Median and minimum of `times`.
fn median_min(mut times: Vec<f64>) -> (f64, f64) {
    times.sort_by(f64::total_cmp);
    (times.get(times.len() / 2).copied().unwrap_or(f64::NAN), times.first().copied().unwrap_or(f64::NAN))
}

/// What this machine's cores reach and what the standard factorisation asks of them: a dense f32 matrix
/// product on one core (the fastest kernel the factorisation uses), the incised RK 4 model's f32
/// factorisation alone on all cores with its operation count, and one triangular solve with it (it reads
/// the whole factor twice, so its rate is the memory bandwidth it gets). Rows of (case, (unknowns, median,
/// min)).
fn factor_rates(eye: &Eye, mesh: &mesh::Mesh, runs: usize) -> Result<Vec<(String, Timed)>, BenchError> {
    use faer::linalg::matmul::matmul;
    let size = 2048;
    let a = faer::Mat::<f32>::from_fn(size, size, |i, j| ((i * 7 + j * 13) % 17) as f32 / 17.0);
    let b = faer::Mat::<f32>::from_fn(size, size, |i, j| ((i * 5 + j * 3) % 11) as f32 / 11.0);
    let mut c = faer::Mat::<f32>::zeros(size, size);
    let mut times = Vec::new();
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        matmul(c.as_mut(), faer::Accum::Replace, a.as_ref(), b.as_ref(), 1.0, fem::Par::Seq);
        times.push(t.elapsed().as_secs_f64());
    }
    let dense = median_min(times);
    let dense_flops = 2.0 * (size as f64).powi(3);
    let problem = model::problem(eye)?;
    let mut dofs = fem::DofMap::new(mesh, &problem.support, State::Incised);
    let prepared = fem::prepare(mesh, &problem, &mut dofs, FillOrdering::NestedDissection)?;
    let (mut factor, mut solve) = (Vec::new(), Vec::new());
    for _ in 0..runs.max(1) {
        let timing = timed_single(&prepared, fem::Par::rayon(0))?;
        factor.push(timing.factor_s);
        solve.push(timing.solve_s);
    }
    let (factor, solve) = (median_min(factor), median_min(solve));
    let (flops, entries) = (prepared.factor_flops(), prepared.factor_nnz());
    Ok(vec![
        (
            format!(
                "reference: dense f32 matrix product {size}^3, one core ({:.0} GFLOP/s)",
                dense_flops / dense.0 * 1e-9
            ),
            (0, dense.0, dense.1),
        ),
        (
            format!(
                "factor f32 alone: RK4 incised, standard, {flops:.3e} flop ({:.0} GFLOP/s)",
                flops / factor.0 * 1e-9
            ),
            (dofs.unknowns, factor.0, factor.1),
        ),
        (
            format!(
                "one f32 triangular solve: {:.1}M factor entries ({:.1} GB/s)",
                entries as f64 * 1e-6,
                2.0 * 4.0 * entries as f64 / solve.0 * 1e-9
            ),
            (dofs.unknowns, solve.0, solve.1),
        ),
    ])
}

/// The largest relative residual of one single-precision solve that a right factor gives: single
/// precision on these stiffness matrices leaves a few per cent (the scleral shell's preview model 2.8e-2,
/// its far edge's sliding unknowns making it the worst conditioned); a wrong factor leaves order one.
const SINGLE_SOLVE_MAX_RESIDUAL: f64 = 0.1;

/// One timed single-precision factorisation and solve; a factor whose solve misses its matrix by a
/// residual single precision cannot explain is refused rather than timed.
fn timed_single(prepared: &fem::Prepared, par: fem::Par) -> Result<fem::SingleTiming, BenchError> {
    let timing = prepared.time_single_factor_and_solve(par)?;
    if !(timing.relative_residual < SINGLE_SOLVE_MAX_RESIDUAL) {
        return Err(BenchError::Factor(timing.relative_residual));
    }
    Ok(timing)
}

/// The incised model's f32 factorisation alone, timed on one core, with its operation count in the case's
/// name: what the scleral shell's ring of separators costs beside the hinged cornea (docs/performance.md).
fn factor_count(
    eye: &Eye,
    plan: &crate::plan::Plan,
    options: &MeshOptions,
    par: fem::Par,
    what: &str,
    runs: usize,
) -> Result<(String, Timed), BenchError> {
    let m = mesh::build(eye, plan, options)?;
    let problem = model::problem(eye)?;
    let mut dofs = fem::DofMap::new(&m, &problem.support, State::Incised);
    let prepared = fem::prepare(&m, &problem, &mut dofs, FillOrdering::Auto)?;
    let mut times = Vec::new();
    for _ in 0..runs.max(1) {
        times.push(timed_single(&prepared, par)?.factor_s);
    }
    let (median, min) = median_min(times);
    let case = format!(
        "  factor f32 alone: incised, {what}, {:.2e} flop, {:.1}M entries",
        prepared.factor_flops(),
        prepared.factor_nnz() as f64 * 1e-6
    );
    Ok((case, (dofs.unknowns, median, min)))
}

/// The Newton history of a finite-strain simulate, for the case's name.
fn newton_note(o: &super::Outcome) -> String {
    match o.computed_from.solver.incised {
        fem::Method::Newton { load_steps, iterations, factorisations } => {
            format!("{load_steps} steps, {iterations} iterations, {factorisations} factors")
        }
        m => m.to_string(),
    }
}

/// Our finite-strain solve of one model against `ccx` on its exported deck (NLGEOM), side by side: the
/// neo-Hookean RK 4 incised at 15 mmHg on the quadratic preview mesh.
fn against_calculix(eye: &Eye) -> Result<Vec<(String, Timed)>, BenchError> {
    use crate::cornea::Material;
    let mut eye = eye.clone();
    eye.material = Material::NeoHookean { young_mpa: 3.0, poisson: 0.45 };
    let plan = Preset::Rk4.plan();
    let mesh = mesh::build(&eye, &plan, &MeshOptions::new(Resolution::Preview, ElementOrder::Quadratic))?;
    let problem = model::problem(&eye)?;
    let mut note = String::new();
    let ours = time_runs(1, || {
        let mut dofs = fem::DofMap::new(&mesh, &problem.support, State::Incised);
        let s = fem::inflate_finite_strain(
            &mesh,
            &problem,
            &mut dofs,
            None,
            FillOrdering::Auto,
            &fem::newton::NewtonOptions::default(),
            &[1.0],
            fem::Par::rayon(0),
            None,
            &|_| {},
        )?;
        note = format!("{:.1} iterations per step", s.report.iterations_per_step());
        Ok::<_, BenchError>(s.solution.unknowns)
    })?;
    let deck = fem::inp::to_inp(&mesh, &problem, State::Incised, &plan.name)?;
    let dir = std::env::temp_dir().join(format!("keratoplan-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| BenchError::Calculix(format!("{}: {e}", dir.display())))?;
    std::fs::write(dir.join("model.inp"), deck).map_err(|e| BenchError::Calculix(format!("{}: {e}", dir.display())))?;
    let theirs = time_runs(1, || {
        let out = std::process::Command::new("ccx")
            .arg("model")
            .current_dir(&dir)
            .env("OMP_NUM_THREADS", rayon::current_num_threads().to_string())
            .output()
            .map_err(|e| BenchError::Calculix(format!("ccx could not run ({e}): install calculix-ccx")))?;
        if !out.status.success() {
            return Err(BenchError::Calculix(format!("ccx failed: {}", String::from_utf8_lossy(&out.stdout))));
        }
        Ok(ours.0)
    });
    let _ = std::fs::remove_dir_all(&dir);
    Ok(vec![
        (format!("finite strain: RK4 incised, neo-Hookean, preview quadratic ({note})"), ours),
        ("  ccx NLGEOM on the same deck".to_string(), theirs?),
    ])
}

/// The calibrated Demiray cornea from its stress-free shape (RK 4): a new patient's reference on the uncut
/// mesh, then the simulate with it kept (in memory), a drag's preview on it, and without a cache (recovered
/// on the plan's mesh from the measured shape), with the fixed point's and Newton's iterations.
fn stress_free_rows(eye: &Eye, options: &SimulationOptions, runs: usize) -> Result<Vec<(String, Timed)>, BenchError> {
    use super::references::ReferenceCache;
    let demiray = Eye {
        material: crate::cornea::Material::default_for("demiray").unwrap_or(eye.material),
        reference: crate::cornea::Reference::StressFree,
        ..eye.clone()
    };
    let rk4 = Preset::Rk4.plan();
    let mesh_name = format!("{:?}", options.mesh.resolution).to_lowercase();
    let problem = model::problem(&demiray)?;
    let mut iterations = 0;
    let patient = time_runs(runs, || {
        let cache = ReferenceCache::in_memory();
        let (entry, _, _) = cache.get(&demiray, &problem, &options.mesh, options.ordering, None, &|_, _| {})?;
        iterations = entry.report().iterations;
        Ok::<_, BenchError>(3 * mesh::build(&demiray, &crate::plan::Plan::empty("intact"), &options.mesh)?.nodes.len())
    })?;
    let kept = ReferenceCache::in_memory();
    super::simulate_with_references(&demiray, &rk4, options, Some(&kept), None)?;
    let timed = |options: &SimulationOptions, cache: Option<&ReferenceCache>| {
        let mut note = String::new();
        let r = time_runs(runs, || {
            let o = super::simulate_with_references(&demiray, &rk4, options, cache, None)?;
            note = format!("{} reference iterations, incised {}", o.reference.iterations, newton_note(&o));
            Ok::<_, BenchError>(o.unknowns)
        });
        r.map(|r| (note, r))
    };
    let drag = SimulationOptions { solve: super::Solve::DragPreview, ..*options };
    let (kept_note, with_kept) = timed(options, Some(&kept))?;
    let (drag_note, dragged) = timed(&drag, Some(&kept))?;
    let (cold_note, cold) = timed(options, None)?;
    let name = format!("RK4, {mesh_name}, calibrated Demiray");
    Ok(vec![
        (
            format!(
                "reference: a new patient's stress-free shape, calibrated Demiray, {mesh_name} ({iterations} iterations)"
            ),
            patient,
        ),
        (format!("simulate: {name}, the patient's reference kept ({kept_note})"), with_kept),
        (format!("simulate: {name}, drag preview on the kept reference ({drag_note})"), dragged),
        (format!("simulate: {name}, no cache ({cold_note})"), cold),
    ])
}

/// Run the benchmark cases on the default eye; `standard` adds the standard-mesh cases (slow), `calculix`
/// the finite-strain solve against CalculiX's (minutes), `validate` the whole preview validation table on
/// both default models (`study::validate`, about a minute, timed once), `stress_free_standard` the
/// calibrated Demiray cornea's stress-free rows on the standard mesh (several minutes, timed once).
#[allow(clippy::too_many_arguments)]
pub fn run(
    runs: usize,
    standard: bool,
    stress_free_standard: bool,
    calculix: bool,
    validate: bool,
    mut report: impl FnMut(&BenchRow),
) -> Result<Vec<BenchRow>, BenchError> {
    // The linear rows are the seed's cornea's; the calibrated default's rows are `stress_free_rows`.
    let eye = Eye::seed_linear();
    let mut rows = Vec::new();
    let mut push = |case: &str, runs: usize, r: Timed| {
        let row = BenchRow {
            case: case.into(),
            unknowns: r.0,
            runs,
            median_s: r.1,
            min_s: r.2,
            peak_rss_mib: peak_rss_mib(),
        };
        report(&row);
        rows.push(row);
    };
    let rk8 = Preset::Rk8.plan();
    let rk4 = Preset::Rk4.plan();
    let opts = MeshOptions::new(Resolution::Standard, ElementOrder::Quadratic);
    push(
        "mesh: RK8, standard, quadratic",
        runs,
        time_runs(runs, || mesh::build(&eye, &rk8, &opts).map(|m| 3 * m.nodes.len()))?,
    );
    let preview = SimulationOptions::new(Resolution::Preview);
    // The corneo-scleral model beside the hinged one, same plan and mesh resolution, each with its stages.
    let mut sclera = eye.clone();
    sclera.boundary = Boundary::Sclera;
    for (e, case) in [(&eye, "both inflations + map"), (&sclera, "on the sclera")] {
        let mut stages = Vec::new();
        let r = time_runs(runs, || {
            let o = simulate(e, &rk4, &preview, None)?;
            stages.push(o.timings_s);
            Ok::<_, BenchError>(o.unknowns)
        })?;
        push(&format!("simulate: RK4, preview (linear), {case}"), runs, r);
        for (name, rows) in stage_rows(&stages) {
            push(&format!("  stage: {name}"), runs, (r.0, rows.0, rows.1));
        }
    }
    let linear = MeshOptions::new(Resolution::Preview, ElementOrder::Linear);
    for (e, what) in [(&eye, "hinged, one core"), (&sclera, "on the sclera, one core")] {
        let (case, r) = factor_count(e, &rk4, &linear, fem::Par::Seq, what, runs)?;
        push(&case, runs, r);
    }
    // The seed's exponential law at finite strain (Newton's method) beside them.
    let mut exponential = eye.clone();
    exponential.material = crate::cornea::Material::seed_exponential();
    let mut note = String::new();
    let r = time_runs(runs, || {
        let o = simulate(&exponential, &rk4, &preview, None)?;
        note = newton_note(&o);
        Ok::<_, BenchError>(o.unknowns)
    })?;
    push(&format!("simulate: RK4, preview (linear), exponential ({note})"), runs, r);
    for row in stress_free_rows(&eye, &preview, runs)? {
        push(&row.0, runs, row.1);
    }
    if validate {
        use super::validate::{BUILT_IN, Model, parse_literature};
        let literature = parse_literature("built-in", BUILT_IN)?;
        let models = [Model::SeedLinear, Model::Calibrated("demiray")];
        let simulations = literature.cases.iter().map(|c| c.points.len()).sum::<usize>() * models.len();
        let r = time_runs(1, || {
            super::validate::validate(&literature, &eye, &models, &preview, &|_, _| {}).map(|v| v.rows.len())
        })?;
        push(
            &format!("validate: the preview table, seed linear + calibrated demiray ({simulations} simulations)"),
            1,
            r,
        );
    }
    if calculix {
        for (case, r) in against_calculix(&eye)? {
            push(&case, 1, r);
        }
    }
    if stress_free_standard {
        let standard = SimulationOptions::new(Resolution::Standard);
        for row in stress_free_rows(&eye, &standard, 1)? {
            push(&row.0, 1, row.1);
        }
    }
    if standard {
        let m = mesh::build(&eye, &rk4, &opts)?;
        let problem = model::problem(&eye)?;
        for ordering in [FillOrdering::NestedDissection, FillOrdering::Amd] {
            push(
                &format!("inflate: RK4 incised, standard (quadratic), {ordering:?}"),
                1,
                time_runs(1, || fem::inflate(&m, &problem, State::Incised, ordering).map(|s| s.unknowns))?,
            );
        }
        for row in factor_rates(&eye, &m, runs)? {
            push(&row.0, runs, row.1);
        }
        let (case, r) = factor_count(&sclera, &rk4, &opts, fem::Par::rayon(0), "standard, on the sclera", runs)?;
        push(&case, runs, r);
        let standard = SimulationOptions::new(Resolution::Standard);
        push(
            "simulate: RK4, standard (quadratic), both inflations + map",
            runs,
            time_runs(runs, || simulate(&eye, &rk4, &standard, None).map(|o| o.unknowns))?,
        );
        push(
            "simulate: RK4, standard (quadratic), on the sclera",
            runs,
            time_runs(runs, || simulate(&sclera, &rk4, &standard, None).map(|o| o.unknowns))?,
        );
        let mut note = String::new();
        let r = time_runs(runs, || {
            let o = simulate(&exponential, &rk4, &standard, None)?;
            note = newton_note(&o);
            Ok::<_, BenchError>(o.unknowns)
        })?;
        push(&format!("simulate: RK4, standard (quadratic), exponential ({note})"), runs, r);
    }
    Ok(rows)
}
