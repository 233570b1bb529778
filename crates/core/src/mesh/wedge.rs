//! Wedge (triangular prism) elements: node layout, faces, shape functions and quadrature.
//!
//! Node order (as Abaqus/CalculiX C3D6 and C3D15): 0-2 the bottom triangle (the deeper, posterior side),
//! counter-clockwise seen from the anterior side, 3-5 the top triangle above them; for 15 nodes, 6-8 the
//! mid-edges of the bottom (0-1, 1-2, 2-0), 9-11 of the top (3-4, 4-5, 5-3), 12-14 of the vertical edges
//! (0-3, 1-4, 2-5). Parametric coordinates: (xi, eta) on the unit triangle, zeta in [-1, 1] bottom to top.

/// Linear (6-node) or quadratic (15-node) wedges.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ElementOrder {
    Linear,
    Quadratic,
}

impl ElementOrder {
    pub fn nodes_per_element(self) -> usize {
        match self {
            ElementOrder::Linear => 6,
            ElementOrder::Quadratic => 15,
        }
    }
}

/// Most nodes an element has (the 15-node wedge).
pub const MAX_NODES: usize = 15;

/// Local faces, corners first (outward normal by the right-hand rule), then mid-edge nodes.
pub const FACE_BOTTOM: usize = 0;
pub const FACE_TOP: usize = 1;
/// Side faces 2, 3, 4 stand on the triangle edges 0-1, 1-2, 2-0.
pub const FACES_LINEAR: [&[usize]; 5] = [&[0, 2, 1], &[3, 4, 5], &[0, 1, 4, 3], &[1, 2, 5, 4], &[2, 0, 3, 5]];
pub const FACES_QUADRATIC: [&[usize]; 5] = [
    &[0, 2, 1, 8, 7, 6],
    &[3, 4, 5, 9, 10, 11],
    &[0, 1, 4, 3, 6, 13, 9, 12],
    &[1, 2, 5, 4, 7, 14, 10, 13],
    &[2, 0, 3, 5, 8, 12, 11, 14],
];

pub fn faces(order: ElementOrder) -> &'static [&'static [usize]; 5] {
    match order {
        ElementOrder::Linear => &FACES_LINEAR,
        ElementOrder::Quadratic => &FACES_QUADRATIC,
    }
}

/// Number of corner nodes of a local face.
pub fn face_corners(face: usize) -> usize {
    if face < 2 { 3 } else { 4 }
}

/// Parametric coordinates of the nodes.
pub fn node_coordinates(order: ElementOrder) -> Vec<[f64; 3]> {
    let tri = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let mut out: Vec<[f64; 3]> = Vec::new();
    for z in [-1.0, 1.0] {
        for t in tri {
            out.push([t[0], t[1], z]);
        }
    }
    if order == ElementOrder::Quadratic {
        let mids = [[0.5, 0.0], [0.5, 0.5], [0.0, 0.5]];
        for z in [-1.0, 1.0] {
            for m in mids {
                out.push([m[0], m[1], z]);
            }
        }
        for t in tri {
            out.push([t[0], t[1], 0.0]);
        }
    }
    out
}

/// Shape functions and their parametric derivatives [d/dxi, d/deta, d/dzeta] at (xi, eta, zeta).
pub fn shape(order: ElementOrder, p: [f64; 3]) -> (Vec<f64>, Vec<[f64; 3]>) {
    let (xi, eta, z) = (p[0], p[1], p[2]);
    // Area coordinates and their (xi, eta) derivatives.
    let l = [1.0 - xi - eta, xi, eta];
    let dl = [[-1.0, -1.0], [1.0, 0.0], [0.0, 1.0]];
    match order {
        ElementOrder::Linear => {
            let mut n = Vec::with_capacity(6);
            let mut d = Vec::with_capacity(6);
            for (s, zs) in [(-1.0, 0.5 * (1.0 - z)), (1.0, 0.5 * (1.0 + z))] {
                for i in 0..3 {
                    n.push(l[i] * zs);
                    d.push([dl[i][0] * zs, dl[i][1] * zs, l[i] * 0.5 * s]);
                }
            }
            (n, d)
        }
        ElementOrder::Quadratic => {
            let mut n = vec![0.0; 15];
            let mut d = vec![[0.0; 3]; 15];
            for (base, s) in [(0usize, -1.0f64), (3, 1.0)] {
                let zs = 1.0 + s * z; // (1 - z) bottom, (1 + z) top
                for i in 0..3 {
                    // N = L/2 [(2L - 1)(1 + s z) - (1 - z^2)]
                    let a = (2.0 * l[i] - 1.0) * zs - (1.0 - z * z);
                    n[base + i] = 0.5 * l[i] * a;
                    let dn_dl = 0.5 * (a + l[i] * 2.0 * zs);
                    d[base + i] = [dn_dl * dl[i][0], dn_dl * dl[i][1], 0.5 * l[i] * ((2.0 * l[i] - 1.0) * s + 2.0 * z)];
                }
                let mid_base = if s < 0.0 { 6 } else { 9 };
                for (k, (i, j)) in [(0usize, 1usize), (1, 2), (2, 0)].into_iter().enumerate() {
                    n[mid_base + k] = 2.0 * l[i] * l[j] * zs;
                    d[mid_base + k] = [
                        2.0 * (dl[i][0] * l[j] + l[i] * dl[j][0]) * zs,
                        2.0 * (dl[i][1] * l[j] + l[i] * dl[j][1]) * zs,
                        2.0 * l[i] * l[j] * s,
                    ];
                }
            }
            for i in 0..3 {
                n[12 + i] = l[i] * (1.0 - z * z);
                d[12 + i] = [dl[i][0] * (1.0 - z * z), dl[i][1] * (1.0 - z * z), -2.0 * l[i] * z];
            }
            (n, d)
        }
    }
}

