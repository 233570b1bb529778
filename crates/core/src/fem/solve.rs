//! The sparse solve: the symbolic analysis (elimination tree, supernodes) done once per pattern and reused
//! for every numeric factorisation on it; conjugate gradients preconditioned by the single-precision factor,
//! or the double-precision factor directly; every solve's relative residual checked against the assembled
//! matrix.

use std::sync::atomic::AtomicBool;

use faer::Par;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::cholesky::simplicial::EliminationTreeRef;
use faer::sparse::linalg::cholesky::supernodal::{
    SymbolicSupernodalCholesky, factorize_supernodal_symbolic_cholesky, factorize_supernodal_symbolic_cholesky_scratch,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};

use super::error::{FemError, MAX_RELATIVE_RESIDUAL, check_cancel};
use super::numeric::{self, FactorError, Real, Schedule};
use super::ordering::FillOrdering;
use super::pattern::{Pattern, symmetric_mul};

/// Relative residual at which the preconditioned conjugate gradients stop.
const CG_TOLERANCE: f64 = 1e-11;

/// Conjugate-gradient iterations tried before falling back to the double-precision factorisation (4 or 5
/// suffice on the cornea models).
const MAX_CG_ITERATIONS: usize = 30;

/// How a linear system was solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Method {
    /// Conjugate gradients preconditioned by the single-precision Cholesky factor.
    PreconditionedCg { iterations: usize },
    /// The double-precision Cholesky factor, solved directly.
    Direct,
    /// Newton's method on the finite-strain model (`newton`): its converged load steps, iterations, and
    /// factorisations of the tangent (each GMRES-preconditioned step checked to its residual).
    Newton { load_steps: usize, iterations: usize, factorisations: usize },
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Method::PreconditionedCg { iterations } => {
                write!(f, "CG preconditioned by single-precision Cholesky, {iterations} iterations")
            }
            Method::Direct => write!(f, "double-precision Cholesky"),
            Method::Newton { load_steps, iterations, factorisations } => write!(
                f,
                "Newton, {load_steps} load steps, {iterations} iterations, {factorisations} factorisations (GMRES preconditioned by single-precision Cholesky)"
            ),
        }
    }
}

/// A pattern with its symbolic factorisation.
pub struct SymbolicSystem {
    /// The pattern, its unknowns numbered in elimination order.
    pub pattern: Pattern,
    cholesky: SymbolicSupernodalCholesky<usize>,
    /// Which core factors which subtrees.
    schedule: Schedule,
    pub ordering: FillOrdering,
}

impl std::fmt::Debug for SymbolicSystem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SymbolicSystem")
            .field("n", &self.pattern.n)
            .field("nnz", &self.pattern.nnz())
            .field("factor_nnz", &self.cholesky.len_val())
            .finish()
    }
}

/// Elimination tree and column counts of the factor, computed on the group graph and expanded to the
/// unknowns. faer's own analysis walks every row subtree of the scalar matrix (work of the size of the
/// factor, 15-20 ms of a 25 ms analysis on the preview mesh); on groups the walk is nine times shorter.
/// Within a group the unknowns form a chain (each is the parent of the one before), and the last one's
/// parent is the first unknown of the parent group, exactly the elimination tree of the scalar matrix,
/// since every unknown of a group has the pattern of the group.
fn elimination_tree(graph: &[Vec<usize>], group_offset: &[usize], group_size: &[usize]) -> (Vec<isize>, Vec<usize>) {
    let ng = graph.len();
    let n: usize = group_size.iter().sum();
    let mut parent = vec![usize::MAX; ng];
    let mut visited = vec![usize::MAX; ng];
    // Unknowns of the other groups in each group's column of the factor.
    let mut below = vec![0usize; ng];
    for j in 0..ng {
        visited[j] = j;
        for &start in graph[j].iter().take_while(|&&i| i < j) {
            let mut i = start;
            while visited[i] != j {
                if parent[i] == usize::MAX {
                    parent[i] = j;
                }
                below[i] += group_size[j];
                visited[i] = j;
                i = parent[i];
            }
        }
    }
    let mut etree = vec![-1isize; n];
    let mut col_counts = vec![0usize; n];
    for g in 0..ng {
        let (first, size) = (group_offset[g], group_size[g]);
        for k in 0..size {
            col_counts[first + k] = (size - k) + below[g];
            etree[first + k] = if k + 1 < size {
                (first + k + 1) as isize
            } else if parent[g] != usize::MAX {
                group_offset[parent[g]] as isize
            } else {
                -1
            };
        }
    }
    (etree, col_counts)
}

