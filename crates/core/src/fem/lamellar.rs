//! The lamellar cornea's linear law: transversely isotropic about the through-thickness direction, the
//! lamellae's plane its plane of isotropy (Hanna, Jouve, Waring and Ciarlet 1992; Pinsky and Datye 1991).
//! The law is given in its own frame (axis 3 through the thickness); each element takes it rotated into
//! its frame, axis 3 along the element's through-thickness direction (`through_thickness`), which the
//! mesh's layers give.

use nalgebra::{Matrix3, Vector3};

use super::material::{Lame, MaterialLaw, Tangent, Voigt};
use crate::mesh::Mesh;
use crate::mesh::wedge::{jacobian, shape};

/// Voigt order's index pairs (xx, yy, zz, xy, yz, zx).
const PAIRS: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (2, 0)];

/// A transversely isotropic linear elastic law: E and nu in the plane, E_t and nu_pt across it (nu_pt the
/// thickness's contraction under an in-plane stress), G_t the out-of-plane shear modulus.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransverselyIsotropic {
    /// The elasticity matrix in the law's frame (axis 3 through the thickness).
    pub local: Tangent,
}

impl TransverselyIsotropic {
    /// The law of the constants, None where its compliance is not positive definite.
    pub fn new(young_mpa: f64, poisson: f64, young_t_mpa: f64, poisson_t: f64, shear_t_mpa: f64) -> Option<Self> {
        let (e, nu, et, nut, gt) = (young_mpa, poisson, young_t_mpa, poisson_t, shear_t_mpa);
        let mut s = Tangent::zeros();
        s[(0, 0)] = 1.0 / e;
        s[(1, 1)] = 1.0 / e;
        s[(2, 2)] = 1.0 / et;
        s[(0, 1)] = -nu / e;
        s[(1, 0)] = -nu / e;
        for i in 0..2 {
            s[(i, 2)] = -nut / e;
            s[(2, i)] = -nut / e;
        }
        s[(3, 3)] = 2.0 * (1.0 + nu) / e;
        s[(4, 4)] = 1.0 / gt;
        s[(5, 5)] = 1.0 / gt;
        s.cholesky()?;
        Some(Self { local: s.try_inverse()? })
    }

    /// The elasticity matrix with the law's axis 3 along `axis` (any unit vector; the law is isotropic in
    /// the plane normal to it, so the in-plane axes may be any).
    pub fn rotated(&self, axis: Vector3<f64>) -> Tangent {
        rotated(&self.local, &frame(axis))
    }
}

impl MaterialLaw for TransverselyIsotropic {
    /// In the law's own frame.
    fn stress(&self, strain: &Voigt) -> Voigt {
        self.local * strain
    }

    fn tangent(&self, _strain: &Voigt) -> Tangent {
        self.local
    }

    fn isotropic_lame(&self) -> Option<Lame> {
        None
    }

    fn lamellar(&self) -> Option<&TransverselyIsotropic> {
        Some(self)
    }
}

/// A linear law with the elasticity matrix `.0` in the global frame: the lamellar law rotated into one
/// element's frame, for the stress at a point of that element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oriented(pub Tangent);

impl MaterialLaw for Oriented {
    fn stress(&self, strain: &Voigt) -> Voigt {
        self.0 * strain
    }

    fn tangent(&self, _strain: &Voigt) -> Tangent {
        self.0
    }

    fn isotropic_lame(&self) -> Option<Lame> {
        None
    }
}

/// A rotation whose third column is `axis` (normalised; z where it is zero).
pub(crate) fn frame(axis: Vector3<f64>) -> Matrix3<f64> {
    let n = axis.try_normalize(1e-12).unwrap_or_else(Vector3::z);
    let helper = if n.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let e1 = (helper - n * helper.dot(&n)).normalize();
    let e2 = n.cross(&e1);
    Matrix3::from_columns(&[e1, e2, n])
}

