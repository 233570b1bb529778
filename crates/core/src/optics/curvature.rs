//! Axial and tangential curvature per ANSI Z80.23 / ISO 19980, analytically or by the seed's three-point
//! circle, and a "virtual topographer" that samples a surface's curvature per meridian.

use crate::cornea::{CurvatureKind, MeridianCurvature, MeridianSamples};
use crate::cornea::{MeridianSlope, Sag, Surface, meridian_slope_of};

/// How curvature along a meridian is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CurvatureMethod {
    /// From the surface's exact slope and curvature.
    #[default]
    Analytic,
    /// From the circle through three successive points of a meridian (the seed's discrete method, also
    /// what one can do on FE nodes): its radius is the tangential radius; the distance from the middle point
    /// along the circle's normal to the optical axis is the axial radius.
    ThreePointCircle,
}

/// Axial (sagittal) curvature (1/mm) at (x, y): sin(theta) / r, theta the meridional slope angle. At the
/// apex its limit, the tangential curvature along the meridian `phi_rad` (elsewhere `phi_rad` is unused).
pub fn axial_curvature(surface: &dyn Surface, x: f64, y: f64, phi_rad: f64) -> f64 {
    axial_from(|x, y, phi| surface.meridian_slope(x, y, phi), x, y, phi_rad)
}

/// `axial_curvature` of a surface whose meridional slopes come from its sag (the `Surface` default, as for
/// the deformed FE surface), given that sag and its derivatives at (x, y).
pub fn axial_curvature_of(sag: &Sag, x: f64, y: f64, phi_rad: f64) -> f64 {
    axial_from(|_, _, phi| meridian_slope_of(sag, phi), x, y, phi_rad)
}

/// Axial curvature from the surface's meridional slope at (x, y) along a meridian.
fn axial_from(slope: impl Fn(f64, f64, f64) -> MeridianSlope, x: f64, y: f64, phi_rad: f64) -> f64 {
    let r = x.hypot(y);
    if r < 1e-9 {
        return tangential_of(slope(0.0, 0.0, phi_rad));
    }
    let m = slope(x, y, y.atan2(x));
    m.s_r / (1.0 + m.s_r * m.s_r).sqrt() / r
}

/// Tangential (meridional) curvature (1/mm) at (x, y) along the meridian at `phi_rad` (only used at the
/// apex, where the meridian is otherwise undefined).
pub fn tangential_curvature(surface: &dyn Surface, x: f64, y: f64, phi_rad: f64) -> f64 {
    let r = x.hypot(y);
    let phi = if r < 1e-9 { phi_rad } else { y.atan2(x) };
    tangential_of(surface.meridian_slope(x, y, phi))
}

fn tangential_of(m: MeridianSlope) -> f64 {
    m.s_rr / (1.0 + m.s_r * m.s_r).powf(1.5)
}

/// Circle through three points of a meridional plane (u = signed distance from the axis, h = elevation):
/// its centre, and +1 when the profile is convex towards the observer (centre below), -1 otherwise.
fn circle_through(p0: (f64, f64), p1: (f64, f64), p2: (f64, f64)) -> Option<((f64, f64), f64)> {
    let (ax, ay) = (p0.0 - p1.0, p0.1 - p1.1);
    let (bx, by) = (p2.0 - p1.0, p2.1 - p1.1);
    let d = 2.0 * (ax * by - ay * bx);
    if d.abs() < 1e-300 {
        return None;
    }
    let (a2, b2) = (ax * ax + ay * ay, bx * bx + by * by);
    let centre = (p1.0 + (by * a2 - ay * b2) / d, p1.1 + (ax * b2 - bx * a2) / d);
    let convex = if centre.1 < p1.1 { 1.0 } else { -1.0 };
    Some((centre, convex))
}

/// Tangential and axial curvature at `at` from the circle through three meridian points. The axial radius
/// is the distance from `at` along the circle's normal to the optical axis: 1/R_a = -nu_u / u, nu the normal
/// pointing into the eye.
pub fn three_point_curvatures(pts: [(f64, f64); 3], at: (f64, f64)) -> (f64, f64) {
    let Some((c, convex)) = circle_through(pts[0], pts[1], pts[2]) else {
        return (0.0, 0.0); // Collinear points: a flat profile.
    };
    let radius = (c.0 - at.0).hypot(c.1 - at.1);
    let kappa_t = convex / radius;
    if at.0.abs() < 1e-12 {
        return (kappa_t, kappa_t);
    }
    let nu_u = convex * (c.0 - at.0) / radius;
    (kappa_t, -nu_u / at.0)
}

