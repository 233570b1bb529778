//! The stiffness matrix (lower triangle, compressed sparse columns) and the pressure load.
//!
//! The pattern is built once per (mesh, unknowns) from group adjacency: a node's three unknowns or a hinge
//! column's rotation form a group, so each element scatters whole blocks found by one binary search.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering as AtomicOrdering};

use rayon::prelude::*;

use super::FemError;
use super::dofs::DofMap;
use super::element::{LINEAR_STRESS_OPERATOR, linear_stiffness_and_stress_into, stiffness_into};
use crate::mesh::wedge::{ElementOrder, FACE_BOTTOM, shape};
use crate::mesh::{FaceRef, Mesh};

/// Sparsity of the lower triangle of the stiffness matrix (what faer's supernodal factorisation reads).
#[derive(Debug, Clone)]
pub struct Pattern {
    pub n: usize,
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
    /// For each group: its higher-numbered neighbour groups (sorted).
    neighbours: Vec<Vec<usize>>,
    /// For each group: prefix sums of the neighbour group sizes (same length as `neighbours`).
    prefix: Vec<Vec<usize>>,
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
    fn block_base(&self, h: usize, g: usize) -> Option<usize> {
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
                            if let Some(h) = dofs.node_group[w] {
                                if marker[h] != g {
                                    marker[h] = g;
                                    out.push(h);
                                }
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

/// Numeric values of the stiffness matrix on `pattern`, elements assembled in parallel.
pub fn assemble(mesh: &Mesh, dofs: &DofMap, pattern: &Pattern, d: &[[f64; 6]; 6]) -> Result<Vec<f64>, FemError> {
    let mut values = assemble_many(mesh, &[(dofs, pattern)], d, None, None)?;
    values.pop().ok_or_else(|| FemError::Invalid("assembly lost the model".into()))
}

/// Elements integrated per batch: enough to keep both cores busy, small enough to stay in cache.
const BATCH: usize = 128;

/// Every element's stiffness matrix of one mesh and material (dense, row-major), integrated once in
/// parallel, for models of that mesh that are assembled apart: the intact and incised preview models run
/// side by side from ordering to solution, and each integrated every element again (a fifth of the
/// preview's CPU time went to the linear wedge's kernel, twice over).
///
/// For linear wedges it also keeps each element's centroid stress as a map of its nodal displacements
/// (`element::linear_stiffness_and_stress_into`): recovering the stress of a solution by integrating every
/// element again took as long as a third of the preview's assembly.
pub struct ElementMatrices {
    values: Vec<f64>,
    /// Linear wedges: 6 x 18 per element (empty for other orders).
    stress: Vec<f64>,
    /// Each element's node coordinates, bit for bit (3 per node), so a later store can take over the
    /// matrices of elements that did not move (`new_reusing`).
    keys: Vec<u64>,
    order: ElementOrder,
    d: [[f64; 6]; 6],
    reused: usize,
    /// The matrices and stress maps of the store before this one (`recycle`), overwritten by the next
    /// store instead of fresh memory: on the preview mesh those are 28 MB, whose zeroing and first-touch
    /// page faults took 3-11 ms of each drag step, on one core.
    spare: (Vec<f64>, Vec<f64>),
}

/// Hashes element keys (coordinate bits) by multiply-and-rotate: they are not chosen by an adversary, and
/// SipHash over 144 bytes a key would cost a tenth of integrating the element.
#[derive(Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        self.0
    }

    fn write(&mut self, bytes: &[u8]) {
        let mut chunks = bytes.chunks_exact(8);
        for c in &mut chunks {
            let mut word = [0u8; 8];
            word.copy_from_slice(c);
            self.write_u64(u64::from_le_bytes(word));
        }
        for &b in chunks.remainder() {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

impl ElementMatrices {
    /// Bytes that `new` would hold for `mesh`.
    pub fn bytes(mesh: &Mesh) -> usize {
        let npe = mesh.order.nodes_per_element();
        let ndof = 3 * npe;
        let stress = if mesh.order == ElementOrder::Linear { LINEAR_STRESS_OPERATOR } else { 0 };
        mesh.element_count() * (ndof * ndof + stress + ndof) * std::mem::size_of::<f64>()
    }

    pub fn new(mesh: &Mesh, d: &[[f64; 6]; 6]) -> Self {
        Self::new_reusing(mesh, d, None)
    }

    /// Keep the buffers of `older` (a store this one replaces) for the next `new_reusing` to overwrite.
    pub fn recycle(&mut self, older: ElementMatrices) {
        self.spare = (older.values, older.stress);
    }

    /// As `new`, copying from `previous` (a store of an earlier mesh, such as the last preview of a drag)
    /// the matrices of every element whose nodes sit at exactly the same coordinates, in the same order,
    /// with the same material: the matrices are a function of those alone, so the copy is what integrating
    /// would give, bit for bit. Moving one cut leaves most of the preview mesh where it was (62-69 % of
    /// the elements when a radial cut's end moves by 0.05-0.55 mm).
    ///
    /// The buffers `previous` was given by `recycle` are taken over and overwritten: every element's matrix
    /// (and stress map) is written whole, copied or integrated.
    pub fn new_reusing(mesh: &Mesh, d: &[[f64; 6]; 6], mut previous: Option<&mut ElementMatrices>) -> Self {
        let (spare_values, spare_stress) =
            previous.as_deref_mut().map(|p| std::mem::take(&mut p.spare)).unwrap_or_default();
        let previous = previous.map(|p| &*p);
        let ne = mesh.element_count();
        let ndof = 3 * mesh.order.nodes_per_element();
        let linear = mesh.order == ElementOrder::Linear;
        let op = if linear { LINEAR_STRESS_OPERATOR } else { 0 };
        let mut keys = vec![0u64; ne * ndof];
        keys.par_chunks_mut(ndof).enumerate().for_each(|(e, key)| {
            let (coords, n) = mesh.element_coords(e);
            for (k, v) in key.iter_mut().zip(coords[..n].iter().flatten()) {
                *k = v.to_bits();
            }
        });
        // A store of another order or material, or one without the stress maps this one needs, gives
        // nothing.
        let previous =
            previous.filter(|p| p.order == mesh.order && p.d == *d && p.stress.len() * ndof == p.keys.len() * op);
        let index: HashMap<&[u64], usize, BuildHasherDefault<KeyHasher>> = previous
            .map(|p| p.keys.chunks_exact(ndof).enumerate().map(|(j, key)| (key, j)).collect())
            .unwrap_or_default();
        let reused = AtomicUsize::new(0);
        let element = |e: usize, key: &[u64], ke: &mut [f64], se: &mut [f64]| -> bool {
            if let (Some(p), Some(&j)) = (previous, index.get(key)) {
                ke.copy_from_slice(&p.values[j * ndof * ndof..(j + 1) * ndof * ndof]);
                se.copy_from_slice(&p.stress[j * op..(j + 1) * op]);
                reused.fetch_add(1, AtomicOrdering::Relaxed);
                return true;
            }
            let (coords, n) = mesh.element_coords(e);
            if linear {
                linear_stiffness_and_stress_into(&coords[..n], d, ke, se)
            } else {
                stiffness_into(mesh.order, &coords[..n], d, ke);
                true
            }
        };
        let mut values = overwritable(spare_values, ne * ndof * ndof);
        if linear {
            let mut stress = overwritable(spare_stress, ne * op);
            let all = values
                .par_chunks_mut(ndof * ndof)
                .zip(stress.par_chunks_mut(op))
                .zip(keys.par_chunks(ndof))
                .enumerate()
                .map(|(e, ((ke, se), key))| element(e, key, ke, se))
                .all(|written| written);
            if all {
                let reused = reused.into_inner();
                return Self { values, stress, keys, order: mesh.order, d: *d, reused, spare: Default::default() };
            }
            // Not all 6-node wedges (never, for a linear mesh): no stress maps, every element integrated.
            values.par_chunks_mut(ndof * ndof).enumerate().for_each(|(e, ke)| {
                let (coords, n) = mesh.element_coords(e);
                stiffness_into(mesh.order, &coords[..n], d, ke);
            });
            let (order, spare) = (mesh.order, Default::default());
            return Self { values, stress: Vec::new(), keys: Vec::new(), order, d: *d, reused: 0, spare };
        }
        values.par_chunks_mut(ndof * ndof).zip(keys.par_chunks(ndof)).enumerate().for_each(|(e, (ke, key))| {
            element(e, key, ke, &mut []);
        });
        let reused = reused.into_inner();
        Self { values, stress: Vec::new(), keys, order: mesh.order, d: *d, reused, spare: Default::default() }
    }

    /// How many elements `new_reusing` copied from the earlier store.
    pub fn reused(&self) -> usize {
        self.reused
    }

    /// Each element's centroid stress map (6 x 18, row-major, Voigt rows as `element::stress_at`), if this
    /// store holds them for a mesh of `elements` elements and material `d`.
    pub fn stress_maps(&self, elements: usize, d: &[[f64; 6]; 6]) -> Option<&[f64]> {
        (self.stress.len() == elements * LINEAR_STRESS_OPERATOR && self.d == *d).then_some(&self.stress[..])
    }
}

/// The stiffness values of several models of one mesh (the intact and the incised cornea: same elements,
/// different unknowns). Each element matrix is integrated once, in parallel batches, and then scattered into
/// every system, each system by one thread, so no thread needs a private copy of a whole matrix; with
/// `integrated` (made for this mesh and `d`) the element matrices are read from there instead.
/// `cancel` is checked between batches (the preview's assembly takes ~20 ms, too long to ignore a cancel).
pub fn assemble_many(
    mesh: &Mesh,
    systems: &[(&DofMap, &Pattern)],
    d: &[[f64; 6]; 6],
    integrated: Option<&ElementMatrices>,
    cancel: Option<&AtomicBool>,
) -> Result<Vec<Vec<f64>>, FemError> {
    let ne = mesh.element_count();
    let npe = mesh.order.nodes_per_element();
    let ndof = 3 * npe;
    if let Some(m) = integrated
        && (m.values.len() != ne * ndof * ndof || m.d != *d)
    {
        return Err(FemError::Invalid("element matrices integrated for another mesh or material".into()));
    }
    let mut values: Vec<Vec<f64>> = systems.iter().map(|(_, p)| written_zeros(p.nnz())).collect();
    let mut buffer = if integrated.is_some() { Vec::new() } else { vec![0.0; BATCH * ndof * ndof] };
    for first in (0..ne).step_by(BATCH) {
        super::solver::check(cancel)?;
        let last = (first + BATCH).min(ne);
        let batch: &[f64] = match integrated {
            Some(m) => &m.values[first * ndof * ndof..last * ndof * ndof],
            None => {
                buffer[..(last - first) * ndof * ndof].par_chunks_mut(ndof * ndof).enumerate().for_each(|(i, ke)| {
                    let (coords, n) = mesh.element_coords(first + i);
                    stiffness_into(mesh.order, &coords[..n], d, ke);
                });
                &buffer
            }
        };
        values.par_iter_mut().zip(systems.par_iter()).for_each(|(values, &(dofs, pattern))| {
            for e in first..last {
                let ke = &batch[(e - first) * ndof * ndof..(e - first + 1) * ndof * ndof];
                scatter(mesh.element(e), ke, dofs, pattern, values);
            }
        });
    }
    Ok(values)
}

/// `n` values for a store to overwrite: `spare` cut or grown to length `n` where it has the room (its old
/// values stand until overwritten), fresh zeros otherwise. A fresh buffer has room for a quarter more: a
/// cut dragged longer adds elements at every step, and a buffer sized exactly would be too small for the
/// next step each time (a serial 28 MB memset on the preview mesh instead of a reuse). The room is never
/// touched until used, so it costs address space, not memory.
fn overwritable(mut spare: Vec<f64>, n: usize) -> Vec<f64> {
    if spare.capacity() < n {
        let mut fresh = Vec::with_capacity(n + n / 4);
        fresh.resize(n, 0.0);
        return fresh;
    }
    spare.resize(n, 0.0);
    spare
}

/// A vector of zeros that are really written. `vec![0.0; n]` maps the kernel's shared zero page, so the
/// first `+=` on each page is a copy-on-write fault that flushes the TLB of every core running this
/// process; on two cores that cost a fifth of the preview's assembly.
pub(crate) fn written_zeros(n: usize) -> Vec<f64> {
    let mut v = Vec::with_capacity(n);
    v.resize(n, 0.0);
    v
}

/// Add one element matrix (dense, row-major, 3 unknowns per node) into the lower triangle `values`.
fn scatter(el: &[usize], ke: &[f64], dofs: &DofMap, pattern: &Pattern, values: &mut [f64]) {
    let npe = el.len();
    let ndof = 3 * npe;
    for a in 0..npe {
        let Some(ga) = dofs.node_group[el[a]] else { continue };
        let la = dofs.node_lever[el[a]];
        for b in 0..npe {
            let Some(gb) = dofs.node_group[el[b]] else { continue };
            if ga < gb {
                continue;
            }
            let lb = dofs.node_lever[el[b]];
            let block = |i: usize, j: usize| ke[(3 * a + i) * ndof + 3 * b + j];
            // One search per block; then (row unknown i of ga, column unknown j of gb) sits at `at(i, j)`.
            let base = if ga == gb {
                None
            } else {
                match pattern.block_base(ga, gb) {
                    Some(base) => Some(base),
                    None => continue,
                }
            };
            let (col0, size) = (dofs.group_offset[gb], dofs.group_size[gb]);
            let at = |i: usize, j: usize| {
                let start = pattern.col_ptr[col0 + j];
                match base {
                    None => start + i - j,
                    Some(base) => start + (size - j) + base + i,
                }
            };
            match (la, lb) {
                (None, None) => {
                    for j in 0..3 {
                        let imin = if base.is_none() { j } else { 0 };
                        for i in imin..3 {
                            values[at(i, j)] += block(i, j);
                        }
                    }
                }
                (None, Some(lb)) => {
                    for i in 0..3 {
                        values[at(i, 0)] += (0..3).map(|j| block(i, j) * lb[j]).sum::<f64>();
                    }
                }
                (Some(la), None) => {
                    for j in 0..3 {
                        values[at(0, j)] += (0..3).map(|i| la[i] * block(i, j)).sum::<f64>();
                    }
                }
                (Some(la), Some(lb)) => {
                    let v: f64 = (0..3).map(|i| (0..3).map(|j| la[i] * block(i, j) * lb[j]).sum::<f64>()).sum();
                    values[at(0, 0)] += v;
                }
            }
        }
    }
}

/// Consistent nodal forces of a pressure `p_mpa` on the posterior faces, pushing into the cornea.
pub fn pressure_forces(mesh: &Mesh, faces: &[FaceRef], p_mpa: f64) -> Vec<[f64; 3]> {
    let mut f = vec![[0.0; 3]; mesh.nodes.len()];
    // Triangle rule on the face (xi, eta) at zeta = -1 (the bottom face).
    let rule: Vec<([f64; 2], f64)> = match mesh.order {
        ElementOrder::Linear => vec![
            ([1.0 / 6.0, 1.0 / 6.0], 1.0 / 6.0),
            ([2.0 / 3.0, 1.0 / 6.0], 1.0 / 6.0),
            ([1.0 / 6.0, 2.0 / 3.0], 1.0 / 6.0),
        ],
        ElementOrder::Quadratic => {
            let (a, wa) = (0.445_948_490_915_965, 0.223_381_589_678_011 / 2.0);
            let (b, wb) = (0.091_576_213_509_771, 0.109_951_743_655_322 / 2.0);
            vec![
                ([a, a], wa),
                ([1.0 - 2.0 * a, a], wa),
                ([a, 1.0 - 2.0 * a], wa),
                ([b, b], wb),
                ([1.0 - 2.0 * b, b], wb),
                ([b, 1.0 - 2.0 * b], wb),
            ]
        }
    };
    for face in faces {
        debug_assert_eq!(face.face, FACE_BOTTOM);
        let el = mesh.element(face.element);
        for &(pt, w) in &rule {
            let (n, dn) = shape(mesh.order, [pt[0], pt[1], -1.0]);
            let (mut dxi, mut deta) = ([0.0; 3], [0.0; 3]);
            for (k, &v) in el.iter().enumerate() {
                for c in 0..3 {
                    dxi[c] += dn[k][0] * mesh.nodes[v][c];
                    deta[c] += dn[k][1] * mesh.nodes[v][c];
                }
            }
            // x_xi x x_eta points into the element (towards the top face): the direction pressure pushes.
            let area = [
                dxi[1] * deta[2] - dxi[2] * deta[1],
                dxi[2] * deta[0] - dxi[0] * deta[2],
                dxi[0] * deta[1] - dxi[1] * deta[0],
            ];
            for (k, &v) in el.iter().enumerate() {
                if n[k].abs() < 1e-15 {
                    continue;
                }
                for c in 0..3 {
                    f[v][c] += p_mpa * n[k] * area[c] * w;
                }
            }
        }
    }
    f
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
    use crate::cornea::Eye;
    use crate::fem::State;
    use crate::mesh::{MeshOptions, Resolution, build};
    use crate::plan::Preset;

    /// The marker walk finds exactly the groups that share an element, for the tied (intact) and the opened
    /// (incised) unknowns alike.
    #[test]
    fn group_adjacency_is_the_element_sharing_relation() {
        let eye = Eye::default_eye();
        let mesh = build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear))
            .expect("mesh");
        for state in [State::Intact, State::Incised] {
            let dofs = DofMap::new(&mesh, &eye, state);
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

    /// A set cancel flag stops the analysis and the assembly with `Cancelled`; a clear one changes nothing.
    /// Element matrices integrated once give both models exactly what their own integration gives, and
    /// matrices made for another material are refused.
    #[test]
    fn shared_element_matrices_assemble_the_same_values() {
        let eye = Eye::default_eye();
        let mesh = build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear))
            .expect("mesh");
        let d = crate::fem::material::isotropic_d(3.0, 0.45);
        let integrated = ElementMatrices::new(&mesh, &d);
        let held = integrated.values.len() + integrated.stress.len() + integrated.keys.len();
        assert_eq!(held * 8, ElementMatrices::bytes(&mesh));
        for state in [State::Intact, State::Incised] {
            let mut dofs = DofMap::new(&mesh, &eye, state);
            let (system, _) = crate::fem::analyse(&mesh, &mut dofs, crate::fem::Ordering::Amd, None).expect("analysis");
            let pair = [(&dofs, &system.pattern)];
            let shared = assemble_many(&mesh, &pair, &d, Some(&integrated), None).expect("assembled");
            assert_eq!(shared, vec![assemble(&mesh, &dofs, &system.pattern, &d).expect("assembled")], "{state:?}");
            let other = crate::fem::material::isotropic_d(2.0, 0.45);
            let err = assemble_many(&mesh, &pair, &other, Some(&integrated), None).expect_err("other material");
            assert!(matches!(err, FemError::Invalid(_)), "{err:?}");
        }
        // Their stress maps give the stresses that recovering each element from its kinematics gives.
        let solution = crate::fem::inflate(&mesh, &eye, State::Incised, crate::fem::Ordering::Amd).expect("solved");
        let u = &solution.displacements;
        let direct = crate::fem::max_principal_stress(&mesh, &eye, u, None).expect("stress");
        let mapped = crate::fem::max_principal_stress(&mesh, &eye, u, Some(&integrated)).expect("stress");
        let scale = direct.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(scale > 0.0 && direct.len() == mesh.element_count());
        for (e, (a, b)) in direct.iter().zip(&mapped).enumerate() {
            assert!((a - b).abs() <= 1e-12 * scale, "element {e}: {b} from the map, {a} recovered");
        }
        assert!(integrated.stress_maps(mesh.element_count(), &crate::fem::material::isotropic_d(2.0, 0.45)).is_none());
        assert!(integrated.stress_maps(mesh.element_count() + 1, &d).is_none());
    }

    /// A store that takes over an earlier mesh's matrices equals one integrated from scratch, bit for bit,
    /// and really takes most of them over when one cut's end moves; a store for another material gives
    /// nothing.
    #[test]
    fn reused_element_matrices_are_those_integrated_afresh() {
        use crate::plan::{Depth, Incision};
        let eye = Eye::default_eye();
        let mesh_for = |outer: f64| {
            let mut plan = Preset::Rk4.plan();
            plan.incisions.push(Incision::Radial {
                count: 1,
                optical_zone_mm: 3.0,
                outer_diameter_mm: Some(outer),
                length_mm: None,
                axis_deg: 30.0,
                depth: Depth::fraction(0.9),
            });
            build(&eye, &plan, &MeshOptions::new(Resolution::Preview, ElementOrder::Linear)).expect("mesh")
        };
        let (before, after) = (mesh_for(6.0), mesh_for(6.3));
        let d = crate::fem::material::isotropic_d(3.0, 0.45);
        let mut earlier = ElementMatrices::new(&before, &d);
        assert_eq!(earlier.reused(), 0);
        let mut reused = ElementMatrices::new_reusing(&after, &d, Some(&mut earlier));
        let fresh = ElementMatrices::new(&after, &d);
        assert!(reused.values == fresh.values && reused.stress == fresh.stress && reused.keys == fresh.keys);
        assert!(!fresh.stress.is_empty());
        let n = after.element_count();
        assert!(2 * reused.reused() > n && reused.reused() < n, "{} of {n} elements reused", reused.reused());
        let other = crate::fem::material::isotropic_d(2.0, 0.45);
        assert_eq!(ElementMatrices::new_reusing(&after, &other, Some(&mut earlier)).reused(), 0);

        // Buffers recycled from a replaced store are overwritten whole: filled with NaN, taken over by
        // the next store (the same memory), they leave nothing of theirs in it.
        let mut junk = ElementMatrices::new(&after, &d);
        junk.values.fill(f64::NAN);
        junk.stress.fill(f64::NAN);
        let at = (junk.values.as_ptr(), junk.stress.as_ptr());
        reused.recycle(junk);
        let next = ElementMatrices::new_reusing(&before, &d, Some(&mut reused));
        assert_eq!((next.values.as_ptr(), next.stress.as_ptr()), at, "the recycled buffers were not taken over");
        let fresh = ElementMatrices::new(&before, &d);
        assert!(next.reused() > 0 && next.values == fresh.values && next.stress == fresh.stress);
        assert!(reused.spare.0.is_empty(), "a recycled buffer is handed on once");

        // A cut dragged longer adds elements at each step: the buffers of the shorter cut's store still
        // take the longer cut's matrices (the memory of an exactly sized buffer could not).
        assert!(after.element_count() > before.element_count());
        let mut shorter = ElementMatrices::new(&before, &d);
        shorter.values.fill(f64::NAN);
        shorter.stress.fill(f64::NAN);
        let at = (shorter.values.as_ptr(), shorter.stress.as_ptr());
        let mut replacing = ElementMatrices::new(&before, &d);
        replacing.recycle(shorter);
        let longer = ElementMatrices::new_reusing(&after, &d, Some(&mut replacing));
        assert_eq!((longer.values.as_ptr(), longer.stress.as_ptr()), at, "a longer cut's store allocated afresh");
        let fresh = ElementMatrices::new(&after, &d);
        assert!(longer.values == fresh.values && longer.stress == fresh.stress);
    }

    #[test]
    fn analysis_and_assembly_stop_when_cancelled() {
        use std::sync::atomic::Ordering as AtomicOrdering;
        let eye = Eye::default_eye();
        let mesh = build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Linear))
            .expect("mesh");
        let d = crate::fem::material::isotropic_d(3.0, 0.45);
        let cancel = AtomicBool::new(true);
        let mut dofs = DofMap::new(&mesh, &eye, State::Incised);
        let err = crate::fem::analyse(&mesh, &mut dofs, crate::fem::Ordering::Amd, Some(&cancel)).err();
        assert_eq!(err, Some(FemError::Cancelled));
        let mut dofs = DofMap::new(&mesh, &eye, State::Incised);
        let (system, _) = crate::fem::analyse(&mesh, &mut dofs, crate::fem::Ordering::Amd, None).expect("analysis");
        let err = assemble_many(&mesh, &[(&dofs, &system.pattern)], &d, None, Some(&cancel)).err();
        assert_eq!(err, Some(FemError::Cancelled));
        cancel.store(false, AtomicOrdering::Relaxed);
        let values = assemble_many(&mesh, &[(&dofs, &system.pattern)], &d, None, Some(&cancel)).expect("assembled");
        assert_eq!(values, vec![assemble(&mesh, &dofs, &system.pattern, &d).expect("assembled")]);
        assert!(values[0].iter().any(|&v| v != 0.0));
    }
}
