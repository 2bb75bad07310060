//! The crate's one error type. Every variant names the field or argument at fault, so a
//! Python user sees which keyword to fix and what range it allows.

use std::fmt;

/// Result alias used across the crate.
pub type Result<T> = std::result::Result<T, Error>;

/// Bad input. Outcomes of a well-formed call (a collision, a failed solve) are statuses, not errors.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A configuration field is missing, unknown or outside its allowed range.
    InvalidConfig { field: String, message: String },
    /// A call argument (an action, a seed, a state) is malformed or non-finite.
    InvalidArgument { argument: String, message: String },
    /// The call is not allowed in the object's current state (e.g. `step` before `reset`).
    InvalidState { message: String },
}

impl Error {
    /// A configuration error naming `field`.
    pub fn config(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidConfig { field: field.into(), message: message.into() }
    }

    /// An argument error naming `argument`.
    pub fn argument(argument: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidArgument { argument: argument.into(), message: message.into() }
    }

    /// A call made in the wrong state.
    pub fn state(message: impl Into<String>) -> Self {
        Error::InvalidState { message: message.into() }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::InvalidConfig { field, message } => write!(f, "invalid `{field}`: {message}"),
            Error::InvalidArgument { argument, message } => {
                write!(f, "invalid `{argument}`: {message}")
            }
            Error::InvalidState { message } => write!(f, "{message}"),
        }
    }
}

impl std::error::Error for Error {}

/// Checks that `value` is finite and inside `[lo, hi]`, naming `field` otherwise.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<()> {
    if !value.is_finite() || value < lo || value > hi {
        return Err(Error::config(
            field,
            format!("must be a finite number in [{lo}, {hi}] {unit}, got {value}"),
        ));
    }
    Ok(())
}

/// Checks that `value` is finite and strictly positive (at most `hi`), naming `field` otherwise.
pub fn check_positive(field: &str, value: f64, hi: f64, unit: &str) -> Result<()> {
    if !value.is_finite() || value <= 0.0 || value > hi {
        return Err(Error::config(
            field,
            format!("must be a finite number in (0, {hi}] {unit}, got {value}"),
        ));
    }
    Ok(())
}
