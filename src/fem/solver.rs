//! Sparse Cholesky with faer: the symbolic analysis (ordering, elimination tree, supernodes) is done once
//! per pattern and reused for every numeric factorisation on it; every solve's relative residual is
//! checked against the assembled matrix.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltParams;
use faer::perm::Perm;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par, Side, Spec};

use super::FemError;
use super::assembly::{Pattern, symmetric_mul};

/// Fill-reducing ordering of the unknowns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Ordering {
    /// The faster of the two for the model's size, as measured on the cornea models (`keratoplan bench`):
    /// AMD below `AUTO_ND_FROM_UNKNOWNS` unknowns (cheaper analysis, similar fill), nested dissection above
    /// (standard mesh: 123M vs 173M factor entries, 7.7 s vs 10.3 s).
    Auto,
    /// METIS nested dissection of the node graph (built from source by metis-sys).
    NestedDissection,
    /// faer's approximate minimum degree.
    Amd,
}

/// Size from which `Ordering::Auto` picks nested dissection.
pub const AUTO_ND_FROM_UNKNOWNS: usize = 50_000;

impl Ordering {
    /// The concrete ordering used for a system of `n` unknowns.
    pub fn resolve(self, n: usize) -> Ordering {
        match self {
            Ordering::Auto if n < AUTO_ND_FROM_UNKNOWNS => Ordering::Amd,
            Ordering::Auto => Ordering::NestedDissection,
            other => other,
        }
    }
}

/// Largest relative residual ||K u - f|| / ||f|| accepted.
pub const MAX_RELATIVE_RESIDUAL: f64 = 1e-8;

/// A pattern with its symbolic factorisation.
pub struct SymbolicSystem {
    pub pattern: Pattern,
    symbolic_matrix: SymbolicSparseColMat<usize>,
    cholesky: SymbolicCholesky<usize>,
    pub ordering: Ordering,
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

/// Nested-dissection permutation (new -> old) of the unknowns from METIS on the group graph.
fn nested_dissection(pattern: &Pattern, group_offset: &[usize], group_size: &[usize]) -> Result<Vec<usize>, FemError> {
    let ng = pattern.group_graph.len();
    if ng < 2 {
        return Ok((0..pattern.n).collect());
    }
    let to_idx =
        |v: usize| metis_sys::idx_t::try_from(v).map_err(|_| FemError::Ordering("graph too large for METIS".into()));
    let mut xadj = Vec::with_capacity(ng + 1);
    let mut adjncy = Vec::new();
    xadj.push(0);
    for nb in &pattern.group_graph {
        for &h in nb {
            adjncy.push(to_idx(h)?);
        }
        xadj.push(to_idx(adjncy.len())?);
    }
    let mut vwgt: Vec<metis_sys::idx_t> = group_size.iter().map(|&s| to_idx(s)).collect::<Result<_, _>>()?;
    let mut nvtxs = to_idx(ng)?;
    let mut perm = vec![0 as metis_sys::idx_t; ng];
    let mut iperm = vec![0 as metis_sys::idx_t; ng];
    let mut options = [0 as metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize];
    // SAFETY: METIS_SetDefaultOptions writes exactly METIS_NOPTIONS entries.
    unsafe { metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr()) };
    options[metis_sys::moptions_et_METIS_OPTION_NUMBERING as usize] = 0;
    // SAFETY: xadj has ng + 1 entries, adjncy xadj[ng] entries with values in 0..ng (a symmetric graph
    // without self loops, built above), vwgt ng entries; perm and iperm have room for ng entries.
    let status = unsafe {
        metis_sys::METIS_NodeND(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            vwgt.as_mut_ptr(),
            options.as_mut_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return Err(FemError::Ordering(format!("METIS_NodeND failed with status {status}")));
    }
    // METIS: row i of the permuted matrix is row perm[i] of the original; expand groups to unknowns.
    let mut out = Vec::with_capacity(pattern.n);
    for &g in &perm {
        let g = usize::try_from(g).map_err(|_| FemError::Ordering("METIS returned a negative index".into()))?;
        out.extend(group_offset[g]..group_offset[g] + group_size[g]);
    }
    Ok(out)
}

impl SymbolicSystem {
    pub fn new(
        pattern: Pattern,
        group_offset: &[usize],
        group_size: &[usize],
        ordering: Ordering,
    ) -> Result<Self, FemError> {
        let n = pattern.n;
        let symbolic_matrix =
            SymbolicSparseColMat::new_checked(n, n, pattern.col_ptr.clone(), None, pattern.row_idx.clone());
        let params = CholeskySymbolicParams::default();
        let ordering = ordering.resolve(n);
        let cholesky = match ordering {
            Ordering::Amd | Ordering::Auto => {
                factorize_symbolic_cholesky(symbolic_matrix.as_ref(), Side::Upper, SymmetricOrdering::Amd, params)
            }
            Ordering::NestedDissection => {
                let fwd = nested_dissection(&pattern, group_offset, group_size)?;
                let mut inv = vec![0usize; n];
                for (new, &old) in fwd.iter().enumerate() {
                    inv[old] = new;
                }
                let perm = Perm::<usize>::new_checked(fwd.into_boxed_slice(), inv.into_boxed_slice(), n);
                factorize_symbolic_cholesky(
                    symbolic_matrix.as_ref(),
                    Side::Upper,
                    SymmetricOrdering::Custom(perm.as_ref()),
                    params,
                )
            }
        }
        .map_err(|e| FemError::Factorisation(format!("symbolic analysis failed: {e:?}")))?;
        Ok(Self { pattern, symbolic_matrix, cholesky, ordering })
    }

