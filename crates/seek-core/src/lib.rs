//! Grid geometry for Bayesian source seeking.
//!
//! The workspace `X` of the paper is a grid of `W x H` unit cells ([`Grid`], [`Cell`]); the
//! robot moves between 4- or 8-neighbours, or stays ([`Motion`], [`Move`]); the planner and the
//! detection function count how often it has been in each cell ([`VisitCounts`]).
//!
//! Everything above this crate (fields, the estimator, planners, the simulator) speaks in
//! these types.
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
mod visits;

pub use error::{Error, Result};
pub use grid::{Cell, Grid};
pub use motion::{Connectivity, Motion, Move};
pub use visits::VisitCounts;
