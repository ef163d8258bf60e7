//! The exponential field of section II: `R = Rs exp(-|x - theta| / length)`.

use serde::{Deserialize, Serialize};

use seek_core::{Cell, math};

use crate::error::positive;
use seek_core::ParamError;

use crate::Field;

/// Parameters of the exponential field (`model = "exponential"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExponentialParams {
    /// Rate at the source, `Rs` (hits per second).
    #[serde(default = "one")]
    pub release_rate: f64,
    /// Decay length (cells).
    #[serde(default = "ten")]
    pub length: f64,
}

fn one() -> f64 {
    1.0
}

fn ten() -> f64 {
    10.0
}

impl Default for ExponentialParams {
    fn default() -> Self {
        Self {
            release_rate: 1.0,
            length: 10.0,
        }
    }
}

impl ExponentialParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// A rate or length that is not a finite positive number.
    pub fn validate(self) -> Result<Exponential, ParamError> {
        positive("release_rate", self.release_rate)?;
        positive("length", self.length)?;
        Ok(Exponential { params: self })
    }
}

/// `R_theta(x) = Rs exp(-|x - theta| / length)`, Euclidean distance; translation invariant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exponential {
    params: ExponentialParams,
}

impl Exponential {
    /// The validated parameters.
    #[must_use]
    pub fn params(&self) -> &ExponentialParams {
        &self.params
    }

    /// The rate at offset `(dx, dy)` from the source.
    #[must_use]
    pub fn rate_offset(&self, dx: i64, dy: i64) -> f64 {
        let d = ((dx * dx + dy * dy) as f64).sqrt();
        self.params.release_rate * math::exp(-d / self.params.length)
    }
}

impl Field for Exponential {
    fn rate(&self, source: Cell, at: Cell) -> f64 {
        let (dx, dy) = at.offset_to(source);
        self.rate_offset(dx, dy)
    }

    fn rate_at_offset(&self, dx: i64, dy: i64) -> Option<f64> {
        Some(self.rate_offset(dx, dy))
    }

    fn is_linear_in_release_rate(&self) -> bool {
        true
    }
}

#[cfg(test)]
#[allow(
    clippy::disallowed_methods,
    reason = "the platform's libm as an independent reference"
)]
mod tests {
    use super::*;

    #[test]
    fn decays_exponentially() {
        let f = ExponentialParams {
            release_rate: 2.0,
            length: 4.0,
        }
        .validate()
        .unwrap();
        let s = Cell::new(5, 5);
        assert_eq!(f.rate(s, s), 2.0);
        let r = f.rate(s, Cell::new(8, 9));
        assert!((r - 2.0 * (-5.0_f64 / 4.0).exp()).abs() < 1e-15);
        assert!(f.is_translation_invariant());
    }

    #[test]
    fn rejects_bad_length() {
        let e = ExponentialParams {
            release_rate: 1.0,
            length: 0.0,
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.to_string(), "length must be > 0, got 0");
    }
}
