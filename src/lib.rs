//! keratoplan: planning corneal incisional refractive surgery.
//!
//! Data flows one way: `cornea` (the patient's geometry and material) -> mesh -> FE -> `optics` (maps,
//! keratometry, astigmatism) -> pictures. Each stage is a pure function of the previous stage's output.

pub mod app;
pub mod cornea;
pub mod error;
pub mod optics;

pub use error::{Error, InputError, Result};
pub mod fem;
pub mod mesh;
pub mod plan;
pub mod render;
pub mod study;
