//! Errors about the user's input and about model computations.
//!
//! An input error always names the file, the place in it (field path and/or line) and the
//! reason, and prints on one line, because the engineer's first question is "where?".

use std::fmt;

/// Something wrong in a vehicle file, a CSV table or another input file.
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    /// The file as the user named it.
    pub file: String,
    /// Where in the file: `field `tanks[1].radius_m``, `line 12, column `ei_n_m2``, ...
    pub location: String,
    /// What is wrong, in one sentence without a trailing period.
    pub reason: String,
}

impl InputError {
    pub fn new(file: impl Into<String>, location: impl Into<String>, reason: impl Into<String>) -> Self {
        Self { file: file.into(), location: location.into(), reason: reason.into() }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let reason = self.reason.replace('\n', " ");
        if self.location.is_empty() {
            write!(f, "{}: {}", self.file, reason)
        } else {
            write!(f, "{}: {}: {}", self.file, self.location, reason)
        }
    }
}

impl std::error::Error for InputError {}

/// A model computation that could not produce a trustworthy answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("bending eigen-solve did not converge at t = {time_s} s (worst relative residual {residual:.1e})")]
    EigenNotConverged { time_s: f64, residual: f64 },
    #[error(
        "beam matrix is not positive definite after the shift (pivot {pivot} at DOF {dof}); check EI and mass per length"
    )]
    NotPositiveDefinite { dof: usize, pivot: f64 },
    #[error("requested {requested} flexible modes but the beam mesh only has {available}")]
    TooManyModes { requested: usize, available: usize },
    #[error("flight time {time_s} s is outside the vehicle's life (0 to {end_s} s)")]
    TimeOutOfRange { time_s: f64, end_s: f64 },
    #[error(
        "the reference flight holds `{engine}`'s actuator at its rate or position limit at t = {time_s:.2} s: the baseline attitude loop, which reads the vehicle's gyro, does not hold this vehicle (a gyro where a bending mode's slope is large?), and a linear model there is of the limiter, not of the vehicle"
    )]
    ReferenceSaturated { time_s: f64, engine: String },
}
