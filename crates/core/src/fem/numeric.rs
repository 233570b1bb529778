//! The numeric supernodal Cholesky factorisation on faer's symbolic structure, with the independent
//! subtrees of the elimination tree factored on different cores.
//!
//! faer's own supernodal factorisation visits the supernodes one after the other and parallelises only the
//! dense work inside each; on two cores that was slower than one on the standard mesh. Here the supernodal tree is cut below its top into subtrees of about equal work, each core
//! factors its own subtrees, and the top (the widest separators, big dense blocks) follows with faer's
//! parallel dense kernels. The values land in faer's layout, so faer's supernodal solve uses them as they are.
//!
//! Left-looking, like faer: a supernode gathers the updates of the supernodes below it that touch its
//! columns, then factors its diagonal block and solves for the rows below. Most updates land on runs of
//! consecutive rows, and are added there in place by the product itself, rather than formed in a buffer and
//! scattered, which takes a tenth off the standard mesh's factorisation (docs/performance.md).

use std::ops::{AddAssign, SubAssign};
use std::sync::atomic::{AtomicBool, Ordering as AtomicOrdering};

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{LltError, LltParams, cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::sparse::SparseColMatRef;
use faer::sparse::linalg::cholesky::supernodal::SymbolicSupernodalCholesky;
use faer::{Accum, MatMut, MatRef, Par, Spec};
use rayon::prelude::*;

/// The precisions the factorisation runs in.
pub trait Real: faer::traits::RealField + Copy + AddAssign + SubAssign + Send + Sync + 'static {
    const ZERO: Self;
    const ONE: Self;
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
}

/// How the supernodes are shared out: each bin is factored by one core on its own (every supernode's
/// descendants are in its bin), then `top` on all cores.
#[derive(Debug, Clone)]
pub struct Schedule {
    bins: Vec<Vec<usize>>,
    top: Vec<usize>,
    /// For each supernode, the supernodes below it whose rows reach its columns (increasing).
    descendants: Vec<Vec<usize>>,
    /// For each column: the bin that factors it, or `TOP`.
    owner: Vec<usize>,
    /// Estimated work (multiply-adds) of each bin and of the top.
    pub bin_work: Vec<f64>,
    pub top_work: f64,
}

/// An update is added in place, sub-block by sub-block, when its products average at least this many
/// entries; otherwise it is formed in a buffer and scattered.
const DIRECT_ENTRIES_PER_PRODUCT: usize = 1024;

/// `Schedule::owner` of the columns factored after the bins.
const TOP: usize = usize::MAX;

/// Work of factoring one supernode's columns and of the updates it sends up: the sum of the squared
/// column lengths.
fn own_work(width: usize, height: usize) -> f64 {
    (0..width).map(|k| ((height - k) as f64).powi(2)).sum()
}

