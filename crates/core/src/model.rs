//! The model stage: the patient's eye as the problem fem solves (each region's law, the support with the
//! limbus's geometry, the pressure, the reference). The one place where `cornea` meets `fem`, so fem never
//! reads the patient and the patient knows nothing of elements.

use std::sync::Arc;

use crate::cornea::{Boundary, Eye, ShellRegion, Surface};
use crate::fem::{FemError, Problem, RegionLaw, Rim, Support, WallNormals};

/// The problem of `eye`: its cornea's law at its age (`Material::at_age`), its support (the hinge about its own limbal rim, the clamp, or
/// the scleral shell with the shell's laws, checked with the shell), its IOP and its reference.
pub fn problem(eye: &Eye) -> Result<Problem, FemError> {
    let support = match eye.boundary {
        Boundary::Clamped => Support::Clamped,
        Boundary::Hinged => Support::Hinged(Arc::new(LimbalRim(eye.clone()))),
        Boundary::Sclera => {
            eye.sclera
                .check(eye.limbus_radius_mm())
                .map_err(|(field, message)| FemError::Invalid(format!("{field}: {message}")))?;
            let law = |region: ShellRegion| RegionLaw {
                material: *eye.sclera.region(region),
                field: region.material_field(),
            };
            Support::Shell {
                wall: Arc::new(EyeWall(eye.clone())),
                limbus: law(ShellRegion::Limbus),
                sclera: law(ShellRegion::Sclera),
            }
        }
    };
    // The patient file's constants are the reference age's; the model solves them at the patient's age.
    let cornea = RegionLaw { material: eye.aged_material(), field: "material" };
    Problem::new(cornea, support, eye.iop_mmhg, eye.limbus_radius_mm(), eye.reference)
}

/// The hinge's rim: the mid-thickness ring of the eye's own limbus.
struct LimbalRim(Eye);

impl Rim for LimbalRim {
    fn mid_thickness(&self, phi: f64) -> [f64; 3] {
        let eye = &self.0;
        let r = eye.limbus_radius_mm();
        let (x, y) = (r * phi.cos(), r * phi.sin());
        let a = eye.anterior.point(x, y);
        let (p, _) = eye.posterior_below(x, y);
        [0.5 * (a[0] + p[0]), 0.5 * (a[1] + p[1]), 0.5 * (a[2] + p[2])]
    }
}

/// The scleral shell's wall, whose columns the far edge slides along.
struct EyeWall(Eye);

impl WallNormals for EyeWall {
    fn through_thickness(&self, planar: [f64; 2]) -> [f64; 3] {
        self.0.wall().column(planar).1
    }
}

/// Meshes and problems of the default eye for fem's own tests, which would otherwise read the patient.
#[cfg(test)]
pub(crate) mod fixture {
    use super::*;
    use crate::mesh::{ElementOrder, Mesh, MeshOptions, Resolution, build};
    use crate::plan::{Plan, Preset};

    /// `plan` on the default eye at the preview resolution.
    pub fn preview_mesh(plan: &Plan, order: ElementOrder) -> Mesh {
        build(&Eye::seed_linear(), plan, &MeshOptions::new(Resolution::Preview, order)).expect("mesh")
    }

    /// RK 4 on the default eye at the preview resolution, hinged, with its problem.
    pub fn rk4_preview(order: ElementOrder) -> (Mesh, Problem) {
        (preview_mesh(&Preset::Rk4.plan(), order), problem(&Eye::seed_linear()).expect("problem"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_problem_carries_the_eye_s_support_laws_and_pressure() {
        let mut eye = Eye::seed_linear();
        let p = problem(&eye).expect("default eye");
        assert!(matches!(p.support, Support::Hinged(_)));
        assert_eq!(p.iop_mmhg(), eye.iop_mmhg);
        assert_eq!(p.cornea.material, eye.material);
        eye.boundary = Boundary::Sclera;
        let p = problem(&eye).expect("sclera");
        let Support::Shell { limbus, sclera, .. } = p.support else { panic!("shell support") };
        assert_eq!((limbus.material, sclera.material), (eye.sclera.limbus_material, eye.sclera.material));
        assert_eq!((limbus.field, sclera.field), ("sclera.limbus_material", "sclera.material"));
        eye.sclera.extent_deg = 1.0;
        let err = problem(&eye).unwrap_err().to_string();
        assert!(err.contains("sclera.extent_deg"), "{err}");
        eye.boundary = Boundary::Clamped;
        eye.iop_mmhg = 0.0;
        assert!(problem(&eye).unwrap_err().to_string().contains("IOP 0 mmHg"));
    }
}
