//! Loads: the intraocular pressure as consistent nodal forces on the posterior faces.

use crate::mesh::wedge::{FACE_BOTTOM, shape, triangle_quadrature};
use crate::mesh::{FaceRef, Mesh};

/// Consistent nodal forces of a pressure `p_mpa` on the posterior faces, pushing into the cornea.
pub fn pressure_forces(mesh: &Mesh, faces: &[FaceRef], p_mpa: f64) -> Vec<[f64; 3]> {
    let mut f = vec![[0.0; 3]; mesh.nodes.len()];
    // Triangle rule on the face (xi, eta) at zeta = -1 (the bottom face).
    let rule = triangle_quadrature(mesh.order);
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

/// The load stiffness of a follower pressure on one face: d f / d u over the nodes of its element that
/// lie on the face (row-major, 3 per node). It is not symmetric.
#[derive(Debug, Clone)]
pub struct FaceStiffness {
    pub nodes: Vec<usize>,
    pub matrix: Vec<f64>,
}

/// [a]x, the matrix of v -> a x v.
fn skew(a: [f64; 3]) -> [[f64; 3]; 3] {
    [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]
}

/// Nodal forces of a pressure `p_mpa` on the posterior faces of the deformed cornea (nodes at
/// reference + `u`): the pressure follows the surface, pushing along its current normal with its current
/// area. With `stiffness`, each face's load stiffness too, d f_a / d u_b =
/// p ∫ N_a (N_b,eta [x_xi]x - N_b,xi [x_eta]x).
pub fn follower_pressure(
    mesh: &Mesh,
    faces: &[FaceRef],
    p_mpa: f64,
    u: &[[f64; 3]],
    stiffness: bool,
) -> (Vec<[f64; 3]>, Vec<FaceStiffness>) {
    let mut f = vec![[0.0; 3]; mesh.nodes.len()];
    let mut out = Vec::new();
    let rule = triangle_quadrature(mesh.order);
    let shapes: Vec<_> = rule.iter().map(|(pt, w)| (shape(mesh.order, [pt[0], pt[1], -1.0]), *w)).collect();
    for face in faces {
        debug_assert_eq!(face.face, FACE_BOTTOM);
        let el = mesh.element(face.element);
        // The element's nodes on the bottom face: those whose shape function is not zero there.
        let on_face: Vec<usize> =
            (0..el.len()).filter(|&k| shapes.iter().any(|((n, _), _)| n[k].abs() > 1e-12)).collect();
        let m = on_face.len();
        let mut matrix = if stiffness { vec![0.0; 9 * m * m] } else { Vec::new() };
        for ((n, dn), w) in &shapes {
            let (mut dxi, mut deta) = ([0.0; 3], [0.0; 3]);
            for &k in &on_face {
                let v = el[k];
                for c in 0..3 {
                    let x = mesh.nodes[v][c] + u[v][c];
                    dxi[c] += dn[k][0] * x;
                    deta[c] += dn[k][1] * x;
                }
            }
            let area = [
                dxi[1] * deta[2] - dxi[2] * deta[1],
                dxi[2] * deta[0] - dxi[0] * deta[2],
                dxi[0] * deta[1] - dxi[1] * deta[0],
            ];
            for &k in &on_face {
                for c in 0..3 {
                    f[el[k]][c] += p_mpa * n[k] * area[c] * w;
                }
            }
            if stiffness {
                let (sx, se) = (skew(dxi), skew(deta));
                for (a, &ka) in on_face.iter().enumerate() {
                    for (b, &kb) in on_face.iter().enumerate() {
                        let s = p_mpa * w * n[ka];
                        for i in 0..3 {
                            for j in 0..3 {
                                matrix[(3 * a + i) * 3 * m + 3 * b + j] +=
                                    s * (dn[kb][1] * sx[i][j] - dn[kb][0] * se[i][j]);
                            }
                        }
                    }
                }
            }
        }
        if stiffness {
            out.push(FaceStiffness { nodes: on_face.iter().map(|&k| el[k]).collect(), matrix });
        }
    }
    (f, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::wedge::ElementOrder;
    use crate::model::fixture;

    /// At zero displacement the follower load is the dead load, and its load stiffness is the derivative
    /// of the forces (central differences on a deformed state).
    #[test]
    fn follower_load_and_its_stiffness() {
        let (mesh, _) = fixture::rk4_preview(ElementOrder::Quadratic);
        let faces: Vec<FaceRef> = mesh.posterior_faces().into_iter().take(20).collect();
        let zero = vec![[0.0; 3]; mesh.nodes.len()];
        let (f0, _) = follower_pressure(&mesh, &faces, 0.002, &zero, false);
        let dead = pressure_forces(&mesh, &faces, 0.002);
        for (a, b) in f0.iter().zip(&dead) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() < 1e-15);
            }
        }
        let u: Vec<[f64; 3]> =
            mesh.nodes.iter().map(|x| [0.01 * x[1], -0.02 * x[0] * x[1], 0.03 + 0.01 * x[0] * x[0]]).collect();
        let (_, k) = follower_pressure(&mesh, &faces, 0.002, &u, true);
        let face = &k[3];
        let m = face.nodes.len();
        let h = 1e-6;
        let scale = face.matrix.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        for (b, &vb) in face.nodes.iter().enumerate() {
            for j in 0..3 {
                let shifted = |s: f64| {
                    let mut up = u.clone();
                    up[vb][j] += s;
                    follower_pressure(&mesh, &faces[3..4], 0.002, &up, false).0
                };
                let (fp, fm) = (shifted(h), shifted(-h));
                for (a, &va) in face.nodes.iter().enumerate() {
                    for i in 0..3 {
                        let fd = (fp[va][i] - fm[va][i]) / (2.0 * h);
                        let got = face.matrix[(3 * a + i) * 3 * m + 3 * b + j];
                        assert!((fd - got).abs() < 1e-7 * scale, "({a},{i})x({b},{j}): {got} against {fd}");
                    }
                }
            }
        }
    }
}
