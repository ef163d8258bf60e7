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
//! # Example
//! ```
//! use std::sync::Arc;
//! use seek_bayes::{ObservationModel, Posterior};
//! use seek_core::{Cell, Grid};
//! use seek_field::{PlumeParams, PoissonSensor};
//!
//! let grid = Grid::new(31, 31)?;
//! let model = ObservationModel::new(
//!     grid,
//!     Arc::new(PlumeParams::default().validate()?),
//!     Arc::new(PoissonSensor::new(5.0)?),
//! )?;
//! let mut pi = Posterior::uniform(grid);
//! let h0 = pi.entropy();
//! pi.update(&model, Cell::new(3, 4), 2)?; // two hits at (3, 4): eq. (9)
//! assert!(pi.entropy() < h0);
//! let t = pi.expected_rate_map(&model)?; // terminal reward map of problem (11)
//! assert!(t.get(Cell::new(3, 4)) > t.get(Cell::new(30, 30)));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
mod expected_rate;
mod fft;
pub mod kernels;
mod map;
mod model;
mod posterior;
mod table;

pub use error::{Error, Result, check_same_grid};
pub use map::GridMap;
pub use model::{OUTCOME_TAIL, ObservationModel};
pub use posterior::Posterior;
pub use table::{GridRows, OffsetTable};
