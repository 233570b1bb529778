//! The scleral shell that carries the cornea's edge (boundary "sclera"): its parameters with their
//! literature defaults, and the geometry of the corneo-scleral wall beyond the limbus.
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

use super::eye::{Eye, Material};
use super::surface::Surface;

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

/// Nodes and weights of 8-point Gauss-Legendre quadrature on [-1, 1].
const GAUSS_8: [(f64, f64); 8] = [
    (-0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
    (-0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (-0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (-0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.183_434_642_495_649_8, 0.362_683_783_378_362),
    (0.525_532_409_916_329, 0.313_706_645_877_887_3),
    (0.796_666_477_413_626_7, 0.222_381_034_453_374_47),
    (0.960_289_856_497_536_3, 0.101_228_536_290_376_26),
];

/// The quintic smoothstep on [0, 1]: value, slope and curvature 0 at 0 and 1 at 1 (slope, curvature 0).
fn smoothstep(t: f64) -> f64 {
    let t = t.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// The shell of one eye, resolved: where the sphere's centre lies.
#[derive(Debug, Clone, Copy)]
pub struct ShellGeometry<'a> {
    eye: &'a Eye,
    shell: ScleraShell,
    /// z of the globe's centre on the optical axis (mm; negative, inside the eye).
    pub centre_z: f64,
    /// Polar angle of the limbus on the sphere (rad).
    limbus_angle: f64,
}

impl<'a> ShellGeometry<'a> {
    /// The shell of `eye` with the parameters `shell` (checked by `ScleraShell::check`).
    pub fn new(eye: &'a Eye, shell: ScleraShell) -> Self {
        let rl = eye.limbus_radius_mm();
        // The sphere passes through the limbal ring at its mean height.
        let n = 36;
        let mean_z = (0..n)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / n as f64;
                eye.anterior.point(rl * a.cos(), rl * a.sin())[2]
            })
            .sum::<f64>()
            / n as f64;
        let limbus_angle = (rl / shell.radius_mm).asin();
        let centre_z = mean_z - shell.radius_mm * limbus_angle.cos();
        ShellGeometry { eye, shell, centre_z, limbus_angle }
    }

    /// The globe's centre.
    pub fn centre(&self) -> [f64; 3] {
        [0.0, 0.0, self.centre_z]
    }

    /// Planar radius of the shell's far edge (mm): the limbus plus the meridional arc to `extent_deg`.
    pub fn outer_radius_mm(&self) -> f64 {
        self.eye.limbus_radius_mm() + self.shell.radius_mm * (self.shell.extent_deg.to_radians() - self.limbus_angle)
    }

    /// Planar radius where the limbal zone ends.
    pub fn zone_radius_mm(&self) -> f64 {
        self.eye.limbus_radius_mm() + self.shell.limbus_zone_mm
    }

    /// The anterior surface at arc length `s` past the limbus on meridian `theta` (for s < 0, the
    /// cornea's circle of curvature, which the difference quotients of `column` read).
    ///
    /// The meridional profile is given by its slope angle below the horizontal, alpha(s), and integrated
    /// at unit speed: alpha blends from the cornea's (its angle at the limbus growing with its meridional
    /// curvature there) to the sphere's (the sphere's polar angle) across the zone, then grows at
    /// 1 / radius, an arc of the sphere's radius. Blending the angle, not the position, keeps the
    /// profile free of a wiggle (a blend of two positions turns past the sphere's direction in the
    /// middle of the zone, and the posterior surface nearly folds).
    fn anterior(&self, s: f64, theta: f64) -> [f64; 3] {
        let rl = self.eye.limbus_radius_mm();
        let (c, sn) = (theta.cos(), theta.sin());
        let limbal = self.eye.anterior.point(rl * c, rl * sn);
        let sag = self.eye.anterior.sag(rl * c, rl * sn);
        // The cornea's slope angle at the limbus and its meridional curvature there: the cornea continued
        // as the circle of that curvature, so slope and curvature are continuous at the limbus.
        let slope = sag.sx * c + sag.sy * sn;
        let second = sag.sxx * c * c + 2.0 * sag.sxy * c * sn + sag.syy * sn * sn;
        let (cornea_angle, cornea_curvature) = (slope.atan(), second / (1.0 + slope * slope).powf(1.5));
        let (radius, w) = (self.shell.radius_mm, self.shell.limbus_zone_mm);
        let angle = |t: f64| {
            let (cornea, sphere) = (cornea_angle + cornea_curvature * t, self.limbus_angle + t / radius);
            cornea + smoothstep(t / w) * (sphere - cornea)
        };
        // Radial and axial run over [0, s.min(w)] by 8-point Gauss-Legendre (the integrand is smooth).
        let zone_end = s.clamp(0.0, w);
        let (mut dr, mut dz) = (0.0, 0.0);
        if zone_end > 0.0 {
            for (x, wt) in GAUSS_8 {
                let t = 0.5 * zone_end * (1.0 + x);
                let a = angle(t);
                dr += 0.5 * zone_end * wt * a.cos();
                dz -= 0.5 * zone_end * wt * a.sin();
            }
        }
        if s < 0.0 {
            // The cornea's circle of curvature, backwards.
            let (a0, a1) = (cornea_angle, cornea_angle + cornea_curvature * s);
            if cornea_curvature.abs() > 1e-12 {
                dr = (a1.sin() - a0.sin()) / cornea_curvature;
                dz = (a1.cos() - a0.cos()) / cornea_curvature;
            } else {
                dr = s * a0.cos();
                dz = -s * a0.sin();
            }
        } else if s > w {
            // An arc of the sphere's radius on from the zone's end.
            let (a0, a1) = (angle(w), angle(w) + (s - w) / radius);
            dr += radius * (a1.sin() - a0.sin());
            dz += radius * (a1.cos() - a0.cos());
        }
        let r = rl + dr;
        [r * c, r * sn, limbal[2] + dz]
    }

    /// Thickness at arc length `s` past the limbus on meridian `theta`.
    fn thickness(&self, s: f64, theta: f64) -> f64 {
        let rl = self.eye.limbus_radius_mm();
        let cornea = self.eye.posterior_below(rl * theta.cos(), rl * theta.sin()).1;
        let phi = self.limbus_angle + s / self.shell.radius_mm;
        let span = std::f64::consts::FRAC_PI_2 - self.limbus_angle;
        let along = ((phi - self.limbus_angle) / span).clamp(0.0, 1.0);
        let sclera =
            self.shell.thickness_limbus_mm + along * (self.shell.thickness_equator_mm - self.shell.thickness_limbus_mm);
        cornea + smoothstep(s / self.shell.limbus_zone_mm) * (sclera - cornea)
    }

    /// Anterior point and the vector to the posterior point (thickness times the inward normal) of the
    /// column at arc length `s` past the limbus on meridian `theta`.
    pub fn column(&self, s: f64, theta: f64) -> ([f64; 3], [f64; 3]) {
        let a = self.anterior(s, theta);
        let h = 1e-5;
        let diff = |p: [f64; 3], q: [f64; 3]| [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
        let ds = diff(self.anterior(s + h, theta), self.anterior(s - h, theta));
        let dt = diff(self.anterior(s, theta + h), self.anterior(s, theta - h));
        let mut n = [ds[1] * dt[2] - ds[2] * dt[1], ds[2] * dt[0] - ds[0] * dt[2], ds[0] * dt[1] - ds[1] * dt[0]];
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        // Inward: towards the globe's centre.
        let inward = diff(self.centre(), a);
        let sign = if n[0] * inward[0] + n[1] * inward[1] + n[2] * inward[2] < 0.0 { -1.0 } else { 1.0 };
        let t = self.thickness(s, theta);
        for v in n.iter_mut() {
            *v *= sign * t / len;
        }
        (a, n)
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

    /// Why these parameters cannot make a shell for `eye`, naming the field (as in the patient file).
    pub fn check(&self, eye: &Eye) -> Result<(), (String, String)> {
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
        let rl = eye.limbus_radius_mm();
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

    /// The wall is continuous at the limbus and at the end of the zone, with no kink: the anterior
    /// surface's slope and the thickness match on both sides, and the shell reaches the sphere.
    #[test]
    fn the_wall_runs_smoothly_from_cornea_into_sclera() {
        let eye = Eye::default_eye();
        let shell = ScleraShell::default();
        shell.check(&eye).expect("default shell");
        let g = ShellGeometry::new(&eye, shell);
        let rl = eye.limbus_radius_mm();
        for theta in [0.0, 1.0, 2.5] {
            let (c, s) = (f64::cos(theta), f64::sin(theta));
            let cornea = |r: f64| (eye.anterior.point(r * c, r * s), eye.posterior_below(r * c, r * s));
            let (a0, t0) = g.column(0.0, theta);
            let (ac, (pc, _)) = cornea(rl);
            for k in 0..3 {
                assert!((a0[k] - ac[k]).abs() < 1e-9, "anterior step at the limbus");
                assert!((a0[k] + t0[k] - pc[k]).abs() < 1e-6, "posterior step at the limbus: {a0:?} {t0:?} {pc:?}");
            }
            // Slopes: one-sided differences either side of the limbus, per unit of arc length.
            let h = 1e-4;
            let (inside, _) = cornea(rl - h);
            let outside = g.column(h, theta).0;
            let d_in: Vec<f64> = (0..3).map(|k| ac[k] - inside[k]).collect();
            let d_out: Vec<f64> = (0..3).map(|k| outside[k] - a0[k]).collect();
            let cos = d_in.iter().zip(&d_out).map(|(a, b)| a * b).sum::<f64>()
                / (d_in.iter().map(|a| a * a).sum::<f64>().sqrt() * d_out.iter().map(|a| a * a).sum::<f64>().sqrt());
            assert!(cos.acos().to_degrees() < 0.1, "kink of {} deg at the limbus", cos.acos().to_degrees());
            // Past the zone: an arc of the sphere's radius, near the sphere, with the sclera's thickness.
            let s0 = shell.limbus_zone_mm + 0.5;
            let at = |s: f64| {
                let a = g.column(s, theta).0;
                [a[0].hypot(a[1]), a[2]]
            };
            let h = 0.05;
            let (p0, p1, p2) = (at(s0 - h), at(s0), at(s0 + h));
            let turn = ((p2[1] - p1[1]).atan2(p2[0] - p1[0]) - (p1[1] - p0[1]).atan2(p1[0] - p0[0])).abs();
            assert!(
                (turn / h * shell.radius_mm - 1.0).abs() < 1e-3,
                "curvature {} against 1/{}",
                turn / h,
                shell.radius_mm
            );
            let r = (p1[0] * p1[0] + (p1[1] - g.centre_z).powi(2)).sqrt();
            // (The zone turns the wall 0.14 mm inside the nominal sphere on the default eye.)
            assert!((r - shell.radius_mm).abs() < 0.2, "{r} mm from the globe's centre");
            let t = g.column(s0, theta).1;
            let thick = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
            assert!(thick < shell.thickness_limbus_mm && thick > shell.thickness_equator_mm, "{thick}");
        }
        // A shell to the equator: the column at its far edge is horizontal and 0.5 mm thick.
        let equator = ShellGeometry::new(&eye, ScleraShell { extent_deg: 90.0, ..shell });
        let s = equator.outer_radius_mm() - rl;
        let t = equator.column(s, 0.3).1;
        assert!(t[2].abs() < 1e-6, "{t:?}");
        assert!(((t[0] * t[0] + t[1] * t[1]).sqrt() - shell.thickness_equator_mm).abs() < 1e-9);
    }

    #[test]
    fn impossible_shells_name_their_field() {
        let eye = Eye::default_eye();
        let bad = |f: fn(&mut ScleraShell)| {
            let mut s = ScleraShell::default();
            f(&mut s);
            s.check(&eye).expect_err("refused").0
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
        let shell =
            ScleraShell { limbus_material: Material::default_for("hgo").expect("a model"), ..ScleraShell::default() };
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