impl SymbolicSystem {
    /// The symbolic factorisation of `pattern`, whose unknowns are numbered in elimination order
    /// (`order_groups`, then `DofMap::renumber`); `ordering` records which ordering that was.
    pub fn new(
        pattern: Pattern,
        group_offset: &[usize],
        group_size: &[usize],
        ordering: FillOrdering,
    ) -> Result<Self, FemError> {
        let n = pattern.n;
        let (etree, col_counts) = elimination_tree(&pattern.group_graph, group_offset, group_size);
        // The supernodal row structure is found by walking up the supernodal tree from the rows of each
        // column above the diagonal. A group's unknowns always share one fundamental supernode, so the
        // first unknown of each lower neighbour group reaches every supernode the whole group does: that
        // upper pattern, a third of the full one, gives the same structure (a unit test compares the two).
        let mut up_ptr = Vec::with_capacity(n + 1);
        let mut up_idx = Vec::new();
        up_ptr.push(0usize);
        for (g, nb) in pattern.group_graph.iter().enumerate() {
            let lower = nb.iter().take_while(|&&h| h < g).map(|&h| group_offset[h]);
            let start = up_idx.len();
            up_idx.extend(lower);
            let end = up_idx.len();
            for _ in 1..group_size[g] {
                up_idx.extend_from_within(start..end);
            }
            for k in 0..group_size[g] {
                up_ptr.push(start + (k + 1) * (end - start));
            }
        }
        let upper = SymbolicSparseColMatRef::new_checked(n, n, &up_ptr, None, &up_idx);
        // SAFETY: `etree` is the elimination tree of this matrix, the array that
        // `simplicial::prefactorize_symbolic_cholesky` fills (same encoding: parent index, -1 for a root); the
        // unit test `elimination_tree_matches_faer` checks the two agree.
        let tree = unsafe { EliminationTreeRef::<usize>::from_inner(&etree) };
        let mut mem = MemBuffer::try_new(factorize_supernodal_symbolic_cholesky_scratch::<usize>(n))
            .map_err(|_| FemError::Factorisation("out of memory for the symbolic analysis".into()))?;
        let cholesky = factorize_supernodal_symbolic_cholesky(
            upper,
            tree,
            &col_counts,
            MemStack::new(&mut mem),
            Default::default(),
        )
        .map_err(|e| FemError::Factorisation(format!("symbolic analysis failed: {e:?}")))?;
        let schedule = Schedule::new(&cholesky, rayon::current_num_threads());
        Ok(Self { pattern, cholesky, schedule, ordering })
    }

