//! From mesh nodes to the unknowns of the linear system: free nodes (3 unknowns), clamped limbal nodes (none),
//! the scleral shell's far edge (one unknown per node, sliding along the wall's normal), and
//! the hinge: each limbal column (the limbal nodes over one in-plane point) stays straight and rotates
//! rigidly about the tangent of the mid-thickness ring, one rotation unknown per column. For the intact
//! cornea, the copies made when the cuts were opened are tied back to their originals.

use super::problem::Support;
use crate::mesh::Mesh;

/// Which model of the same mesh is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum State {
    /// Cuts closed: duplicated nodes tied to their originals.
    Intact,
    /// Cuts open.
    Incised,
}

/// A limbal column of the hinge.
#[derive(Debug, Clone, PartialEq)]
pub struct HingeColumn {
    /// Mid-thickness point of the column (on the hinge ring).
    pub pivot: [f64; 3],
    /// Unit tangent of the ring there: the rotation axis.
    pub axis: [f64; 3],
    /// Nodes with their lever vectors: displacement = theta * lever.
    pub nodes: Vec<(usize, [f64; 3])>,
}

/// Unknowns grouped per node (3) or per hinge column (1).
#[derive(Debug, Clone)]
pub struct DofMap {
    /// Group of each mesh node (None: clamped).
    pub node_group: Vec<Option<usize>>,
    /// For nodes in a hinge group: displacement per unit rotation.
    pub node_lever: Vec<Option<[f64; 3]>>,
    /// First unknown of each group; a group has 3 (node) or 1 (hinge column) unknowns.
    pub group_offset: Vec<usize>,
    pub group_size: Vec<usize>,
    pub unknowns: usize,
    pub columns: Vec<HingeColumn>,
    pub state: State,
}

