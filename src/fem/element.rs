//! Wedge element stiffness and stresses. Linear wedges use B-bar (the volumetric strain averaged over the
//! element) so a nearly incompressible stroma (nu up to 0.49) does not lock; quadratic wedges use the 9-point
//! rule (3 triangle points x 3 Gauss points), as CalculiX's C3D15.

use std::sync::OnceLock;

use crate::mesh::wedge::{ElementOrder, jacobian, shape};

/// Quadrature for stiffness: 3 x 2 points for linear wedges, 3 x 3 for quadratic.
pub fn stiffness_quadrature(order: ElementOrder) -> Vec<([f64; 3], f64)> {
    let tri =
        [([1.0 / 6.0, 1.0 / 6.0], 1.0 / 6.0), ([2.0 / 3.0, 1.0 / 6.0], 1.0 / 6.0), ([1.0 / 6.0, 2.0 / 3.0], 1.0 / 6.0)];
    let line: Vec<(f64, f64)> = match order {
        ElementOrder::Linear => vec![(-1.0 / 3f64.sqrt(), 1.0), (1.0 / 3f64.sqrt(), 1.0)],
        ElementOrder::Quadratic => {
            let g = 0.6f64.sqrt();
            vec![(-g, 5.0 / 9.0), (0.0, 8.0 / 9.0), (g, 5.0 / 9.0)]
        }
    };
    let mut out = Vec::new();
    for (t, wt) in tri {
        for &(z, wz) in &line {
            out.push(([t[0], t[1], z], wt * wz));
        }
    }
    out
}

/// Shape function gradients in physical space at a point, and the Jacobian determinant.
pub fn gradients(order: ElementOrder, p: [f64; 3], coords: &[[f64; 3]]) -> (Vec<[f64; 3]>, f64) {
    let (_, dn) = shape(order, p);
    let (j, det) = jacobian(&dn, coords);
    // Inverse of J (columns: derivatives w.r.t. xi, eta, zeta).
    let inv = inverse(&j, det);
    // dN/dx_k = sum_c dN/dxi_c * dxi_c/dx_k, with dxi/dx = J^-1.
    let grads = dn
        .iter()
        .map(|d| {
            let mut g = [0.0; 3];
            for (k, gk) in g.iter_mut().enumerate() {
                *gk = d[0] * inv[0][k] + d[1] * inv[1][k] + d[2] * inv[2][k];
            }
            g
        })
        .collect();
    (grads, det)
}

/// Strain-displacement rows for one node's gradient g: 6 x 3 block.
fn b_block(g: [f64; 3]) -> [[f64; 3]; 6] {
    [[g[0], 0.0, 0.0], [0.0, g[1], 0.0], [0.0, 0.0, g[2]], [g[1], g[0], 0.0], [0.0, g[2], g[1]], [g[2], 0.0, g[0]]]
}

/// Element stiffness (dense, 3n x 3n, row-major) of an isotropic material with Lame constants given by
/// `d` (only d[0][1] = lambda and d[3][3] = mu are read). Written in the closed form
/// (K_ab)_ij = kappa gv_a,i gv_b,j + mu [delta_ij g_a.g_b + g_a,j g_b,i - 2/3 g_a,i g_b,j], kappa the bulk
/// modulus, gv the gradient used for the volumetric strain (its element mean for B-bar): twenty times fewer
/// operations than B^T D B.
pub fn stiffness(order: ElementOrder, coords: &[[f64; 3]], d: &[[f64; 6]; 6]) -> Vec<f64> {
    let ndof = 3 * coords.len();
    let mut k = vec![0.0; ndof * ndof];
    stiffness_into(order, coords, d, &mut k);
    k
}

pub use crate::mesh::wedge::MAX_NODES;
const MAX_POINTS: usize = 9;

/// The stiffness quadrature with the shape function derivatives at its points, which are the same for
/// every element and so are evaluated once per order.
struct Rule {
    weights: Vec<f64>,
    derivatives: Vec<Vec<[f64; 3]>>,
}

