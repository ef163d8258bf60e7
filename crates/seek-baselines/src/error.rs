//! Errors of baseline parameters.

use seek_core::ParamError;

/// What can go wrong in this crate: a baseline parameter out of its range (every
/// `validate()` of the crate returns the [`ParamError`] by itself).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter outside its range.
    #[error(transparent)]
    Param(#[from] ParamError),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl From<Error> for seek_policy::Error {
    /// A baseline parameter error as the policy seam's [`seek_policy::Error::Param`].
    fn from(e: Error) -> Self {
        match e {
            Error::Param(e) => seek_policy::Error::Param(e),
        }
    }
}
