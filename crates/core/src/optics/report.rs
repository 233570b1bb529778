//! The topography summary of an eye: what `keratoplan topo` prints.

use serde::Serialize;

use super::astigmatism::{Astigmatism, PowerVector};
use super::curvature::CurvatureMethod;
use super::keratometry::{Keratometry, SimK, central_power_d, keratometry, sim_k};
use crate::cornea::Eye;
use crate::cornea::Surface;

#[derive(Debug, Clone, Serialize)]
pub struct TopographyReport {
    pub patient: String,
    /// What the numbers are computed from.
    pub computed_from: String,
    pub sim_k: SimK,
    /// Keratometric power of the apical mean curvature (D).
    pub central_power_d: f64,
    /// Keratometer at 1.5 mm diameter (the seed's measure), horizontal and vertical meridians.
    pub keratometry: Keratometry,
    pub astigmatism: Astigmatism,
    pub power_vector: PowerVector,
    pub central_thickness_mm: f64,
    pub limbal_thickness_mm: f64,
    pub limbus_diameter_mm: f64,
    pub anterior_extent_radius_mm: f64,
    pub curvature_method: CurvatureMethod,
}

impl TopographyReport {
    pub fn of(eye: &Eye, method: CurvatureMethod) -> Self {
        let k = sim_k(&eye.anterior, 3.0, method);
        TopographyReport {
            patient: eye.name.clone(),
            computed_from: eye.describe(),
            sim_k: k,
            central_power_d: central_power_d(&eye.anterior),
            keratometry: keratometry(&eye.anterior, 1.5, 0.0),
            astigmatism: Astigmatism::from_sim_k(&k),
            power_vector: PowerVector::from_sim_k(&k),
            central_thickness_mm: eye.posterior_below(0.0, 0.0).1,
            limbal_thickness_mm: eye.posterior_below(eye.limbus_radius_mm(), 0.0).1,
            limbus_diameter_mm: eye.limbus_diameter_mm,
            anterior_extent_radius_mm: eye.anterior.extent_radius_mm(),
            curvature_method: method,
        }
    }

    /// Readable multi-line summary.
    pub fn to_text(&self) -> String {
        let k = &self.sim_k;
        let kt = &self.keratometry;
        format!(
            "patient        {}\ncomputed from  {}\nSim-K (3 mm)   {}   mean {:.2} D\ncentral power  {:.2} D\nkeratometry    {:.1} mm: horizontal {:.2} D (R {:.3} mm), vertical {:.2} D (R {:.3} mm)\npower vector   M {:.2} D  J0 {:+.3} D  J45 {:+.3} D\nthickness      {:.3} mm central, {:.3} mm at the limbus ({:.2} mm)\n",
            self.patient,
            self.computed_from,
            k.text(),
            k.mean_k_d,
            self.central_power_d,
            kt.diameter_mm,
            kt.horizontal.power_d,
            kt.horizontal.radius_mm,
            kt.vertical.power_d,
            kt.vertical.radius_mm,
            self.power_vector.m_d,
            self.power_vector.j0_d,
            self.power_vector.j45_d,
            self.central_thickness_mm,
            self.limbal_thickness_mm,
            self.limbus_diameter_mm
        )
    }
}