    /// Non-zeros of the Cholesky factor.
    pub fn factor_nnz(&self) -> usize {
        self.cholesky.len_val()
    }

    fn matrix<'a>(&'a self, values: &'a [f64]) -> SparseColMatRef<'a, usize, f64> {
        let s: SymbolicSparseColMatRef<'a, usize> = self.symbolic_matrix.as_ref();
        SparseColMatRef::new(s, values)
    }

    /// Factor `values` (on this pattern) and solve for each right-hand side; returns the solutions and the
    /// worst relative residual, or an error when the matrix is not positive definite or a residual is large.
    pub fn solve(&self, values: &[f64], rhs: &[Vec<f64>], par: Par) -> Result<(Vec<Vec<f64>>, f64), FemError> {
        let n = self.pattern.n;
        let a = self.matrix(values);
        let mut l_values = vec![0.0f64; self.cholesky.len_val()];
        let mut mem = MemBuffer::try_new(
            self.cholesky.factorize_numeric_llt_scratch::<f64>(par, Spec::<LltParams, f64>::default()),
        )
        .map_err(|_| FemError::Factorisation("out of memory for the factorisation workspace".into()))?;
        let llt = self
            .cholesky
            .factorize_numeric_llt(&mut l_values, a, Side::Upper, Default::default(), par, MemStack::new(&mut mem), Default::default())
            .map_err(|e| {
                FemError::Singular(format!(
                    "the stiffness matrix is not positive definite ({e:?}): the model is singular or ill-posed (unsupported rigid motion, a detached piece, or degenerate elements)"
                ))
            })?;
        let k = rhs.len();
        let mut x = faer::Mat::<f64>::zeros(n, k);
        for (j, r) in rhs.iter().enumerate() {
            for i in 0..n {
                x[(i, j)] = r[i];
            }
        }
        let mut solve_mem = MemBuffer::try_new(llt.solve_in_place_scratch::<f64>(k, par))
            .map_err(|_| FemError::Factorisation("out of memory for the solve workspace".into()))?;
        let xm: MatMut<'_, f64> = x.as_mut();
        llt.solve_in_place_with_conj(Conj::No, xm, par, MemStack::new(&mut solve_mem));
        let mut out = Vec::with_capacity(k);
        let mut worst = 0.0f64;
        for (j, r) in rhs.iter().enumerate() {
            let u: Vec<f64> = (0..n).map(|i| x[(i, j)]).collect();
            let ku = symmetric_mul(&self.pattern, values, &u);
            let num: f64 = ku.iter().zip(r).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
            let den: f64 = r.iter().map(|b| b * b).sum::<f64>().sqrt();
            let rel = if den > 0.0 { num / den } else { num };
            if !rel.is_finite() || rel > MAX_RELATIVE_RESIDUAL {
                return Err(FemError::Residual(rel));
            }
            worst = worst.max(rel);
            out.push(u);
        }
        Ok((out, worst))
    }
}
