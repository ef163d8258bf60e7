//! `expected-rate`: step to the candidate with the largest expected rate (SPEC section 6).

use rand::Rng;
use serde::{Deserialize, Serialize};

use seek_core::ParamError;
use seek_policy::{Plan, Policy, SearchState};

use crate::choice::{DEFAULT_TIE_TOLERANCE, best_step, check_tie_tolerance};

/// Parameters of [`ExpectedRate`] (`kind = "expected-rate"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExpectedRateParams {
    /// Relative tolerance under which two candidates' scores tie (see the crate docs'
    /// tie rule); default `1e-12`, at most `1e-3`.
    pub tie_tolerance: f64,
}

impl Default for ExpectedRateParams {
    fn default() -> Self {
        Self {
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }
}

impl ExpectedRateParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// A tie tolerance outside `[0, 1e-3]`.
    pub fn validate(self) -> Result<ExpectedRate, ParamError> {
        Ok(ExpectedRate {
            tie_tolerance: check_tie_tolerance(self.tie_tolerance)?,
        })
    }
}

/// Moves to the candidate cell `x'` (the neighbours, and the robot's own cell when staying is
/// a move) that maximises the expected rate `T(x') = E_{theta ~ pi} R_theta(x')`, then
/// measures. The plan's objective is `-T(x')`.
///
/// This is the "expected rate" baseline of the paper's Table I, read literally (SPEC
/// section 6); greedy in the mean signal, it ignores what the measurement would teach.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpectedRate {
    tie_tolerance: f64,
}

impl Default for ExpectedRate {
    fn default() -> Self {
        Self {
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }
}

impl Policy for ExpectedRate {
    fn plan(&self, state: &SearchState<'_>, _rng: &mut dyn Rng) -> seek_policy::Result<Plan> {
        best_step(state, self.tie_tolerance, 0.0, |cells| {
            cells
                .iter()
                .map(|&c| Ok(-state.expected_rate(c)?))
                .collect()
        })
    }
}
