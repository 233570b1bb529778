//! Corneal geometry: analytic surfaces, topography import and reconstruction, thickness, the patient's eye.

mod conic;
mod csv_lines;
mod elevation_grid;
mod eye;
mod jet;
mod patient;
mod sclera;
mod spline;
mod surface;
mod topography;
mod wall;
mod zernike;

pub use crate::tissue::{Material, POISSON_RANGE, Reference, YOUNG_MPA_RANGE, material_range};
pub use conic::{Conic, ToricConic};
pub use elevation_grid::ElevationGrid;
pub use eye::{
    Anterior, AnteriorShape, Boundary, Eye, IOP_MMHG_RANGE, MMHG_TO_MPA, Posterior, SchematicEye, ZernikeSet,
};
pub use patient::{eye_with_topography, load_patient, parse_patient};
pub use sclera::{
    EXTENT_RANGE_DEG, LIMBUS_ZONE_RANGE_MM, RADIUS_RANGE_MM, ScleraShell, ShellRegion, THICKNESS_RANGE_MM,
};
pub use surface::{MeridianSlope, PrincipalCurvatures, Sag, Surface, meridian_slope_of};
pub use topography::{CurvatureKind, CurvatureUnit, MeridianCurvature, MeridianSamples, ReconstructedSurface};
pub use wall::{ShellGeometry, Wall};
pub use zernike::ZernikeTerm;
