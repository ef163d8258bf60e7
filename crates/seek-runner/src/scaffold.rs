//! TEMPORARY scaffolding until `seek-plan` and `seek-baselines` land on main: a policy that
//! walks to the posterior's most probable cell. Removed when the real kinds are wired.

use rand::Rng;
use serde::Deserialize;

use seek_policy::{Plan, Policy, Result, SearchState};

/// Steps toward the MAP cell, `steps` steps per measurement.
#[derive(Debug)]
pub(crate) struct ToMap {
    steps: usize,
}

/// Parameters of [`ToMap`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ToMapParams {
    #[serde(default = "one")]
    steps: usize,
}

fn one() -> usize {
    1
}

impl ToMapParams {
    pub(crate) fn validate(self) -> std::result::Result<ToMap, String> {
        if self.steps == 0 {
            return Err(format!("steps must be >= 1, got {}", self.steps));
        }
        Ok(ToMap { steps: self.steps })
    }
}

impl Policy for ToMap {
    fn plan(&self, s: &SearchState<'_>, _: &mut dyn Rng) -> Result<Plan> {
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