/// Quadrature points (xi, eta) and weights over the reference triangle (weights sum to 1/2, its area):
/// 3 points for linear wedges, 6 (degree 4) for quadratic ones.
pub fn triangle_quadrature(order: ElementOrder) -> Vec<([f64; 2], f64)> {
    match order {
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
    }
}

/// Quadrature points (xi, eta, zeta) and weights over the wedge (weights sum to 1, its parametric volume):
/// the triangle rule times 2 Gauss points through the thickness (linear) or 3 (quadratic).
pub fn quadrature(order: ElementOrder) -> Vec<([f64; 3], f64)> {
    let tri = triangle_quadrature(order);
    let line: Vec<(f64, f64)> = match order {
        ElementOrder::Linear => vec![(-1.0 / 3f64.sqrt(), 1.0), (1.0 / 3f64.sqrt(), 1.0)],
        ElementOrder::Quadratic => {
            let g = (0.6f64).sqrt();
            vec![(-g, 5.0 / 9.0), (0.0, 8.0 / 9.0), (g, 5.0 / 9.0)]
        }
    };
    let mut out = Vec::new();
    for &(t, wt) in &tri {
        for &(z, wz) in &line {
            out.push(([t[0], t[1], z], wt * wz));
        }
    }
    out
}

/// Jacobian matrix dx/d(xi, eta, zeta) (rows: x, y, z) and its determinant.
pub fn jacobian(dn: &[[f64; 3]], coords: &[[f64; 3]]) -> ([[f64; 3]; 3], f64) {
    let mut j = [[0.0; 3]; 3];
    for (d, x) in dn.iter().zip(coords) {
        for r in 0..3 {
            for c in 0..3 {
                j[r][c] += x[r] * d[c];
            }
        }
    }
    let det = j[0][0] * (j[1][1] * j[2][2] - j[1][2] * j[2][1]) - j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0])
        + j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0]);
    (j, det)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_functions_are_nodal_and_sum_to_one() {
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let nodes = node_coordinates(order);
            for (i, p) in nodes.iter().enumerate() {
                let (n, _) = shape(order, *p);
                for (k, v) in n.iter().enumerate() {
                    let expect = if k == i { 1.0 } else { 0.0 };
                    assert!((v - expect).abs() < 1e-12, "{order:?} node {i} N{k} = {v}");
                }
            }
            let (n, d) = shape(order, [0.2, 0.3, 0.4]);
            assert!((n.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            for c in 0..3 {
                assert!(d.iter().map(|v| v[c]).sum::<f64>().abs() < 1e-12);
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let p = [0.21, 0.33, -0.27];
            let (_, d) = shape(order, p);
            let h = 1e-6;
            for c in 0..3 {
                let mut a = p;
                let mut b = p;
                a[c] += h;
                b[c] -= h;
                let (na, _) = shape(order, a);
                let (nb, _) = shape(order, b);
                for k in 0..na.len() {
                    assert!(((na[k] - nb[k]) / (2.0 * h) - d[k][c]).abs() < 1e-8, "{order:?} N{k} d{c}");
                }
            }
        }
    }

    #[test]
    fn quadrature_integrates_the_unit_wedge() {
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let q = quadrature(order);
            assert!((q.iter().map(|(_, w)| w).sum::<f64>() - 1.0).abs() < 1e-12);
            // Volume of the unit wedge (triangle area 1/2 times height 1) through the Jacobian.
            let coords: Vec<[f64; 3]> =
                node_coordinates(order).iter().map(|p| [p[0], p[1], 0.5 * (p[2] + 1.0)]).collect();
            let v: f64 = q.iter().map(|(p, w)| w * jacobian(&shape(order, *p).1, &coords).1).sum();
            assert!((v - 0.5).abs() < 1e-12, "{v}");
        }
    }
}
