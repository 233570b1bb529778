//! Corneal geometry: analytic surfaces, topography import and reconstruction, thickness, the patient's eye.

pub mod conic;
mod csv_lines;
pub mod elevation_grid;
pub mod eye;
pub mod jet;
pub mod patient;
pub mod spline;
pub mod surface;
pub mod topography;
pub mod zernike;

pub use conic::{Conic, ToricConic};
pub use elevation_grid::ElevationGrid;
pub use eye::{
    Anterior, AnteriorShape, Boundary, Eye, IOP_MMHG_RANGE, MMHG_TO_MPA, Material, POISSON_RANGE, Posterior,
    SchematicEye, YOUNG_MPA_RANGE, ZernikeSet,
};
pub use patient::{eye_with_topography, load_patient, parse_patient};
pub use surface::{PrincipalCurvatures, Sag, Surface};
pub use topography::{CurvatureKind, CurvatureUnit, MeridianCurvature, MeridianSamples, ReconstructedSurface};
pub use zernike::ZernikeTerm;
