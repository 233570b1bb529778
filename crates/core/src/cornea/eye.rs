//! The patient's eye: anterior and posterior surfaces, limbus, material, intraocular pressure, boundary.

use std::sync::Arc;

use super::conic::{Conic, ToricConic};
use super::elevation_grid::ElevationGrid;
use super::sclera::ScleraShell;
use super::surface::{Sag, Surface, normal_of};
use super::topography::ReconstructedSurface;
use super::zernike::{ZernikeTerm, zernike_elevation};
use crate::tissue::{Material, REFERENCE_AGE_YEARS, Reference};

pub use crate::units::MMHG_TO_MPA;

/// The IOP the model accepts (mmHg), wherever it is entered (patient file, planner panel), like the
/// material's ranges (`tissue::YOUNG_MPA_RANGE`).
pub const IOP_MMHG_RANGE: (f64, f64) = (1.0, 80.0);

/// The base shape of the anterior surface.
#[derive(Debug, Clone)]
pub enum AnteriorShape {
    Conic(Conic),
    Toric(ToricConic),
    /// Reconstructed from topographer curvature per meridian; `source` is the file it came from.
    Topography {
        surface: Arc<ReconstructedSurface>,
        source: String,
    },
    /// Interpolated from a topographer elevation grid.
    ElevationGrid {
        surface: Arc<ElevationGrid>,
        source: String,
    },
}

/// Zernike terms added to the anterior elevation over a normalisation disk.
#[derive(Debug, Clone, PartialEq)]
pub struct ZernikeSet {
    pub radius_mm: f64,
    pub terms: Vec<ZernikeTerm>,
}

/// The anterior corneal surface: a base shape plus optional Zernike irregularity.
#[derive(Debug, Clone)]
pub struct Anterior {
    pub shape: AnteriorShape,
    pub zernike: Option<ZernikeSet>,
}

impl Anterior {
    fn base(&self) -> &dyn Surface {
        match &self.shape {
            AnteriorShape::Conic(c) => c,
            AnteriorShape::Toric(t) => t,
            AnteriorShape::Topography { surface, .. } => surface.as_ref(),
            AnteriorShape::ElevationGrid { surface, .. } => surface.as_ref(),
        }
    }

    /// One line saying what the surface is, for labels on results.
    pub fn describe(&self) -> String {
        let base = match &self.shape {
            AnteriorShape::Conic(c) => format!("conic R {:.3} mm Q {:.3}", c.radius_mm, c.q),
            AnteriorShape::Toric(t) => format!(
                "toric R {:.3}/{:.3} mm steep at {:.0} deg",
                t.flat_radius_mm, t.steep_radius_mm, t.steep_axis_deg
            ),
            AnteriorShape::Topography { source, surface } => {
                format!("topography {source} ({} meridians)", surface.meridian_count())
            }
            AnteriorShape::ElevationGrid { source, .. } => format!("elevation grid {source}"),
        };
        match &self.zernike {
            Some(z) if !z.terms.is_empty() => {
                format!("{base} + {} Zernike term(s) over {} mm", z.terms.len(), z.radius_mm)
            }
            _ => base,
        }
    }
}

impl Surface for Anterior {
    fn sag(&self, x: f64, y: f64) -> Sag {
        let b = self.base().sag(x, y);
        match &self.zernike {
            // Zernike terms raise the elevation, so they lower the sag.
            Some(z) => b - zernike_elevation(z.radius_mm, &z.terms, x, y),
            None => b,
        }
    }

    fn extent_radius_mm(&self) -> f64 {
        self.base().extent_radius_mm()
    }
}

/// How the posterior surface is made.
#[derive(Debug, Clone, PartialEq)]
pub enum Posterior {
    /// Its own conic, apex `central_thickness_mm` behind the anterior apex.
    Conic { conic: Conic, central_thickness_mm: f64 },
    /// Anterior surface offset inwards along its normal by a thickness growing quadratically with radius
    /// from `central_mm` at the apex to `peripheral_mm` at the limbus (pachymetry is measured along the normal).
    ThicknessProfile { central_mm: f64, peripheral_mm: f64 },
}

