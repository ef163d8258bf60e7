//! A field: a radio beacon whose signal falls off as `1 / (1 + (d / range)^2)`.

use serde::{Deserialize, Serialize};

use seek_core::{Cell, ParamError};
use seek_field::Field;

/// `[scenario.field] model = "beacon"`: its parameters, checked once by
/// [`BeaconParams::validate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BeaconParams {
    /// Hits per second at the beacon itself; `> 0`.
    pub strength: f64,
    /// Distance (cells) at which the rate has halved; `> 0`.
    pub range: f64,
}

impl Default for BeaconParams {
    fn default() -> Self {
        Self {
            strength: 2.0,
            range: 3.0,
        }
    }
}

impl BeaconParams {
    /// The field.
    ///
    /// # Errors
    /// A `strength` or `range` that is not a finite positive number.
    pub fn validate(self) -> Result<Beacon, ParamError> {
        for (key, value) in [("strength", self.strength), ("range", self.range)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(ParamError::new(key, value, "must be > 0"));
            }
        }
        Ok(Beacon { params: self })
    }
}

/// The beacon's mean hit rate, `strength / (1 + (d / range)^2)`: translation invariant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beacon {
    params: BeaconParams,
}

impl Field for Beacon {
    fn rate(&self, source: Cell, at: Cell) -> f64 {
        let (dx, dy) = at.offset_to(source);
        self.rate_at_offset(dx, dy).unwrap_or(0.0)
    }

    fn rate_at_offset(&self, dx: i64, dy: i64) -> Option<f64> {
        let d2 = (dx * dx + dy * dy) as f64;
        let r = self.params.range;
        Some(self.params.strength / (1.0 + d2 / (r * r)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn halves_at_its_range_and_checks_its_keys() {
        let b = BeaconParams::default().validate().unwrap();
        assert_eq!(b.rate_at_offset(0, 0), Some(2.0));
        assert_eq!(b.rate_at_offset(3, 0), Some(1.0));
        let e = BeaconParams {
            range: 0.0,
            ..BeaconParams::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.to_string(), "range must be > 0, got 0");
    }
}
