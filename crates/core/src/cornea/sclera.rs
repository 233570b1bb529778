//! The scleral shell that carries the cornea's edge (boundary "sclera"): its parameters with their
//! literature defaults. The geometry they describe beyond the limbus is `wall`'s:
//!
//! The in-plane parameter of the mesh is the corneal (x, y) inside the limbus, where the cuts are drawn,
//! and continues outside it by arc length along each meridian: a planar point at radius u > R_L and polar
//! angle theta sits at meridional arc length s = u - R_L past the limbus. So the shell can reach and pass
//! the equator (a projection on the x-y plane could not).
//!
//! Past the limbus each meridian's profile turns, over the limbal zone, from the cornea's own
//! continuation (its slope and curvature at the limbus) into an arc of the sphere's radius centred near
//! the optical axis; the thickness blends from the cornea's limbal thickness to the sclera's, which then
//! thins linearly to the equator. The blends are quintic smoothsteps, so surface and thickness are
//! continuous with continuous slope (no kink or step) at both ends of the zone. The thickness is measured
//! along the inward normal of the blended surface, as the cornea's is along its own.

use crate::tissue::Material;

/// A shell region with a material of its own, and how the patient file names its fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShellRegion {
    Limbus,
    Sclera,
}

impl ShellRegion {
    /// The patient-file name of field `name` of this region's `material`: the linear model's shorthand
    /// (`sclera.young_mpa`, `sclera.limbus_poisson`) or the field inside the region's material object
    /// (`sclera.material.k1`, `sclera.limbus_material.kappa`).
    pub fn field(self, material: &Material, name: &str) -> String {
        if material.is_linear() { self.linear_field(name) } else { format!("{}.{name}", self.material_field()) }
    }

    /// The patient-file name of the linear model's field `name` (`young_mpa`, `poisson`) in this region.
    pub fn linear_field(self, name: &str) -> String {
        match self {
            ShellRegion::Sclera => format!("sclera.{name}"),
            ShellRegion::Limbus => format!("sclera.limbus_{name}"),
        }
    }

    /// The patient-file name of the region's material object.
    pub fn material_field(self) -> &'static str {
        match self {
            ShellRegion::Sclera => "sclera.material",
            ShellRegion::Limbus => "sclera.limbus_material",
        }
    }
}

/// Parameters of the scleral shell (patient file `"sclera"`; every field optional).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(from = "ShellRecord")]
pub struct ScleraShell {
    /// Radius of the sphere the sclera follows (mm).
    pub radius_mm: f64,
    /// Scleral thickness where the limbal zone ends (mm).
    pub thickness_limbus_mm: f64,
    /// Thickness at the equator, reached linearly in the polar angle (mm); constant beyond.
    pub thickness_equator_mm: f64,
    /// Polar angle at the globe's centre, from the optical axis, of the shell's far edge (deg).
    pub extent_deg: f64,
    /// Arc length over which cornea and sclera blend (mm); the limbus region of the materials.
    pub limbus_zone_mm: f64,
    /// The sclera's material: any model the cornea takes (`Material`); linear by default.
    pub material: Material,
    /// The limbal zone's material.
    pub limbus_material: Material,
}

/// A shell as saved (an autosave's settings): today's form, or the form before the regions took any model,
/// whose moduli were four numbers of linear elasticity.
#[derive(serde::Deserialize)]
struct ShellRecord {
    radius_mm: f64,
    thickness_limbus_mm: f64,
    thickness_equator_mm: f64,
    extent_deg: f64,
    limbus_zone_mm: f64,
    material: Option<Material>,
    limbus_material: Option<Material>,
    young_mpa: Option<f64>,
    poisson: Option<f64>,
    limbus_young_mpa: Option<f64>,
    limbus_poisson: Option<f64>,
}

impl From<ShellRecord> for ScleraShell {
    fn from(r: ShellRecord) -> Self {
        let d = ScleraShell::default();
        let linear = |e: Option<f64>, nu: Option<f64>, default: Material| match default {
            Material::Linear { young_mpa, poisson } => {
                Material::Linear { young_mpa: e.unwrap_or(young_mpa), poisson: nu.unwrap_or(poisson) }
            }
            m => m,
        };
        ScleraShell {
            radius_mm: r.radius_mm,
            thickness_limbus_mm: r.thickness_limbus_mm,
            thickness_equator_mm: r.thickness_equator_mm,
            extent_deg: r.extent_deg,
            limbus_zone_mm: r.limbus_zone_mm,
            material: r.material.unwrap_or_else(|| linear(r.young_mpa, r.poisson, d.material)),
            limbus_material: r
                .limbus_material
                .unwrap_or_else(|| linear(r.limbus_young_mpa, r.limbus_poisson, d.limbus_material)),
        }
    }
}

/// The allowed values of each field (inclusive), checked by `ScleraShell::check`.
pub const RADIUS_RANGE_MM: (f64, f64) = (9.0, 16.0);
pub const THICKNESS_RANGE_MM: (f64, f64) = (0.2, 2.0);
pub const EXTENT_RANGE_DEG: (f64, f64) = (50.0, 150.0);
pub const LIMBUS_ZONE_RANGE_MM: (f64, f64) = (0.2, 3.0);

