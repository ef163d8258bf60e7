//! The sensors' parameters as a configuration gives them (`[scenario.sensor]`), each
//! validated once into its sensor.

use serde::{Deserialize, Serialize};

use seek_core::ParamError;

use crate::{BinarySensor, PoissonSensor, TruncatedSensor};

/// The measurement duration when a configuration gives none: the paper's 5 s.
const DEFAULT_DT: f64 = 5.0;

fn default_dt() -> f64 {
    DEFAULT_DT
}

/// Parameters of [`PoissonSensor`] (`model = "poisson"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoissonParams {
    /// Measurement duration `dt`, seconds; default 5.
    #[serde(default = "default_dt")]
    pub dt: f64,
}

impl Default for PoissonParams {
    fn default() -> Self {
        Self { dt: DEFAULT_DT }
    }
}

impl PoissonParams {
    /// The sensor.
    ///
    /// # Errors
    /// `dt` not a finite positive number.
    pub fn validate(self) -> Result<PoissonSensor, ParamError> {
        PoissonSensor::new(self.dt)
    }
}

/// Parameters of [`BinarySensor`] (`model = "binary"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinaryParams {
    /// Measurement duration `dt`, seconds; default 5.
    #[serde(default = "default_dt")]
    pub dt: f64,
}

impl BinaryParams {
    /// The sensor.
    ///
    /// # Errors
    /// `dt` not a finite positive number.
    pub fn validate(self) -> Result<BinarySensor, ParamError> {
        BinarySensor::new(self.dt)
    }
}

/// Parameters of [`TruncatedSensor`] (`model = "truncated"`): `categories` is required.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruncatedParams {
    /// Measurement duration `dt`, seconds; default 5.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Number of classes `K >= 2`, the last meaning "`K - 1` hits or more".
    pub categories: u32,
}

impl TruncatedParams {
    /// The sensor.
    ///
    /// # Errors
    /// `dt` not a finite positive number, or fewer than two categories.
    pub fn validate(self) -> Result<TruncatedSensor, ParamError> {
        TruncatedSensor::new(self.dt, self.categories)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Sensor;

    #[test]
    fn parse_with_defaults_and_refuse_unknown_keys() {
        let p: PoissonParams = toml::from_str("").unwrap();
        assert_eq!(p.dt, 5.0);
        let t: TruncatedParams = toml::from_str("dt = 1.0\ncategories = 3").unwrap();
        assert_eq!(t.validate().unwrap().categories(), Some(3));
        let missing = toml::from_str::<TruncatedParams>("dt = 1.0").unwrap_err();
        assert!(missing.to_string().contains("categories"), "{missing}");
        let bad = toml::from_str::<BinaryParams>("dt = 1.0\nk = 3").unwrap_err();
        assert!(bad.to_string().contains("unknown field `k`"), "{bad}");
        let e = PoissonParams { dt: -1.0 }.validate().unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.reason().as_str()),
            ("dt", "must be > 0, got -1")
        );
    }
}
