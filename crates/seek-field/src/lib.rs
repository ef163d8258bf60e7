//! Signal fields `R_theta(x)` and sensors `p_theta(z | x)` for source seeking.
//!
//! A [`Field`] gives the mean rate of hits (hits per second) at a cell for a source in
//! another; a [`Sensor`] turns a rate into a distribution over measurements, can sample
//! it with an injected random generator, and gives exact log-likelihoods.
//!
//! | field | formula |
//! |---|---|
//! | [`Plume`] | turbulent plume, eq. (16), with wind; finite at the source |
//! | [`Exponential`] | `Rs exp(-|x - theta| / length)` (section II) |
//!
//! | sensor | outcomes |
//! |---|---|
//! | [`PoissonSensor`] | counts `z ~ Poisson(R dt)`, eq. (6) |
//! | [`BinarySensor`] | `1` if the Poisson count is at least one, else `0` |
//! | [`TruncatedSensor`] | `0..K-1`, the last meaning `>= K-1` (OTTO's hit model) |
//!
//! Parameters deserialise into plain structs ([`PlumeParams`], [`PoissonParams`], ...) and
//! one `validate()` turns them into the checked model; a value out of range is a
//! [`ParamError`] naming the parameter and its value. Which model a configuration names
//! (`model = "plume"`) is looked up in the runner's registry, where these models are
//! registered like anyone else's.
//!
//! # Where it sits
//! Below: [`seek-core`](seek_core) (grid and cells). Above:
//! [`seek-bayes`](https://docs.rs/seek-bayes), the estimator that reads these models; then
//! [`seek-policy`](https://docs.rs/seek-policy), [`seek-plan`](https://docs.rs/seek-plan),
//! [`seek-baselines`](https://docs.rs/seek-baselines), [`seek-sim`](https://docs.rs/seek-sim)
//! and [`seek-runner`](https://docs.rs/seek-runner).
//!
//! No optional Cargo features.
//!
//! # Example
//! ```
//! use seek_core::Cell;
//! use seek_field::{Field, PlumeParams, PoissonSensor, Sensor};
//!
//! let plume = PlumeParams::default().validate()?; // the paper's parameters, no wind
//! let sensor = PoissonSensor::new(5.0)?;          // dt = 5 s
//! let rate = plume.rate(Cell::new(15, 85), Cell::new(20, 80));
//! let ll = sensor.log_likelihood(2, rate);
//! assert!(rate > 0.0 && ll < 0.0);
//! # Ok::<(), seek_field::Error>(())
//! ```

mod bessel;
mod error;
mod exponential;
mod field;
mod plume;
mod poisson;
mod sample;
mod sensor;
mod sensor_params;

pub use bessel::bessel_k0;
pub use error::{Error, Result};
pub use exponential::{Exponential, ExponentialParams};
pub use field::Field;
pub use plume::{Plume, PlumeParams, rotate};
pub use poisson::{ln_factorial, poisson_log_pmf, poisson_tail_log};
pub use sample::poisson_sample;
pub use seek_core::ParamError;
pub use sensor::{BinarySensor, PoissonSensor, Sensor, TruncatedSensor, WithBackground};
pub use sensor_params::{BinaryParams, PoissonParams, TruncatedParams};

// The README's example runs with the doc tests, so the registry page cannot drift.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