impl Default for ScleraShell {
    /// Sphere of 12 mm; 0.8 mm thick behind the limbus (AS-OCT in vivo, 0.7-0.8 mm behind the scleral
    /// spur) thinning to 0.5 mm at the equator (Olsen 1998: 0.39 +- 0.17 mm); the shell 30 deg past the
    /// equator (the cornea's answer changes by about 1 % from there to 150 deg, docs/validation.md);
    /// a 1 mm limbal zone (the limbal collagen turns circumferential over 1-2 mm, Newton & Meek 1998);
    /// limbus and sclera 3.6 and 4 times the default cornea's 3 MPa (Srodka & Pierscionek 2008).
    fn default() -> Self {
        ScleraShell {
            radius_mm: 12.0,
            thickness_limbus_mm: 0.8,
            thickness_equator_mm: 0.5,
            extent_deg: 120.0,
            limbus_zone_mm: 1.0,
            material: Material::Linear { young_mpa: 12.0, poisson: 0.45 },
            limbus_material: Material::Linear { young_mpa: 10.8, poisson: 0.45 },
        }
    }
}

impl ScleraShell {
    /// The material of a shell region.
    pub fn region(&self, region: ShellRegion) -> &Material {
        match region {
            ShellRegion::Sclera => &self.material,
            ShellRegion::Limbus => &self.limbus_material,
        }
    }

    pub fn region_mut(&mut self, region: ShellRegion) -> &mut Material {
        match region {
            ShellRegion::Sclera => &mut self.material,
            ShellRegion::Limbus => &mut self.limbus_material,
        }
    }

    /// Why these parameters cannot make a shell for an eye whose limbus has the radius `limbus_radius_mm`,
    /// naming the field (as in the patient file).
    pub fn check(&self, limbus_radius_mm: f64) -> Result<(), (String, String)> {
        let within = |field: &str, v: f64, (lo, hi): (f64, f64), what: &str| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err((field.to_string(), format!("{v} is not a valid {what}: it must lie in {lo}..{hi}")))
            }
        };
        within("sclera.radius_mm", self.radius_mm, RADIUS_RANGE_MM, "scleral radius in mm")?;
        within("sclera.thickness_limbus_mm", self.thickness_limbus_mm, THICKNESS_RANGE_MM, "thickness in mm")?;
        within("sclera.thickness_equator_mm", self.thickness_equator_mm, THICKNESS_RANGE_MM, "thickness in mm")?;
        within("sclera.extent_deg", self.extent_deg, EXTENT_RANGE_DEG, "extent in degrees")?;
        within("sclera.limbus_zone_mm", self.limbus_zone_mm, LIMBUS_ZONE_RANGE_MM, "limbal zone in mm")?;
        for region in [ShellRegion::Sclera, ShellRegion::Limbus] {
            let material = self.region(region);
            material.check().map_err(|(name, why)| (region.field(material, name), why))?;
        }
        let rl = limbus_radius_mm;
        let limbus_deg = (rl / self.radius_mm).asin().to_degrees();
        let zone_deg = (self.limbus_zone_mm / self.radius_mm).to_degrees();
        if self.extent_deg < limbus_deg + zone_deg + 10.0 {
            return Err((
                "sclera.extent_deg".to_string(),
                format!(
                    "the shell must reach at least 10 deg past the limbal zone, which ends at {:.1} deg on this sphere",
                    limbus_deg + zone_deg
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn impossible_shells_name_their_field() {
        let eye = crate::cornea::Eye::seed_linear();
        let bad = |f: fn(&mut ScleraShell)| {
            let mut s = ScleraShell::default();
            f(&mut s);
            s.check(eye.limbus_radius_mm()).expect_err("refused").0
        };
        assert_eq!(bad(|s| s.radius_mm = 6.0), "sclera.radius_mm");
        assert_eq!(bad(|s| (s.limbus_zone_mm, s.extent_deg) = (3.0, 50.0)), "sclera.extent_deg");
        assert_eq!(bad(|s| s.radius_mm = f64::NAN), "sclera.radius_mm");
        assert_eq!(bad(|s| s.extent_deg = 35.0), "sclera.extent_deg");
        assert_eq!(bad(|s| s.thickness_equator_mm = 0.0), "sclera.thickness_equator_mm");
        assert_eq!(bad(|s| s.material = Material::Linear { young_mpa: -1.0, poisson: 0.45 }), "sclera.young_mpa");
        assert_eq!(bad(|s| s.limbus_zone_mm = 5.0), "sclera.limbus_zone_mm");
    }

    #[test]
    fn a_saved_shell_reads_back_and_one_saved_with_four_moduli_still_reads() {
        let shell = ScleraShell { limbus_material: Material::published_hgo(), ..ScleraShell::default() };
        let text = serde_json::to_string(&shell).expect("serialises");
        assert_eq!(serde_json::from_str::<ScleraShell>(&text).expect("reads back"), shell);
        let old = r#"{"radius_mm": 12.0, "thickness_limbus_mm": 0.8, "thickness_equator_mm": 0.5,
            "extent_deg": 120.0, "limbus_zone_mm": 1.0, "young_mpa": 20.0, "poisson": 0.45,
            "limbus_young_mpa": 9.0, "limbus_poisson": 0.4}"#;
        let read: ScleraShell = serde_json::from_str(old).expect("the earlier form reads");
        assert_eq!(read.material, Material::Linear { young_mpa: 20.0, poisson: 0.45 });
        assert_eq!(read.limbus_material, Material::Linear { young_mpa: 9.0, poisson: 0.4 });
    }
}
