//! `thompson`: sample a source from the posterior and step toward it.

use rand::Rng;
use serde::{Deserialize, Serialize};

use seek_core::ParamError;
use seek_policy::{Plan, Policy, SearchState};

use crate::choice::one_step;

/// Parameters of [`Thompson`] (`kind = "thompson"`); there are none.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThompsonParams {}

impl ThompsonParams {
    /// Always valid.
    ///
    /// # Errors
    /// None; the signature is that of every baseline's parameters.
    pub fn validate(self) -> Result<Thompson, ParamError> {
        Ok(Thompson)
    }
}

/// Thompson sampling for search: draws one source cell `theta ~ pi` with the injected
/// generator, then takes the first step of a shortest path to it (fewest steps of the motion
/// model). Among the successors that are equally close to `theta`, the first in
/// [`Motion::moves`](seek_core::Motion::moves) order is taken; with 4-connectivity that walks
/// along `x` first. When `theta` is the robot's own cell the robot stays if staying is a move,
/// and otherwise takes the first move. A cheap sanity baseline: it spends no effort on
/// what a measurement would teach. The plan's objective is the number of steps to `theta`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Thompson;

impl Policy for Thompson {
    fn plan(&self, state: &SearchState<'_>, rng: &mut dyn Rng) -> seek_policy::Result<Plan> {
        let target = state.posterior.sample(rng);
        let motion = state.motion;
        let best = state
            .successors()
            .map(|c| (c, motion.steps_between(c, target)))
            .reduce(|best, next| if next.1 < best.1 { next } else { best })
            .ok_or_else(|| seek_policy::Error::InvalidPlan("the robot has no move".into()))?;
        Ok(one_step(best.0, Some(best.1 as f64)))
    }
}