impl Schedule {
    /// Cut the supernodal tree of `symbolic` into `cores` bins of subtrees of about equal work.
    pub fn new(symbolic: &SymbolicSupernodalCholesky<usize>, cores: usize) -> Self {
        let ns = symbolic.n_supernodes();
        let (begin, end) = (symbolic.supernode_begin(), symbolic.supernode_end());
        let mut index_to_super = vec![0; symbolic.nrows()];
        for s in 0..ns {
            index_to_super[begin[s]..end[s]].fill(s);
        }
        let mut parent = vec![usize::MAX; ns];
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); ns];
        let mut descendants: Vec<Vec<usize>> = vec![Vec::new(); ns];
        let mut work = vec![0.0; ns];
        for d in 0..ns {
            let pattern = symbolic.supernode(d).pattern();
            work[d] += own_work(end[d] - begin[d], end[d] - begin[d] + pattern.len());
            if let Some(&first) = pattern.first() {
                parent[d] = index_to_super[first];
                children[parent[d]].push(d);
                work[parent[d]] += work[d];
            }
            let mut last = usize::MAX;
            for &row in pattern {
                let s = index_to_super[row];
                if s != last {
                    descendants[s].push(d);
                    last = s;
                }
            }
        }
        // `work` is now the work of each whole subtree (children come before their parents).
        let subtree = work;
        let mut candidates: Vec<usize> = (0..ns).filter(|&s| parent[s] == usize::MAX).collect();
        let mut top = Vec::new();
        let cores = cores.max(1);
        let bins_of = |candidates: &[usize]| {
            // Longest first, each into the lightest bin.
            let mut sorted = candidates.to_vec();
            sorted.sort_by(|&a, &b| subtree[b].total_cmp(&subtree[a]));
            let mut bins: Vec<(f64, Vec<usize>)> = vec![(0.0, Vec::new()); cores];
            for c in sorted {
                if let Some(bin) = bins.iter_mut().min_by(|a, b| a.0.total_cmp(&b.0)) {
                    bin.0 += subtree[c];
                    bin.1.push(c);
                }
            }
            bins
        };
        let mut bins = bins_of(&candidates);
        // Split the largest subtree (its root goes to the top) until the bins balance within 5 %, or the
        // top would hold more than a third of the work.
        let total: f64 = candidates.iter().map(|&c| subtree[c]).sum();
        for _ in 0..256 {
            let loads: Vec<f64> = bins.iter().map(|b| b.0).collect();
            let (max, sum) = (loads.iter().copied().fold(0.0, f64::max), loads.iter().sum::<f64>());
            if cores == 1 || max <= 1.05 * sum / cores as f64 || sum < total * 0.67 {
                break;
            }
            let Some(pos) =
                (0..candidates.len()).max_by(|&a, &b| subtree[candidates[a]].total_cmp(&subtree[candidates[b]]))
            else {
                break;
            };
            let c = candidates.swap_remove(pos);
            top.push(c);
            candidates.extend_from_slice(&children[c]);
            bins = bins_of(&candidates);
        }
        let mut bin_lists = Vec::with_capacity(cores);
        let mut bin_work = Vec::with_capacity(cores);
        for (load, roots) in bins {
            let mut list = Vec::new();
            let mut stack = roots;
            while let Some(s) = stack.pop() {
                list.push(s);
                stack.extend_from_slice(&children[s]);
            }
            list.sort_unstable();
            bin_lists.push(list);
            bin_work.push(load);
        }
        top.sort_unstable();
        let mut owner = vec![TOP; symbolic.nrows()];
        for (b, list) in bin_lists.iter().enumerate() {
            for &s in list {
                owner[begin[s]..end[s]].fill(b);
            }
        }
        let top_work = top.iter().map(|&s| subtree[s] - children[s].iter().map(|&c| subtree[c]).sum::<f64>()).sum();
        Schedule { bins: bin_lists, top, descendants, owner, bin_work, top_work }
    }
}

/// The factor's values, shared by the cores that write disjoint supernodes of it.
struct Shared<T> {
    ptr: *mut T,
    len: usize,
}

// SAFETY: the pointer is only dereferenced through `block`, whose callers keep to the rules stated there.
unsafe impl<T: Send> Send for Shared<T> {}
unsafe impl<T: Send + Sync> Sync for Shared<T> {}

impl<T> Shared<T> {
    /// The values of one supernode.
    ///
    /// # Safety
    /// A supernode's block is written by one core only (the one whose bin holds it, or the top phase after
    /// the bins are done), and read only once it is finished: by the core that wrote it (its ancestors in a
    /// bin are in the same bin) or in the top phase. Blocks of different supernodes do not overlap.
    #[allow(clippy::mut_from_ref)]
    unsafe fn block(&self, range: std::ops::Range<usize>) -> &mut [T] {
        debug_assert!(range.start <= range.end && range.end <= self.len);
        // SAFETY: in bounds (the ranges come from the symbolic structure of a factor of `len` values);
        // exclusive by the caller's contract.
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(range.start), range.end - range.start) }
    }
}

impl<T: Real> Shared<T> {
    /// The values of one supernode, set to zero: the factorisation's first write to them, to memory that
    /// may not have been initialised.
    ///
    /// # Safety
    /// As `block`; the block has not been written before (whatever was there is lost).
    #[allow(clippy::mut_from_ref)]
    unsafe fn zeroed_block(&self, range: std::ops::Range<usize>) -> &mut [T] {
        debug_assert!(range.start <= range.end && range.end <= self.len);
        // SAFETY: in bounds, exclusive (the caller's contract); all-zero bits are 0.0 in f32 and f64, the two
        // `Real` types, so the block holds valid values before `block` makes a slice of it.
        unsafe {
            self.ptr.add(range.start).write_bytes(0, range.end - range.start);
            self.block(range)
        }
    }
}

