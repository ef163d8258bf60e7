//! The episode simulator: the only part of the workspace that knows where the source is.
//!
//! A [`Scenario`] fixes the world (observation model, motion, time costs, detection
//! probability, limits) and how each episode places the robot and the source. [`run_episode`]
//! plays one episode of a [`Policy`](seek_policy::Policy) in it:
//!
//! 1. place the robot and the source (given, uniform, or, for the isotropic benchmark of
//!    SPEC section 10, the source drawn from the belief after a positive first measurement);
//! 2. measure at the robot's cell (`dt` seconds), update the posterior (eq. 9);
//! 3. ask the policy for a plan and execute it step by step (`move_time` seconds each):
//!    arriving in the source's cell finds it with probability `detection` and ends the
//!    episode; a visit that does not find it applies the search-theory update to the
//!    posterior;
//! 4. repeat from 2 until found, `max_time` simulated seconds or the step cap.
//!
//! Randomness comes from [`EpisodeSeeds`]: a world stream (placement; shared by every policy
//! of a scenario, so policies face the same sources), a sensor stream and a policy stream,
//! all ChaCha8, so results do not depend on threads or on the order episodes run in.
//!
//! # Where it sits
//! Below: [`seek-policy`](seek_policy) (the policies it runs), [`seek-bayes`](seek_bayes),
//! [`seek-field`](seek_field) and [`seek-core`](seek_core). Above:
//! [`seek-runner`](https://docs.rs/seek-runner), which runs many episodes from a TOML
//! configuration. Policies to run: [`seek-plan`](https://docs.rs/seek-plan) and
//! [`seek-baselines`](https://docs.rs/seek-baselines).
//!
//! No optional Cargo features.
//!
//! # Example
//! ```
//! use std::sync::Arc;
//! use seek_bayes::ObservationModel;
//! use seek_core::{Cell, Connectivity, Grid, Motion};
//! use seek_field::{PlumeParams, PoissonSensor};
//! use seek_policy::{Plan, Policy, Result, SearchState};
//! use seek_sim::{EpisodeSeeds, Placement, Scenario, SourcePlacement, run_episode};
//!
//! /// Walks to the most probable cell, one step per measurement.
//! #[derive(Debug)]
//! struct ToMap;
//! impl Policy for ToMap {
//!     fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> Result<Plan> {
//!         let goal = s.posterior.map_cell();
//!         let next = s.successors().min_by_key(|c| c.manhattan(goal)).unwrap();
//!         Ok(Plan::new(vec![next]))
//!     }
//! }
//!
//! let grid = Grid::new(15, 15)?;
//! let model = ObservationModel::new(
//!     grid,
//!     Arc::new(PlumeParams::default().validate()?),
//!     Arc::new(PoissonSensor::new(5.0)?),
//! )?;
//! let scenario = Scenario::new(Arc::new(model), Motion::new(Connectivity::Four, true))
//!     .with_source(SourcePlacement::Cell(Cell::new(3, 11)))
//!     .with_start(Placement::Cell(Cell::new(12, 2)))
//!     .validate()?;
//! let result = run_episode(&scenario, &ToMap, EpisodeSeeds::derive(2021, "demo", "to-map", 0))?;
//! assert!(result.trajectory_length >= 18 && result.measurements >= 1);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod episode;
mod error;
pub mod frame;
mod initial;
mod observer;
mod scenario;
mod seeds;
mod sources;
mod team;
mod trace;
pub mod world;

pub use episode::{Episode, EpisodeResult, Observer, Status, run_episode, run_episode_observed};
pub use error::{Error, Result};
pub use frame::CompactPosterior;
pub use initial::positive_first_hit_distribution;
pub use scenario::{
    InitialMeasurement, Placement, Scenario, ScenarioBuilder, SourcePlacement, Team, TeamMode,
};
pub use seeds::{EpisodeSeeds, stream_seed};
pub use sources::Sources;
pub use trace::{ParameterPosterior, Trace, TraceEvent, TraceRecorder};
pub use world::{
    FieldAt, ModelWorld, Movie, ParameterPrior, Picture, PriorWorld, PuffParams, PuffWorld,
    ReplayWorld, SourceValues, World, WorldRun,
};

// The README's example runs with the doc tests, so the registry page cannot drift.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
