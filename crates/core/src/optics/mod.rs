//! Optics of a corneal surface: curvature maps, power, Sim-K, keratometry, difference maps, astigmatism
//! vectors and colour scales. Works on any `Surface` (analytic, reconstructed, later the deformed FE surface).

mod astigmatism;
mod colour;
mod curvature;
mod deformed;
mod keratometry;
mod map;
mod map_image;
mod report;
mod surface_values;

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
pub use curvature::{
    CurvatureMethod, axial_curvature, axial_curvature_of, sample_meridian_curvature, tangential_curvature,
};
pub use deformed::DeformedSurface;
pub use keratometry::{
    AXIS_FROM_D, Keratometry, SimK, at_axis, axis_text, central_power_d, keratometry, sim_k, sim_k_together,
};
pub use map::{Map, MapQuantity, PolarGrid, axial_power_maps_together, best_fit_sphere, elevation_map, power_map};
pub use map_image::{MapLayout, TextPainter, check_image_size, draw_legend, render_map, write_map_png};
pub use report::TopographyReport;
pub use surface_values::{ELEVATION_FIT_RADIUS_MM, SurfaceQuantity, surface_values};
