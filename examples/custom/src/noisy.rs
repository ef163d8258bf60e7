//! A sensor: Poisson counts with false alarms, `z ~ Poisson((R + false_alarm_rate) dt)`.

use rand::Rng;
use serde::{Deserialize, Serialize};

use seek_core::ParamError;
use seek_field::{PoissonSensor, Sensor};

/// `[scenario.sensor] model = "noisy-poisson"`: its parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoisyParams {
    /// Measurement duration, seconds; `> 0`.
    pub dt: f64,
    /// Hits per second that arrive whatever the source; `>= 0`.
    pub false_alarm_rate: f64,
}

impl Default for NoisyParams {
    fn default() -> Self {
        Self {
            dt: 1.0,
            false_alarm_rate: 0.05,
        }
    }
}

impl NoisyParams {
    /// The sensor.
    ///
    /// # Errors
    /// A `dt` that is not a finite positive number, or a negative `false_alarm_rate`.
    pub fn validate(self) -> Result<Noisy, ParamError> {
        let counter = PoissonSensor::new(self.dt)?;
        if !(self.false_alarm_rate.is_finite() && self.false_alarm_rate >= 0.0) {
            return Err(ParamError::new(
                "false_alarm_rate",
                self.false_alarm_rate,
                "must be finite and >= 0",
            ));
        }
        Ok(Noisy {
            counter,
            false_alarms: self.false_alarm_rate,
        })
    }
}

/// A Poisson counter that also counts false alarms at a known rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Noisy {
    counter: PoissonSensor,
    false_alarms: f64,
}

impl Sensor for Noisy {
    fn dt(&self) -> f64 {
        self.counter.dt()
    }

    fn categories(&self) -> Option<u32> {
        None
    }

    fn log_likelihood(&self, z: u32, rate: f64) -> f64 {
        self.counter.log_likelihood(z, rate + self.false_alarms)
    }

    fn sample(&self, rate: f64, rng: &mut dyn Rng) -> u32 {
        self.counter.sample(rate + self.false_alarms, rng)
    }

    fn outcome_count(&self, max_rate: f64, tail: f64) -> u32 {
        self.counter
            .outcome_count(max_rate + self.false_alarms, tail)
    }
}
