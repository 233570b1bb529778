//! The surface abstraction every corneal surface implements, and the differential geometry derived from it.
//!
//! Convention (see README, "Coordinates"): z is the optical axis pointing out of the eye, the anterior apex
//! sits at the origin, and a surface is described by its *sag* s(x, y) >= 0 measured into the eye, so the
//! surface point is (x, y, -s). Curvature is positive for a surface convex towards the observer.

use super::jet::Jet2;

/// Sag and its first and second derivatives at one point (mm, dimensionless, 1/mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sag {
    pub s: f64,
    pub sx: f64,
    pub sy: f64,
    pub sxx: f64,
    pub sxy: f64,
    pub syy: f64,
}

impl From<Jet2> for Sag {
    fn from(j: Jet2) -> Self {
        Sag { s: j.v, sx: j.dx, sy: j.dy, sxx: j.dxx, sxy: j.dxy, syy: j.dyy }
    }
}

impl std::ops::Add for Sag {
    type Output = Sag;
    fn add(self, o: Sag) -> Sag {
        Sag {
            s: self.s + o.s,
            sx: self.sx + o.sx,
            sy: self.sy + o.sy,
            sxx: self.sxx + o.sxx,
            sxy: self.sxy + o.sxy,
            syy: self.syy + o.syy,
        }
    }
}

impl std::ops::Neg for Sag {
    type Output = Sag;
    fn neg(self) -> Sag {
        Sag { s: -self.s, sx: -self.sx, sy: -self.sy, sxx: -self.sxx, sxy: -self.sxy, syy: -self.syy }
    }
}

impl std::ops::Sub for Sag {
    type Output = Sag;
    fn sub(self, o: Sag) -> Sag {
        self + (-o)
    }
}

/// Principal curvatures (1/mm, k_max >= k_min) and the in-plane angle of the k_max direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrincipalCurvatures {
    pub k_max: f64,
    pub k_min: f64,
    /// Angle in degrees [0, 180) of the projection onto the x-y plane of the direction of `k_max`.
    pub k_max_axis_deg: f64,
}

impl PrincipalCurvatures {
    pub fn mean(&self) -> f64 {
        0.5 * (self.k_max + self.k_min)
    }
}

/// Derivatives along one meridian (polar angle `phi`) at radius r: what topographers measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeridianSlope {
    /// ds/dr along the meridian.
    pub s_r: f64,
    /// d2s/dr2 along the meridian.
    pub s_rr: f64,
}

/// A smooth corneal surface given as a sag function over a disk.
pub trait Surface: Send + Sync + std::fmt::Debug {
    /// Sag and derivatives at (x, y) in mm. Defined for x^2 + y^2 <= extent_radius_mm()^2.
    fn sag(&self, x: f64, y: f64) -> Sag;

    /// Radius (mm) of the disk about the axis on which the surface is defined.
    fn extent_radius_mm(&self) -> f64;

    /// Elevation z = -sag (mm), apex at the origin, z out of the eye.
    fn elevation(&self, x: f64, y: f64) -> f64 {
        -self.sag(x, y).s
    }

    /// The surface point (x, y, -sag).
    fn point(&self, x: f64, y: f64) -> [f64; 3] {
        [x, y, -self.sag(x, y).s]
    }

    /// Unit normal pointing out of the eye.
    fn normal(&self, x: f64, y: f64) -> [f64; 3] {
        normal_of(&self.sag(x, y))
    }

    /// Slope of the surface along the meridian at polar angle `phi_rad` through (x, y).
    fn meridian_slope(&self, x: f64, y: f64, phi_rad: f64) -> MeridianSlope {
        meridian_slope_of(&self.sag(x, y), phi_rad)
    }

    fn principal_curvatures(&self, x: f64, y: f64) -> PrincipalCurvatures {
        principal_curvatures_of(&self.sag(x, y))
    }
}

pub fn normal_of(d: &Sag) -> [f64; 3] {
    let w = (1.0 + d.sx * d.sx + d.sy * d.sy).sqrt();
    [d.sx / w, d.sy / w, 1.0 / w]
}

pub fn meridian_slope_of(d: &Sag, phi_rad: f64) -> MeridianSlope {
    let (s, c) = phi_rad.sin_cos();
    MeridianSlope { s_r: d.sx * c + d.sy * s, s_rr: d.sxx * c * c + 2.0 * d.sxy * c * s + d.syy * s * s }
}

/// Shape operator of the graph (x, y, -s) with the outward normal: eigenvalues are the principal curvatures.
pub fn principal_curvatures_of(d: &Sag) -> PrincipalCurvatures {
    let w = (1.0 + d.sx * d.sx + d.sy * d.sy).sqrt();
    // First fundamental form I and second fundamental form II (sign chosen so a convex cornea is positive).
    let (e, f, g) = (1.0 + d.sx * d.sx, d.sx * d.sy, 1.0 + d.sy * d.sy);
    let (l, m, n) = (d.sxx / w, d.sxy / w, d.syy / w);
    let det_i = e * g - f * f;
    let gauss = (l * n - m * m) / det_i;
    let mean = (e * n - 2.0 * f * m + g * l) / (2.0 * det_i);
    let disc = (mean * mean - gauss).max(0.0).sqrt();
    let k_max = mean + disc;
    let k_min = mean - disc;
    // Principal direction (du, dv) solves (II - k I) [du dv]^T = 0.
    let (a, b) = (l - k_max * e, m - k_max * f);
    let (c, dd) = (m - k_max * f, n - k_max * g);
    let (du, dv) = if a.abs() + b.abs() >= c.abs() + dd.abs() { (-b, a) } else { (-dd, c) };
    let axis = if du.abs() + dv.abs() < 1e-300 || disc < 1e-12 * mean.abs().max(1e-12) {
        0.0
    } else {
        dv.atan2(du).to_degrees().rem_euclid(180.0)
    };
    PrincipalCurvatures { k_max, k_min, k_max_axis_deg: axis }
}
