//! `random-walk`: a uniformly random legal step.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use seek_core::ParamError;
use seek_policy::{Plan, Policy, SearchState};

use crate::choice::one_step;

/// Parameters of [`RandomWalk`] (`kind = "random-walk"`); there are none.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomWalkParams {}

impl RandomWalkParams {
    /// Always valid.
    ///
    /// # Errors
    /// None; the signature is that of every baseline's parameters.
    pub fn validate(self) -> Result<RandomWalk, ParamError> {
        Ok(RandomWalk)
    }
}

/// Takes one of the robot's successors (staying included when it is a move), uniformly at
/// random with the injected generator, ignoring the posterior: the floor any policy should
/// beat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RandomWalk;

impl Policy for RandomWalk {
    fn plan(&self, state: &SearchState<'_>, rng: &mut dyn Rng) -> seek_policy::Result<Plan> {
        let options: Vec<_> = state.successors().collect();
        if options.is_empty() {
            return Err(seek_policy::Error::InvalidPlan(
                "the robot has no move".into(),
            ));
        }
        let i = rng.random_range(0..options.len());
        Ok(one_step(options[i], None))
    }
}
