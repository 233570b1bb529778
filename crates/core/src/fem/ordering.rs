//! Fill-reducing orderings of the unknowns' groups: METIS nested dissection (its C calls behind the small
//! safe `MetisGraph`) and faer's approximate minimum degree.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMat;
use faer::sparse::linalg::amd;

use super::error::FemError;

/// Fill-reducing ordering of the unknowns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FillOrdering {
    /// The faster of the two for the model's size, as measured on the cornea models (`keratoplan bench
    /// --standard`; docs/performance.md): AMD below `AUTO_ND_FROM_UNKNOWNS` unknowns (cheaper analysis,
    /// similar fill), nested dissection above.
    Auto,
    /// METIS nested dissection of the node graph (built from source by metis-sys).
    NestedDissection,
    /// faer's approximate minimum degree.
    Amd,
}

/// Size from which `FillOrdering::Auto` picks nested dissection.
pub const AUTO_ND_FROM_UNKNOWNS: usize = 50_000;

impl FillOrdering {
    /// The concrete ordering used for a system of `n` unknowns.
    pub fn resolve(self, n: usize) -> FillOrdering {
        match self {
            FillOrdering::Auto if n < AUTO_ND_FROM_UNKNOWNS => FillOrdering::Amd,
            FillOrdering::Auto => FillOrdering::NestedDissection,
            other => other,
        }
    }
}

/// The groups in elimination order (new -> old) for a fill-reducing `ordering` (resolved) of the group graph.
/// A node's three unknowns share their pattern, so ordering groups gives the fill of ordering unknowns on a
/// graph nine times smaller.
///
/// Nested dissection splits the graph of the in-plane columns (`group_column`: each group's column), each
/// weighted by its unknowns, and orders pieces of a few dozen columns node by node. The cornea is a thin
/// shell: a separator of a wide piece runs through the whole thickness anyway, and finding it on a graph
/// a tenth the size is faster; in a narrow piece a separator along a layer is the smaller, and METIS on
/// the nodes finds it. On the standard mesh this orders faster and with less fill than METIS on all nodes
/// at once (docs/model.md gives the figures).
pub fn order_groups(
    graph: &[Vec<usize>],
    group_size: &[usize],
    group_column: &[usize],
    ordering: FillOrdering,
) -> Result<Vec<usize>, FemError> {
    match ordering {
        FillOrdering::NestedDissection => nested_dissection(graph, group_size, group_column),
        FillOrdering::Amd | FillOrdering::Auto => minimum_degree(graph),
    }
}

/// Held while METIS runs. METIS draws its random numbers from one state for the whole process: two
/// orderings at once (the intact and the incised model) would interleave their draws and give different
/// orderings, fill and last digits from run to run. One at a time, each starts from its fixed seed.
static METIS_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Pieces of the column graph up to this many columns are ordered node by node (see `Dissection::dissect`).
/// Of 32, 64, 128 and 512 columns on the standard mesh, 64 gave the least fill over both models for an
/// ordering time that grows with the leaf size.
const LEAF_COLUMNS: usize = 64;

/// Nested dissection by columns at the top, by nodes at the bottom (see `order_groups`).
fn nested_dissection(
    graph: &[Vec<usize>],
    group_size: &[usize],
    group_column: &[usize],
) -> Result<Vec<usize>, FemError> {
    if group_column.len() != graph.len() {
        return Err(FemError::Ordering("a group without a column".into()));
    }
    // Dense column numbers, in order of first appearance.
    let mut dense = vec![usize::MAX; group_column.iter().max().map_or(0, |&c| c + 1)];
    let mut members: Vec<Vec<usize>> = Vec::new();
    let mut column_of = Vec::with_capacity(graph.len());
    for (g, &c) in group_column.iter().enumerate() {
        if dense[c] == usize::MAX {
            dense[c] = members.len();
            members.push(Vec::new());
        }
        members[dense[c]].push(g);
        column_of.push(dense[c]);
    }
    let column_graph: Vec<Vec<usize>> = members
        .iter()
        .enumerate()
        .map(|(c, groups)| {
            let mut nb: Vec<usize> =
                groups.iter().flat_map(|&g| graph[g].iter().map(|&h| column_of[h])).filter(|&d| d != c).collect();
            nb.sort_unstable();
            nb.dedup();
            nb
        })
        .collect();
    let weight: Vec<usize> = members.iter().map(|groups| groups.iter().map(|&g| group_size[g]).sum()).collect();
    let _one_at_a_time = METIS_LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    let mut d = Dissection {
        graph,
        group_size,
        column_graph: &column_graph,
        column_weight: &weight,
        members: &members,
        local: vec![usize::MAX; graph.len().max(members.len())],
        order: Vec::with_capacity(graph.len()),
    };
    d.dissect((0..members.len()).collect())?;
    Ok(d.order)
}

