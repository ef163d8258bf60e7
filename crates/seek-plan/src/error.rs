//! Errors of the planner.

use seek_core::ParamError;

/// What the planner refuses.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A BLMPC or reward-term parameter out of range; its `key` is the configuration key.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A failure of the policy seam: an estimator or grid error, no feasible plan, a reward
    /// term that failed.
    #[error(transparent)]
    Policy(#[from] seek_policy::Error),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl From<Error> for seek_policy::Error {
    fn from(e: Error) -> Self {
        match e {
            Error::Param(e) => seek_policy::Error::Param(e),
            Error::Policy(e) => e,
        }
    }
}
