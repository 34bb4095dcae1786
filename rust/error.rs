//! Errors of the contact kernel: invalid input (naming the field) and non-convergence.
use std::fmt;

/// An error of the contact kernel. Never a panic, never a NaN: every failure is one of these.
#[derive(Debug, Clone, PartialEq)]
pub enum KernelError {
    /// Invalid input: `field` names the argument, `message` the value and what is allowed.
    Config { field: String, message: String },
    /// An iterative solver reached its iteration limit before the tolerance.
    Convergence {
        solver: String,
        iterations: usize,
        residual: f64,
        tolerance: f64,
    },
}

impl KernelError {
    pub fn config(field: &str, message: impl Into<String>) -> Self {
        KernelError::Config {
            field: field.to_string(),
            message: message.into(),
        }
    }
    /// The field name of a `Config` error (for tests).
    pub fn field(&self) -> Option<&str> {
        match self {
            KernelError::Config { field, .. } => Some(field),
            KernelError::Convergence { .. } => None,
        }
    }
}

impl fmt::Display for KernelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KernelError::Config { field, message } => write!(f, "{field}: {message}"),
            KernelError::Convergence {
                solver,
                iterations,
                residual,
                tolerance,
            } => write!(
                f,
                "{solver} did not converge: {iterations} iterations, residual {residual:.3e} \
                 (tolerance {tolerance:.3e})"
            ),
        }
    }
}

impl std::error::Error for KernelError {}

pub type Result<T> = std::result::Result<T, KernelError>;

/// `value` must be finite and > 0.
pub fn check_positive(field: &str, value: f64) -> Result<()> {
    if !value.is_finite() || value <= 0.0 {
        return Err(KernelError::config(
            field,
            format!("must be a finite number > 0, got {value}"),
        ));
    }
    Ok(())
}

/// `value` must be finite.
pub fn check_finite(field: &str, value: f64) -> Result<()> {
    if !value.is_finite() {
        return Err(KernelError::config(
            field,
            format!("must be a finite number, got {value}"),
        ));
    }
    Ok(())
}

/// Every entry of `values` finite and the length `n`.
pub fn check_array(field: &str, values: &[f64], n: usize) -> Result<()> {
    if values.len() != n {
        return Err(KernelError::config(
            field,
            format!(
                "must have length N = {n} (the number of inner nodes), got {}",
                values.len()
            ),
        ));
    }
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(KernelError::config(
            field,
            format!("entry {k} is not finite ({})", values[k]),
        ));
    }
    Ok(())
}
