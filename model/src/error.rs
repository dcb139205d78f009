//! The crate's error type: every failure is a value naming the field and the limit.

use std::fmt;

/// Errors of the model library and its command line. Never a panic, never a NaN result.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// An input value outside its admissible range: `field`, the offending value, the limit.
    Invalid { field: String, value: String, limit: String },
    /// The Newton solve for a steady state did not converge (residual norm reached, iterations).
    NoSteadyState { residual: f64, iterations: usize, reason: String },
    /// The integrator failed (step size underflow, non-finite state).
    Integration(String),
    /// The least-squares fit failed.
    Fit(String),
    /// Reading or parsing an input file.
    Input(String),
    /// Writing the output failed (a closed pipe, a full disk): the output is incomplete.
    Output(String),
}

impl ModelError {
    pub fn invalid(field: &str, value: impl fmt::Display, limit: &str) -> ModelError {
        ModelError::Invalid { field: field.to_string(), value: value.to_string(), limit: limit.to_string() }
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Invalid { field, value, limit } => write!(f, "invalid {field} = {value}: must satisfy {limit}"),
            ModelError::NoSteadyState { residual, iterations, reason } => write!(
                f,
                "steady state not found: {reason} (residual norm {residual:.3e} after {iterations} Newton iterations)"
            ),
            ModelError::Integration(m) => write!(f, "integration failed: {m}"),
            ModelError::Fit(m) => write!(f, "fit failed: {m}"),
            ModelError::Input(m) | ModelError::Output(m) => write!(f, "{m}"),
        }
    }
}

impl std::error::Error for ModelError {}

/// Checks that `v` is finite, naming `field` otherwise.
pub(crate) fn finite(field: &str, v: f64) -> Result<f64, ModelError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ModelError::invalid(field, v, "a finite number"))
    }
}

/// A number as error messages print it: as Rust prints it for 1e-4 <= |x| < 1e6 (and 0),
/// in scientific notation otherwise (1e300 is not printed as 301 digits).
pub(crate) fn num_text(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}
