//! Extrusion of the planar mesh through the thickness into layered wedges.

use std::collections::HashMap;

use super::wedge::ElementOrder;
use super::{FaceRef, Mesh, MeshOptions, NodeInfo, PlanarMesh};
use crate::cornea::Eye;
use crate::plan::Cut;

/// Thinnest layer a second incision depth may add next to another's (fraction of the thickness, about
/// 5 um). Two cuts given the same depth in micrometres get fractions that differ in the fifth digit where
/// their thinnest points differ by a fraction of a micrometre; an interface for each made a layer 6 nm thick
/// (two 400 um cuts: element aspect ratio 87,000, 15 % more unknowns, and a standard solve that failed its
/// residual check). Such a depth shares the other's interface instead (`interface_depth`).
pub const MIN_LAYER_FRACTION: f64 = 0.01;

/// Layer interfaces (fractions of the thickness): `base` equal layers, with an interface placed exactly at
/// each incision depth, moving the nearest base interface there when it lies within a quarter layer; a depth
/// within `MIN_LAYER_FRACTION` of another depth's interface uses that one.
pub fn layer_fractions(base: usize, depths: &[f64]) -> Vec<f64> {
    let mut f: Vec<f64> = (0..=base).map(|k| k as f64 / base as f64).collect();
    let mut fixed = vec![true; f.len()];
    for v in fixed.iter_mut().skip(1).take(base - 1) {
        *v = false;
    }
    let mut ds: Vec<f64> = depths.to_vec();
    ds.sort_by(f64::total_cmp);
    ds.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    for d in ds {
        let served = |k: usize| (f[k] - d).abs() < if fixed[k] { MIN_LAYER_FRACTION } else { 1e-9 };
        if (1..f.len() - 1).any(served) {
            continue;
        }
        let nearest =
            (0..f.len()).filter(|&k| !fixed[k]).min_by(|&a, &b| (f[a] - d).abs().total_cmp(&(f[b] - d).abs()));
        match nearest {
            Some(k) if (f[k] - d).abs() < 0.25 / base as f64 => {
                f[k] = d;
                fixed[k] = true;
            }
            _ => {
                let k = f.partition_point(|&x| x < d);
                f.insert(k, d);
                fixed.insert(k, true);
            }
        }
    }
    f
}

/// The interface a cut of `depth` ends on: the interior interface nearest to it (exactly its depth, or
/// within `MIN_LAYER_FRACTION` of it, by `layer_fractions`).
pub fn interface_depth(fractions: &[f64], depth: f64) -> f64 {
    fractions[1..fractions.len() - 1]
        .iter()
        .copied()
        .min_by(|a, b| (a - depth).abs().total_cmp(&(b - depth).abs()))
        .unwrap_or(depth)
}

/// In-plane nodes: the triangle vertices, then (quadratic) one midpoint per edge.
struct PlanarNodes {
    positions: Vec<[f64; 2]>,
    vertex_count: usize,
    /// Midpoint node of each undirected edge.
    midpoint: HashMap<(usize, usize), usize>,
}

fn edge_key(a: usize, b: usize) -> (usize, usize) {
    if a < b { (a, b) } else { (b, a) }
}

fn planar_nodes(planar: &PlanarMesh, order: ElementOrder) -> PlanarNodes {
    let mut positions = planar.points.clone();
    let mut midpoint = HashMap::new();
    let arc_edges: HashMap<(usize, usize), f64> =
        planar.cut_edges.iter().filter_map(|c| c.arc_radius.map(|r| (edge_key(c.a, c.b), r))).collect();
    if order == ElementOrder::Quadratic {
        for t in &planar.triangles {
            for k in 0..3 {
                let key = edge_key(t[k], t[(k + 1) % 3]);
                midpoint.entry(key).or_insert_with(|| {
                    let (a, b) = (planar.points[key.0], planar.points[key.1]);
                    let mut m = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
                    // The limbus and arcuate cuts are circles: their mid-edge nodes go onto them, not the chord.
                    let on_circle =
                        |v: usize, r: f64| (planar.points[v][0].hypot(planar.points[v][1]) - r).abs() < 1e-9;
                    let circle = if planar.is_boundary_edge(key.0, key.1) {
                        Some(planar.domain.outer_mm())
                    } else if let Some(&r) = planar.ring_edges.get(&key) {
                        Some(r)
                    } else {
                        arc_edges.get(&key).copied().filter(|&r| on_circle(key.0, r) && on_circle(key.1, r))
                    };
                    if let Some(radius) = circle {
                        let r = m[0].hypot(m[1]);
                        m = [m[0] * radius / r, m[1] * radius / r];
                    }
                    positions.push(m);
                    positions.len() - 1
                });
            }
        }
    }
    PlanarNodes { positions, vertex_count: planar.points.len(), midpoint }
}

