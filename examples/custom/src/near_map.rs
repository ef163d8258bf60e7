//! A BLMPC reward term: end the planning window near the most probable cell.

use serde::{Deserialize, Serialize};

use seek_core::ParamError;
use seek_plan::{Decision, RewardTables, RewardTerm};

/// `{ term = "near-map", weight = ... }`: its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NearMapParams {
    /// Reward lost per cell of distance between the window's end and the most probable
    /// cell; finite and `>= 0`.
    pub weight: f64,
}

impl Default for NearMapParams {
    fn default() -> Self {
        Self { weight: 0.01 }
    }
}

impl NearMapParams {
    /// The term.
    ///
    /// # Errors
    /// A `weight` that is negative or not finite.
    pub fn validate(self) -> Result<NearMap, ParamError> {
        if self.weight.is_finite() && self.weight >= 0.0 {
            Ok(NearMap {
                weight: self.weight,
            })
        } else {
            Err(ParamError::new(
                "weight",
                self.weight,
                "must be finite and >= 0",
            ))
        }
    }
}

/// `-weight |x_I - MAP|`, added to the terminal reward of every end cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NearMap {
    weight: f64,
}

impl RewardTerm for NearMap {
    fn accumulate(&self, d: &Decision<'_>, tables: &mut RewardTables) -> seek_policy::Result<()> {
        let map = d.state.posterior.map_cell();
        tables.add_terminal(|cell| -self.weight * cell.euclidean(map));
        Ok(())
    }
}