struct Dissection<'a> {
    graph: &'a [Vec<usize>],
    group_size: &'a [usize],
    column_graph: &'a [Vec<usize>],
    column_weight: &'a [usize],
    members: &'a [Vec<usize>],
    /// Scratch: local number of each vertex of the subgraph being built (usize::MAX elsewhere).
    local: Vec<usize>,
    order: Vec<usize>,
}

impl Dissection<'_> {
    /// Order the groups of `columns`: split them by a column separator, order each side, the separator
    /// last; pieces of `LEAF_COLUMNS` or fewer by METIS nested dissection of their nodes, which there cuts
    /// through the layers too (in a piece a few columns wide, a separator along a layer is the smaller).
    fn dissect(&mut self, columns: Vec<usize>) -> Result<(), FemError> {
        if columns.len() > LEAF_COLUMNS {
            let mut sub = MetisGraph::induced(self.column_graph, self.column_weight, &columns, &mut self.local)?;
            let part = sub.separator()?;
            let side = |k: i64| columns.iter().zip(&part).filter(move |&(_, &p)| i64::from(p) == k).map(|(&c, _)| c);
            let (a, b): (Vec<usize>, Vec<usize>) = (side(0).collect(), side(1).collect());
            if !a.is_empty() && !b.is_empty() {
                let separator: Vec<usize> = side(2).collect();
                self.dissect(a)?;
                self.dissect(b)?;
                for c in separator {
                    self.order.extend_from_slice(&self.members[c]);
                }
                return Ok(());
            }
        }
        let groups: Vec<usize> = columns.iter().flat_map(|&c| self.members[c].iter().copied()).collect();
        let mut sub = MetisGraph::induced(self.graph, self.group_size, &groups, &mut self.local)?;
        for i in sub.node_nd()? {
            self.order.push(groups[i]);
        }
        Ok(())
    }
}

/// A graph in METIS's compressed form.
struct MetisGraph {
    xadj: Vec<metis_sys::idx_t>,
    adjncy: Vec<metis_sys::idx_t>,
    vwgt: Vec<metis_sys::idx_t>,
}

fn to_idx(v: usize) -> Result<metis_sys::idx_t, FemError> {
    metis_sys::idx_t::try_from(v).map_err(|_| FemError::Ordering("graph too large for METIS".into()))
}

impl MetisGraph {
    /// The subgraph of `graph` on `vertices` (numbered in that order), each weighted by `weight`.
    fn induced(
        graph: &[Vec<usize>],
        weight: &[usize],
        vertices: &[usize],
        local: &mut [usize],
    ) -> Result<Self, FemError> {
        for (i, &v) in vertices.iter().enumerate() {
            local[v] = i;
        }
        let mut xadj = Vec::with_capacity(vertices.len() + 1);
        let mut adjncy = Vec::new();
        xadj.push(0);
        for &v in vertices {
            for &h in &graph[v] {
                if local[h] != usize::MAX {
                    adjncy.push(to_idx(local[h])?);
                }
            }
            xadj.push(to_idx(adjncy.len())?);
        }
        let vwgt = vertices.iter().map(|&v| to_idx(weight[v])).collect::<Result<_, _>>()?;
        for &v in vertices {
            local[v] = usize::MAX;
        }
        Ok(Self { xadj, adjncy, vwgt })
    }

