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