fn rule(order: ElementOrder) -> &'static Rule {
    static LINEAR: OnceLock<Rule> = OnceLock::new();
    static QUADRATIC: OnceLock<Rule> = OnceLock::new();
    let cell = match order {
        ElementOrder::Linear => &LINEAR,
        ElementOrder::Quadratic => &QUADRATIC,
    };
    cell.get_or_init(|| {
        let q = stiffness_quadrature(order);
        Rule {
            weights: q.iter().map(|(_, w)| *w).collect(),
            derivatives: q.iter().map(|(p, _)| shape(order, *p).1).collect(),
        }
    })
}

/// `stiffness` written into `k` (length (3n)^2, overwritten). Only the blocks with a <= b are integrated;
/// the others are their transposes, which halves the work.
pub fn stiffness_into(order: ElementOrder, coords: &[[f64; 3]], d: &[[f64; 6]; 6], k: &mut [f64]) {
    let n = coords.len();
    let ndof = 3 * n;
    let (lambda, mu) = (d[0][1], d[3][3]);
    let kappa = lambda + 2.0 * mu / 3.0;
    let rule = rule(order);
    let points = rule.weights.len().min(MAX_POINTS);
    // Physical gradients and weight x det J at each point, on the stack.
    let mut grads = [[[0.0f64; 3]; MAX_NODES]; MAX_POINTS];
    let mut wdet = [0.0f64; MAX_POINTS];
    for q in 0..points {
        let dn = &rule.derivatives[q];
        let (j, det) = jacobian(dn, coords);
        let inv = inverse(&j, det);
        for a in 0..n.min(MAX_NODES) {
            let d = dn[a];
            for c in 0..3 {
                grads[q][a][c] = d[0] * inv[0][c] + d[1] * inv[1][c] + d[2] * inv[2][c];
            }
        }
        wdet[q] = det * rule.weights[q];
    }
    let bbar = order == ElementOrder::Linear;
    // The volumetric gradient for B-bar: the element mean of each node's gradient.
    let vol: f64 = wdet[..points].iter().sum();
    let mut gbar = [[0.0f64; 3]; MAX_NODES];
    if bbar {
        for (a, gb) in gbar.iter_mut().enumerate().take(n) {
            for q in 0..points {
                for c in 0..3 {
                    gb[c] += grads[q][a][c] * wdet[q] / vol;
                }
            }
        }
    }
    let vol_factor = if bbar { -(2.0 / 3.0) * mu } else { kappa - (2.0 / 3.0) * mu };
    for a in 0..n {
        for b in a..n {
            // m = sum over points of w g_a g_b^T; the block is mu m^T + vol_factor m + mu tr(m) I (plus the
            // B-bar volumetric part), so each point costs nine multiply-adds.
            let mut m = [[0.0f64; 3]; 3];
            for q in 0..points {
                let (ga, gb, w) = (grads[q][a], grads[q][b], wdet[q]);
                for (i, row) in m.iter_mut().enumerate() {
                    let wa = w * ga[i];
                    for (j, v) in row.iter_mut().enumerate() {
                        *v += wa * gb[j];
                    }
                }
            }
            let trace = mu * (m[0][0] + m[1][1] + m[2][2]);
            let mut block = [[0.0f64; 3]; 3];
            for (i, row) in block.iter_mut().enumerate() {
                for (j, v) in row.iter_mut().enumerate() {
                    *v = mu * m[j][i] + vol_factor * m[i][j];
                    if bbar {
                        // Volumetric part, constant over the element: kappa V gbar_a gbar_b^T.
                        *v += kappa * vol * gbar[a][i] * gbar[b][j];
                    }
                }
                row[i] += trace;
            }
            for i in 0..3 {
                for j in 0..3 {
                    k[(3 * a + i) * ndof + 3 * b + j] = block[i][j];
                    k[(3 * b + j) * ndof + 3 * a + i] = block[i][j];
                }
            }
        }
    }
}

/// Inverse of a 3 x 3 matrix with determinant `det`.
fn inverse(j: &[[f64; 3]; 3], det: f64) -> [[f64; 3]; 3] {
    [
        [
            (j[1][1] * j[2][2] - j[1][2] * j[2][1]) / det,
            (j[0][2] * j[2][1] - j[0][1] * j[2][2]) / det,
            (j[0][1] * j[1][2] - j[0][2] * j[1][1]) / det,
        ],
        [
            (j[1][2] * j[2][0] - j[1][0] * j[2][2]) / det,
            (j[0][0] * j[2][2] - j[0][2] * j[2][0]) / det,
            (j[0][2] * j[1][0] - j[0][0] * j[1][2]) / det,
        ],
        [
            (j[1][0] * j[2][1] - j[1][1] * j[2][0]) / det,
            (j[0][1] * j[2][0] - j[0][0] * j[2][1]) / det,
            (j[0][0] * j[1][1] - j[0][1] * j[1][0]) / det,
        ],
    ]
}