/// Support at the limbus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Boundary {
    /// Limbal ring held in place but free to rotate (the seed's support).
    Hinged,
    /// Limbal face fully fixed.
    Clamped,
    /// The cornea continues into a scleral shell (`Eye::sclera`), whose far edge slides along the rays
    /// from the globe's centre.
    Sclera,
}

impl Boundary {
    /// The name the patient file and the labels use.
    pub fn name(self) -> &'static str {
        match self {
            Boundary::Hinged => "hinged",
            Boundary::Clamped => "clamped",
            Boundary::Sclera => "sclera",
        }
    }
}

/// Everything about the patient that the model is computed from.
#[derive(Debug, Clone)]
pub struct Eye {
    pub name: String,
    pub anterior: Anterior,
    pub posterior: Posterior,
    pub limbus_diameter_mm: f64,
    pub material: Material,
    pub iop_mmhg: f64,
    pub boundary: Boundary,
    /// The scleral shell and its materials, modelled when `boundary` is `Sclera`; kept with the other
    /// boundaries too, so switching the boundary back and forth loses none of its parameters.
    pub sclera: ScleraShell,
    /// The geometry the models inflate from (`fem::reference`).
    pub reference: Reference,
    /// The patient's age (years), which moves the cornea's law along Knox Cartwright's line
    /// (`Material::at_age`); None: the calibration's reference age, `tissue::REFERENCE_AGE_YEARS`.
    pub age_years: Option<f64>,
}

impl Eye {
    /// Whether every region the model has is linear elastic (then it is solved by the linear solve, else
    /// by Newton's method with the linear regions neo-Hookean of their constants).
    pub fn is_linear(&self) -> bool {
        self.material.is_linear()
            && (self.boundary != Boundary::Sclera
                || (self.sclera.material.is_linear() && self.sclera.limbus_material.is_linear()))
    }

    /// The built-in schematic eye (Navarro / Le Grand values from DESIGN.md), its cornea the Demiray law
    /// calibrated to inflation data and inflated from the recovered stress-free shape: the model that gives
    /// the published cadaver effects at their size (docs/validation.md), where the seed's linear cornea
    /// (`seed_linear`) gives about half of them.
    pub fn default_eye() -> Self {
        Eye {
            name: "default schematic eye".into(),
            material: Material::CALIBRATED_DEMIRAY,
            reference: Reference::StressFree,
            ..Eye::seed_linear()
        }
    }

    /// The same schematic eye with the seed's cornea: linear elastic, E 3 MPa, nu 0.45, from the measured
    /// shape (the default before the calibration; `"material": {"model": "linear"}, "reference":
    /// "as-measured"` in a patient file). One linear solve per model, which is what most tests of the
    /// mechanics need.
    pub fn seed_linear() -> Self {
        Eye {
            name: "seed linear schematic eye".into(),
            anterior: Anterior { shape: AnteriorShape::Conic(Conic::new(7.72, -0.26)), zernike: None },
            posterior: Posterior::ThicknessProfile { central_mm: 0.55, peripheral_mm: 0.70 },
            limbus_diameter_mm: 11.7,
            material: Material::SEED_LINEAR,
            iop_mmhg: 15.0,
            boundary: Boundary::Hinged,
            sclera: ScleraShell::default(),
            reference: Reference::AsMeasured,
            age_years: None,
        }
    }

    /// The age the model takes (years): the patient's, else the calibration's reference age.
    pub fn age(&self) -> f64 {
        self.age_years.unwrap_or(REFERENCE_AGE_YEARS)
    }

    /// The cornea's law at the patient's age (`Material::at_age`): the law the model solves.
    pub fn aged_material(&self) -> Material {
        self.material.at_age(self.age())
    }

    pub fn limbus_radius_mm(&self) -> f64 {
        0.5 * self.limbus_diameter_mm
    }

    pub fn iop_mpa(&self) -> f64 {
        self.iop_mmhg * MMHG_TO_MPA
    }

    /// Thickness profile value at anterior radial distance r (profile posterior only).
    fn profile_thickness(&self, central: f64, peripheral: f64, r: f64) -> f64 {
        let rho = r / self.limbus_radius_mm();
        central + (peripheral - central) * rho * rho
    }

