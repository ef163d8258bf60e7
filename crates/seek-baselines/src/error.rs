//! Errors of baseline parameters.

/// A baseline parameter out of its range, found by a `validate()`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter outside its range.
    #[error("{name} {expected}, got {value}")]
    Parameter {
        /// The parameter's name, as in the configuration.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must be (`"must be in [0, 1e-3]"`).
        expected: &'static str,
    },
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl From<Error> for seek_policy::Error {
    /// A baseline parameter error as the policy seam's [`seek_policy::Error::Parameter`].
    fn from(e: Error) -> Self {
        match e {
            Error::Parameter {
                name,
                value,
                expected,
            } => seek_policy::Error::Parameter {
                name,
                value: value.to_string(),
                expected,
            },
        }
    }
}
