//! Mesh quality: sizes, angles, aspect ratios, inverted elements.

use rayon::prelude::*;
use serde::Serialize;

use super::wedge::{jacobian, node_coordinates, shape};
use super::{ElementOrder, Mesh};

#[derive(Debug, Clone, Serialize)]
pub struct QualityReport {
    pub order: ElementOrder,
    pub elements: usize,
    pub nodes: usize,
    /// Three displacement components per node.
    pub unknowns: usize,
    pub planar_triangles: usize,
    pub planar_vertices: usize,
    pub layers: usize,
    pub layer_fractions: Vec<f64>,
    pub min_angle_deg: f64,
    pub max_angle_deg: f64,
    /// Longest over shortest corner edge, worst element.
    pub max_aspect_ratio: f64,
    pub mean_aspect_ratio: f64,
    pub inverted_elements: usize,
    pub cuts: usize,
    pub cut_faces: usize,
    pub duplicated_nodes: usize,
    pub volume_mm3: f64,
}

impl QualityReport {
    pub fn to_text(&self) -> String {
        format!(
            "mesh            {} wedges ({:?}), {} nodes, {} unknowns\nin-plane        {} triangles, {} vertices, angles {:.1}..{:.1} deg\nthrough         {} layers at {:?}\naspect ratio    max {:.2}, mean {:.2}\ninverted        {}\ncuts            {} cut(s), {} cut faces, {} duplicated nodes\nvolume          {:.4} mm^3\n",
            self.elements,
            self.order,
            self.nodes,
            self.unknowns,
            self.planar_triangles,
            self.planar_vertices,
            self.min_angle_deg,
            self.max_angle_deg,
            self.layers,
            self.layer_fractions.iter().map(|f| (f * 1000.0).round() / 1000.0).collect::<Vec<_>>(),
            self.max_aspect_ratio,
            self.mean_aspect_ratio,
            self.inverted_elements,
            self.cuts,
            self.cut_faces,
            self.duplicated_nodes,
            self.volume_mm3
        )
    }
}

/// Elements whose Jacobian determinant is not positive at a node or at the centroid.
pub(super) fn inverted_elements(mesh: &Mesh) -> usize {
    inverted_list(mesh).len()
}

pub(super) fn inverted_list(mesh: &Mesh) -> Vec<usize> {
    let mut points = node_coordinates(mesh.order);
    points.push([1.0 / 3.0, 1.0 / 3.0, 0.0]);
    let derivs: Vec<_> = points.iter().map(|p| shape(mesh.order, *p).1).collect();
    // Checked on every mesh build; in parallel (rayon keeps the element order in the list).
    (0..mesh.element_count())
        .into_par_iter()
        .filter(|&e| {
            let (coords, n) = mesh.element_coords(e);
            derivs.iter().any(|d| jacobian(d, &coords[..n]).1 <= 0.0)
        })
        .collect()
}

fn angle_deg(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    let cos = (u[0] * v[0] + u[1] * v[1]) / (u[0].hypot(u[1]) * v[0].hypot(v[1]));
    cos.clamp(-1.0, 1.0).acos().to_degrees()
}

pub(super) fn report(mesh: &Mesh) -> QualityReport {
    let (mut min_a, mut max_a) = (180.0f64, 0.0f64);
    for t in &mesh.planar.triangles {
        let p = [mesh.planar.points[t[0]], mesh.planar.points[t[1]], mesh.planar.points[t[2]]];
        for k in 0..3 {
            let a = angle_deg(p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
            min_a = min_a.min(a);
            max_a = max_a.max(a);
        }
    }
    const EDGES: [(usize, usize); 9] = [(0, 1), (1, 2), (2, 0), (3, 4), (4, 5), (5, 3), (0, 3), (1, 4), (2, 5)];
    let (mut max_ar, mut sum_ar) = (0.0f64, 0.0);
    for e in 0..mesh.element_count() {
        let el = mesh.element(e);
        let lens = EDGES.map(|(i, j)| {
            let (a, b) = (mesh.nodes[el[i]], mesh.nodes[el[j]]);
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        });
        let (lo, hi) = lens.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &l| (lo.min(l), hi.max(l)));
        let ar = hi / lo;
        max_ar = max_ar.max(ar);
        sum_ar += ar;
    }
    let n = mesh.element_count();
    QualityReport {
        order: mesh.order,
        elements: n,
        nodes: mesh.nodes.len(),
        unknowns: 3 * mesh.nodes.len(),
        planar_triangles: mesh.planar.triangles.len(),
        planar_vertices: mesh.planar.points.len(),
        layers: mesh.layers(),
        layer_fractions: mesh.layer_fractions.clone(),
        min_angle_deg: min_a,
        max_angle_deg: max_a,
        max_aspect_ratio: max_ar,
        mean_aspect_ratio: if n > 0 { sum_ar / n as f64 } else { 0.0 },
        inverted_elements: inverted_elements(mesh),
        cuts: mesh.cuts.len(),
        cut_faces: mesh.cut_faces.len(),
        duplicated_nodes: mesh.duplicated_nodes,
        volume_mm3: mesh.volume(),
    }
}