    /// The posterior point reached from the anterior point over (x, y) along the inward anterior normal,
    /// and the distance travelled (the local thickness along the thickness direction).
    pub fn posterior_below(&self, x: f64, y: f64) -> ([f64; 3], f64) {
        let a = self.anterior.point(x, y);
        let n = self.anterior.normal(x, y);
        let t = match &self.posterior {
            Posterior::ThicknessProfile { central_mm, peripheral_mm } => {
                self.profile_thickness(*central_mm, *peripheral_mm, x.hypot(y))
            }
            Posterior::Conic { conic, central_thickness_mm } => {
                // Newton on f(t) = z(t) + sag_post(x(t), y(t)) along the ray a - t n.
                let mut t = *central_thickness_mm;
                for _ in 0..50 {
                    let p = [a[0] - t * n[0], a[1] - t * n[1], a[2] - t * n[2]];
                    let d = conic.sag(p[0], p[1]);
                    let f = p[2] + central_thickness_mm + d.s;
                    let df = -n[2] - d.sx * n[0] - d.sy * n[1];
                    let step = f / df;
                    t -= step;
                    if step.abs() < 1e-13 {
                        break;
                    }
                }
                t
            }
        };
        ([a[0] - t * n[0], a[1] - t * n[1], a[2] - t * n[2]], t)
    }

    /// Posterior sag (mm below the anterior apex plane) at (x, y).
    pub fn posterior_sag_value(&self, x: f64, y: f64) -> f64 {
        match &self.posterior {
            Posterior::Conic { conic, central_thickness_mm } => central_thickness_mm + conic.sag(x, y).s,
            Posterior::ThicknessProfile { .. } => {
                // Find the anterior point whose normal offset lands over (x, y): the map is a small
                // perturbation of the identity (contraction factor about thickness / radius), so iterate.
                let (mut u, mut v) = (x, y);
                let mut p = self.posterior_below(u, v).0;
                for _ in 0..60 {
                    let (du, dv) = (x - p[0], y - p[1]);
                    u += du;
                    v += dv;
                    p = self.posterior_below(u, v).0;
                    if du.abs() + dv.abs() < 1e-14 {
                        break;
                    }
                }
                -p[2]
            }
        }
    }

    /// The posterior surface as a `Surface` (for optics and checks).
    pub fn posterior_surface(&self) -> PosteriorSurface<'_> {
        PosteriorSurface { eye: self }
    }

    /// Short label of what a result is computed from.
    pub fn describe(&self) -> String {
        let post = match &self.posterior {
            Posterior::Conic { conic, central_thickness_mm } => {
                format!("posterior conic R {:.2} Q {:.2}, CCT {:.3} mm", conic.radius_mm, conic.q, central_thickness_mm)
            }
            Posterior::ThicknessProfile { central_mm, peripheral_mm } => {
                format!("thickness {central_mm:.3}/{peripheral_mm:.3} mm")
            }
        };
        let material = match self.material {
            Material::Linear { young_mpa, poisson } => format!("linear E {young_mpa} MPa nu {poisson}"),
            m => m.describe(),
        };
        format!(
            "{}: {}; {post}; limbus {:.2} mm; {material}; IOP {} mmHg; {}; {} reference",
            self.name,
            self.anterior.describe(),
            self.limbus_diameter_mm,
            self.iop_mmhg,
            match self.boundary {
                Boundary::Sclera => {
                    let s = &self.sclera;
                    let moduli = match (s.limbus_material, s.material) {
                        (Material::Linear { young_mpa: limbus, .. }, Material::Linear { young_mpa: sclera, .. }) => {
                            format!("E {limbus}/{sclera} MPa (limbus/sclera)")
                        }
                        (limbus, sclera) => format!("limbus {}, sclera {}", limbus.describe(), sclera.describe()),
                    };
                    format!(
                        "sclera R {} mm, {}/{} mm thick to {} deg, {moduli}, zone {} mm",
                        s.radius_mm, s.thickness_limbus_mm, s.thickness_equator_mm, s.extent_deg, s.limbus_zone_mm
                    )
                }
                b => b.name().to_string(),
            },
            self.reference.name()
        ) + &self.age_years.map(|a| format!("; age {a} years")).unwrap_or_default()
    }
}

