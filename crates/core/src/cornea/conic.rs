//! Rotationally symmetric and toric conic surfaces (the schematic-eye and clinical descriptions).

use super::jet::Jet2;
use super::surface::{Sag, Surface};

/// A conic of revolution: apical radius R (mm) and asphericity Q (Q = -e^2; 0 a sphere, -0.26 a typical cornea).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conic {
    pub radius_mm: f64,
    pub q: f64,
}

impl Conic {
    pub fn new(radius_mm: f64, q: f64) -> Self {
        Self { radius_mm, q }
    }

    /// Largest radius at which the sag is defined (the conic's rim for Q > -1).
    pub fn rim_radius_mm(&self) -> f64 {
        if self.q > -1.0 { self.radius_mm / (1.0 + self.q).sqrt() } else { f64::INFINITY }
    }

    /// Sag of the meridian profile at radius r, for tests and reconstruction checks.
    pub fn sag_at_radius(&self, r: f64) -> f64 {
        let c = 1.0 / self.radius_mm;
        c * r * r / (1.0 + (1.0 - (1.0 + self.q) * c * c * r * r).sqrt())
    }

    /// Analytic axial (sagittal) radius at radial distance r: sqrt(R^2 - Q r^2).
    pub fn axial_radius_mm(&self, r: f64) -> f64 {
        (self.radius_mm * self.radius_mm - self.q * r * r).sqrt()
    }

    /// Analytic tangential (meridional) radius at radial distance r: (R^2 - Q r^2)^(3/2) / R^2.
    pub fn tangential_radius_mm(&self, r: f64) -> f64 {
        self.axial_radius_mm(r).powi(3) / (self.radius_mm * self.radius_mm)
    }
}

impl Surface for Conic {
    fn sag(&self, x: f64, y: f64) -> Sag {
        let (x, y) = (Jet2::var_x(x), Jet2::var_y(y));
        let c = 1.0 / self.radius_mm;
        let r2 = x * x + y * y;
        let root = (Jet2::constant(1.0) - r2 * ((1.0 + self.q) * c * c)).sqrt();
        ((r2 * c) / (root + 1.0)).into()
    }

    fn extent_radius_mm(&self) -> f64 {
        self.rim_radius_mm()
    }
}

/// A biconic (toric conic): different apical radii in two perpendicular principal meridians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToricConic {
    pub steep_radius_mm: f64,
    pub flat_radius_mm: f64,
    /// Meridian (TABO degrees) of the steep principal radius.
    pub steep_axis_deg: f64,
    pub q_steep: f64,
    pub q_flat: f64,
}

impl Surface for ToricConic {
    fn sag(&self, x: f64, y: f64) -> Sag {
        let (sa, ca) = self.steep_axis_deg.to_radians().sin_cos();
        let (x, y) = (Jet2::var_x(x), Jet2::var_y(y));
        // u along the steep meridian, v along the flat one.
        let u = x * ca + y * sa;
        let v = y * ca - x * sa;
        let (cu, cv) = (1.0 / self.steep_radius_mm, 1.0 / self.flat_radius_mm);
        let num = u * u * cu + v * v * cv;
        let g = u * u * ((1.0 + self.q_steep) * cu * cu) + v * v * ((1.0 + self.q_flat) * cv * cv);
        let root = (Jet2::constant(1.0) - g).sqrt();
        (num / (root + 1.0)).into()
    }

    fn extent_radius_mm(&self) -> f64 {
        let rim = |r: f64, q: f64| if q > -1.0 { r / (1.0 + q).sqrt() } else { f64::INFINITY };
        rim(self.steep_radius_mm, self.q_steep).min(rim(self.flat_radius_mm, self.q_flat))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_has_curvature_one_over_r_everywhere() {
        let s = Conic::new(7.8, 0.0);
        for &(x, y) in &[(0.0, 0.0), (1.0, 2.0), (-3.0, 4.0), (5.0, -1.5)] {
            let k = s.principal_curvatures(x, y);
            assert!((k.k_max - 1.0 / 7.8).abs() < 1e-12, "{k:?}");
            assert!((k.k_min - 1.0 / 7.8).abs() < 1e-12, "{k:?}");
        }
        let n = s.normal(3.0, 4.0);
        // The sphere's normal passes through its centre on the axis.
        let p = s.point(3.0, 4.0);
        let t = -p[0] / n[0];
        assert!((p[1] + t * n[1]).abs() < 1e-12);
        assert!((p[2] + t * n[2] + 7.8).abs() < 1e-12);
    }

    #[test]
    fn toric_principal_meridians_have_their_radii_at_the_apex() {
        let t =
            ToricConic { steep_radius_mm: 7.6, flat_radius_mm: 7.9, steep_axis_deg: 90.0, q_steep: -0.2, q_flat: -0.2 };
        let k = t.principal_curvatures(0.0, 0.0);
        assert!((1.0 / k.k_max - 7.6).abs() < 1e-12);
        assert!((1.0 / k.k_min - 7.9).abs() < 1e-12);
        assert!((k.k_max_axis_deg - 90.0).abs() < 1e-9, "{k:?}");
    }
}