pub(super) fn extrude(eye: &Eye, planar: PlanarMesh, mut cuts: Vec<Cut>, options: &MeshOptions) -> Mesh {
    let order = options.order;
    let depths: Vec<f64> = cuts.iter().map(|c| c.depth_fraction).collect();
    let fractions = layer_fractions(options.base_layers, &depths);
    // The mesh's cuts end on their interfaces (at most 1 % of the thickness from the plan's depth).
    for cut in cuts.iter_mut() {
        cut.depth_fraction = interface_depth(&fractions, cut.depth_fraction);
    }
    let layers = fractions.len() - 1;
    let pn = planar_nodes(&planar, order);
    // Anterior point, inward thickness vector (t * n) for each planar node.
    let wall = eye.wall();
    let columns: Vec<([f64; 3], [f64; 3])> = pn.positions.iter().map(|&p| wall.column(p)).collect();
    // Levels: linear, the layer interfaces; quadratic, interfaces and layer middles (vertices only there).
    let level_fraction = |level: usize| match order {
        ElementOrder::Linear => fractions[level],
        ElementOrder::Quadratic if level.is_multiple_of(2) => fractions[level / 2],
        ElementOrder::Quadratic => 0.5 * (fractions[level / 2] + fractions[level / 2 + 1]),
    };
    let n_levels = match order {
        ElementOrder::Linear => layers + 1,
        ElementOrder::Quadratic => 2 * layers + 1,
    };
    let mut nodes = Vec::new();
    let mut node_info = Vec::new();
    // Nodes level by level; level_start[level] + p is planar node p's node on that level.
    let mut level_start = Vec::with_capacity(n_levels);
    for level in 0..n_levels {
        let f = level_fraction(level);
        let count =
            if order == ElementOrder::Quadratic && level % 2 == 1 { pn.vertex_count } else { pn.positions.len() };
        level_start.push(nodes.len());
        for p in 0..count {
            let (a, t) = columns[p];
            node_info.push(NodeInfo { planar: pn.positions[p], fraction: f, original: nodes.len(), planar_node: p });
            nodes.push([a[0] + f * t[0], a[1] + f * t[1], a[2] + f * t[2]]);
        }
    }
    let id = |p: usize, level: usize| level_start[level] + p;
    let npe = order.nodes_per_element();
    let mut elements = Vec::with_capacity(planar.triangles.len() * layers * npe);
    let mut element_layer = Vec::new();
    let mut element_triangle = Vec::new();
    let mut element_region = Vec::new();
    for (ti, t) in planar.triangles.iter().enumerate() {
        for k in 0..layers {
            match order {
                ElementOrder::Linear => {
                    for &v in t {
                        elements.push(id(v, k + 1));
                    }
                    for &v in t {
                        elements.push(id(v, k));
                    }
                }
                ElementOrder::Quadratic => {
                    let (top, mid, bottom) = (2 * k, 2 * k + 1, 2 * k + 2);
                    let m = |i: usize, j: usize| pn.midpoint[&edge_key(t[i], t[j])];
                    for &v in t {
                        elements.push(id(v, bottom));
                    }
                    for &v in t {
                        elements.push(id(v, top));
                    }
                    for lev in [bottom, top] {
                        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                            elements.push(id(m(i, j), lev));
                        }
                    }
                    for &v in t {
                        elements.push(id(v, mid));
                    }
                }
            }
            element_layer.push(k);
            element_triangle.push(ti);
            element_region.push(planar.triangle_region[ti]);
        }
    }
    // Cut faces: side faces standing on a cut edge, in layers above the cut's depth.
    let mut edge_triangles: HashMap<(usize, usize), Vec<(usize, usize)>> = HashMap::new();
    for (ti, t) in planar.triangles.iter().enumerate() {
        for k in 0..3 {
            edge_triangles.entry(edge_key(t[k], t[(k + 1) % 3])).or_default().push((ti, k));
        }
    }
    let mut cut_faces = Vec::new();
    for ce in &planar.cut_edges {
        let depth = cuts[ce.cut].depth_fraction;
        for &(ti, side) in edge_triangles.get(&edge_key(ce.a, ce.b)).map(Vec::as_slice).unwrap_or(&[]) {
            for k in 0..layers {
                if fractions[k + 1] <= depth + 1e-9 {
                    cut_faces.push(FaceRef { element: ti * layers + k, face: 2 + side });
                }
            }
        }
    }
    cut_faces.sort();
    cut_faces.dedup();
    Mesh {
        order,
        nodes,
        node_info,
        elements,
        element_layer,
        element_triangle,
        element_region,
        layer_fractions: fractions,
        planar,
        cuts,
        cut_faces,
        duplicated_nodes: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::layer_fractions;

    #[test]
    fn depths_become_interfaces() {
        let f = layer_fractions(5, &[0.9]);
        assert_eq!(f.len(), 7);
        assert!(f.contains(&0.9));
        let f = layer_fractions(5, &[0.62]);
        assert_eq!(f, vec![0.0, 0.2, 0.4, 0.62, 0.8, 1.0]);
        let f = layer_fractions(4, &[0.9, 0.95, 0.5]);
        assert!(f.contains(&0.9) && f.contains(&0.95) && f.contains(&0.5));
        assert!(f.windows(2).all(|w| w[1] > w[0]));
        assert_eq!((f[0], f[f.len() - 1]), (0.0, 1.0));
    }

    /// Depths a hair apart share one interface, each cut ends on it, and no layer is thinner than the limit;
    /// depths further apart keep their own.
    #[test]
    fn nearly_equal_depths_share_an_interface() {
        use super::{MIN_LAYER_FRACTION, interface_depth};
        let depths = [0.698_97, 0.698_99, 0.704, 0.72];
        let f = layer_fractions(5, &depths);
        assert!(f.windows(2).all(|w| w[1] - w[0] >= MIN_LAYER_FRACTION), "{f:?}");
        assert_eq!(f.iter().filter(|&&x| (x - 0.7).abs() < MIN_LAYER_FRACTION).count(), 1, "{f:?}");
        assert!(f.contains(&0.72), "{f:?}");
        for d in depths {
            let at = interface_depth(&f, d);
            assert!(f.contains(&at) && (at - d).abs() < MIN_LAYER_FRACTION, "{d} -> {at} in {f:?}");
        }
        // A base interface is moved onto a depth, not kept beside it.
        assert_eq!(layer_fractions(5, &[0.6005]), vec![0.0, 0.2, 0.4, 0.6005, 0.8, 1.0]);
    }
}
