//! Grid geometry for Bayesian source seeking.
//!
//! The workspace `X` of the paper is a grid of `W x H` unit cells ([`Grid`], [`Cell`]); the
//! robot moves between 4- or 8-neighbours, or stays ([`Motion`], [`Move`]); the planner and the
//! detection function count how often it has been in each cell ([`VisitCounts`]).
//!
//! Everything above this crate (fields, the estimator, planners, the simulator) speaks in
//! these types, and reports a parameter out of range as one [`ParamError`].
//!
//! # Where it sits
//! Below: nothing of `seek`. Above: [`seek-field`](https://docs.rs/seek-field) (fields and
//! sensors on this grid), and through it every other crate:
//! [`seek-bayes`](https://docs.rs/seek-bayes), [`seek-policy`](https://docs.rs/seek-policy),
//! [`seek-plan`](https://docs.rs/seek-plan),
//! [`seek-baselines`](https://docs.rs/seek-baselines), [`seek-sim`](https://docs.rs/seek-sim),
//! [`seek-runner`](https://docs.rs/seek-runner).
//!
//! No optional Cargo features.
//!
//! # Example
//! ```
//! use seek_core::{Cell, Connectivity, Grid, Motion};
//!
//! let grid = Grid::new(3, 3)?;
//! let motion = Motion::new(Connectivity::Four, true);
//! let next: Vec<Cell> = motion.successors(grid, Cell::new(0, 0)).map(|(_, c)| c).collect();
//! assert_eq!(next, [Cell::new(0, 0), Cell::new(1, 0), Cell::new(0, 1)]);
//! # Ok::<(), seek_core::Error>(())
//! ```

mod error;
mod grid;
pub mod math;
mod motion;
mod param;
mod visits;

pub use error::{Error, Result};
pub use grid::{Cell, Grid};
pub use motion::{Connectivity, Motion, Move};
pub use param::ParamError;
pub use visits::VisitCounts;

// The README's example runs with the doc tests, so the registry page cannot drift.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