/// `d` (Voigt, engineering shears: its entries are the elasticity tensor's C_ijkl) with its frame's axes
/// the columns of `r`: C'_ijkl = r_ia r_jb r_kc r_ld C_abcd.
fn rotated(d: &Tangent, r: &Matrix3<f64>) -> Tangent {
    let voigt = |i: usize, j: usize| match (i.min(j), i.max(j)) {
        (a, b) if a == b => a,
        (0, 1) => 3,
        (1, 2) => 4,
        _ => 5,
    };
    let c = |a: usize, b: usize, cc: usize, dd: usize| d[(voigt(a, b), voigt(cc, dd))];
    Tangent::from_fn(|row, col| {
        let ((i, j), (k, l)) = (PAIRS[row], PAIRS[col]);
        let mut v = 0.0;
        for a in 0..3 {
            for b in 0..3 {
                let rab = r[(i, a)] * r[(j, b)];
                if rab == 0.0 {
                    continue;
                }
                for cc in 0..3 {
                    for dd in 0..3 {
                        v += rab * r[(k, cc)] * r[(l, dd)] * c(a, b, cc, dd);
                    }
                }
            }
        }
        v
    })
}

/// Element `e`'s through-thickness direction: the Jacobian's zeta column at its centroid (the mesh's
/// layers are its zeta direction).
pub fn through_thickness(mesh: &Mesh, e: usize) -> Vector3<f64> {
    let (_, dn) = shape(mesh.order, [1.0 / 3.0, 1.0 / 3.0, 0.0]);
    let (coords, n) = mesh.element_coords(e);
    let (j, _) = jacobian(&dn, &coords[..n]);
    Vector3::new(j[0][2], j[1][2], j[2][2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn with_isotropic_constants_it_is_the_isotropic_law_in_every_frame() {
        let (e, nu) = (3.0, 0.45);
        let iso = TransverselyIsotropic::new(e, nu, e, nu, e / (2.0 * (1.0 + nu))).expect("positive definite");
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        let mu = e / (2.0 * (1.0 + nu));
        for axis in [Vector3::z(), Vector3::new(0.3, -0.5, 0.8), Vector3::x()] {
            let d = iso.rotated(axis);
            for r in 0..6 {
                for c in 0..6 {
                    let want = match (r, c) {
                        (r, c) if r < 3 && c < 3 => lambda + if r == c { 2.0 * mu } else { 0.0 },
                        (r, c) if r == c => mu,
                        _ => 0.0,
                    };
                    assert!((d[(r, c)] - want).abs() < 1e-9, "({r}, {c}) about {axis:?}: {} against {want}", d[(r, c)]);
                }
            }
        }
    }

    #[test]
    fn simple_stretches_give_the_engineering_constants_along_the_rotated_axes() {
        let (e, nu, et, nut, gt) = (3.0, 0.45, 1.5, 0.3, 0.03);
        let law = TransverselyIsotropic::new(e, nu, et, nut, gt).expect("positive definite");
        // The thickness along (1, 1, 0)/sqrt 2: a uniaxial stress along it strains it by 1/E_t and
        // contracts the plane by nu_pt / E, and a shear in a plane holding it is 1/G_t.
        let n = Vector3::new(1.0, 1.0, 0.0).normalize();
        let d = law.rotated(n);
        let s = d.try_inverse().expect("invertible");
        // Stress n n^T in Voigt form: (1/2, 1/2, 0, 1/2, 0, 0).
        let eps = s * Voigt::from([0.5, 0.5, 0.0, 0.5, 0.0, 0.0]);
        let along = 0.5 * eps[0] + 0.5 * eps[1] + 0.5 * eps[3];
        assert!((along - 1.0 / et).abs() < 1e-9, "{along}");
        assert!((eps[2] + nut / e).abs() < 1e-9, "z is in the plane: {}", eps[2]);
        // Shear stress tau in the (n, z) plane: sigma_nz = 1, engineering strain 1/G_t.
        let tau = Voigt::from([0.0, 0.0, 0.0, 0.0, n.y, n.x]);
        let g = s * tau;
        let gamma = g[4] * n.y + g[5] * n.x;
        assert!((gamma - 1.0 / gt).abs() < 1e-6 * gamma, "{gamma}");
        assert!(TransverselyIsotropic::new(3.0, 0.45, 3.0, 0.55, 0.03).is_none(), "nu_pt too large");
    }
}
