//! Finite elements: wedge elements, materials (linear, and hyperelastic at finite strain), the limbal boundary conditions, the intraocular
//! pressure, and the sparse Cholesky solve with its residual checked.
//!
//! fem solves a `Problem` (each region's law, the support, the pressure, the reference), which the model
//! stage (`crate::model`) builds from the patient's eye: nothing here reads the patient.
//!
//! The arrows go one way: `pattern` -> `ordering` -> `numeric` (the supernodal Cholesky) -> `solve`;
//! `element` and `material` -> `store` -> `assembly`; all of them -> `inflate`, which runs one model from mesh
//! to displacements. The finite-strain models: `hyperelastic` (the laws) and `fibres` -> `finite_strain`
//! (the element) and `loads` (the follower pressure) -> `newton` (Newton's method, `gmres` for its steps),
//! run by `inflate::inflate_finite_strain`. `error` sits below everything.

pub mod assembly;
pub mod dofs;
pub mod element;
mod error;
pub mod fibres;
pub mod finite_strain;
mod gmres;
pub mod hyperelastic;
mod inflate;
pub mod inp;
pub mod lamellar;
pub mod loads;
pub mod material;
pub mod newton;
mod numeric;
mod ordering;
pub mod pattern;
mod problem;
pub mod reference;
mod solve;
mod store;
mod stress;

pub use dofs::{DofMap, State};
pub use error::{FemError, MAX_RELATIVE_RESIDUAL, check_cancel};
pub use faer::Par;
pub use inflate::{
    FiniteStrainSolution, Prepared, Solution, SolveTimings, analyse, elastic_constants, inflate, inflate_finite_strain,
    inflate_nonlinear, inflate_with, laws, materials, prepare, prepare_many, prepare_one,
};
pub use ordering::{AUTO_ND_FROM_UNKNOWNS, FillOrdering, order_groups};
pub use problem::{Problem, RegionLaw, Rim, Support, WallNormals};
pub use solve::{Method, SingleTiming, SymbolicSystem};
pub use store::ElementMatrices;
pub use stress::max_principal_stress;
