//! Materials as the element kernels see them: one trait, the stress and the tangent at a point, with linear
//! elasticity one law among several.

/// A symmetric tensor in Voigt order (xx, yy, zz, xy, yz, zx); strains with engineering shears.
pub type Voigt = [f64; 6];

/// A material tangent (d stress / d strain) in Voigt form.
pub type Tangent = [[f64; 6]; 6];

use super::error::FemError;

/// Zero strain: where a law's small-strain tangent is taken.
pub const NO_STRAIN: Voigt = [0.0; 6];

/// A constitutive law: the stress at a strain and the tangent there.
pub trait MaterialLaw: Send + Sync + std::fmt::Debug {
    /// The stress at `strain`.
    fn stress(&self, strain: &Voigt) -> Voigt;
    /// d stress / d strain at `strain`.
    fn tangent(&self, strain: &Voigt) -> Tangent;
    /// The Lame constants (lambda, mu) where the law is linear and isotropic: the small-strain element
    /// kernels have a closed form for that case alone. None for any other law.
    fn isotropic_lame(&self) -> Option<Lame>;
}

/// The two constants of linear isotropic elasticity, as the closed-form element kernels take them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lame {
    pub lambda: f64,
    pub mu: f64,
}

/// The Lame constants of `law` for the small-strain element kernels, or why it has none.
pub fn small_strain_lame(law: &dyn MaterialLaw) -> Result<Lame, FemError> {
    law.isotropic_lame().ok_or_else(|| {
        FemError::Invalid(format!("{law:?}: the small-strain element kernels take linear isotropic elasticity only"))
    })
}

/// Linear elastic isotropic material (small strains).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearElastic {
    pub young_mpa: f64,
    pub poisson: f64,
    d: Tangent,
}

impl LinearElastic {
    pub fn new(young_mpa: f64, poisson: f64) -> Self {
        Self { young_mpa, poisson, d: isotropic_d(young_mpa, poisson) }
    }
}

impl MaterialLaw for LinearElastic {
    fn stress(&self, strain: &Voigt) -> Voigt {
        std::array::from_fn(|r| (0..6).map(|c| self.d[r][c] * strain[c]).sum())
    }

    fn tangent(&self, _strain: &Voigt) -> Tangent {
        self.d
    }

    fn isotropic_lame(&self) -> Option<Lame> {
        Some(Lame { lambda: self.d[0][1], mu: self.d[3][3] })
    }
}

/// Elasticity matrix (Voigt order xx, yy, zz, xy, yz, zx; engineering shear strains).
fn isotropic_d(young_mpa: f64, poisson: f64) -> Tangent {
    let (e, nu) = (young_mpa, poisson);
    let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let mu = e / (2.0 * (1.0 + nu));
    let mut d = [[0.0; 6]; 6];
    for i in 0..3 {
        for j in 0..3 {
            d[i][j] = lambda;
        }
        d[i][i] = lambda + 2.0 * mu;
        d[i + 3][i + 3] = mu;
    }
    d
}

/// Eigenvalues of a symmetric 3x3 tensor given in Voigt order (xx, yy, zz, xy, yz, zx), largest first.
pub fn principal_values(s: [f64; 6]) -> [f64; 3] {
    let (a, b, c, d, e, f) = (s[0], s[1], s[2], s[3], s[4], s[5]);
    let p1 = d * d + e * e + f * f;
    let q = (a + b + c) / 3.0;
    if p1 < 1e-30 * (a * a + b * b + c * c).max(1e-300) {
        let mut v = [a, b, c];
        v.sort_by(|x, y| y.total_cmp(x));
        return v;
    }
    let p2 = (a - q).powi(2) + (b - q).powi(2) + (c - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    // B = (A - qI) / p; r = det(B) / 2.
    let (ba, bb, bc) = ((a - q) / p, (b - q) / p, (c - q) / p);
    let (bd, be, bf) = (d / p, e / p, f / p);
    let det = ba * (bb * bc - be * be) - bd * (bd * bc - be * bf) + bf * (bd * be - bb * bf);
    let r = (det / 2.0).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let e1 = q + 2.0 * p * phi.cos();
    let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    [e1, 3.0 * q - e1 - e3, e3]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_values_of_a_rotated_diagonal_tensor() {
        // diag(3, 1, -2) rotated 30 deg about z.
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let xx = 3.0 * c * c + 1.0 * s * s;
        let yy = 3.0 * s * s + 1.0 * c * c;
        let xy = (3.0 - 1.0) * c * s;
        let v = principal_values([xx, yy, -2.0, xy, 0.0, 0.0]);
        assert!((v[0] - 3.0).abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12 && (v[2] + 2.0).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn linear_elastic_law_gives_uniaxial_stress() {
        let (e, nu) = (3.0, 0.45);
        let law = LinearElastic::new(e, nu);
        // Uniaxial stress sigma_xx = 1: strains (1/E, -nu/E, -nu/E).
        let eps = [1.0 / e, -nu / e, -nu / e, 0.0, 0.0, 0.0];
        let sigma = law.stress(&eps);
        assert!((sigma[0] - 1.0).abs() < 1e-12 && sigma[1].abs() < 1e-12 && sigma[2].abs() < 1e-12);
        assert!(sigma[3..].iter().all(|s| s.abs() < 1e-12));
        // The tangent is the stress's derivative, and the Lame constants are its entries.
        let d = law.tangent(&eps);
        let lame = law.isotropic_lame().expect("isotropic");
        assert_eq!((d[0][1], d[3][3]), (lame.lambda, lame.mu));
        assert!((lame.mu - e / (2.0 * (1.0 + nu))).abs() < 1e-12);
        for c in 0..6 {
            let mut step = eps;
            step[c] += 1e-3;
            let s = law.stress(&step);
            for r in 0..6 {
                assert!(((s[r] - sigma[r]) / 1e-3 - d[r][c]).abs() < 1e-9, "tangent ({r}, {c})");
            }
        }
    }
}
