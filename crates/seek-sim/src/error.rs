//! Errors of scenarios and episodes.

/// A scenario that cannot be simulated, or an episode that could not go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scenario parameter out of range; `key` is its configuration name.
    #[error("{key} {expected}, got {value}")]
    Parameter {
        /// Configuration key (`scenario.start`, `max_time`, ...).
        key: &'static str,
        /// The offending value, printed.
        value: String,
        /// What it must be.
        expected: String,
    },
    /// The policy failed to plan.
    #[error("policy: {0}")]
    Policy(#[from] seek_policy::Error),
    /// The estimator refused an update.
    #[error("estimator: {0}")]
    Bayes(#[from] seek_bayes::Error),
    /// An episode that cannot go on as asked (a plan after its end, a first measurement
    /// that cannot be drawn).
    #[error("episode: {0}")]
    Episode(String),
    /// A grid problem.
    #[error(transparent)]
    Grid(#[from] seek_core::Error),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
