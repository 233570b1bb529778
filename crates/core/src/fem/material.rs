//! Materials as the element kernels see them: one trait, the stress and the tangent at a point, with linear
//! elasticity one law among several.

use nalgebra::{Matrix3, SMatrix, SVector};

use super::error::FemError;
use super::lamellar::TransverselyIsotropic;
use crate::mesh::Region;

/// A symmetric tensor in Voigt order (xx, yy, zz, xy, yz, zx); strains with engineering shears.
pub type Voigt = SVector<f64, 6>;

/// A material tangent (d stress / d strain) in Voigt form.
pub type Tangent = SMatrix<f64, 6, 6>;

/// Zero strain: where a law's small-strain tangent is taken.
pub const NO_STRAIN: Voigt = Voigt::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0);

/// A constitutive law: the stress at a strain and the tangent there.
pub trait MaterialLaw: Send + Sync + std::fmt::Debug {
    /// The stress at `strain`.
    fn stress(&self, strain: &Voigt) -> Voigt;
    /// d stress / d strain at `strain`.
    fn tangent(&self, strain: &Voigt) -> Tangent;
    /// The Lame constants (lambda, mu) where the law is linear and isotropic: the small-strain element
    /// kernels have a closed form for that case alone. None for any other law.
    fn isotropic_lame(&self) -> Option<Lame>;
    /// The law where it is the lamellar cornea's (linear, transversely isotropic about each element's
    /// through-thickness direction), which the small-strain kernels integrate element by element.
    fn lamellar(&self) -> Option<&TransverselyIsotropic> {
        None
    }
}

/// What the small-strain kernels integrate for one region's law.
#[derive(Debug, Clone, PartialEq)]
pub enum SmallStrain {
    /// Linear isotropic: the closed form.
    Isotropic(Lame),
    /// Linear transversely isotropic: B-bar^T D B-bar with D rotated into each element's frame.
    Lamellar(Box<TransverselyIsotropic>),
}

/// The two constants of linear isotropic elasticity, as the closed-form element kernels take them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lame {
    pub lambda: f64,
    pub mu: f64,
}

/// What the small-strain element kernels integrate for `law`, or why they cannot.
pub fn small_strain(law: &dyn MaterialLaw) -> Result<SmallStrain, FemError> {
    if let Some(lame) = law.isotropic_lame() {
        return Ok(SmallStrain::Isotropic(lame));
    }
    law.lamellar().map(|l| SmallStrain::Lamellar(Box::new(*l))).ok_or_else(|| {
        FemError::Invalid(format!(
            "{law:?}: the small-strain element kernels take linear elasticity only (isotropic or lamellar)"
        ))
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
        self.d * strain
    }

    fn tangent(&self, _strain: &Voigt) -> Tangent {
        self.d
    }

    fn isotropic_lame(&self) -> Option<Lame> {
        Some(Lame { lambda: self.d[(0, 1)], mu: self.d[(3, 3)] })
    }
}

/// The law of each region of a mesh (cornea, limbus, sclera; `mesh::Region`).
#[derive(Debug, Clone)]
pub struct Materials {
    laws: [std::sync::Arc<dyn MaterialLaw>; 3],
}

impl Materials {
    /// One law for every region.
    pub fn uniform(law: impl MaterialLaw + 'static) -> Self {
        let law: std::sync::Arc<dyn MaterialLaw> = std::sync::Arc::new(law);
        Materials { laws: [law.clone(), law.clone(), law] }
    }

    /// These laws, in `Region::ALL` order.
    pub fn from_laws(laws: [std::sync::Arc<dyn MaterialLaw>; 3]) -> Self {
        Materials { laws }
    }

    /// A law per region, in `Region::ALL` order.
    pub fn per_region(
        cornea: impl MaterialLaw + 'static,
        limbus: impl MaterialLaw + 'static,
        sclera: impl MaterialLaw + 'static,
    ) -> Self {
        Materials { laws: [std::sync::Arc::new(cornea), std::sync::Arc::new(limbus), std::sync::Arc::new(sclera)] }
    }

    pub fn law(&self, region: Region) -> &dyn MaterialLaw {
        self.laws[region.index()].as_ref()
    }

    /// What the small-strain kernels integrate for each region, or why a law cannot be.
    pub fn small_strain(&self) -> Result<[SmallStrain; 3], FemError> {
        Ok([
            small_strain(self.law(Region::Cornea))?,
            small_strain(self.law(Region::Limbus))?,
            small_strain(self.law(Region::Sclera))?,
        ])
    }

    /// Each region's small-strain tangent: what element matrices integrated for these laws depend on.
    pub fn tangents(&self) -> [Tangent; 3] {
        Region::ALL.map(|r| self.law(r).tangent(&NO_STRAIN))
    }
}

/// Elasticity matrix (Voigt order xx, yy, zz, xy, yz, zx; engineering shear strains).
fn isotropic_d(young_mpa: f64, poisson: f64) -> Tangent {
    let (e, nu) = (young_mpa, poisson);
    let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let mu = e / (2.0 * (1.0 + nu));
    let mut d = Tangent::zeros();
    for i in 0..3 {
        for j in 0..3 {
            d[(i, j)] = lambda;
        }
        d[(i, i)] = lambda + 2.0 * mu;
        d[(i + 3, i + 3)] = mu;
    }
    d
}

/// Principal values of a symmetric tensor given in Voigt order (xx, yy, zz, xy, yz, zx), largest first.
pub fn principal_values(s: &Voigt) -> [f64; 3] {
    let t = Matrix3::new(s[0], s[3], s[5], s[3], s[1], s[4], s[5], s[4], s[2]);
    let mut v: [f64; 3] = t.symmetric_eigenvalues().into();
    v.sort_by(|a, b| b.total_cmp(a));
    v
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
        let v = principal_values(&Voigt::from([xx, yy, -2.0, xy, 0.0, 0.0]));
        assert!((v[0] - 3.0).abs() < 1e-12 && (v[1] - 1.0).abs() < 1e-12 && (v[2] + 2.0).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn linear_elastic_law_gives_uniaxial_stress() {
        let (e, nu) = (3.0, 0.45);
        let law = LinearElastic::new(e, nu);
        // Uniaxial stress sigma_xx = 1: strains (1/E, -nu/E, -nu/E).
        let eps = Voigt::from([1.0 / e, -nu / e, -nu / e, 0.0, 0.0, 0.0]);
        let sigma = law.stress(&eps);
        assert!((sigma[0] - 1.0).abs() < 1e-12 && sigma[1].abs() < 1e-12 && sigma[2].abs() < 1e-12);
        assert!(sigma.rows(3, 3).iter().all(|s| s.abs() < 1e-12));
        // The tangent is the stress's derivative, and the Lame constants are its entries.
        let d = law.tangent(&eps);
        let lame = law.isotropic_lame().expect("isotropic");
        assert_eq!((d[(0, 1)], d[(3, 3)]), (lame.lambda, lame.mu));
        assert!((lame.mu - e / (2.0 * (1.0 + nu))).abs() < 1e-12);
        for c in 0..6 {
            let mut step = eps;
            step[c] += 1e-3;
            let s = law.stress(&step);
            for r in 0..6 {
                assert!(((s[r] - sigma[r]) / 1e-3 - d[(r, c)]).abs() < 1e-9, "tangent ({r}, {c})");
            }
        }
    }
}
