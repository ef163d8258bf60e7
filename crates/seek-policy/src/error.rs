//! Errors of policies.

/// Why a policy could not return a plan.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The estimator refused an operation.
    #[error(transparent)]
    Bayes(#[from] seek_bayes::Error),
    /// A grid or motion problem.
    #[error(transparent)]
    Grid(#[from] seek_core::Error),
    /// A policy parameter out of range.
    #[error(transparent)]
    Param(#[from] seek_core::ParamError),
    /// No plan satisfies the cost constraint.
    #[error("no feasible plan: the cheapest costs {needed} s, the budget left is {budget} s")]
    Infeasible {
        /// Cost of the cheapest plan.
        needed: f64,
        /// Budget left.
        budget: f64,
    },
    /// A plan that is empty or leaves the motion model.
    #[error("invalid plan: {0}")]
    InvalidPlan(String),
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
