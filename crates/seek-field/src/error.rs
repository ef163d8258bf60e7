//! Errors of field and sensor parameters.

use seek_core::ParamError;

/// What can go wrong in this crate: a field or sensor parameter out of its range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter out of its range (every `validate()` and checking constructor of the
    /// crate returns this error by itself).
    #[error(transparent)]
    Param(#[from] ParamError),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// `value` if it is finite and > 0.
pub(crate) fn positive(name: &'static str, value: f64) -> std::result::Result<f64, ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else if value.is_nan() {
        Err(ParamError::new(name, value, "must be finite"))
    } else {
        Err(ParamError::new(name, value, "must be > 0"))
    }
}

/// `value` if it is finite.
pub(crate) fn finite(name: &'static str, value: f64) -> std::result::Result<f64, ParamError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError::new(name, value, "must be finite"))
    }
}