impl<T: Copy> Shared<T> {
    /// Entry i.
    ///
    /// # Safety
    /// In bounds; no other core writes entry i meanwhile (the solve's ownership rules).
    unsafe fn get(&self, i: usize) -> T {
        debug_assert!(i < self.len);
        // SAFETY: by the caller's contract.
        unsafe { *self.ptr.add(i) }
    }

    /// # Safety
    /// In bounds; entry i belongs to the calling core (no other core reads or writes it meanwhile).
    unsafe fn set(&self, i: usize, v: T) {
        debug_assert!(i < self.len);
        // SAFETY: by the caller's contract.
        unsafe { *self.ptr.add(i) = v }
    }
}

/// Work space of one core.
struct Scratch<T> {
    /// Position of each row in the supernode being factored (usize::MAX elsewhere).
    local: Vec<usize>,
    /// Where each row of the current update lands in the supernode's block (row within a column).
    targets: Vec<usize>,
    update: Vec<T>,
    /// Runs of consecutive target rows of the current update: (first, one past the last).
    runs: Vec<(usize, usize)>,
    mem: MemBuffer,
}

/// Why a factorisation stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FactorError {
    /// The matrix is not positive definite in this precision (the pivot's column).
    NotPositive { column: usize },
    /// The cancel flag was set.
    Cancelled,
}

/// Factor `a` (lower triangle, numbered as `symbolic` was analysed) into faer's supernodal layout. `cancel`
/// is looked at before every supernode, so a factorisation nobody waits for stops within a supernode's
/// work (on the standard mesh the whole factorisation is seconds).
pub fn factor<T: Real>(
    symbolic: &SymbolicSupernodalCholesky<usize>,
    schedule: &Schedule,
    a: SparseColMatRef<'_, usize, T>,
    par: Par,
    cancel: Option<&AtomicBool>,
) -> Result<Vec<T>, FactorError> {
    let cancelled = || cancel.is_some_and(|c| c.load(AtomicOrdering::Relaxed));
    // Memory left as the allocator gives it, each block zeroed by the core that factors it just before use
    // (`Shared::zeroed_block`): the first touch of every page is that core's write, and there is no serial
    // memset of the whole factor. Zeroed memory from the allocator was no cheaper: a drag's previews free
    // and take back factors of the same size, and reused heap memory is zeroed by calloc, 14 MB per model
    // on the preview mesh, on one core, before the factorisation could start.
    let len = symbolic.len_val();
    let mut values: Vec<T> = Vec::with_capacity(len);
    let shared = Shared { ptr: values.as_mut_ptr(), len };
    let widest = |list: &[usize]| {
        list.iter().map(|&s| symbolic.supernode_end()[s] - symbolic.supernode_begin()[s]).max().unwrap_or(0)
    };
    let scratch = |list: &[usize], par: Par| Scratch {
        local: vec![usize::MAX; symbolic.nrows()],
        targets: Vec::new(),
        update: Vec::new(),
        runs: Vec::new(),
        mem: MemBuffer::new(cholesky_in_place_scratch::<T>(widest(list), par, Spec::<LltParams, T>::default())),
    };
    let pivot = |LltError::NonPositivePivot { index }| FactorError::NotPositive { column: index };
    let bins: Result<Vec<()>, FactorError> = schedule
        .bins
        .par_iter()
        .map(|list| {
            let mut work = scratch(list, Par::Seq);
            for &s in list {
                if cancelled() {
                    return Err(FactorError::Cancelled);
                }
                // SAFETY: bins hold disjoint, descendant-closed sets of supernodes (`Schedule::new`).
                unsafe { supernode(symbolic, schedule, &shared, a, s, &mut work, Par::Seq) }.map_err(pivot)?;
            }
            Ok(())
        })
        .collect();
    bins?;
    let mut work = scratch(&schedule.top, par);
    for &s in &schedule.top {
        if cancelled() {
            return Err(FactorError::Cancelled);
        }
        // SAFETY: the bins are finished; the top is factored by this thread alone, in increasing order.
        unsafe { supernode(symbolic, schedule, &shared, a, s, &mut work, par) }.map_err(pivot)?;
    }
    // SAFETY: every supernode has been factored (each is in one bin or in the top), so every block, and the
    // blocks tile the values (`col_ptr_for_val` runs from 0 to `len_val`), has been zeroed and written.
    debug_assert_eq!(symbolic.col_ptr_for_val().last().copied(), Some(len));
    unsafe { values.set_len(len) };
    Ok(values)
}

