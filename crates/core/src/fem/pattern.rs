//! The sparsity pattern of the stiffness matrix (lower triangle, compressed sparse columns) and products with it.
//!
//! The pattern is built once per (mesh, unknowns) from group adjacency: a node's three unknowns or a hinge
//! column's rotation form a group, so each element scatters whole blocks found by one binary search.

use rayon::prelude::*;

use super::dofs::DofMap;
use crate::mesh::Mesh;

/// Sparsity of the lower triangle of the stiffness matrix (what faer's supernodal factorisation reads).
#[derive(Debug, Clone)]
pub struct Pattern {
    pub n: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// For each group: its higher-numbered neighbour groups (sorted).
    pub(super) neighbours: Vec<Vec<usize>>,
    /// For each group: prefix sums of the neighbour group sizes (same length as `neighbours`).
    pub(super) prefix: Vec<Vec<usize>>,
    /// Group adjacency (symmetric, without self), for orderings and the symbolic analysis.
    pub group_graph: Vec<Vec<usize>>,
}

impl Pattern {
    /// The pattern of the unknowns as `dofs` numbers them.
    pub fn new(mesh: &Mesh, dofs: &DofMap) -> Self {
        Self::from_groups(group_adjacency(mesh, dofs), dofs)
    }

    /// The pattern from the group adjacency (symmetric, sorted lists, without self) in `dofs`' numbering.
    /// Column j of group g holds the group's own unknowns from j on, then every unknown of each
    /// higher-numbered neighbour group: whole blocks, so an element scatters a block after one search.
    pub fn from_groups(adj: Vec<Vec<usize>>, dofs: &DofMap) -> Self {
        let ng = dofs.group_size.len();
        let mut neighbours = Vec::with_capacity(ng);
        let mut prefix = Vec::with_capacity(ng);
        let mut col_ptr = Vec::with_capacity(dofs.unknowns + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for (g, nb) in adj.iter().enumerate() {
            let higher: Vec<usize> = nb.iter().copied().filter(|&h| h > g).collect();
            let mut pre = Vec::with_capacity(higher.len());
            let mut acc = 0;
            for &h in &higher {
                pre.push(acc);
                acc += dofs.group_size[h];
            }
            let own = dofs.group_offset[g]..dofs.group_offset[g] + dofs.group_size[g];
            for local in 0..dofs.group_size[g] {
                row_idx.extend(own.start + local..own.end);
                for &h in &higher {
                    row_idx.extend(dofs.group_offset[h]..dofs.group_offset[h] + dofs.group_size[h]);
                }
                col_ptr.push(row_idx.len());
            }
            neighbours.push(higher);
            prefix.push(pre);
        }
        Pattern { n: dofs.unknowns, col_ptr, row_idx, neighbours, prefix, group_graph: adj }
    }

    /// A pattern of one-unknown groups from its lower-triangle columns (for solver tests on small matrices).
    #[cfg(test)]
    pub(crate) fn from_lower_columns(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Self {
        let mut group_graph = vec![Vec::new(); n];
        for j in 0..n {
            for &i in &row_idx[col_ptr[j]..col_ptr[j + 1]] {
                if i != j {
                    group_graph[i].push(j);
                    group_graph[j].push(i);
                }
            }
        }
        for g in group_graph.iter_mut() {
            g.sort_unstable();
        }
        Pattern { n, col_ptr, row_idx, neighbours: Vec::new(), prefix: Vec::new(), group_graph }
    }

    /// Frees the block index (neighbours, offsets, group graph) once the matrix is assembled and ordered;
    /// what stays is the compressed columns the factorisation and the residual check read. Only
    /// `fem::prepare_many` calls this, on systems it never assembles again.
    pub(crate) fn release_assembly_index(&mut self) {
        self.neighbours = Vec::new();
        self.prefix = Vec::new();
        self.group_graph = Vec::new();
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Offset of row group `h` after the diagonal part of every column of group `g` (h > g): entry
    /// (h, i; g, j) is at col_ptr[offset(g) + j] + (size(g) - j) + block_base + i.
    pub(super) fn block_base(&self, h: usize, g: usize) -> Option<usize> {
        let k = self.neighbours[g].binary_search(&h).ok()?;
        Some(self.prefix[g][k])
    }
}

/// `items[offset[i]..offset[i + 1]]` lists what belongs to key i (compressed rows built by counting).
fn compressed(keys: usize, pairs: impl Iterator<Item = (usize, usize)> + Clone) -> (Vec<usize>, Vec<usize>) {
    let mut offset = vec![0usize; keys + 1];
    for (k, _) in pairs.clone() {
        offset[k + 1] += 1;
    }
    for i in 0..keys {
        offset[i + 1] += offset[i];
    }
    let mut fill = offset.clone();
    let mut items = vec![0usize; offset[keys]];
    for (k, v) in pairs {
        items[fill[k]] = v;
        fill[k] += 1;
    }
    (offset, items)
}

/// For each group, the other groups it shares an element with (sorted). Each group walks the elements of its
/// nodes with a marker array, in parallel over groups: no per-element pair lists to sort and merge.
pub(crate) fn group_adjacency(mesh: &Mesh, dofs: &DofMap) -> Vec<Vec<usize>> {
    let ng = dofs.group_size.len();
    let npe = mesh.order.nodes_per_element();
    let ne = mesh.element_count();
    let (node_elements_at, node_elements) =
        compressed(mesh.nodes.len(), (0..ne).flat_map(|e| mesh.element(e).iter().map(move |&v| (v, e))));
    let (group_nodes_at, group_nodes) =
        compressed(ng, dofs.node_group.iter().enumerate().filter_map(|(v, g)| g.map(|g| (g, v))));
    (0..ng)
        .into_par_iter()
        .map_init(
            || vec![usize::MAX; ng],
            |marker, g| {
                marker[g] = g;
                let mut out = Vec::new();
                for &v in &group_nodes[group_nodes_at[g]..group_nodes_at[g + 1]] {
                    for &e in &node_elements[node_elements_at[v]..node_elements_at[v + 1]] {
                        for &w in &mesh.elements[e * npe..(e + 1) * npe] {
                            if let Some(h) = dofs.node_group[w]
                                && marker[h] != g
                            {
                                marker[h] = g;
                                out.push(h);
                            }
                        }
                    }
                }
                out.sort_unstable();
                out
            },
        )
        .collect()
}

/// The group graph in a new numbering: group `new_to_old[k]` becomes k (lists sorted again).
pub(crate) fn relabel_groups(graph: Vec<Vec<usize>>, new_to_old: &[usize]) -> Vec<Vec<usize>> {
    let mut old_to_new = vec![0; graph.len()];
    for (new, &old) in new_to_old.iter().enumerate() {
        old_to_new[old] = new;
    }
    new_to_old
        .par_iter()
        .map(|&old| {
            let mut nb: Vec<usize> = graph[old].iter().map(|&h| old_to_new[h]).collect();
            nb.sort_unstable();
            nb
        })
        .collect()
}

/// y = A x for the symmetric matrix stored as one triangle. Each column's transposed part (row j of the
/// upper triangle) is summed in a local, so the loop is not a chain of dependent updates of y[j].
pub fn symmetric_mul(pattern: &Pattern, values: &[f64], x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; pattern.n];
    for (j, &xj) in x.iter().enumerate().take(pattern.n) {
        let range = pattern.col_ptr[j]..pattern.col_ptr[j + 1];
        let mut upper = 0.0;
        for (&i, &a) in pattern.row_idx[range.clone()].iter().zip(&values[range]) {
            y[i] += a * xj;
            if i != j {
                upper += a * x[i];
            }
        }
        y[j] += upper;
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::State;
    use crate::mesh::wedge::ElementOrder;
    use crate::model::fixture;

    /// The marker walk finds exactly the groups that share an element, for the tied (intact) and the opened
    /// (incised) unknowns alike.
    #[test]
    fn group_adjacency_is_the_element_sharing_relation() {
        let (mesh, problem) = fixture::rk4_preview(ElementOrder::Linear);
        for state in [State::Intact, State::Incised] {
            let dofs = DofMap::new(&mesh, &problem.support, state);
            let mut expected: Vec<Vec<usize>> = vec![Vec::new(); dofs.group_size.len()];
            for e in 0..mesh.element_count() {
                let groups: Vec<usize> = mesh.element(e).iter().filter_map(|&v| dofs.node_group[v]).collect();
                for &a in &groups {
                    expected[a].extend(groups.iter().copied().filter(|&b| b != a));
                }
            }
            for list in expected.iter_mut() {
                list.sort_unstable();
                list.dedup();
            }
            assert_eq!(group_adjacency(&mesh, &dofs), expected, "{state:?}");
        }
    }
}
