//! What fem solves, independent of where it came from: each region's law, the support at the limbus, the
//! pressure, and the configuration the mesh's nodes are. The model stage (`crate::model`) builds it from the
//! patient's eye once; everything in fem works from it, so fem never reads the patient.

use std::fmt;
use std::sync::Arc;

use super::error::FemError;
use crate::tissue::{Material, Reference};
use crate::units::MMHG_TO_MPA;

/// The mid-thickness ring of the limbus the hinge rotates about.
pub trait Rim: Send + Sync {
    /// The ring's point over the limbal point at polar angle `phi` (rad).
    fn mid_thickness(&self, phi: f64) -> [f64; 3];
}

/// The eye wall's through-thickness directions, along which the scleral shell's far edge slides.
pub trait WallNormals: Send + Sync {
    /// The wall's through-thickness direction (not necessarily unit) over in-plane point `planar`.
    fn through_thickness(&self, planar: [f64; 2]) -> [f64; 3];
}

/// A region's law and the name its input gives it (for errors: `material`, `sclera.material`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionLaw {
    pub material: Material,
    pub field: &'static str,
}

/// How the limbus is held.
#[derive(Clone)]
pub enum Support {
    /// The limbal face fully fixed.
    Clamped,
    /// Each limbal column stays straight and rotates about the tangent of the rim.
    Hinged(Arc<dyn Rim>),
    /// The cornea continues into a scleral shell with its own laws, whose far edge slides along the wall.
    Shell { wall: Arc<dyn WallNormals>, limbus: RegionLaw, sclera: RegionLaw },
}

impl fmt::Debug for Support {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Support::Clamped => write!(f, "Clamped"),
            Support::Hinged(_) => write!(f, "Hinged"),
            Support::Shell { limbus, sclera, .. } => {
                f.debug_struct("Shell").field("limbus", limbus).field("sclera", sclera).finish()
            }
        }
    }
}

/// One model of the eye, as fem solves it.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The cornea's law.
    pub cornea: RegionLaw,
    pub support: Support,
    /// The pressure on the posterior surface (mmHg), positive (`Problem::new`).
    iop_mmhg: f64,
    /// The limbus's radius (mm), which orients the fibre laws' lamellae; positive.
    limbus_radius_mm: f64,
    /// Whether the mesh's nodes are the loaded shape to recover the stress-free one from (`fem::reference`).
    pub reference: Reference,
}

impl Problem {
    /// A problem with a positive IOP and limbus; each law's constants are checked where it is solved
    /// (`fem::materials`, `fem::laws`).
    pub fn new(
        cornea: RegionLaw,
        support: Support,
        iop_mmhg: f64,
        limbus_radius_mm: f64,
        reference: Reference,
    ) -> Result<Self, FemError> {
        if !(iop_mmhg.is_finite() && iop_mmhg > 0.0) {
            return Err(FemError::Invalid(format!("IOP {iop_mmhg} mmHg must be positive")));
        }
        if !(limbus_radius_mm.is_finite() && limbus_radius_mm > 0.0) {
            return Err(FemError::Invalid(format!("limbus radius {limbus_radius_mm} mm must be positive")));
        }
        Ok(Problem { cornea, support, iop_mmhg, limbus_radius_mm, reference })
    }

    pub fn iop_mmhg(&self) -> f64 {
        self.iop_mmhg
    }

    pub fn limbus_radius_mm(&self) -> f64 {
        self.limbus_radius_mm
    }

    pub fn iop_mpa(&self) -> f64 {
        self.iop_mmhg * MMHG_TO_MPA
    }

    /// The laws of the regions the mesh has: the cornea, then the shell's limbus and sclera.
    pub fn region_laws(&self) -> Vec<RegionLaw> {
        match &self.support {
            Support::Shell { limbus, sclera, .. } => vec![self.cornea, *limbus, *sclera],
            _ => vec![self.cornea],
        }
    }

    /// Whether every region is linear elastic (then the linear solve runs, else Newton's method with the
    /// linear regions neo-Hookean of their constants).
    pub fn is_linear(&self) -> bool {
        self.region_laws().iter().all(|l| l.material.is_linear())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_problem_refuses_a_bad_pressure_or_limbus() {
        let law = RegionLaw { material: Material::Linear { young_mpa: 3.0, poisson: 0.45 }, field: "material" };
        let err = Problem::new(law, Support::Clamped, -1.0, 6.0, Reference::AsMeasured).unwrap_err();
        assert!(err.to_string().contains("IOP -1"), "{err}");
        let err = Problem::new(law, Support::Clamped, f64::NAN, 6.0, Reference::AsMeasured).unwrap_err();
        assert!(err.to_string().contains("IOP NaN"), "{err}");
        let err = Problem::new(law, Support::Clamped, 15.0, 0.0, Reference::AsMeasured).unwrap_err();
        assert!(err.to_string().contains("limbus radius 0"), "{err}");
        let ok = Problem::new(law, Support::Clamped, 15.0, 6.0, Reference::AsMeasured).expect("valid");
        assert!(ok.is_linear());
        assert_eq!(ok.iop_mpa(), 15.0 * MMHG_TO_MPA);
    }
}
