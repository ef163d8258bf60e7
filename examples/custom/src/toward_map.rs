//! A policy: walk toward the most probable cell, a few steps per measurement.

use rand::Rng;
use serde::{Deserialize, Serialize};

use seek_core::ParamError;
use seek_policy::{Plan, Policy, Result, SearchState};

/// `[policies.NAME] kind = "toward-map"`: its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TowardMapParams {
    /// Steps before measuring again; in `[1, 10]`.
    pub steps: usize,
}

impl Default for TowardMapParams {
    fn default() -> Self {
        Self { steps: 2 }
    }
}

impl TowardMapParams {
    /// The policy.
    ///
    /// # Errors
    /// A `steps` outside `[1, 10]`.
    pub fn validate(self) -> std::result::Result<TowardMap, ParamError> {
        if (1..=10).contains(&self.steps) {
            Ok(TowardMap { steps: self.steps })
        } else {
            Err(ParamError::new("steps", self.steps, "must be in [1, 10]"))
        }
    }
}

/// Each step goes to the successor nearest (Manhattan) to the posterior's most probable
/// cell, the first in move order on ties.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TowardMap {
    steps: usize,
}

impl Policy for TowardMap {
    fn plan(&self, s: &SearchState<'_>, _rng: &mut dyn Rng) -> Result<Plan> {
        let goal = s.posterior.map_cell();
        let grid = s.model.grid();
        let mut at = s.robot;
        let mut steps = Vec::with_capacity(self.steps);
        for _ in 0..self.steps {
            let next = s
                .motion
                .successors(grid, at)
                .map(|(_, c)| c)
                .min_by_key(|c| c.manhattan(goal))
                .unwrap_or(at);
            steps.push(next);
            at = next;
        }
        Ok(Plan::new(steps))
    }
}
