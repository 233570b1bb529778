//! Optics of a corneal surface: curvature maps, power, Sim-K, keratometry, difference maps, astigmatism
//! vectors and colour scales. Works on any `Surface` (analytic, reconstructed, later the deformed FE surface).

pub mod astigmatism;
pub mod colour;
pub mod curvature;
pub mod deformed;
pub mod keratometry;
pub mod map;
pub mod map_image;
pub mod report;

pub use crate::units::KERATOMETRIC_INDEX_CONSTANT;

/// Keratometric power (D) of a radius of curvature (mm).
pub fn power_from_radius(radius_mm: f64) -> f64 {
    KERATOMETRIC_INDEX_CONSTANT / radius_mm
}

/// Keratometric power (D) of a curvature (1/mm).
pub fn power_from_curvature(curvature_per_mm: f64) -> f64 {
    KERATOMETRIC_INDEX_CONSTANT * curvature_per_mm
}

pub use astigmatism::{AlpinsAnalysis, Astigmatism, PowerVector, alpins};
pub use colour::{ColourScale, DiopterStep};
pub use curvature::{CurvatureMethod, axial_curvature, sample_meridian_curvature, tangential_curvature};
pub use keratometry::{Keratometry, SimK, central_power_d, keratometry, sim_k};
pub use map::{Map, MapQuantity, PolarGrid};
