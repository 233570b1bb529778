//! Opening the cuts by node duplication (one rule, no special cases): for every node on a cut face, the
//! elements around it are grouped into components that stay connected through faces containing the node
//! that are not cut faces; each component gets its own copy of the node. Tips and the bottom edge of a cut
//! stay shared by themselves, and crossings need no extra code.

use std::collections::{HashMap, HashSet};

use super::wedge::{face_corners, faces};
use super::{FaceRef, Mesh};

/// A face's corner nodes, sorted; triangles end with usize::MAX. A fixed array, so building the face map
/// allocates nothing per face.
type FaceKey = [usize; 4];

fn face_key(mesh: &Mesh, f: FaceRef) -> FaceKey {
    let el = mesh.element(f.element);
    key_of(faces(mesh.order)[f.face][..face_corners(f.face)].iter().map(|&k| el[k]))
}

fn key_of(corners: impl Iterator<Item = usize>) -> FaceKey {
    let mut k = [usize::MAX; 4];
    for (slot, v) in k.iter_mut().zip(corners) {
        *slot = v;
    }
    k.sort_unstable();
    k
}

fn face_map(mesh: &Mesh) -> HashMap<FaceKey, Vec<FaceRef>> {
    face_map_where(mesh, 0..mesh.element_count(), |_| true)
}

/// The faces of `elements` (in increasing order) that have a corner passing `keep`, by key.
fn face_map_where(
    mesh: &Mesh,
    elements: impl Iterator<Item = usize>,
    keep: impl Fn(usize) -> bool,
) -> HashMap<FaceKey, Vec<FaceRef>> {
    let mut map: HashMap<FaceKey, Vec<FaceRef>> = HashMap::new();
    let local = faces(mesh.order);
    for element in elements {
        let el = mesh.element(element);
        for (face, nodes) in local.iter().enumerate() {
            let corners = &nodes[..face_corners(face)];
            if !corners.iter().any(|&k| keep(el[k])) {
                continue;
            }
            map.entry(key_of(corners.iter().map(|&k| el[k]))).or_default().push(FaceRef { element, face });
        }
    }
    map
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

/// Duplicate nodes along the cut faces; returns how many nodes were added. Afterwards `mesh.cut_faces`
/// lists the cut walls of both sides.
pub(super) fn open_cuts(mesh: &mut Mesh) -> usize {
    if mesh.cut_faces.is_empty() {
        return 0;
    }
    let cut_keys: HashSet<FaceKey> = mesh.cut_faces.iter().map(|&f| face_key(mesh, f)).collect();
    let mut on_cut: Vec<usize> = mesh.cut_faces.iter().flat_map(|&f| mesh.face_nodes(f)).collect();
    on_cut.sort_unstable();
    on_cut.dedup();
    let mut is_on_cut = vec![false; mesh.nodes.len()];
    for &n in &on_cut {
        is_on_cut[n] = true;
    }
    let npe = mesh.order.nodes_per_element();
    let mut elements_of: HashMap<usize, Vec<usize>> = HashMap::new();
    let mut touching = Vec::new();
    for e in 0..mesh.element_count() {
        let mut touches = false;
        for &n in mesh.element(e) {
            if is_on_cut[n] {
                elements_of.entry(n).or_default().push(e);
                touches = true;
            }
        }
        if touches {
            touching.push(e);
        }
    }
    // Only faces touching a cut node are ever looked up (the faces around a cut node, and each cut face's
    // partner): a map of those alone, from the elements touching a cut node, is a small fraction of all
    // faces.
    let faces_of = face_map_where(mesh, touching.into_iter(), |v| is_on_cut[v]);
    let local_faces = faces(mesh.order);
    // (element, local node slot, new node id) replacements, applied after all components are known.
    let mut replacements: Vec<(usize, usize, usize)> = Vec::new();
    let mut added = 0;
    for &n in &on_cut {
        let around = &elements_of[&n];
        let index: HashMap<usize, usize> = around.iter().enumerate().map(|(i, &e)| (e, i)).collect();
        let mut parent: Vec<usize> = (0..around.len()).collect();
        for (i, &e) in around.iter().enumerate() {
            let el = mesh.element(e);
            for (face, local) in local_faces.iter().enumerate() {
                if !local.iter().any(|&k| el[k] == n) {
                    continue;
                }
                let key = face_key(mesh, FaceRef { element: e, face });
                if cut_keys.contains(&key) {
                    continue;
                }
                for other in &faces_of[&key] {
                    if let Some(&j) = index.get(&other.element) {
                        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                        parent[ri.max(rj)] = ri.min(rj);
                    }
                }
            }
        }
        // The component of the first element keeps the node; each other component gets a copy.
        let mut copy_of_root: HashMap<usize, usize> = HashMap::new();
        let first_root = find(&mut parent, 0);
        for (i, &e) in around.iter().enumerate() {
            let root = find(&mut parent, i);
            if root == first_root {
                continue;
            }
            let new_id = *copy_of_root.entry(root).or_insert_with(|| {
                let id = mesh.nodes.len() + added;
                added += 1;
                id
            });
            let slot = mesh.element(e).iter().position(|&m| m == n).unwrap_or(0);
            replacements.push((e, slot, new_id));
        }
    }
    // Create the copies in id order, then rewire the elements.
    let mut new_nodes: Vec<(usize, usize)> =
        replacements.iter().map(|&(e, slot, id)| (id, mesh.elements[e * npe + slot])).collect();
    new_nodes.sort_unstable();
    new_nodes.dedup();
    for (id, original) in new_nodes {
        debug_assert_eq!(id, mesh.nodes.len());
        mesh.nodes.push(mesh.nodes[original]);
        let mut info = mesh.node_info[original];
        info.original = original;
        mesh.node_info.push(info);
    }
    for (e, slot, id) in replacements {
        mesh.elements[e * npe + slot] = id;
    }
    // Each cut face of the uncut mesh now is two boundary faces (one per side).
    let mut all: Vec<FaceRef> = mesh.cut_faces.clone();
    for &f in &mesh.cut_faces {
        // The partner is the other element's face over the same planar edge and layer.
        for other in &faces_of[&face_key_original(mesh, f)] {
            if other.element != f.element {
                all.push(*other);
            }
        }
    }
    all.sort();
    all.dedup();
    mesh.cut_faces = all;
    added
}

/// Face key in terms of original (pre-duplication) node ids.
fn face_key_original(mesh: &Mesh, f: FaceRef) -> FaceKey {
    key_of(mesh.face_nodes(f)[..face_corners(f.face)].iter().map(|&n| mesh.node_info[n].original))
}

/// Faces that belong to exactly one element.
pub(super) fn boundary_faces(mesh: &Mesh) -> Vec<FaceRef> {
    let mut out: Vec<FaceRef> = face_map(mesh).into_values().filter(|v| v.len() == 1).map(|v| v[0]).collect();
    out.sort();
    out
}
