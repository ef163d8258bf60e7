//! Baseline source-seeking policies: what a new method is compared against (SPEC section 6).
//!
//! Every baseline implements [`seek_policy::Policy`], measures after every step (each plan is
//! one step) and depends on no planner. Each has a parameter struct that deserialises from a
//! `[policies.NAME]` table (with `kind` stripped) and `validate()`s into the policy, or
//! returns a [`ParamError`](seek_core::ParamError) naming the key; the runner's registry
//! maps each `kind` below to its parameters.
//!
//! | `kind` | policy | moves to the successor `x'` that |
//! |---|---|---|
//! | `expected-rate` | [`ExpectedRate`] | maximises `T(x') = E_pi R_theta(x')` |
//! | `infotaxis` | [`Infotaxis`] | minimises `(1 - p_end) sum_z p_hat(z \| x') H(pi \| x', z)` |
//! | `entrotaxis` | [`Entrotaxis`] | maximises the entropy of `p_hat(. \| x')` |
//! | `space-aware-infotaxis` | [`SpaceAwareInfotaxis`] | minimises `sum_z (1 - p_end) p_hat(z \| x') log2(D_z + 2^(H_z - 1) - 1/2)` |
//! | `thompson` | [`Thompson`] | is first on a shortest path to a source drawn from `pi` |
//! | `random-walk` | [`RandomWalk`] | is drawn uniformly |
//! | `tree-search` | [`TreeSearch`] | minimises the expected steps left of an expectimax over moves and outcomes, `depth` moves deep, with a space-aware leaf value |
//! | `perseus` | [`Perseus`] | minimises `1 + sum_z w_z V(x', b_z)`, `V` the value sets of a point-based value iteration solved on the first decision, one set per robot cell (grids up to [`PERSEUS_MAX_CELLS`] cells) or, with `frame = "offset"`, one over the source's offset from the robot (up to [`PERSEUS_MAX_OFFSET_CELLS`]); with `decision = "plan"`, the first step of the best plan of the sets |
//!
//! `p_end = detection * pi(x')` is the chance of finding the source on arrival; `p_hat` and
//! the updated beliefs are taken on the belief conditioned on not finding it there, as in
//! OTTO (Loisy & Eloy 2022). The expensive part, for every candidate and every outcome the
//! updated belief's entropy and mean distance, is written once in [`Lookahead`], on the
//! model's cached likelihood tables; see its docs for the outcome cut-off (`OUTCOME_TAIL =
//! 1e-12`).
//!
//! # Ties
//! Candidates are the robot's successors in [`Motion::moves`](seek_core::Motion::moves) order
//! (stay, east, west, north, south, then the diagonals). The scored policies take, in this
//! order of precedence: a candidate that finds the source with certainty (`p_end >= 1 -
//! 1e-10`, OTTO's forced move); the best score, scores within a relative `tie_tolerance`
//! (default `1e-12` of the largest score magnitude, at least of `1` for the entropy-based
//! scores) counting as equal, so floating-point noise in symmetric situations never decides;
//! among those the larger `p_end`; then the first in move order. [`Thompson`] takes the first
//! shortest-path step in move order. OTTO orders its moves `-x, +x, -y, +y`: in a symmetric
//! situation it goes west where these go east, a mirror image with the same statistics.
//!
//! # Where it sits
//! Below: [`seek-policy`](seek_policy) (the [`Policy`](seek_policy::Policy) trait),
//! [`seek-bayes`](seek_bayes) (posterior, likelihood tables), [`seek-field`](seek_field) and
//! [`seek-core`](seek_core). Above: [`seek-runner`](https://docs.rs/seek-runner), which
//! registers every kind below; [`seek-sim`](https://docs.rs/seek-sim) runs them in episodes.
//! Beside it: the BLMPC planner of [`seek-plan`](https://docs.rs/seek-plan).
//!
//! No optional Cargo features.
//!
//! # Example
//! ```
//! use std::sync::Arc;
//! use rand::SeedableRng;
//! use seek_baselines::{InfotaxisParams, SpaceAwareInfotaxisParams};
//! use seek_bayes::{ObservationModel, Posterior};
//! use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
//! use seek_field::{PlumeParams, TruncatedSensor};
//! use seek_policy::{Costs, Policy, SearchState};
//!
//! // OTTO's isotropic-19 case: 19 x 19 grid, lambda = 1, R dt = 1, three hit categories.
//! let grid = Grid::new(19, 19)?;
//! let model = ObservationModel::new(
//!     grid,
//!     Arc::new(PlumeParams::isotropic(1.0, 1.0, 1.0).validate()?),
//!     Arc::new(TruncatedSensor::new(1.0, 3)?),
//! )?;
//! let start = grid.center();
//! let mut pi = Posterior::uniform_except(grid, &[start])?;
//! pi.update(&model, start, 1)?; // one hit at the start
//! let mut visits = VisitCounts::new(grid);
//! visits.visit(start);
//! let motion = Motion::new(Connectivity::Four, false);
//! let state = SearchState::new(&model, motion, &pi, start, &visits)?
//!     .with_costs(Costs { move_time: 1.0, measurement_time: 1.0 })
//!     .with_measurements_taken(1);
//! let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
//! for policy in [
//!     Box::new(InfotaxisParams::default().validate()?) as Box<dyn Policy>,
//!     Box::new(SpaceAwareInfotaxisParams::default().validate()?),
//! ] {
//!     let plan = policy.plan(&state, &mut rng)?;
//!     // The belief is symmetric about the start: the tie rule takes the first move, east.
//!     assert_eq!(plan.steps, [Cell::new(10, 9)]);
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod choice;
mod entrotaxis;
mod error;
mod expected_rate;
mod fastmath;
mod infotaxis;
mod lookahead;
mod perseus;
mod perseus_offset;
mod perseus_params;
mod perseus_points;
mod random_walk;
mod space_aware;
mod thompson;
mod tree_search;

pub use choice::DEFAULT_TIE_TOLERANCE;
pub use entrotaxis::{Entrotaxis, EntrotaxisParams};
pub use error::{Error, Result};
pub use expected_rate::{ExpectedRate, ExpectedRateParams};
pub use infotaxis::{Infotaxis, InfotaxisParams};
pub use lookahead::{Forecast, Lookahead, OutcomeForecast};
pub use perseus::{
    Backup as PerseusBackup, Decision as PerseusDecision, FirstMeasurement, Frame as PerseusFrame,
    MAX_CELLS as PERSEUS_MAX_CELLS, MAX_OFFSET_CELLS as PERSEUS_MAX_OFFSET_CELLS, Perseus,
    PerseusParams, Solution as PerseusSolution,
};
pub use random_walk::{RandomWalk, RandomWalkParams};
pub use space_aware::{SpaceAwareInfotaxis, SpaceAwareInfotaxisParams, space_aware_value};
pub use thompson::{Thompson, ThompsonParams};
pub use tree_search::{LeafValue, TreeSearch, TreeSearchParams};

// The README's example runs with the doc tests, so the registry page cannot drift.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