    /// The numeric Cholesky factor of `a` (this pattern's lower triangle) in precision T, its subtrees
    /// spread over the cores (`numeric`); `par` is for the dense work at the top of the tree.
    fn factor<T: Real>(
        &self,
        a: SparseColMatRef<'_, usize, T>,
        par: Par,
        cancel: Option<&AtomicBool>,
    ) -> Result<Factor<'_, T>, FactorError> {
        numeric::factor(&self.cholesky, &self.schedule, a, par, cancel).map(|l| Factor { system: self, l })
    }

    /// faer's symbolic factor (tests compare against faer's own numeric factorisation).
    #[cfg(test)]
    pub(crate) fn supernodal(&self) -> &SymbolicSupernodalCholesky<usize> {
        &self.cholesky
    }

    #[cfg(test)]
    pub(crate) fn pattern_ref(&self) -> SymbolicSparseColMatRef<'_, usize> {
        pattern_ref(&self.pattern)
    }

    /// Non-zeros of the Cholesky factor.
    pub fn factor_nnz(&self) -> usize {
        self.cholesky.len_val()
    }

    /// Floating-point operations of one numeric factorisation: the sum over the factor's columns of their
    /// squared lengths (the dense count n^3 / 3 for a full matrix).
    pub fn factor_flops(&self) -> f64 {
        self.schedule.bin_work.iter().sum::<f64>() + self.schedule.top_work
    }

    /// The single-precision factorisation that `solve` preconditions with, and one triangular solve with
    /// it, each timed alone: `keratoplan bench` turns them into the rates this machine reaches. The solve's
    /// relative residual (in double precision) is returned with them, so a timing of a wrong factor shows.
    pub fn time_single_factor_and_solve(&self, values: &[f64], par: Par) -> Result<SingleTiming, FemError> {
        let single: Vec<f32> = values.iter().map(|&v| v as f32).collect();
        let a = SparseColMatRef::new(pattern_ref(&self.pattern), &single[..]);
        let t = std::time::Instant::now();
        let l = self.factor(a, par, None).map_err(|e| match e {
            FactorError::Cancelled => FemError::Cancelled,
            FactorError::NotPositive { column } => {
                FemError::Singular(format!("not positive definite in single precision (pivot of unknown {column})"))
            }
        })?;
        let factor_s = t.elapsed().as_secs_f64();
        let mut x = vec![1.0f32; self.pattern.n];
        let t = std::time::Instant::now();
        l.solve_in_place(&mut x);
        let solve_s = t.elapsed().as_secs_f64();
        let x: Vec<f64> = x.into_iter().map(f64::from).collect();
        let relative_residual = relative_residual(&self.pattern, values, &x, &vec![1.0; self.pattern.n]);
        Ok(SingleTiming { factor_s, solve_s, relative_residual })
    }

    /// Factor `values` (on this pattern) and solve for each right-hand side; returns the solutions, the
    /// worst relative residual and how they were found, or an error when the matrix is not positive
    /// definite or a residual is large.
    ///
    /// The factorisation is done in single precision and used to precondition conjugate gradients in double
    /// precision: half the memory and about a third less time than a double-precision factorisation, and
    /// the same answer (the iterations stop at a relative residual of 1e-11, where the double-precision
    /// solve also lands; measured on the cornea models, the displacements agree to 1e-12). When single
    /// precision cannot factor the matrix, or the iterations stall, the double-precision factorisation
    /// solves it directly.
    ///
    /// `cancel` is checked before and after the factorisation and at every iteration, so a solve nobody
    /// waits for any more stops within one stage (inside the factorisation: before every supernode).
    pub fn solve(
        &self,
        values: &[f64],
        rhs: &[Vec<f64>],
        par: Par,
        cancel: Option<&AtomicBool>,
    ) -> Result<(Vec<Vec<f64>>, f64, Method), FemError> {
        check_cancel(cancel)?;
        if let Some(ConvergedAll { x, residual, iterations }) = self.solve_preconditioned(values, rhs, par, cancel)? {
            return Ok((x, residual, Method::PreconditionedCg { iterations }));
        }
        let (x, residual) = self.solve_direct_or_cancel(values, rhs, par, cancel)?;
        Ok((x, residual, Method::Direct))
    }

    /// Conjugate gradients preconditioned by the single-precision factor; None when that factorisation
    /// fails or the iterations do not reach the tolerance.
    fn solve_preconditioned(
        &self,
        values: &[f64],
        rhs: &[Vec<f64>],
        par: Par,
        cancel: Option<&AtomicBool>,
    ) -> Result<Option<ConvergedAll>, FemError> {
        let n = self.pattern.n;
        let single: Vec<f32> = values.iter().map(|&v| v as f32).collect();
        if single.iter().any(|v| !v.is_finite()) {
            return Ok(None);
        }
        let a = SparseColMatRef::new(pattern_ref(&self.pattern), &single[..]);
        let factor = match self.factor(a, par, cancel) {
            Ok(l) => l,
            Err(FactorError::Cancelled) => return Err(FemError::Cancelled),
            Err(FactorError::NotPositive { .. }) => return Ok(None),
        };
        // The factor holds its own copy of the values.
        drop(single);
        check_cancel(cancel)?;
        let mut z_single = vec![0.0f32; n];
        // z = (L L^T)^-1 r, with r scaled to unit size so single precision neither overflows nor underflows.
        let mut precondition = |r: &[f64], z: &mut [f64]| {
            let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let scale = if scale > 0.0 { scale } else { 1.0 };
            for (zs, ri) in z_single.iter_mut().zip(r) {
                *zs = (ri / scale) as f32;
            }
            factor.solve_in_place(&mut z_single);
            for (zi, zs) in z.iter_mut().zip(&z_single) {
                *zi = f64::from(*zs) * scale;
            }
        };
        let mut out = Vec::with_capacity(rhs.len());
        let (mut worst, mut iterations) = (0.0f64, 0);
        for b in rhs {
            let Some(solved) = conjugate_gradients(&self.pattern, values, b, &mut precondition, cancel)? else {
                return Ok(None);
            };
            worst = worst.max(solved.residual);
            iterations += solved.iterations;
            out.push(solved.x);
        }
        Ok(Some(ConvergedAll { x: out, residual: worst, iterations }))
    }

    /// Solve with the single-precision factor kept in `kept` as the preconditioner, where it still brings
    /// the conjugate gradients to the tolerance (a matrix a little different from the one it factors, as
    /// in the stress-free fixed point's iterations); otherwise factor `values` afresh and keep that, and as
    /// a last resort solve directly in double precision. The residual is checked either way.
    pub fn solve_reusing<'s>(
        &'s self,
        values: &[f64],
        rhs: &[f64],
        kept: &mut Option<Factor<'s>>,
        par: Par,
        cancel: Option<&AtomicBool>,
    ) -> Result<(Vec<f64>, f64, Method), FemError> {
        for renew in [false, true] {
            if renew {
                *kept = self.factor_single(values, par, cancel).ok();
            }
            if let Some(factor) = kept.as_ref() {
                debug_assert!(factor.is_of(self), "a factor kept for another system");
                let mut precondition = |r: &[f64], z: &mut [f64]| factor.apply(r, z);
                if let Some(c) = conjugate_gradients(&self.pattern, values, rhs, &mut precondition, cancel)? {
                    return Ok((c.x, c.residual, Method::PreconditionedCg { iterations: c.iterations }));
                }
            }
        }
        check_cancel(cancel)?;
        let (mut x, residual) = self.solve_direct_or_cancel(values, &[rhs.to_vec()], par, cancel)?;
        Ok((x.remove(0), residual, Method::Direct))
    }

    /// The double-precision factorisation and a direct solve (the fallback of `solve`, and its reference).
    pub fn solve_direct(&self, values: &[f64], rhs: &[Vec<f64>], par: Par) -> Result<(Vec<Vec<f64>>, f64), FemError> {
        self.solve_direct_or_cancel(values, rhs, par, None)
    }

    fn solve_direct_or_cancel(
        &self,
        values: &[f64],
        rhs: &[Vec<f64>],
        par: Par,
        cancel: Option<&AtomicBool>,
    ) -> Result<(Vec<Vec<f64>>, f64), FemError> {
        let a = SparseColMatRef::new(pattern_ref(&self.pattern), values);
        let factor = self.factor(a, par, cancel).map_err(|e| match e {
            FactorError::Cancelled => FemError::Cancelled,
            FactorError::NotPositive { column } => FemError::Singular(format!(
                "the stiffness matrix is not positive definite (pivot of unknown {column}): the model is singular or ill-posed (unsupported rigid motion, a detached piece, or degenerate elements)"
            )),
        })?;
        let mut out = Vec::with_capacity(rhs.len());
        let mut worst = 0.0f64;
        for r in rhs {
            let mut u = r.clone();
            factor.solve_in_place(&mut u);
            let rel = relative_residual(&self.pattern, values, &u, r);
            if !rel.is_finite() || rel > MAX_RELATIVE_RESIDUAL {
                return Err(FemError::Residual(rel));
            }
            worst = worst.max(rel);
            out.push(u);
        }
        Ok((out, worst))
    }
}