/// Curvature along meridian `phi_rad` at each of the equally spaced `radii` (radii[0] may be 0), by the
/// three-point circle. Returns (tangential, axial) curvatures; NaN when fewer than three radii are given.
pub fn three_point_meridian(surface: &dyn Surface, phi_rad: f64, radii: &[f64]) -> Vec<(f64, f64)> {
    let (s, c) = phi_rad.sin_cos();
    let pt = |u: f64| (u, -surface.sag(u * c, u * s).s);
    let n = radii.len();
    (0..n)
        .map(|i| {
            if n < 3 {
                return (f64::NAN, f64::NAN);
            }
            let us = if i == 0 && radii[0].abs() < 1e-12 {
                // Across the apex: the opposite semi-meridian gives the point before.
                [-radii[1], radii[0], radii[1]]
            } else if i == 0 {
                [radii[0], radii[1], radii[2]]
            } else if i == n - 1 {
                [radii[n - 3], radii[n - 2], radii[n - 1]]
            } else {
                [radii[i - 1], radii[i], radii[i + 1]]
            };
            three_point_curvatures([pt(us[0]), pt(us[1]), pt(us[2])], pt(radii[i]))
        })
        .collect()
}

/// A virtual topographer: curvature of `surface` per semi-meridian at `radii`, as a topographer exports it.
pub fn sample_meridian_curvature(
    surface: &dyn Surface,
    kind: CurvatureKind,
    radii: &[f64],
    n_meridians: usize,
) -> MeridianCurvature {
    let meridians = (0..n_meridians)
        .map(|j| {
            let angle_deg = 360.0 * j as f64 / n_meridians as f64;
            let phi = angle_deg.to_radians();
            let curvature_per_mm = radii
                .iter()
                .map(|&r| {
                    let (x, y) = (r * phi.cos(), r * phi.sin());
                    match kind {
                        CurvatureKind::Axial => axial_curvature(surface, x, y, phi),
                        CurvatureKind::Tangential => tangential_curvature(surface, x, y, phi),
                    }
                })
                .collect();
            MeridianSamples { angle_deg, radii_mm: radii.to_vec(), curvature_per_mm, lines: vec![0; radii.len()] }
        })
        .collect();
    MeridianCurvature { kind, meridians }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cornea::Conic;

    #[test]
    fn conic_axial_and_tangential_match_closed_forms() {
        let c = Conic::new(7.72, -0.26);
        for &r in &[0.0, 0.5, 1.5, 3.0, 4.5, 5.85] {
            let (x, y) = (r * 0.6, r * 0.8);
            let ka = axial_curvature(&c, x, y, 0.0);
            let kt = tangential_curvature(&c, x, y, 0.0);
            assert!((1.0 / ka - c.axial_radius_mm(r)).abs() < 1e-10, "r {r}");
            assert!((1.0 / kt - c.tangential_radius_mm(r)).abs() < 1e-10, "r {r}");
        }
    }

    #[test]
    fn three_point_circle_is_exact_on_a_sphere() {
        let sphere = Conic::new(7.8, 0.0);
        let radii: Vec<f64> = (0..=20).map(|i| i as f64 * 0.25).collect();
        for (kt, ka) in three_point_meridian(&sphere, 0.3, &radii) {
            assert!((1.0 / kt - 7.8).abs() < 1e-9, "{kt}");
            assert!((1.0 / ka - 7.8).abs() < 1e-9, "{ka}");
        }
    }

    #[test]
    fn three_point_circle_approximates_a_conic() {
        let c = Conic::new(7.72, -0.26);
        let radii: Vec<f64> = (0..=40).map(|i| i as f64 * 0.125).collect();
        for (i, (kt, ka)) in three_point_meridian(&c, 1.0, &radii).into_iter().enumerate().take(40) {
            let r = radii[i];
            assert!((337.5 * (kt - 1.0 / c.tangential_radius_mm(r))).abs() < 0.02, "r {r}");
            assert!((337.5 * (ka - 1.0 / c.axial_radius_mm(r))).abs() < 0.02, "r {r}");
        }
    }
}
