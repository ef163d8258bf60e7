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
//! Parameters deserialise into plain structs ([`PlumeParams`], ...) and one `validate()`
//! turns them into the checked model, with errors that name the parameter and its value.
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
mod spec;

pub use bessel::bessel_k0;
pub use error::{Error, Result};
pub use exponential::{Exponential, ExponentialParams};
pub use field::Field;
pub use plume::{Plume, PlumeParams};
pub use poisson::{ln_factorial, poisson_log_pmf, poisson_tail_log};
pub use sensor::{BinarySensor, PoissonSensor, Sensor, TruncatedSensor};
pub use spec::{FieldSpec, SensorSpec};
