//! Sim-K from the 3 mm ring, keratometer readings (four points plus the apex), central power.

use serde::Serialize;

use super::curvature::{CurvatureMethod, axial_curvature, axial_curvature_of, three_point_meridian};
use super::deformed::DeformedSurface;
use super::{power_from_curvature, power_from_radius};
use crate::cornea::Surface;

/// Simulated keratometry: flat K1, steep K2, the steep meridian and the cylinder.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimK {
    /// Flat keratometric power (D).
    pub k1_d: f64,
    /// Steep keratometric power (D).
    pub k2_d: f64,
    pub steep_axis_deg: f64,
    pub flat_axis_deg: f64,
    /// k2 - k1 (D), >= 0.
    pub cylinder_d: f64,
    pub mean_k_d: f64,
    /// Diameter of the ring the values come from (mm).
    pub ring_diameter_mm: f64,
}

/// Cylinders under this are written without an axis (the planner's panels, the command line's summaries).
/// Plans with no astigmatic intent (RK 4, RK 8, hexagonal, on the default eye) still show up to 0.015 D of
/// cylinder, from meshes that are not exactly symmetric, and its axis jumps from one result to the next; a
/// sphere's axis is arbitrary; clinical keratometry resolves 0.12 D. The JSON keeps every value.
pub const AXIS_FROM_D: f64 = 0.05;

/// " @ 86 deg", or ", no axis" for a cylinder under `AXIS_FROM_D`.
pub fn at_axis(cylinder_d: f64, axis_deg: f64) -> String {
    if cylinder_d.abs() < AXIS_FROM_D { ", no axis".into() } else { format!(" @ {} deg", axis_text(axis_deg)) }
}

/// An axis as shown: whole degrees in 0-179, so one meridian is always written the same way (179.6 and 0.3
/// are both "0", not "180" and "0").
pub fn axis_text(axis_deg: f64) -> String {
    format!("{:.0}", axis_deg.round().rem_euclid(180.0))
}

impl SimK {
    /// One line for a summary: "K1 42.52 D @ 0  K2 44.18 D @ 90  cyl 1.66 D", the axes left out (", no axis")
    /// under `AXIS_FROM_D`.
    pub fn text(&self) -> String {
        if self.cylinder_d.abs() < AXIS_FROM_D {
            format!("K1 {:.2} D  K2 {:.2} D  cyl {:.2} D, no axis", self.k1_d, self.k2_d, self.cylinder_d)
        } else {
            format!(
                "K1 {:.2} D @ {}  K2 {:.2} D @ {}  cyl {:.2} D",
                self.k1_d,
                axis_text(self.flat_axis_deg),
                self.k2_d,
                axis_text(self.steep_axis_deg),
                self.cylinder_d
            )
        }
    }
}

/// Sim-K from the axial power on a ring: the power along the ring is fitted by M + A cos 2(phi - axis) (the
/// regular-astigmatism part; higher harmonics of an irregular cornea do not move K1/K2), K1 = M - A, K2 = M + A.
pub fn sim_k(surface: &dyn Surface, ring_diameter_mm: f64, method: CurvatureMethod) -> SimK {
    let r = 0.5 * ring_diameter_mm;
    let powers: Vec<f64> = (0..RING_POINTS)
        .map(|j| {
            let (x, y, phi) = ring_point(j, r);
            let k = match method {
                CurvatureMethod::Analytic => axial_curvature(surface, x, y, phi),
                // Three points 0.05 mm apart around the ring radius.
                CurvatureMethod::ThreePointCircle => three_point_meridian(surface, phi, &[r - 0.05, r, r + 0.05])[1].1,
            };
            power_from_curvature(k)
        })
        .collect();
    sim_k_from_ring(&powers, ring_diameter_mm)
}

/// `sim_k` (analytic curvature) of two deformed states of one surface, fitted together
/// (`DeformedSurface::sag_together`).
pub fn sim_k_together<S: Surface>(a: &DeformedSurface<S>, b: &DeformedSurface<S>, ring_diameter_mm: f64) -> [SimK; 2] {
    let r = 0.5 * ring_diameter_mm;
    let powers: Vec<[f64; 2]> = (0..RING_POINTS)
        .map(|j| {
            let (x, y, phi) = ring_point(j, r);
            a.sag_together(b, x, y).map(|s| power_from_curvature(axial_curvature_of(&s, x, y, phi)))
        })
        .collect();
    [0, 1].map(|k| sim_k_from_ring(&powers.iter().map(|p| p[k]).collect::<Vec<_>>(), ring_diameter_mm))
}

/// Points on the Sim-K ring: one per degree from 0.
const RING_POINTS: usize = 360;

/// Point j of the ring of radius r: (x, y, meridian in radians).
fn ring_point(j: usize, r: f64) -> (f64, f64, f64) {
    let phi = (j as f64).to_radians();
    (r * phi.cos(), r * phi.sin(), phi)
}