/// A numeric Cholesky factor and the symbolic analysis it was computed on, which alone can read its values
/// (their layout is that analysis's supernodes): a factor cannot be applied with another system's
/// structure. Single precision by default: the one kept for several solves, the Newton iterations'
/// preconditioner while it still works (`newton`) and the stress-free fixed point's.
pub struct Factor<'s, T: Real = f32> {
    system: &'s SymbolicSystem,
    l: Vec<T>,
}

impl<T: Real> Factor<'_, T> {
    /// Solve L L^T x = b in place (b given in x).
    fn solve_in_place(&self, x: &mut [T]) {
        numeric::solve_in_place(&self.system.cholesky, &self.system.schedule, &self.l, x);
    }

    /// Whether this is a factor of `system`.
    pub fn is_of(&self, system: &SymbolicSystem) -> bool {
        std::ptr::eq(self.system, system)
    }
}

impl Factor<'_, f32> {
    /// z = (L L^T)^-1 r, r scaled to unit size so single precision neither overflows nor underflows.
    pub fn apply(&self, r: &[f64], z: &mut [f64]) {
        let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = if scale > 0.0 { scale } else { 1.0 };
        let mut zs: Vec<f32> = r.iter().map(|v| (v / scale) as f32).collect();
        self.solve_in_place(&mut zs);
        for (zi, v) in z.iter_mut().zip(&zs) {
            *zi = f64::from(*v) * scale;
        }
    }
}