/// Factor supernode `s`: gather its columns of A and the updates from below, factor the diagonal block,
/// solve for the rows below.
///
/// # Safety
/// See `Shared::block`: `s` is written only here, and every descendant of `s` is finished.
unsafe fn supernode<T: Real>(
    symbolic: &SymbolicSupernodalCholesky<usize>,
    schedule: &Schedule,
    shared: &Shared<T>,
    a: SparseColMatRef<'_, usize, T>,
    s: usize,
    work: &mut Scratch<T>,
    par: Par,
) -> Result<(), LltError> {
    let (start, end) = (symbolic.supernode_begin()[s], symbolic.supernode_end()[s]);
    let width = end - start;
    let pattern = symbolic.supernode(s).pattern();
    let height = width + pattern.len();
    let vals = symbolic.col_ptr_for_val();
    // SAFETY: by this function's contract; nothing has written the block before.
    let block = unsafe { shared.zeroed_block(vals[s]..vals[s + 1]) };
    for (i, &row) in pattern.iter().enumerate() {
        work.local[row] = width + i;
    }
    for j in start..end {
        let column = &mut block[(j - start) * height..(j - start + 1) * height];
        for (&i, &v) in a.row_idx_of_col_raw(j).iter().zip(a.val_of_col(j)) {
            if i >= j {
                let r = if i < end { i - start } else { work.local[i] };
                column[r] += v;
            }
        }
    }
    for &d in &schedule.descendants[s] {
        let (d_start, d_end) = (symbolic.supernode_begin()[d], symbolic.supernode_end()[d]);
        let d_width = d_end - d_start;
        let d_pattern = symbolic.supernode(d).pattern();
        // SAFETY: d is a finished descendant of s, read only.
        let d_block: &[T] = unsafe { shared.block(vals[d]..vals[d + 1]) };
        let ld = MatRef::from_column_major_slice(d_block, d_width + d_pattern.len(), d_width);
        let p0 = d_pattern.partition_point(|&r| r < start);
        // L_d's rows from s's first column on, and how many of them are s's columns.
        let rows = &d_pattern[p0..];
        let k = rows.partition_point(|&r| r < end);
        let below = ld.subrows(d_width + p0, rows.len());
        subtract_update(block, height, start, below, rows, k, work, par);
    }
    for &row in pattern {
        work.local[row] = usize::MAX;
    }
    let ls = MatMut::from_column_major_slice_mut(block, height, width);
    let (mut diagonal, below) = ls.split_at_row_mut(width);
    cholesky_in_place(
        diagonal.as_mut(),
        Default::default(),
        par,
        MemStack::new(&mut work.mem),
        Spec::<LltParams, T>::default(),
    )
    .map_err(|LltError::NonPositivePivot { index }| LltError::NonPositivePivot { index: index + start })?;
    solve_lower_triangular_in_place(diagonal.as_ref().conjugate(), below.transpose_mut(), par);
    Ok(())
}