/// View of an eye's posterior surface (sag derivatives by central differences of the exact sag: the
/// offset surface has no closed form).
#[derive(Debug, Clone, Copy)]
pub struct PosteriorSurface<'a> {
    eye: &'a Eye,
}

impl Surface for PosteriorSurface<'_> {
    fn sag(&self, x: f64, y: f64) -> Sag {
        let h = 1e-3;
        let f = |dx: f64, dy: f64| self.eye.posterior_sag_value(x + dx, y + dy);
        let c = f(0.0, 0.0);
        let (xp, xm, yp, ym) = (f(h, 0.0), f(-h, 0.0), f(0.0, h), f(0.0, -h));
        Sag {
            s: c,
            sx: (xp - xm) / (2.0 * h),
            sy: (yp - ym) / (2.0 * h),
            sxx: (xp - 2.0 * c + xm) / (h * h),
            syy: (yp - 2.0 * c + ym) / (h * h),
            sxy: (f(h, h) - f(h, -h) - f(-h, h) + f(-h, -h)) / (4.0 * h * h),
        }
    }

    fn extent_radius_mm(&self) -> f64 {
        self.eye.limbus_radius_mm()
    }

    fn normal(&self, x: f64, y: f64) -> [f64; 3] {
        normal_of(&self.sag(x, y))
    }
}

/// Built-in schematic eyes for the planner's patient panel (no patient file needed).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SchematicEye {
    /// R 7.72 mm, Q -0.26, 0.55/0.70 mm (the default eye).
    Default,
    /// A steep cornea: R 7.3 mm (46.2 D), Q -0.26.
    Steep,
    /// A flat cornea: R 8.2 mm (41.2 D), Q -0.26.
    Flat,
    /// With-the-rule astigmatism: steep 7.6 mm at 90 deg, flat 7.85 mm (about 1.4 D of cylinder).
    WithTheRule,
    /// A thin cornea: 0.48 mm centrally, 0.62 mm at the limbus.
    Thin,
}

impl SchematicEye {
    pub const ALL: [SchematicEye; 5] =
        [SchematicEye::Default, SchematicEye::Steep, SchematicEye::Flat, SchematicEye::WithTheRule, SchematicEye::Thin];

    /// The name the command line takes (`--patient steep`), as in the autosave file.
    pub fn name(self) -> &'static str {
        match self {
            SchematicEye::Default => "default",
            SchematicEye::Steep => "steep",
            SchematicEye::Flat => "flat",
            SchematicEye::WithTheRule => "with-the-rule",
            SchematicEye::Thin => "thin",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            SchematicEye::Default => "default schematic eye",
            SchematicEye::Steep => "steep schematic eye (R 7.3)",
            SchematicEye::Flat => "flat schematic eye (R 8.2)",
            SchematicEye::WithTheRule => "with-the-rule toric eye (7.6/7.85 @ 90)",
            SchematicEye::Thin => "thin schematic eye (0.48/0.62 mm)",
        }
    }

    pub fn eye(self) -> Eye {
        let mut eye = Eye::default_eye();
        eye.name = self.label().into();
        match self {
            SchematicEye::Default => {}
            SchematicEye::Steep => eye.anterior.shape = AnteriorShape::Conic(Conic::new(7.3, -0.26)),
            SchematicEye::Flat => eye.anterior.shape = AnteriorShape::Conic(Conic::new(8.2, -0.26)),
            SchematicEye::WithTheRule => {
                eye.anterior.shape = AnteriorShape::Toric(ToricConic {
                    steep_radius_mm: 7.6,
                    flat_radius_mm: 7.85,
                    steep_axis_deg: 90.0,
                    q_steep: -0.26,
                    q_flat: -0.26,
                })
            }
            SchematicEye::Thin => eye.posterior = Posterior::ThicknessProfile { central_mm: 0.48, peripheral_mm: 0.62 },
        }
        eye
    }
}

#[cfg(test)]
mod tests {
    use super::SchematicEye;

    #[test]
    fn a_schematic_eye_s_command_line_name_is_its_autosave_name() {
        for e in SchematicEye::ALL {
            assert_eq!(serde_json::to_string(&e).expect("serialises"), format!("\"{}\"", e.name()));
        }
    }
}