impl SymbolicSystem {
    /// The single-precision factor of `values` (this pattern), or why it has none.
    pub fn factor_single(&self, values: &[f64], par: Par, cancel: Option<&AtomicBool>) -> Result<Factor<'_>, FemError> {
        let single: Vec<f32> = values.iter().map(|&v| v as f32).collect();
        if single.iter().any(|v| !v.is_finite()) {
            return Err(FemError::Singular("the tangent matrix has entries too large for single precision".into()));
        }
        let a = SparseColMatRef::new(pattern_ref(&self.pattern), &single[..]);
        self.factor(a, par, cancel).map_err(|e| match e {
            FactorError::Cancelled => FemError::Cancelled,
            FactorError::NotPositive { column } => FemError::Singular(format!(
                "the tangent matrix is not positive definite (pivot of unknown {column}): the structure is unstable at this load or unsupported"
            )),
        })
    }
}

/// The pattern (lower triangle) as faer's symbolic matrix, borrowed rather than copied (on the standard mesh
/// a copy is 72 MB per model). `Pattern::from_groups` builds sorted, in-range columns, which faer checks again.
fn pattern_ref(pattern: &Pattern) -> SymbolicSparseColMatRef<'_, usize> {
    SymbolicSparseColMatRef::new_checked(pattern.n, pattern.n, &pattern.col_ptr, None, &pattern.row_idx)
}

/// A solve of the conjugate gradients that reached the tolerance.
/// Conjugate gradients converged on every right-hand side: the solutions, the worst relative residual and
/// the iterations of all of them.
struct ConvergedAll {
    x: Vec<Vec<f64>>,
    residual: f64,
    iterations: usize,
}

struct Converged {
    x: Vec<f64>,
    /// ||K x - b|| / ||b|| against the assembled matrix.
    residual: f64,
    iterations: usize,
}