/// Subtract from a supernode's block (`height` rows, column-major; its first column is `start`) the update L_d L_d[..k]^T of a
/// descendant, `below` being L_d's rows `rows` (sorted; the first k are columns of s).
///
/// Where the rows land on runs of consecutive rows of the block, each run against each run of columns is
/// a contiguous sub-block that the product updates in place (the diagonal pieces only in their lower
/// triangle). Where runs are too short for that to pay, the update is formed in one product and scattered.
#[allow(clippy::too_many_arguments)]
fn subtract_update<T: Real>(
    block: &mut [T],
    height: usize,
    start: usize,
    below: MatRef<'_, T>,
    rows: &[usize],
    k: usize,
    work: &mut Scratch<T>,
    par: Par,
) {
    let m = rows.len();
    // Each row's place in the block, looked up once per descendant rather than once per entry.
    work.targets.clear();
    work.targets.extend(rows.iter().enumerate().map(|(r, &row)| if r < k { row - start } else { work.local[row] }));
    // Runs split where s's columns end, so the first `column_runs` runs are runs of columns as well.
    work.runs.clear();
    let mut r = 0;
    while r < m {
        let limit = if r < k { k } else { m };
        let mut e = r + 1;
        while e < limit && work.targets[e] == work.targets[e - 1] + 1 {
            e += 1;
        }
        work.runs.push((r, e));
        r = e;
    }
    let column_runs = work.runs.partition_point(|&(r0, _)| r0 < k);
    let products: usize = (0..column_runs).map(|j| work.runs.len() - j).sum();
    if products * DIRECT_ENTRIES_PER_PRODUCT <= m * k {
        let mut ls = MatMut::from_column_major_slice_mut(block, height, block.len() / height);
        // Threads pay off only for big products (the top's widest separators).
        let par_for = |rows: usize, cols: usize| if rows * cols * below.ncols() >= 1 << 21 { par } else { Par::Seq };
        for (j, &(c0, c1)) in work.runs[..column_runs].iter().enumerate() {
            let (col, w) = (work.targets[c0], c1 - c0);
            let right = below.subrows(c0, w).transpose();
            triangular::matmul(
                ls.as_mut().submatrix_mut(col, col, w, w),
                BlockStructure::TriangularLower,
                Accum::Add,
                below.subrows(c0, w),
                BlockStructure::Rectangular,
                right,
                BlockStructure::Rectangular,
                -T::ONE,
                par_for(w, w),
            );
            for &(r0, r1) in &work.runs[j + 1..] {
                matmul(
                    ls.as_mut().submatrix_mut(work.targets[r0], col, r1 - r0, w),
                    Accum::Add,
                    below.subrows(r0, r1 - r0),
                    right,
                    -T::ONE,
                    par_for(r1 - r0, w),
                );
            }
        }
        return;
    }
    work.update.resize(m * k, T::ZERO);
    let mut update = MatMut::from_column_major_slice_mut(&mut work.update[..m * k], m, k);
    matmul(update.as_mut(), Accum::Replace, below, below.subrows(0, k).transpose(), T::ONE, par);
    for c in 0..k {
        let column = &mut block[work.targets[c] * height..(work.targets[c] + 1) * height];
        let u = &work.update[c * m..(c + 1) * m];
        for (&at, &v) in work.targets[c..].iter().zip(&u[c..]) {
            column[at] -= v;
        }
    }
}

/// Solve L L^T x = b in place with the factor from `factor`. The forward sweep runs the bins side by side
/// (each keeps what it sends to the top rows apart, added up before the top's turn) and then the top; the
/// backward sweep the top first, then the bins side by side.
pub fn solve_in_place<T: Real>(
    symbolic: &SymbolicSupernodalCholesky<usize>,
    schedule: &Schedule,
    values: &[T],
    x: &mut [T],
) {
    let n = x.len();
    debug_assert_eq!(n, symbolic.nrows());
    let shared = Shared { ptr: x.as_mut_ptr(), len: n };
    let owner = &schedule.owner;
    let sent: Vec<Vec<(usize, T)>> = schedule
        .bins
        .par_iter()
        .enumerate()
        .map(|(b, list)| {
            let mut to_top = vec![T::ZERO; n];
            let mut tmp = Vec::new();
            for &s in list {
                // SAFETY: columns of s belong to bin b; its rows below are in bin b (written by this core
                // only) or in the top (collected in `to_top`, not written here).
                unsafe {
                    forward(symbolic, values, s, &shared, &mut tmp, |row, v| {
                        if owner[row] == b {
                            shared.set(row, shared.get(row) - v);
                        } else {
                            to_top[row] -= v;
                        }
                    })
                };
            }
            to_top.iter().enumerate().filter(|(_, v)| **v != T::ZERO).map(|(i, &v)| (i, v)).collect()
        })
        .collect();
    for (i, v) in sent.into_iter().flatten() {
        x[i] += v;
    }
    let shared = Shared { ptr: x.as_mut_ptr(), len: n };
    let mut tmp = Vec::new();
    for &s in &schedule.top {
        // SAFETY: the bins are done; this thread alone works on the top, whose rows below are top rows.
        unsafe { forward(symbolic, values, s, &shared, &mut tmp, |row, v| shared.set(row, shared.get(row) - v)) };
    }
    for &s in schedule.top.iter().rev() {
        // SAFETY: as above; rows below a top supernode are top rows, already final.
        unsafe { backward(symbolic, values, s, &shared, &mut tmp) };
    }
    schedule.bins.par_iter().for_each(|list| {
        let mut tmp = Vec::new();
        for &s in list.iter().rev() {
            // SAFETY: writes only the columns of s (bin-owned); reads rows below it, which are final top
            // rows or this bin's, done earlier in this descending sweep.
            unsafe { backward(symbolic, values, s, &shared, &mut tmp) };
        }
    });
}

