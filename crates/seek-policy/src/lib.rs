//! The seam between estimation and decision: what a source-seeking policy sees and returns.
//!
//! A [`Policy`] is given the [`SearchState`] a robot would know (the observation model, the
//! motion model, the posterior, its cell, its visit counts, the time costs and the budget
//! left; never the true source) and returns a [`Plan`]: the steps to take before the next
//! measurement. The BLMPC planner, the baselines and any user policy implement it; the
//! simulator owns the loop (measure, update, plan, move).
//!
//! # Where it sits
//! Below: [`seek-bayes`](seek_bayes) (the posterior and observation model in the state) and
//! [`seek-core`](seek_core) (cells, moves, visits). Above: the policies,
//! [`seek-plan`](https://docs.rs/seek-plan) (BLMPC) and
//! [`seek-baselines`](https://docs.rs/seek-baselines); the simulator
//! [`seek-sim`](https://docs.rs/seek-sim) that runs any of them; the runner
//! [`seek-runner`](https://docs.rs/seek-runner).
//!
//! No optional Cargo features.
//!
//! # Example: a policy of your own
//! ```
//! use seek_policy::{Plan, Policy, Result, SearchState};
//!
//! /// Steps to the neighbouring cell (or stays) where the posterior is largest.
//! #[derive(Debug)]
//! struct Greedy;
//!
//! impl Policy for Greedy {
//!     fn plan(&self, s: &SearchState<'_>, _rng: &mut dyn rand::Rng) -> Result<Plan> {
//!         let best = s
//!             .successors()
//!             .max_by(|a, b| s.posterior.prob(*a).total_cmp(&s.posterior.prob(*b)))
//!             .expect("a grid cell always has a successor or may stay");
//!         Ok(Plan::new(vec![best]))
//!     }
//! }
//! ```

mod error;
mod plan;
mod state;
mod team;

pub use error::{Error, Result};
pub use plan::{Plan, PlanInfo};
pub use state::{Costs, SearchState, SourceTerms};
pub use team::{cut_to_shortest, plan_in_turn};

use std::fmt::Debug;

use rand::Rng;

/// A source-seeking decision rule.
///
/// `plan` is called after every measurement and returns the steps to execute before the
/// next one (at least one). Policies hold no per-episode state: everything they may use is
/// in the [`SearchState`], so one policy value can serve many episodes on many threads.
/// Randomised policies draw from the injected generator only.
pub trait Policy: Send + Sync + Debug {
    /// The steps to take before the next measurement.
    ///
    /// # Errors
    /// When no feasible plan exists or the state is inconsistent.
    fn plan(&self, state: &SearchState<'_>, rng: &mut dyn Rng) -> Result<Plan>;

    /// The plans of a team of robots sharing one belief (SPEC section 14), one per robot and
    /// all of the same length: `states[r]` is robot `r`'s state, the same posterior and
    /// visits (every robot's) with its own cell.
    ///
    /// The default decides robot by robot with [`Policy::plan`], each seeing the cells its
    /// teammates before it will search as already searched ([`plan_in_turn`]). BLMPC
    /// overrides it with its joint problem.
    ///
    /// # Errors
    /// As [`Policy::plan`] for any robot, or no states.
    fn plan_team(&self, states: &[SearchState<'_>], rng: &mut dyn Rng) -> Result<Vec<Plan>> {
        plan_in_turn(self, states, rng)
    }

    /// Whether the policy can decide for a team ([`Policy::plan_team`]); the configuration
    /// refuses a team of a policy that says no. Every policy of `seek` can.
    fn can_plan_team(&self) -> bool {
        true
    }
}

impl<P: Policy + ?Sized> Policy for Box<P> {
    fn plan(&self, state: &SearchState<'_>, rng: &mut dyn Rng) -> Result<Plan> {
        (**self).plan(state, rng)
    }

    fn plan_team(&self, states: &[SearchState<'_>], rng: &mut dyn Rng) -> Result<Vec<Plan>> {
        (**self).plan_team(states, rng)
    }

    fn can_plan_team(&self) -> bool {
        (**self).can_plan_team()
    }
}

impl<P: Policy + ?Sized> Policy for std::sync::Arc<P> {
    fn plan(&self, state: &SearchState<'_>, rng: &mut dyn Rng) -> Result<Plan> {
        (**self).plan(state, rng)
    }

    fn plan_team(&self, states: &[SearchState<'_>], rng: &mut dyn Rng) -> Result<Vec<Plan>> {
        (**self).plan_team(states, rng)
    }

    fn can_plan_team(&self) -> bool {
        (**self).can_plan_team()
    }
}

// The README's example runs with the doc tests, so the registry page cannot drift.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