/// Conjugate gradients on the symmetric `values` (lower triangle of `pattern`) for `b`, preconditioned by
/// `precondition` (z = M^-1 r), or None when they do not reach the tolerance, break down, or leave a
/// residual over the bound.
fn conjugate_gradients(
    pattern: &Pattern,
    values: &[f64],
    b: &[f64],
    precondition: &mut dyn FnMut(&[f64], &mut [f64]),
    cancel: Option<&AtomicBool>,
) -> Result<Option<Converged>, FemError> {
    let n = pattern.n;
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let b_norm = dot(b, b).sqrt();
    let (mut x, mut r, mut z) = (vec![0.0; n], b.to_vec(), vec![0.0; n]);
    let mut converged = b_norm == 0.0;
    let mut iterations = 0;
    precondition(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    for _ in 0..MAX_CG_ITERATIONS {
        if converged {
            break;
        }
        iterations += 1;
        check_cancel(cancel)?;
        let q = symmetric_mul(pattern, values, &p);
        let pq = dot(&p, &q);
        if !(pq.is_finite() && pq > 0.0) {
            return Ok(None);
        }
        let alpha = rz / pq;
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        if dot(&r, &r).sqrt() <= CG_TOLERANCE * b_norm {
            converged = true;
            break;
        }
        precondition(&r, &mut z);
        let rz_next = dot(&r, &z);
        let beta = rz_next / rz;
        rz = rz_next;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    let residual = relative_residual(pattern, values, &x, b);
    if !converged || !residual.is_finite() || residual > MAX_RELATIVE_RESIDUAL {
        return Ok(None);
    }
    Ok(Some(Converged { x, residual, iterations }))
}

/// What `SymbolicSystem::time_single_factor_and_solve` measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleTiming {
    pub factor_s: f64,
    pub solve_s: f64,
    /// ||K x - b|| / ||b|| of the single-precision solve, in double precision.
    pub relative_residual: f64,
}

/// ||K u - f|| / ||f|| (||K u|| when f is zero).
fn relative_residual(pattern: &Pattern, values: &[f64], u: &[f64], f: &[f64]) -> f64 {
    let ku = symmetric_mul(pattern, values, u);
    let num: f64 = ku.iter().zip(f).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
    let den: f64 = f.iter().map(|b| b * b).sum::<f64>().sqrt();
    if den > 0.0 { num / den } else { num }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::Support;
    use crate::fem::order_groups;
    use crate::fem::pattern::{group_adjacency, relabel_groups};
    use crate::fem::{DofMap, State};
    use crate::mesh::wedge::ElementOrder;
    use crate::model::fixture;
    use faer::Side;
    use faer::sparse::linalg::cholesky::{
        CholeskySymbolicParams, SymbolicCholeskyRaw, SymmetricOrdering, factorize_symbolic_cholesky, simplicial,
    };

    /// Nested dissection of the columns orders every group once, and its factor is as sparse as AMD's (a
    /// few percent either way on the cornea models) and far sparser than the mesh's own numbering.
    #[test]
    fn nested_dissection_of_columns_is_a_good_permutation() {
        let (mesh, problem) = fixture::rk4_preview(ElementOrder::Quadratic);
        let factor_nnz = |ordering: Option<FillOrdering>| {
            let mut dofs = DofMap::new(&mesh, &problem.support, State::Incised);
            let graph = group_adjacency(&mesh, &dofs);
            let columns = dofs.group_columns(&mesh);
            let order = match ordering {
                Some(o) => order_groups(&graph, &dofs.group_size, &columns, o).expect("ordering"),
                None => (0..graph.len()).collect(),
            };
            let mut seen = vec![false; graph.len()];
            for &g in &order {
                assert!(!seen[g], "group {g} ordered twice");
                seen[g] = true;
            }
            assert!(seen.iter().all(|&s| s), "a group left out");
            dofs.renumber(&order);
            let pattern = Pattern::from_groups(relabel_groups(graph, &order), &dofs);
            SymbolicSystem::new(pattern, &dofs.group_offset, &dofs.group_size, FillOrdering::Amd)
                .expect("symbolic")
                .factor_nnz()
        };
        let (nd, amd, natural) =
            (factor_nnz(Some(FillOrdering::NestedDissection)), factor_nnz(Some(FillOrdering::Amd)), factor_nnz(None));
        assert!(nd as f64 <= 1.1 * amd as f64, "nested dissection {nd} against AMD {amd} factor entries");
        assert!(2 * nd < natural, "nested dissection {nd} against the mesh numbering {natural} factor entries");
    }

    /// The elimination tree, column counts and supernodal structure computed on groups (with the thinned
    /// upper pattern) are exactly faer's own analysis of the full scalar matrix: for the tied and the opened
    /// unknowns, hinged (one-unknown hinge groups) and clamped, linear and quadratic.
    #[test]
    fn elimination_tree_matches_faer() {
        for (order, clamped) in
            [(ElementOrder::Linear, false), (ElementOrder::Linear, true), (ElementOrder::Quadratic, false)]
        {
            let (mesh, mut problem) = fixture::rk4_preview(order);
            if clamped {
                problem.support = Support::Clamped;
            }
            for state in [State::Intact, State::Incised] {
                let mut dofs = DofMap::new(&mesh, &problem.support, state);
                let graph = group_adjacency(&mesh, &dofs);
                let group_order = order_groups(&graph, &dofs.group_size, &[], FillOrdering::Amd).expect("ordering");
                dofs.renumber(&group_order);
                let pattern = Pattern::from_groups(relabel_groups(graph, &group_order), &dofs);
                let n = pattern.n;
                // The full upper triangle: the transpose of the stored lower one.
                let mut up: Vec<Vec<usize>> = vec![Vec::new(); n];
                for j in 0..n {
                    for &i in &pattern.row_idx[pattern.col_ptr[j]..pattern.col_ptr[j + 1]] {
                        up[i].push(j);
                    }
                }
                let up_ptr: Vec<usize> = std::iter::once(0)
                    .chain(up.iter().scan(0, |acc, c| {
                        *acc += c.len();
                        Some(*acc)
                    }))
                    .collect();
                let up_idx: Vec<usize> = up.concat();
                let upper = SymbolicSparseColMatRef::new_checked(n, n, &up_ptr, None, &up_idx);
                let (mut etree, mut counts) = (vec![0isize; n], vec![0usize; n]);
                let mut mem =
                    MemBuffer::new(simplicial::prefactorize_symbolic_cholesky_scratch::<usize>(n, up_idx.len()));
                simplicial::prefactorize_symbolic_cholesky(&mut etree, &mut counts, upper, MemStack::new(&mut mem));
                let (ours_tree, ours_counts) =
                    elimination_tree(&pattern.group_graph, &dofs.group_offset, &dofs.group_size);
                assert_eq!(ours_tree, etree, "{order:?} clamped {clamped} {state:?}");
                assert_eq!(ours_counts, counts, "{order:?} clamped {clamped} {state:?}");
                let faer_own = factorize_symbolic_cholesky(
                    upper,
                    Side::Upper,
                    SymmetricOrdering::Identity,
                    CholeskySymbolicParams {
                        supernodal_flop_ratio_threshold: faer::sparse::linalg::SupernodalThreshold::FORCE_SUPERNODAL,
                        ..Default::default()
                    },
                )
                .expect("faer symbolic");
                let SymbolicCholeskyRaw::Supernodal(theirs) = faer_own.raw() else { panic!("supernodal forced") };
                let ours = SymbolicSystem::new(pattern, &dofs.group_offset, &dofs.group_size, FillOrdering::Amd)
                    .expect("ours");
                let mine = &ours.cholesky;
                assert_eq!(mine.supernode_begin(), theirs.supernode_begin(), "{order:?} clamped {clamped} {state:?}");
                assert_eq!(mine.col_ptr_for_row_idx(), theirs.col_ptr_for_row_idx());
                assert_eq!(mine.row_idx(), theirs.row_idx());
                assert_eq!(mine.len_val(), theirs.len_val());
            }
        }
    }

    /// A symmetric positive definite matrix that single precision rounds to a singular one: the solve falls
    /// back to the double-precision factorisation and still answers, with its residual checked.
    #[test]
    fn falls_back_to_double_precision_when_single_cannot_factor() {
        let pattern = Pattern::from_lower_columns(2, vec![0, 2, 3], vec![0, 1, 1]);
        let system = SymbolicSystem::new(pattern, &[0, 1], &[1, 1], FillOrdering::Amd).expect("symbolic");
        let off = 1.0 - 1e-10;
        let values = vec![1.0, off, 1.0];
        let rhs = vec![1.0, -1.0];
        let (x, residual, method) = system.solve(&values, std::slice::from_ref(&rhs), Par::Seq, None).expect("solves");
        assert_eq!(method, Method::Direct);
        assert!(residual < 1e-6, "{residual}");
        // Exact: x = (1, -1) / (1 - off).
        let expect = 1.0 / (1.0 - off);
        assert!((x[0][0] - expect).abs() < 1e-4 * expect && (x[0][1] + expect).abs() < 1e-4 * expect, "{x:?}");
    }

    #[test]
    fn a_cancelled_solve_stops_with_cancelled() {
        let pattern = Pattern::from_lower_columns(2, vec![0, 2, 3], vec![0, 1, 1]);
        let system = SymbolicSystem::new(pattern, &[0, 1], &[1, 1], FillOrdering::Amd).expect("symbolic");
        let cancel = AtomicBool::new(true);
        let err = system.solve(&[2.0, 0.5, 2.0], &[vec![1.0, 0.0]], Par::Seq, Some(&cancel)).expect_err("cancelled");
        assert_eq!(err, FemError::Cancelled);
        cancel.store(false, std::sync::atomic::Ordering::Relaxed);
        let (x, _, method) =
            system.solve(&[2.0, 0.5, 2.0], &[vec![1.0, 0.0]], Par::Seq, Some(&cancel)).expect("solves");
        assert!(matches!(method, Method::PreconditionedCg { .. }), "{method:?}");
        // [[2, 0.5], [0.5, 2]]^-1 (1, 0) = (2, -0.5) / 3.75.
        assert!((x[0][0] - 2.0 / 3.75).abs() < 1e-12 && (x[0][1] + 0.5 / 3.75).abs() < 1e-12, "{x:?}");
    }

    #[test]
    fn factor_flops_are_the_squared_column_lengths_of_the_factor() {
        // Dense 4 x 4: columns of 4, 3, 2 and 1 entries.
        let dense = Pattern::from_lower_columns(4, vec![0, 4, 7, 9, 10], vec![0, 1, 2, 3, 1, 2, 3, 2, 3, 3]);
        let system = SymbolicSystem::new(dense, &[0, 1, 2, 3], &[1; 4], FillOrdering::Amd).expect("symbolic");
        assert_eq!(system.factor_flops(), 30.0);
        // Two independent dense 2 x 2 blocks: 2 x (4 + 1).
        let blocks = Pattern::from_lower_columns(4, vec![0, 2, 3, 5, 6], vec![0, 1, 1, 2, 3, 3]);
        let system = SymbolicSystem::new(blocks, &[0, 1, 2, 3], &[1; 4], FillOrdering::Amd).expect("symbolic");
        assert_eq!(system.factor_flops(), 10.0);
        let spd = [2.0, -1.0, 2.0, 2.0, -1.0, 2.0];
        let timing = system.time_single_factor_and_solve(&spd, Par::Seq).expect("factors");
        // Both blocks [[2, -1], [-1, 2]] with b = 1 give x = 1, to single precision (measured 1.9e-7).
        assert!(timing.relative_residual < 1e-6, "{timing:?}");
        assert!(timing.factor_s.is_finite() && timing.solve_s.is_finite(), "{timing:?}");
        let indefinite = [1.0, 2.0, 1.0, 2.0, -1.0, 2.0];
        let err = system.time_single_factor_and_solve(&indefinite, Par::Seq).expect_err("indefinite");
        assert!(matches!(err, FemError::Singular(_)), "{err:?}");
    }

    /// A factor kept from one matrix preconditions a nearby one (the stress-free iterations' case) to the
    /// same answer as a direct solve; where it no longer does, the matrix is factored afresh and kept.
    #[test]
    fn a_kept_factor_preconditions_a_nearby_matrix_and_is_renewed_when_it_cannot() {
        let n = 60;
        let (mut col_ptr, mut row_idx) = (vec![0], Vec::new());
        for j in 0..n {
            row_idx.push(j);
            if j + 1 < n {
                row_idx.push(j + 1);
            }
            col_ptr.push(row_idx.len());
        }
        let pattern = Pattern::from_lower_columns(n, col_ptr, row_idx);
        let groups: Vec<usize> = (0..n).collect();
        let system = SymbolicSystem::new(pattern, &groups, &vec![1; n], FillOrdering::Amd).expect("symbolic");
        let tridiagonal = |diagonal: f64| -> Vec<f64> {
            (0..n).flat_map(|j| if j + 1 < n { vec![diagonal, -1.0] } else { vec![diagonal] }).collect()
        };
        let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let mut kept = None;
        let (_, _, first) = system.solve_reusing(&tridiagonal(2.0), &rhs, &mut kept, Par::Seq, None).expect("solves");
        assert!(matches!(first, Method::PreconditionedCg { iterations } if iterations <= 3), "{first:?}");
        assert!(kept.is_some(), "the factor is kept");
        for (diagonal, most) in [(2.0005, 12), (40.0, 3)] {
            let values = tridiagonal(diagonal);
            let (x, residual, method) = system.solve_reusing(&values, &rhs, &mut kept, Par::Seq, None).expect("solves");
            let (direct, _) = system.solve_direct(&values, std::slice::from_ref(&rhs), Par::Seq).expect("solves");
            let worst = x.iter().zip(&direct[0]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let size = direct[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(residual < 1e-10 && worst < 1e-8 * size, "diagonal {diagonal}: {residual:e}, {worst:e}");
            assert!(
                matches!(method, Method::PreconditionedCg { iterations } if iterations <= most),
                "diagonal {diagonal}: {method:?}"
            );
        }
    }

    #[test]
    fn a_singular_matrix_is_an_error_not_a_panic() {
        let pattern = Pattern::from_lower_columns(2, vec![0, 2, 3], vec![0, 1, 1]);
        let system = SymbolicSystem::new(pattern, &[0, 1], &[1, 1], FillOrdering::Amd).expect("symbolic");
        let err = system.solve(&[1.0, 1.0, 1.0], &[vec![1.0, 0.0]], Par::Seq, None).expect_err("singular");
        assert!(matches!(err, FemError::Singular(_)), "{err:?}");
    }
}