/// Sim-K from axial powers at n equally spaced meridians starting at 0 deg.
pub fn sim_k_from_ring(powers: &[f64], ring_diameter_mm: f64) -> SimK {
    let n = powers.len() as f64;
    let (mut m, mut a, mut b) = (0.0, 0.0, 0.0);
    for (j, p) in powers.iter().enumerate() {
        let phi = std::f64::consts::TAU * j as f64 / n;
        m += p;
        a += p * (2.0 * phi).cos();
        b += p * (2.0 * phi).sin();
    }
    m /= n;
    a *= 2.0 / n;
    b *= 2.0 / n;
    let amp = a.hypot(b);
    // A spherical ring has no steep meridian; report 0 deg rather than the angle of round-off noise.
    let steep = if amp < 1e-9 { 0.0 } else { (0.5 * b.atan2(a).to_degrees()).rem_euclid(180.0) };
    SimK {
        k1_d: m - amp,
        k2_d: m + amp,
        steep_axis_deg: steep,
        flat_axis_deg: (steep + 90.0).rem_euclid(180.0),
        cylinder_d: 2.0 * amp,
        mean_k_d: m,
        ring_diameter_mm,
    }
}

/// One keratometer reading: the circle through the apex and the two mire points on a meridian.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct KeratometerReading {
    pub meridian_deg: f64,
    pub radius_mm: f64,
    pub power_d: f64,
}

/// The keratometer's four points (two meridians) plus the apex at one diameter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Keratometry {
    pub diameter_mm: f64,
    /// Along the meridian `axis_deg` (0: horizontal).
    pub horizontal: KeratometerReading,
    /// Along `axis_deg + 90` (vertical for axis 0).
    pub vertical: KeratometerReading,
}

/// Keratometry at `diameter_mm` (the seed uses 1.5 mm) along `axis_deg` and `axis_deg + 90`.
pub fn keratometry(surface: &dyn Surface, diameter_mm: f64, axis_deg: f64) -> Keratometry {
    let reading = |deg: f64| {
        let (s, c) = deg.to_radians().sin_cos();
        let h = 0.5 * diameter_mm;
        let p = |u: f64| {
            let q = surface.point(u * c, u * s);
            (u, q[2])
        };
        // Circle through (-h, z-), (0, z0), (h, z+) in the meridional plane.
        let (a, o, b) = (p(-h), p(0.0), p(h));
        let (ax, ay) = (a.0 - o.0, a.1 - o.1);
        let (bx, by) = (b.0 - o.0, b.1 - o.1);
        let d = 2.0 * (ax * by - ay * bx);
        let (a2, b2) = (ax * ax + ay * ay, bx * bx + by * by);
        let (cx, cy) = ((by * a2 - ay * b2) / d, (ax * b2 - bx * a2) / d);
        let radius = cx.hypot(cy) * if cy < 0.0 { 1.0 } else { -1.0 };
        KeratometerReading {
            meridian_deg: deg.rem_euclid(180.0),
            radius_mm: radius,
            power_d: power_from_radius(radius),
        }
    };
    Keratometry { diameter_mm, horizontal: reading(axis_deg), vertical: reading(axis_deg + 90.0) }
}

/// Keratometric power of the mean curvature at the apex (D): the average over meridians of the apical power.
pub fn central_power_d(surface: &dyn Surface) -> f64 {
    power_from_curvature(surface.principal_curvatures(0.0, 0.0).mean())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cornea::{Conic, ToricConic};

    #[test]
    fn a_summary_gives_axes_only_to_a_cylinder_that_has_one() {
        let sphere = sim_k(&Conic::new(7.8, 0.0), 3.0, CurvatureMethod::Analytic);
        assert_eq!(sphere.text(), "K1 43.27 D  K2 43.27 D  cyl 0.00 D, no axis");
        let t =
            ToricConic { steep_radius_mm: 7.6, flat_radius_mm: 7.9, steep_axis_deg: 90.0, q_steep: 0.0, q_flat: 0.0 };
        let toric = sim_k(&t, 3.0, CurvatureMethod::Analytic);
        let text = toric.text();
        assert!(text.starts_with("K1 42.72 D @ 0  K2 44.41 D @ 90  cyl 1.69 D"), "{text}");
    }

    #[test]
    fn sphere_sim_k_is_exact() {
        let s = Conic::new(7.8, 0.0);
        let k = sim_k(&s, 3.0, CurvatureMethod::Analytic);
        let expect = 337.5 / 7.8;
        assert!((k.k1_d - expect).abs() < 1e-9 && (k.k2_d - expect).abs() < 1e-9, "{k:?}");
        assert!(k.cylinder_d < 1e-9);
        let kt = keratometry(&s, 1.5, 0.0);
        assert!((kt.horizontal.radius_mm - 7.8).abs() < 1e-9 && (kt.vertical.radius_mm - 7.8).abs() < 1e-9);
    }

    #[test]
    fn toric_keratometer_reads_its_principal_meridians() {
        let t =
            ToricConic { steep_radius_mm: 7.6, flat_radius_mm: 7.9, steep_axis_deg: 90.0, q_steep: 0.0, q_flat: 0.0 };
        let kt = keratometry(&t, 1.5, 0.0);
        // A circle through three points of a circular principal section is that circle.
        assert!((kt.horizontal.radius_mm - 7.9).abs() < 1e-9, "{kt:?}");
        assert!((kt.vertical.radius_mm - 7.6).abs() < 1e-9, "{kt:?}");
    }
}
