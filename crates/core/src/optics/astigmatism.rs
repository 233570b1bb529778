//! Astigmatism as vectors: power vectors (M, J0, J45) and the Alpins analysis of surgical astigmatism.
//!
//! Corneal astigmatism is written as a magnitude (D, >= 0) at the steep meridian (plus-cylinder notation of
//! keratometry). Vector arithmetic happens in double-angle space, where meridians 180 deg apart coincide.

use serde::Serialize;

use super::keratometry::SimK;

/// Corneal astigmatism: cylinder magnitude at the steep meridian.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Astigmatism {
    pub magnitude_d: f64,
    pub axis_deg: f64,
}

impl Astigmatism {
    pub fn new(magnitude_d: f64, axis_deg: f64) -> Self {
        // Axes live in [0, 180); 179.999999... from round-off is the 0 deg meridian.
        let a = axis_deg.rem_euclid(180.0);
        Self { magnitude_d, axis_deg: if a > 180.0 - 1e-9 { 0.0 } else { a } }
    }

    pub fn from_sim_k(k: &SimK) -> Self {
        Self::new(k.cylinder_d, k.steep_axis_deg)
    }

    /// Double-angle vector (D cos 2a, D sin 2a).
    pub fn double_angle(&self) -> (f64, f64) {
        let t = 2.0 * self.axis_deg.to_radians();
        (self.magnitude_d * t.cos(), self.magnitude_d * t.sin())
    }

    pub fn from_double_angle(x: f64, y: f64) -> Self {
        let m = x.hypot(y);
        let axis = if m < 1e-15 { 0.0 } else { 0.5 * y.atan2(x).to_degrees() };
        Self::new(m, axis)
    }
}

/// Power vector of the corneal power: P(theta) = M + J0 cos 2 theta + J45 sin 2 theta in meridian theta.
/// A with-the-rule cornea (steep at 90 deg) has J0 < 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PowerVector {
    pub m_d: f64,
    pub j0_d: f64,
    pub j45_d: f64,
}

impl PowerVector {
    pub fn from_sim_k(k: &SimK) -> Self {
        let (x, y) = Astigmatism::from_sim_k(k).double_angle();
        Self { m_d: k.mean_k_d, j0_d: 0.5 * x, j45_d: 0.5 * y }
    }
}

/// The Alpins vector analysis of an astigmatic correction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AlpinsAnalysis {
    /// Target induced astigmatism: target minus preoperative.
    pub tia: Astigmatism,
    /// Surgically induced astigmatism: postoperative minus preoperative.
    pub sia: Astigmatism,
    /// Difference vector: target minus postoperative (what would still be needed).
    pub difference_vector: Astigmatism,
    /// |SIA| / |TIA| (1 ideal, > 1 overcorrection); None when no correction was targeted.
    pub correction_index: Option<f64>,
    /// Axis of SIA minus axis of TIA in (-90, 90] deg (positive: counter-clockwise of target).
    pub angle_of_error_deg: Option<f64>,
    /// |SIA| - |TIA| (D).
    pub magnitude_of_error_d: f64,
}

pub fn alpins(pre: Astigmatism, post: Astigmatism, target: Astigmatism) -> AlpinsAnalysis {
    let (p, q, t) = (pre.double_angle(), post.double_angle(), target.double_angle());
    let tia = Astigmatism::from_double_angle(t.0 - p.0, t.1 - p.1);
    let sia = Astigmatism::from_double_angle(q.0 - p.0, q.1 - p.1);
    let dv = Astigmatism::from_double_angle(t.0 - q.0, t.1 - q.1);
    let has_target = tia.magnitude_d > 1e-12;
    let ae = (has_target && sia.magnitude_d > 1e-12).then(|| {
        let d = (sia.axis_deg - tia.axis_deg).rem_euclid(180.0);
        if d > 90.0 { d - 180.0 } else { d }
    });
    AlpinsAnalysis {
        tia,
        sia,
        difference_vector: dv,
        correction_index: has_target.then(|| sia.magnitude_d / tia.magnitude_d),
        angle_of_error_deg: ae,
        magnitude_of_error_d: sia.magnitude_d - tia.magnitude_d,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpins_textbook_case() {
        // 1.00 D with the rule, target zero, 0.25 D left at 90: an undercorrection on axis.
        let a = alpins(Astigmatism::new(1.0, 90.0), Astigmatism::new(0.25, 90.0), Astigmatism::new(0.0, 0.0));
        assert!((a.tia.magnitude_d - 1.0).abs() < 1e-12 && a.tia.axis_deg.abs() < 1e-9);
        assert!((a.sia.magnitude_d - 0.75).abs() < 1e-12 && a.sia.axis_deg.abs() < 1e-9);
        assert!((a.correction_index.expect("target set") - 0.75).abs() < 1e-12);
        assert!(a.angle_of_error_deg.expect("target set").abs() < 1e-9);
        assert!((a.difference_vector.magnitude_d - 0.25).abs() < 1e-12);
        assert!((a.magnitude_of_error_d + 0.25).abs() < 1e-12);
    }

    #[test]
    fn alpins_angle_of_error_sign() {
        // Induced astigmatism 10 deg counter-clockwise of the intended axis.
        let pre = Astigmatism::new(2.0, 90.0);
        let sia = Astigmatism::new(2.0, 10.0);
        let (p, s) = (pre.double_angle(), sia.double_angle());
        let post = Astigmatism::from_double_angle(p.0 + s.0, p.1 + s.1);
        let a = alpins(pre, post, Astigmatism::new(0.0, 0.0));
        assert!((a.angle_of_error_deg.expect("target set") - 10.0).abs() < 1e-9, "{a:?}");
        assert!((a.correction_index.expect("target set") - 1.0).abs() < 1e-12);
    }

    #[test]
    fn power_vector_of_with_the_rule_cornea() {
        let k = SimK {
            k1_d: 43.0,
            k2_d: 44.0,
            steep_axis_deg: 90.0,
            flat_axis_deg: 0.0,
            cylinder_d: 1.0,
            mean_k_d: 43.5,
            ring_diameter_mm: 3.0,
        };
        let v = PowerVector::from_sim_k(&k);
        assert!((v.j0_d + 0.5).abs() < 1e-12 && v.j45_d.abs() < 1e-12);
        // P(90) = M + J0 cos 180 = 44.
        assert!((v.m_d - v.j0_d - 44.0).abs() < 1e-12);
    }
}
