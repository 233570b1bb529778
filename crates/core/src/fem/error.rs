//! What a finite-element solve can fail with.

use std::sync::atomic::AtomicBool;

/// Largest relative residual ||K u - f|| / ||f|| a solve may leave: above it the solve is an error.
pub const MAX_RELATIVE_RESIDUAL: f64 = 1e-8;

/// Why a model could not be solved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FemError {
    #[error("{0}")]
    Singular(String),
    #[error("the linear solve is inaccurate: relative residual {0:.2e} exceeds {MAX_RELATIVE_RESIDUAL:.0e}")]
    Residual(f64),
    #[error("ordering failed: {0}")]
    Ordering(String),
    #[error("factorisation failed: {0}")]
    Factorisation(String),
    #[error("invalid model: {0}")]
    Invalid(String),
    #[error("cancelled")]
    Cancelled,
    /// A broken invariant of the program itself, not of the user's model: a bug to report.
    #[error("internal error (a bug in keratoplan, please report it): {0}")]
    Internal(&'static str),
    /// Newton's method gave up: where, the last load it reached, and why.
    #[error(
        "the nonlinear solve did not converge at {at_mmhg:.2} mmHg ({reason}); the last converged state is at {last_converged_mmhg:.2} mmHg"
    )]
    NotConverged { at_mmhg: f64, last_converged_mmhg: f64, reason: String },
}

/// `FemError::Cancelled` once the flag is set: called between the stages of a solve, so a solve nobody waits
/// for stops within one of them.
pub fn check_cancel(cancel: Option<&AtomicBool>) -> Result<(), FemError> {
    match cancel {
        Some(c) if c.load(std::sync::atomic::Ordering::Relaxed) => Err(FemError::Cancelled),
        _ => Ok(()),
    }
}