    fn options() -> [metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize] {
        let mut options = [0 as metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize];
        // SAFETY: METIS_SetDefaultOptions writes exactly METIS_NOPTIONS entries.
        unsafe { metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr()) };
        options[metis_sys::moptions_et_METIS_OPTION_NUMBERING as usize] = 0;
        options
    }

    /// METIS_NodeND: the vertices in elimination order. The caller holds `METIS_LOCK`.
    fn node_nd(&mut self) -> Result<Vec<usize>, FemError> {
        let n = self.vwgt.len();
        if n < 2 {
            return Ok((0..n).collect());
        }
        let mut nvtxs = to_idx(n)?;
        let (mut perm, mut iperm) = (vec![0 as metis_sys::idx_t; n], vec![0 as metis_sys::idx_t; n]);
        let mut options = Self::options();
        // One refinement pass instead of ten: on the standard mesh the ordering takes a fifth less time for
        // about 1 % more fill.
        options[metis_sys::moptions_et_METIS_OPTION_NITER as usize] = 1;
        // SAFETY: xadj has n + 1 entries, adjncy xadj[n] entries with values in 0..n (a symmetric graph
        // without self loops: an induced subgraph of one), vwgt n entries; perm and iperm have room for n.
        let status = unsafe {
            metis_sys::METIS_NodeND(
                &mut nvtxs,
                self.xadj.as_mut_ptr(),
                self.adjncy.as_mut_ptr(),
                self.vwgt.as_mut_ptr(),
                options.as_mut_ptr(),
                perm.as_mut_ptr(),
                iperm.as_mut_ptr(),
            )
        };
        if status != metis_sys::rstatus_et_METIS_OK {
            return Err(FemError::Ordering(format!("METIS_NodeND failed with status {status}")));
        }
        // METIS: row i of the permuted matrix is row perm[i] of the original.
        perm.iter()
            .map(|&g| usize::try_from(g).map_err(|_| FemError::Ordering("METIS returned a negative index".into())))
            .collect()
    }

    /// METIS_ComputeVertexSeparator: each vertex's part, 0 or 1, or 2 for the separator. The caller holds
    /// `METIS_LOCK`.
    fn separator(&mut self) -> Result<Vec<metis_sys::idx_t>, FemError> {
        let n = self.vwgt.len();
        let mut nvtxs = to_idx(n)?;
        let mut part = vec![0 as metis_sys::idx_t; n];
        let mut size: metis_sys::idx_t = 0;
        let mut options = Self::options();
        // Sides may differ by up to 40 % (METIS's default for orderings is 20 %) for a shorter separator:
        // factor entries 1-7 % fewer for 19 of the 20 standard models of the plan library (intact and
        // incised; arcs 90 intact 1 % more), 118.4M/120.6M -> 115.1M/116.8M for RK 4, fine mesh
        // 328.3M/335.8M -> 325.4M/326.6M.
        options[metis_sys::moptions_et_METIS_OPTION_UFACTOR as usize] = 400;
        // SAFETY: as in `node_nd`; part has room for n.
        let status = unsafe {
            metis_sys::METIS_ComputeVertexSeparator(
                &mut nvtxs,
                self.xadj.as_mut_ptr(),
                self.adjncy.as_mut_ptr(),
                self.vwgt.as_mut_ptr(),
                options.as_mut_ptr(),
                &mut size,
                part.as_mut_ptr(),
            )
        };
        if status != metis_sys::rstatus_et_METIS_OK {
            return Err(FemError::Ordering(format!("METIS_ComputeVertexSeparator failed with status {status}")));
        }
        Ok(part)
    }
}

/// faer's approximate minimum degree on the group graph.
fn minimum_degree(graph: &[Vec<usize>]) -> Result<Vec<usize>, FemError> {
    let ng = graph.len();
    let mut col_ptr = Vec::with_capacity(ng + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0usize);
    for nb in graph {
        row_idx.extend_from_slice(nb);
        col_ptr.push(row_idx.len());
    }
    let graph = SymbolicSparseColMat::new_checked(ng, ng, col_ptr, None, row_idx);
    let (mut perm, mut perm_inv) = (vec![0usize; ng], vec![0usize; ng]);
    let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(ng, graph.compute_nnz()))
        .map_err(|_| FemError::Ordering("out of memory for the minimum-degree ordering".into()))?;
    amd::order(&mut perm, &mut perm_inv, graph.as_ref(), Default::default(), MemStack::new(&mut mem))
        .map_err(|e| FemError::Ordering(format!("minimum-degree ordering failed: {e:?}")))?;
    Ok(perm)
}
