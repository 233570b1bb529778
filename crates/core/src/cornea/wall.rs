//! The wall of an eye as the mesh extrudes it: the cornea's columns inside the limbus and, where the eye has
//! a scleral shell, the corneo-scleral wall beyond it (the profile `sclera`'s header describes).

use super::eye::{Boundary, Eye};
use super::sclera::ScleraShell;
use super::surface::Surface;

impl Eye {
    /// The scleral shell's geometry where the boundary is the sclera.
    pub fn shell(&self) -> Option<ShellGeometry<'_>> {
        (self.boundary == Boundary::Sclera).then(|| ShellGeometry::new(self, self.sclera))
    }

    /// The wall's geometry, resolved once for many columns (`Wall::column`).
    pub fn wall(&self) -> Wall<'_> {
        Wall { eye: self, shell: self.shell() }
    }
}

/// The wall of an eye: the cornea, and the scleral shell beyond the limbus where there is one.
#[derive(Debug, Clone, Copy)]
pub struct Wall<'a> {
    eye: &'a Eye,
    shell: Option<ShellGeometry<'a>>,
}

impl Wall<'_> {
    /// Anterior point and the vector to the posterior point of the wall's column over the in-plane point
    /// `p`: the cornea's (x, y) inside the limbus, arc length past it on the scleral shell (`sclera`).
    pub fn column(&self, p: [f64; 2]) -> ([f64; 3], [f64; 3]) {
        let r = p[0].hypot(p[1]);
        let rl = self.eye.limbus_radius_mm();
        if let Some(g) = self.shell.filter(|_| r > rl) {
            return g.column(r - rl, p[1].atan2(p[0]));
        }
        let a = self.eye.anterior.point(p[0], p[1]);
        let (post, _) = self.eye.posterior_below(p[0], p[1]);
        (a, [post[0] - a[0], post[1] - a[1], post[2] - a[2]])
    }

    /// Wall thickness (mm) over the in-plane point `p` (`column`).
    pub fn thickness_at(&self, p: [f64; 2]) -> f64 {
        let t = self.column(p).1;
        (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt()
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The wall is continuous at the limbus and at the end of the zone, with no kink: the anterior
    /// surface's slope and the thickness match on both sides, and the shell reaches the sphere.
    #[test]
    fn the_wall_runs_smoothly_from_cornea_into_sclera() {
        let eye = Eye::seed_linear();
        let shell = ScleraShell::default();
        shell.check(eye.limbus_radius_mm()).expect("default shell");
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
}
