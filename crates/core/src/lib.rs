//! keratoplan's core: the patient cornea, incision plans, the cut mesh, the finite-element inflation, the
//! optics of the deformed cornea and the studies built on them. No GUI or GPU code: the planner and the
//! renderer are crates above this one.
//!
//! Data flows one way: `cornea` (the patient's geometry) and `plan` (incisions) -> `mesh`; `cornea` ->
//! `model` (the eye as a `fem::Problem`: laws from `tissue`, support, pressure) -> `fem` -> `optics` (maps,
//! keratometry, astigmatism) -> `study` (simulate, exports, bench). Each stage is a pure function of the
//! previous stage's output.

pub mod cornea;
pub mod error;
pub mod fem;
pub mod mesh;
pub mod model;
pub mod optics;
pub mod plan;
pub mod study;
pub mod tissue;
pub mod units;

pub use error::{Error, InputError, Result};