/// The textbook B^T D B element stiffness (no B-bar), kept to check the closed form against.
pub fn stiffness_btdb(order: ElementOrder, coords: &[[f64; 3]], d: &[[f64; 6]; 6]) -> Vec<f64> {
    let n = coords.len();
    let ndof = 3 * n;
    let mut k = vec![0.0; ndof * ndof];
    for (p, w) in stiffness_quadrature(order) {
        let (g, det) = gradients(order, p, coords);
        let blocks: Vec<[[f64; 3]; 6]> = g.iter().map(|ga| b_block(*ga)).collect();
        for a in 0..n {
            for b in 0..n {
                for i in 0..3 {
                    for j in 0..3 {
                        let mut s = 0.0;
                        for r in 0..6 {
                            for c in 0..6 {
                                s += blocks[a][r][i] * d[r][c] * blocks[b][c][j];
                            }
                        }
                        k[(3 * a + i) * ndof + 3 * b + j] += s * det * w;
                    }
                }
            }
        }
    }
    k
}

/// Stress (Voigt) at parametric point p from nodal displacements.
pub fn stress_at(order: ElementOrder, p: [f64; 3], coords: &[[f64; 3]], u: &[[f64; 3]], d: &[[f64; 6]; 6]) -> [f64; 6] {
    let (g, _) = gradients(order, p, coords);
    let mut eps = [0.0; 6];
    for (ga, ua) in g.iter().zip(u) {
        let b = b_block(*ga);
        for r in 0..6 {
            eps[r] += b[r][0] * ua[0] + b[r][1] * ua[1] + b[r][2] * ua[2];
        }
    }
    let mut s = [0.0; 6];
    for r in 0..6 {
        s[r] = (0..6).map(|c| d[r][c] * eps[c]).sum();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::material::isotropic_d;
    use crate::mesh::wedge::node_coordinates;

    fn distorted(order: ElementOrder) -> Vec<[f64; 3]> {
        node_coordinates(order)
            .iter()
            .map(|p| {
                [p[0] * 0.9 + 0.1 * p[1] + 0.02 * p[2], p[1] * 1.1 - 0.05 * p[0], 0.15 * p[2] + 0.03 * p[0] * p[1]]
            })
            .collect()
    }

    #[test]
    fn closed_form_matches_btdb_for_quadratic_wedges() {
        let d = isotropic_d(3.0, 0.45);
        let c = distorted(ElementOrder::Quadratic);
        let (a, b) = (stiffness(ElementOrder::Quadratic, &c, &d), stiffness_btdb(ElementOrder::Quadratic, &c, &d));
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12 * scale, "{x} vs {y}");
        }
    }

    #[test]
    fn stiffness_is_symmetric_with_rigid_body_null_space() {
        let d = isotropic_d(3.0, 0.49);
        for order in [ElementOrder::Linear, ElementOrder::Quadratic] {
            let c = distorted(order);
            let k = stiffness(order, &c, &d);
            let n = 3 * c.len();
            let scale = k.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..n {
                for j in 0..n {
                    assert!((k[i * n + j] - k[j * n + i]).abs() < 1e-12 * scale);
                }
            }
            // Translations and an infinitesimal rotation produce no forces.
            let modes: Vec<Vec<f64>> = vec![
                c.iter().flat_map(|_| [1.0, 0.0, 0.0]).collect(),
                c.iter().flat_map(|_| [0.0, 0.0, 1.0]).collect(),
                c.iter().flat_map(|x| [-x[1], x[0], 0.0]).collect(),
                c.iter().flat_map(|x| [x[2], 0.0, -x[0]]).collect(),
            ];
            for m in modes {
                for i in 0..n {
                    let f: f64 = (0..n).map(|j| k[i * n + j] * m[j]).sum();
                    assert!(f.abs() < 1e-10 * scale, "{order:?}: rigid mode force {f}");
                }
            }
        }
    }
}