/// Columns, rows below the diagonal block and values of supernode s of the factor.
fn supernode_view<'a, T: Real>(
    symbolic: &'a SymbolicSupernodalCholesky<usize>,
    values: &'a [T],
    s: usize,
) -> (usize, usize, &'a [usize], MatRef<'a, T>) {
    let (start, end) = (symbolic.supernode_begin()[s], symbolic.supernode_end()[s]);
    let pattern = symbolic.supernode(s).pattern();
    let vals = symbolic.col_ptr_for_val();
    let ls = MatRef::from_column_major_slice(&values[vals[s]..vals[s + 1]], end - start + pattern.len(), end - start);
    (start, end, pattern, ls)
}

/// x_s = L_ss^-1 x_s, then `send(row, v)` for each row below: x_row -= v.
///
/// # Safety
/// The entries of x in the columns of s belong to the caller; `send` keeps the ownership rules.
unsafe fn forward<T: Real>(
    symbolic: &SymbolicSupernodalCholesky<usize>,
    values: &[T],
    s: usize,
    x: &Shared<T>,
    tmp: &mut Vec<T>,
    mut send: impl FnMut(usize, T),
) {
    let (start, end, pattern, ls) = supernode_view(symbolic, values, s);
    let width = end - start;
    // SAFETY: columns of s are the caller's.
    let xs = unsafe { x.block(start..end) };
    let (diagonal, below) = ls.split_at_row(width);
    solve_lower_triangular_in_place(diagonal, MatMut::from_column_major_slice_mut(xs, width, 1), Par::Seq);
    tmp.resize(pattern.len(), T::ZERO);
    let mut out = MatMut::from_column_major_slice_mut(&mut tmp[..], pattern.len(), 1);
    matmul(out.as_mut(), Accum::Replace, below, MatRef::from_column_major_slice(xs, width, 1), T::ONE, Par::Seq);
    for (&row, &v) in pattern.iter().zip(tmp.iter()) {
        send(row, v);
    }
}

