//! The BLMPC planner of process-aware source seeking (paper section IV.B-C, Algorithm 1).
//!
//! After each measurement the robot updates its posterior `pi_k` (in `seek-bayes`), and
//! [`BlmpcPolicy`] decides the steps to take before the next one:
//!
//! 1. the planning horizon of eq. (10), `I_k = clamp(floor(kappa S / H(pi_k)), 1,
//!    max_horizon)` ([`planning_horizon`]), cut so that the window's steps and its closing
//!    measurement fit the budget left ([`steps_within_budget`]);
//! 2. the MPC problem (11) over the `I_k` steps, `J_k = sum_i pi_k(x_i) beta(x_i, m(x_i)) +
//!    lambda T(x_I)`, built from [`RewardTerm`]s (the detection reward with a
//!    [`DetectionFunction`], the terminal reward on the expected-rate map, and any term of
//!    your own) into a [`Problem`];
//! 3. a [`Solver`]: the exhaustive scenario tree ([`Exhaustive`], the reference), or
//!    branch and bound ([`BranchAndBound`]), exact with admissible bounds (dynamic
//!    programming, a decay-aware relaxation, a tour bound), a transposition table and a
//!    pilot beam for its first incumbent, or bounded by a node limit; the policy's default
//!    stops at a safety node limit, so no decision runs unbounded.
//!
//! Parameters come from a configuration as [`BlmpcParams`] and are checked once by
//! [`BlmpcParams::validate`]; a configuration may list the terms of the objective itself
//! (`terms = [{ term = "detection" }, { term = "terminal", lambda = 0.8 }]`), each term's
//! parameters ([`DetectionTermParams`], [`TerminalTermParams`], [`InformationTermParams`])
//! validated into its [`RewardTerm`].
//!
//! # Where it sits
//! Below: [`seek-policy`](seek_policy) (the [`Policy`](seek_policy::Policy) trait it
//! implements), [`seek-bayes`](seek_bayes) (posterior, expected-rate map) and
//! [`seek-core`](seek_core). Above: [`seek-runner`](https://docs.rs/seek-runner), which
//! registers it as `kind = "blmpc"`; [`seek-sim`](https://docs.rs/seek-sim) runs it in
//! episodes. Beside it: the baselines of [`seek-baselines`](https://docs.rs/seek-baselines).
//!
//! No optional Cargo features.
//!
//! # Example: BLMPC in your own simulation loop
//! ```
//! use std::sync::Arc;
//! use rand::SeedableRng;
//! use seek_bayes::{ObservationModel, Posterior};
//! use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
//! use seek_field::{PlumeParams, PoissonSensor};
//! use seek_plan::BlmpcParams;
//! use seek_policy::{Policy, SearchState};
//!
//! let grid = Grid::new(21, 21)?;
//! let model = ObservationModel::new(
//!     grid,
//!     Arc::new(PlumeParams::default().validate()?),
//!     Arc::new(PoissonSensor::new(5.0)?),
//! )?;
//! let motion = Motion::new(Connectivity::Four, true);
//! let policy = BlmpcParams::default().validate()?; // the paper's parameters
//! let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
//!
//! let source = Cell::new(4, 15); // known to the simulation only
//! let mut robot = Cell::new(16, 5);
//! let mut posterior = Posterior::uniform(grid);
//! let mut visits = VisitCounts::new(grid);
//! visits.visit(robot);
//! let mut found = false;
//! for _window in 0..100 {
//!     // Measure where the robot is and update the belief, eq. (9).
//!     let z = model.sensor().sample(model.rate(source, robot), &mut rng);
//!     posterior.update(&model, robot, z)?;
//!     let state = SearchState::new(&model, motion, &posterior, robot, &visits)?;
//!     let plan = policy.plan(&state, &mut rng)?;
//!     assert!(plan.info.proven_optimal == Some(true));
//!     // Execute the window; stop on arriving at the source.
//!     for &next in &plan.steps {
//!         robot = next;
//!         visits.visit(robot);
//!         if robot == source {
//!             found = true;
//!             break;
//!         }
//!         posterior.observe_absence(robot, 1.0)?;
//!     }
//!     if found {
//!         break;
//!     }
//! }
//! assert!(found);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod detection;
mod error;
mod horizon;
mod params;
mod policy;
mod problem;
mod reward;
pub mod solver;
pub mod team;
mod team_information;
mod terms;

pub use detection::{DetectionFunction, Geometric};
pub use error::{Error, Result};
pub use horizon::{EntropyUnit, planning_horizon, steps_within_budget};
pub use params::{
    BlmpcParams, DEFAULT_SAFETY_NODE_LIMIT, MAX_HORIZON_LIMIT, SolverKind, TeamHorizon,
};
pub use policy::BlmpcPolicy;
pub use problem::Problem;
pub use reward::{
    Decision, DetectionReward, InformationReward, RewardTables, RewardTerm, TerminalReward,
};
pub use solver::{BranchAndBound, Exhaustive, Solution, Solver};
pub use team::{SPACING_PENALTY, TEAM_NODE_LIMIT, TEAM_PASSES, TeamSolution};
pub use terms::{DetectionTermParams, InformationTermParams, TerminalTermParams};

// The README's example runs with the doc tests, so the registry page cannot drift.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
