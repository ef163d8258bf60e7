//! The grid Bayesian estimator of the source location (paper section IV.A).
//!
//! - [`ObservationModel`]: a grid, a [`Field`](seek_field::Field) and a
//!   [`Sensor`](seek_field::Sensor), with the tables the estimator and the planners share:
//!   one rate kernel of size `(2W-1) x (2H-1)` for a translation-invariant field, and
//!   lazily built likelihood tables per outcome.
//! - [`Posterior`]: `pi_k(theta)` over the grid, stored in a `faer` matrix; the update of
//!   eq. (9) (numerically stable: a fast pass in linear space, falling back to log space when
//!   the evidence underflows), entropy, the marginal likelihood `p_hat_k(z | x)` of Lemma 1,
//!   the search-theory update for a visit that did not find the source, the MAP cell, and
//!   the expected-rate map `T(x) = sum_theta pi(theta) R_theta(x)` (FFT convolution for a
//!   translation-invariant field, direct sum otherwise).
//!
//! # Where it sits
//! Below: [`seek-field`](seek_field) (the [`Field`](seek_field::Field) and
//! [`Sensor`](seek_field::Sensor) it is built on) and [`seek-core`](seek_core) (grid and
//! cells). Above: [`seek-policy`](https://docs.rs/seek-policy) (the state a policy sees holds
//! this posterior), then the planner [`seek-plan`](https://docs.rs/seek-plan), the baselines
//! [`seek-baselines`](https://docs.rs/seek-baselines), the simulator
//! [`seek-sim`](https://docs.rs/seek-sim) and the runner
//! [`seek-runner`](https://docs.rs/seek-runner).
//!
//! One optional Cargo feature, off by default: `avx512` runs the estimator's update on
//! AVX-512's 8 lanes where the CPU has it (the same bits as the 4-lane engines, faster on
//! such CPUs); it needs Rust 1.89, above the crate's minimum supported version, 1.85.
//!
//! # Example
//! ```
//! use std::sync::Arc;
//!
//! use seek_bayes::{ObservationModel, Posterior};
//! use seek_core::{Cell, Grid};
//! use seek_field::{PlumeParams, PoissonSensor};
//!
//! fn main() -> Result<(), Box<dyn std::error::Error>> {
//!     let grid = Grid::new(31, 31)?;
//!     let model = ObservationModel::new(
//!         grid,
//!         Arc::new(PlumeParams::default().validate()?),
//!         Arc::new(PoissonSensor::new(5.0)?),
//!     )?;
//!     let mut pi = Posterior::uniform(grid);
//!     let h0 = pi.entropy();
//!     pi.update(&model, Cell::new(3, 4), 2)?; // two hits at (3, 4): eq. (9)
//!     assert!(pi.entropy() < h0);
//!     let t = pi.expected_rate_map(&model)?; // terminal reward map of problem (11)
//!     assert!(t.get(Cell::new(3, 4)) > t.get(Cell::new(30, 30)));
//!     println!("entropy {h0:.3} -> {:.3} nats", pi.entropy());
//!     Ok(())
//! }
//! ```

mod error;
mod expected_rate;
mod fft;
mod kernels;
mod map;
mod model;
mod posterior;
mod source_sets;
mod source_terms;
mod table;

pub use error::{Error, Result, check_same_grid};
pub use map::GridMap;
pub use model::{MAX_MEAN_COUNT, OUTCOME_TAIL, ObservationModel};
pub use posterior::Posterior;
pub use source_sets::{
    EXACT_SET_LIMIT, MAX_PARTICLES, MAX_SOURCES, MIN_PARTICLES, MOVE_EVERY, PARTICLE_FLOOR,
    SetEstimator, SourceSetBelief,
};
pub use source_terms::{Axis, JointPosterior, MAX_LEVELS, SourceTermModel, TABLE_BUDGET};
pub use table::{GridRows, OffsetTable};

/// Not part of the public API and not covered by the version policy: the SIMD engine that
/// the estimator shares with `seek-baselines`' lookahead and with this crate's benches, so
/// that both run the same instruction set and summation order. Its signatures name `pulp`
/// types; it may change in any release. Hidden from the documentation.
#[doc(hidden)]
pub mod internal {
    pub use crate::kernels::{Engine, LANES};
}

// The README's example runs with the doc tests, so the registry page cannot drift.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