/// x_s = L_ss^-T (x_s - L_bs^T x_below).
///
/// # Safety
/// The entries of x in the columns of s belong to the caller, the rows below are final and not written.
unsafe fn backward<T: Real>(
    symbolic: &SymbolicSupernodalCholesky<usize>,
    values: &[T],
    s: usize,
    x: &Shared<T>,
    tmp: &mut Vec<T>,
) {
    let (start, end, pattern, ls) = supernode_view(symbolic, values, s);
    let width = end - start;
    tmp.clear();
    // SAFETY: rows below are final (by the contract).
    tmp.extend(pattern.iter().map(|&row| unsafe { x.get(row) }));
    // SAFETY: columns of s are the caller's.
    let xs = unsafe { x.block(start..end) };
    let (diagonal, below) = ls.split_at_row(width);
    let mut xs_mat = MatMut::from_column_major_slice_mut(xs, width, 1);
    matmul(
        xs_mat.as_mut(),
        Accum::Add,
        below.transpose(),
        MatRef::from_column_major_slice(&tmp[..], pattern.len(), 1),
        -T::ONE,
        Par::Seq,
    );
    solve_upper_triangular_in_place(diagonal.transpose(), xs_mat, Par::Seq);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::assembly::assemble;
    use crate::fem::{DofMap, FillOrdering, State, analyse, material};
    use crate::mesh::wedge::ElementOrder;
    use crate::model::fixture;
    use faer::sparse::linalg::cholesky::supernodal::{
        SupernodalLltRef, factorize_supernodal_numeric_llt, factorize_supernodal_numeric_llt_scratch,
    };

    /// The subtree schedule gives faer's own factor (to rounding), for several bin counts, and every
    /// supernode is factored exactly once with its descendants in its own bin.
    #[test]
    fn matches_faer_and_covers_every_supernode_once() {
        let d = material::Materials::uniform(material::LinearElastic::new(3.0, 0.45));
        for (order, ordering) in
            [(ElementOrder::Linear, FillOrdering::Amd), (ElementOrder::Quadratic, FillOrdering::NestedDissection)]
        {
            let (mesh, problem) = fixture::rk4_preview(order);
            let mut dofs = DofMap::new(&mesh, &problem.support, State::Incised);
            let (system, _) = analyse(&mesh, &mut dofs, ordering, None).expect("analysis");
            let values = assemble(&mesh, &dofs, &system.pattern, &d).expect("assembled");
            let symbolic = system.supernodal();
            let a = SparseColMatRef::new(system.pattern_ref(), &values[..]);
            let mut theirs = vec![0.0f64; symbolic.len_val()];
            let mut mem = MemBuffer::new(factorize_supernodal_numeric_llt_scratch::<usize, f64>(
                symbolic,
                Par::Seq,
                Default::default(),
            ));
            factorize_supernodal_numeric_llt(
                &mut theirs,
                a,
                Default::default(),
                symbolic,
                Par::Seq,
                MemStack::new(&mut mem),
                Default::default(),
            )
            .expect("faer factors");
            let scale = theirs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for cores in [1, 2, 3] {
                let schedule = Schedule::new(symbolic, cores);
                let mut seen = vec![0usize; symbolic.n_supernodes()];
                for (b, list) in schedule.bins.iter().enumerate() {
                    for &s in list {
                        seen[s] += 1;
                        for &dsc in &schedule.descendants[s] {
                            assert!(list.binary_search(&dsc).is_ok(), "bin {b}: descendant {dsc} of {s} elsewhere");
                        }
                    }
                }
                for &s in &schedule.top {
                    seen[s] += 1;
                }
                assert!(seen.iter().all(|&c| c == 1), "{order:?} {cores} cores: every supernode once");
                if cores > 1 {
                    assert!(schedule.bins.iter().all(|b| !b.is_empty()), "{order:?}: {cores} non-empty bins");
                }
                let ours = factor(symbolic, &schedule, a, Par::rayon(2), None).expect("factors");
                let gap = ours.iter().zip(&theirs).map(|(x, y)| (x - y).abs()).fold(0.0f64, f64::max);
                assert!(gap <= 1e-10 * scale, "{order:?} {cores} cores: factor differs by {gap:e} (scale {scale:e})");
                // The solve with the bins side by side gives faer's supernodal solve.
                let b: Vec<f64> = (0..symbolic.nrows()).map(|i| ((i * 7919) % 1000) as f64 / 500.0 - 1.0).collect();
                let mut x = b.clone();
                solve_in_place(symbolic, &schedule, &ours, &mut x);
                let mut y = faer::Mat::<f64>::from_fn(b.len(), 1, |i, _| b[i]);
                let mut mem = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(1, Par::Seq));
                SupernodalLltRef::new(symbolic, &theirs).solve_in_place_with_conj(
                    faer::Conj::No,
                    y.as_mut(),
                    Par::Seq,
                    MemStack::new(&mut mem),
                );
                let size = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let gap = (0..b.len()).map(|i| (x[i] - y[(i, 0)]).abs()).fold(0.0f64, f64::max);
                assert!(
                    size > 0.0 && gap <= 1e-9 * size,
                    "{order:?} {cores} cores: solves differ by {gap:e} of {size:e}"
                );
            }
        }
    }

    /// A matrix that is not positive definite stops the factorisation with the pivot's column; a set cancel
    /// flag stops it before any work.
    #[test]
    fn a_non_positive_pivot_is_reported() {
        use crate::fem::pattern::Pattern;
        let pattern = Pattern::from_lower_columns(2, vec![0, 2, 3], vec![0, 1, 1]);
        let system = crate::fem::SymbolicSystem::new(pattern, &[0, 1], &[1, 1], FillOrdering::Amd).expect("symbolic");
        let values = [1.0f64, 2.0, 1.0];
        let a = SparseColMatRef::new(system.pattern_ref(), &values[..]);
        let schedule = Schedule::new(system.supernodal(), 2);
        let err = factor(system.supernodal(), &schedule, a, Par::Seq, None).expect_err("indefinite");
        assert!(matches!(err, FactorError::NotPositive { column: 1 }), "{err:?}");
        let cancel = AtomicBool::new(true);
        let err = factor(system.supernodal(), &schedule, a, Par::Seq, Some(&cancel)).expect_err("cancelled");
        assert_eq!(err, FactorError::Cancelled);
    }
}