/// First unknown of each group.
fn offsets(group_size: &[usize]) -> Vec<usize> {
    let mut acc = 0;
    group_size
        .iter()
        .map(|&s| {
            acc += s;
            acc - s
        })
        .collect()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalise(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

impl DofMap {
    pub fn new(mesh: &Mesh, support: &Support, state: State) -> Self {
        let n = mesh.nodes.len();
        let limbal = mesh.limbal_nodes();
        let mut is_limbal = vec![false; n];
        for &v in &limbal {
            is_limbal[v] = true;
        }
        let mut node_group = vec![None; n];
        let mut node_lever = vec![None; n];
        let mut group_size = Vec::new();
        let mut columns = Vec::new();
        // Free nodes first (ties for the intact state resolved below), numbered column by column through
        // the thickness: an element's nodes then get nearby unknowns, which keeps assembly in cache (the
        // mesh numbers nodes level by level, a whole layer apart).
        let mut by_column: Vec<usize> = (0..n).collect();
        by_column.sort_by(|&a, &b| {
            let (ia, ib) = (&mesh.node_info[a], &mesh.node_info[b]);
            ia.planar_node.cmp(&ib.planar_node).then(ia.fraction.total_cmp(&ib.fraction)).then(a.cmp(&b))
        });
        for v in by_column {
            let original = mesh.node_info[v].original;
            if is_limbal[v] || (state == State::Intact && original != v) {
                continue;
            }
            node_group[v] = Some(group_size.len());
            group_size.push(3);
        }
        if state == State::Intact {
            for v in 0..n {
                let o = mesh.node_info[v].original;
                if o != v {
                    node_group[v] = node_group[o];
                }
            }
        }
        if let Support::Hinged(rim) = support {
            // Columns: limbal nodes grouped by their in-plane node.
            let mut by_column: std::collections::BTreeMap<usize, Vec<usize>> = std::collections::BTreeMap::new();
            for &v in &limbal {
                by_column.entry(mesh.node_info[v].planar_node).or_default().push(v);
            }
            for (_, nodes) in by_column {
                let p = mesh.node_info[nodes[0]].planar;
                let phi = p[1].atan2(p[0]);
                let pivot = rim.mid_thickness(phi);
                let h = 1e-4;
                let (ahead, behind) = (rim.mid_thickness(phi + h), rim.mid_thickness(phi - h));
                let axis = normalise([ahead[0] - behind[0], ahead[1] - behind[1], ahead[2] - behind[2]]);
                let group = group_size.len();
                group_size.push(1);
                let mut members = Vec::with_capacity(nodes.len());
                for v in nodes {
                    let x = mesh.nodes[v];
                    let lever = cross(axis, [x[0] - pivot[0], x[1] - pivot[1], x[2] - pivot[2]]);
                    node_group[v] = Some(group);
                    node_lever[v] = Some(lever);
                    members.push((v, lever));
                }
                columns.push(HingeColumn { pivot, axis, nodes: members });
            }
        }
        if let Support::Shell { wall, .. } = support {
            // The shell's far edge slides along the wall's normal there, for a sphere the ray from its
            // centre: exact for a pressurised sphere cut anywhere (the Lame solution), at the equator the
            // symmetry plane with no twist, and no rigid motion is left.
            for &v in &limbal {
                let t = wall.through_thickness(mesh.node_info[v].planar);
                node_group[v] = Some(group_size.len());
                node_lever[v] = Some(normalise(t));
                group_size.push(1);
            }
        }
        let group_offset = offsets(&group_size);
        let unknowns = group_size.iter().sum();
        DofMap { node_group, node_lever, group_offset, group_size, unknowns, columns, state }
    }

    /// A symmetry boundary for verification on spherical shells: each limbal node slides along the ray from
    /// `centre` through it (one unknown per node), which is exact for a cap cut from a sphere by a cone
    /// through its centre under uniform pressure (the Lame solution).
    pub fn sliding_on_rays(mesh: &Mesh, centre: [f64; 3]) -> Self {
        let n = mesh.nodes.len();
        let mut is_limbal = vec![false; n];
        for v in mesh.limbal_nodes() {
            is_limbal[v] = true;
        }
        let mut node_group = vec![None; n];
        let mut node_lever = vec![None; n];
        let mut group_size = Vec::new();
        for v in 0..n {
            if !is_limbal[v] {
                node_group[v] = Some(group_size.len());
                group_size.push(3);
            }
        }
        for v in 0..n {
            if is_limbal[v] {
                let x = mesh.nodes[v];
                node_group[v] = Some(group_size.len());
                node_lever[v] = Some(normalise([x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]]));
                group_size.push(1);
            }
        }
        let group_offset = offsets(&group_size);
        let unknowns = group_size.iter().sum();
        DofMap {
            node_group,
            node_lever,
            group_offset,
            group_size,
            unknowns,
            columns: Vec::new(),
            state: State::Incised,
        }
    }

    /// Every node free (no support): for patch tests of the assembled operator.
    pub fn unsupported(mesh: &Mesh) -> Self {
        let n = mesh.nodes.len();
        DofMap {
            node_group: (0..n).map(Some).collect(),
            node_lever: vec![None; n],
            group_offset: (0..n).map(|v| 3 * v).collect(),
            group_size: vec![3; n],
            unknowns: 3 * n,
            columns: Vec::new(),
            state: State::Incised,
        }
    }

    /// The in-plane column (`NodeInfo::planar_node`) of each group: that of its node, of the original of
    /// a tied copy, or of its hinge column.
    pub fn group_columns(&self, mesh: &Mesh) -> Vec<usize> {
        let mut column = vec![usize::MAX; self.group_size.len()];
        for (v, g) in self.node_group.iter().enumerate() {
            // A mesh without node information (none is built so) gets one column per group.
            match (*g, mesh.node_info.get(v)) {
                (Some(g), Some(info)) if column[g] == usize::MAX || info.original == v => column[g] = info.planar_node,
                (Some(g), None) => column[g] = g,
                _ => {}
            }
        }
        column
    }

    /// Renumber the groups so that group `new_to_old[k]` becomes group k; the unknowns follow the groups.
    /// Numbering the unknowns in elimination order lets the factorisation work on the matrix as assembled,
    /// with no permuted copy of it. `new_to_old` must be a permutation of the groups.
    pub fn renumber(&mut self, new_to_old: &[usize]) {
        let ng = self.group_size.len();
        debug_assert_eq!(new_to_old.len(), ng);
        let mut old_to_new = vec![0; ng];
        for (new, &old) in new_to_old.iter().enumerate() {
            old_to_new[old] = new;
        }
        for g in self.node_group.iter_mut().flatten() {
            *g = old_to_new[*g];
        }
        self.group_size = new_to_old.iter().map(|&old| self.group_size[old]).collect();
        self.group_offset = offsets(&self.group_size);
    }

    /// Renumber this map's groups as `other`'s, a map of the same mesh topology and state already in its
    /// elimination order, so that the pattern and factorisation analysed for `other` serve this one (the
    /// stress-free fixed point moves the nodes, and with them the hinge's levers, but not the groups).
    /// False, and nothing changed, where the two maps' groups do not correspond one to one.
    pub fn renumber_like(&mut self, other: &DofMap) -> bool {
        let ng = self.group_size.len();
        if other.group_size.len() != ng || other.node_group.len() != self.node_group.len() {
            return false;
        }
        let mut new_to_old = vec![usize::MAX; ng];
        for (mine, theirs) in self.node_group.iter().zip(&other.node_group) {
            match (mine, theirs) {
                (Some(m), Some(t)) if new_to_old[*t] == usize::MAX || new_to_old[*t] == *m => new_to_old[*t] = *m,
                (None, None) => {}
                _ => return false,
            }
        }
        let mut seen = vec![false; ng];
        for (&old, &size) in new_to_old.iter().zip(&other.group_size) {
            if old == usize::MAX || seen[old] || self.group_size[old] != size {
                return false;
            }
            seen[old] = true;
        }
        self.renumber(&new_to_old);
        true
    }

    /// The unknowns and coefficients a node's displacement component k depends on (none when clamped).
    pub fn dof(&self, node: usize, k: usize) -> Option<(usize, f64)> {
        let g = self.node_group[node]?;
        match self.node_lever[node] {
            Some(lever) => Some((self.group_offset[g], lever[k])),
            None => Some((self.group_offset[g] + k, 1.0)),
        }
    }

    /// Nodal displacements from the solution vector.
    pub fn expand(&self, x: &[f64]) -> Vec<[f64; 3]> {
        (0..self.node_group.len())
            .map(|v| {
                let mut u = [0.0; 3];
                for (k, uk) in u.iter_mut().enumerate() {
                    if let Some((i, c)) = self.dof(v, k) {
                        *uk = c * x[i];
                    }
                }
                u
            })
            .collect()
    }

    /// Nodal forces gathered into the unknowns (the transpose of `expand`).
    pub fn gather(&self, forces: &[[f64; 3]]) -> Vec<f64> {
        let mut r = vec![0.0; self.unknowns];
        for (v, f) in forces.iter().enumerate() {
            for (k, fk) in f.iter().enumerate() {
                if let Some((i, c)) = self.dof(v, k) {
                    r[i] += c * fk;
                }
            }
        }
        r
    }

    /// The unknowns whose expansion is nearest `displacements` in the least-squares sense: a free node's
    /// own, the mean of tied copies, a hinge column's rotation fitted to its nodes (the left inverse of
    /// `expand` on the displacements it can make). For starting Newton from a state of another model.
    pub fn restrict(&self, displacements: &[[f64; 3]]) -> Vec<f64> {
        let mut sums = vec![0.0; self.unknowns];
        let mut weights = vec![0.0; self.unknowns];
        for (v, u) in displacements.iter().enumerate().take(self.node_group.len()) {
            for (k, uk) in u.iter().enumerate() {
                if let Some((i, c)) = self.dof(v, k) {
                    sums[i] += c * uk;
                    weights[i] += c * c;
                }
            }
        }
        sums.iter().zip(&weights).map(|(s, w)| if *w > 0.0 { s / w } else { 0.0 }).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::ElementOrder;
    use crate::model::fixture;

    /// A map of the same mesh renumbered like one in elimination order takes its numbering node for node (the
    /// hinge's columns too); a map of the other state, with other groups, is refused and left alone.
    #[test]
    fn a_fresh_map_takes_an_analysed_map_s_numbering() {
        let (mesh, problem) = fixture::rk4_preview(ElementOrder::Linear);
        let mut analysed = DofMap::new(&mesh, &problem.support, State::Intact);
        let reversed: Vec<usize> = (0..analysed.group_size.len()).rev().collect();
        analysed.renumber(&reversed);
        let mut fresh = DofMap::new(&mesh, &problem.support, State::Intact);
        assert!(fresh.renumber_like(&analysed));
        assert_eq!(fresh.node_group, analysed.node_group);
        assert_eq!(fresh.group_offset, analysed.group_offset);
        let mut incised = DofMap::new(&mesh, &problem.support, State::Incised);
        let before = incised.node_group.clone();
        assert!(!incised.renumber_like(&analysed), "the opened cuts have groups of their own");
        assert_eq!(incised.node_group, before);
    }

    /// `restrict` undoes `expand` on both states (hinge columns and tied copies included), so a state carried
    /// from the intact map onto the incised one through the nodes is the same displacement field.
    #[test]
    fn restricting_an_expanded_state_gives_it_back() {
        let (mesh, problem) = fixture::rk4_preview(ElementOrder::Linear);
        for state in [State::Intact, State::Incised] {
            let dofs = DofMap::new(&mesh, &problem.support, state);
            let q: Vec<f64> = (0..dofs.unknowns).map(|i| ((i * 7919) % 1000) as f64 * 1e-3 - 0.5).collect();
            let back = dofs.restrict(&dofs.expand(&q));
            let worst = q.iter().zip(&back).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(worst < 1e-12, "{state:?}: {worst}");
        }
        let intact = DofMap::new(&mesh, &problem.support, State::Intact);
        let incised = DofMap::new(&mesh, &problem.support, State::Incised);
        let q: Vec<f64> = (0..intact.unknowns).map(|i| (i as f64 * 0.37).sin()).collect();
        let u = intact.expand(&q);
        let carried = incised.expand(&incised.restrict(&u));
        let worst =
            u.iter().zip(&carried).flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs())).fold(0.0, f64::max);
        assert!(worst < 1e-12, "intact -> incised: {worst}");
    }
}
