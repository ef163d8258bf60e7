//! Sensor models `p_theta(z | x)` (eq. 6 and SPEC section 3).

use std::fmt::Debug;

use rand::Rng;
use seek_core::math;

use crate::error::positive;
use crate::poisson::{poisson_log_pmf, poisson_tail_log};
use crate::sample::poisson_sample;
use seek_core::ParamError;

/// A sensor: the distribution of a measurement `z` taken for `dt` seconds in a field of
/// mean rate `rate` (hits per second), `p_theta(z | x)` with `rate = R_theta(x)`.
///
/// Outcomes are non-negative integers; a categorical sensor has outcomes `0..K`.
/// Measurements are conditionally independent given the source (Assumption 2).
pub trait Sensor: Send + Sync + Debug {
    /// Duration of one measurement, seconds (`dt`).
    fn dt(&self) -> f64;

    /// `Some(K)` for a sensor with outcomes `0..K`, `None` for unbounded counts.
    fn categories(&self) -> Option<u32>;

    /// Exact `ln p(z | rate)`; `-inf` for an impossible outcome (never NaN).
    fn log_likelihood(&self, z: u32, rate: f64) -> f64;

    /// Draws one measurement with the injected generator.
    fn sample(&self, rate: f64, rng: &mut dyn Rng) -> u32;

    /// The number `n` of outcomes `0..n` worth enumerating when every rate is at most
    /// `max_rate`: `P(z >= n) <= tail` for all such rates. A categorical sensor returns `K`.
    fn outcome_count(&self, max_rate: f64, tail: f64) -> u32;

    /// `p(z | rate)`.
    fn likelihood(&self, z: u32, rate: f64) -> f64 {
        math::exp(self.log_likelihood(z, rate))
    }
}

/// A sensor that also registers false alarms: `background` hits per second added to the rate
/// of every cell (SPEC section 12's remedy for a wrong model: no hit is impossible anywhere,
/// so one hit the field says cannot happen does not zero a cell for good).
/// `p(z | rate) = p_inner(z | rate + background)`.
#[derive(Debug, Clone)]
pub struct WithBackground {
    inner: std::sync::Arc<dyn Sensor>,
    background: f64,
}

impl WithBackground {
    /// `inner` with `background` hits per second everywhere.
    ///
    /// # Errors
    /// `background` not a finite number `>= 0`.
    pub fn new(inner: std::sync::Arc<dyn Sensor>, background: f64) -> Result<Self, ParamError> {
        if !(background >= 0.0 && background.is_finite()) {
            return Err(ParamError::new(
                "background",
                background,
                "must be a finite number >= 0",
            ));
        }
        Ok(Self { inner, background })
    }

    /// Hits per second added everywhere.
    #[must_use]
    pub fn background(&self) -> f64 {
        self.background
    }
}

impl Sensor for WithBackground {
    fn dt(&self) -> f64 {
        self.inner.dt()
    }

    fn categories(&self) -> Option<u32> {
        self.inner.categories()
    }

    fn log_likelihood(&self, z: u32, rate: f64) -> f64 {
        self.inner.log_likelihood(z, rate + self.background)
    }

    fn sample(&self, rate: f64, rng: &mut dyn Rng) -> u32 {
        self.inner.sample(rate + self.background, rng)
    }

    fn outcome_count(&self, max_rate: f64, tail: f64) -> u32 {
        self.inner.outcome_count(max_rate + self.background, tail)
    }
}

/// Counts `z ~ Poisson(rate * dt)`, eq. (6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoissonSensor {
    dt: f64,
}

impl PoissonSensor {
    /// A Poisson counter integrating over `dt` seconds.
    ///
    /// # Errors
    /// `dt` not a finite positive number.
    pub fn new(dt: f64) -> Result<Self, ParamError> {
        Ok(Self {
            dt: positive("dt", dt)?,
        })
    }
}

impl Sensor for PoissonSensor {
    fn dt(&self) -> f64 {
        self.dt
    }

    fn categories(&self) -> Option<u32> {
        None
    }

    fn log_likelihood(&self, z: u32, rate: f64) -> f64 {
        poisson_log_pmf(z, rate * self.dt)
    }

    fn sample(&self, rate: f64, rng: &mut dyn Rng) -> u32 {
        poisson_sample(rate * self.dt, rng)
    }

    fn outcome_count(&self, max_rate: f64, tail: f64) -> u32 {
        let mean = max_rate * self.dt;
        // No count a u32 holds leaves less than `tail` above it: saturate (the estimator
        // refuses such a model). The walk below would overflow its start.
        if !(mean < f64::from(u32::MAX)) {
            return u32::MAX;
        }
        let tail = math::ln(tail.max(f64::MIN_POSITIVE));
        // P(Z >= n) falls with n; start at the mean and walk up.
        let mut n = mean.floor().max(0.0) as u32 + 1;
        while n < u32::MAX && poisson_tail_log(n, mean) > tail {
            n += 1;
        }
        n
    }
}

/// Detects whether at least one hit arrived: `z = 1` if the Poisson count is `>= 1`, else `0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BinarySensor {
    dt: f64,
}

impl BinarySensor {
    /// A binary detector integrating over `dt` seconds.
    ///
    /// # Errors
    /// `dt` not a finite positive number.
    pub fn new(dt: f64) -> Result<Self, ParamError> {
        Ok(Self {
            dt: positive("dt", dt)?,
        })
    }
}

impl Sensor for BinarySensor {
    fn dt(&self) -> f64 {
        self.dt
    }

    fn categories(&self) -> Option<u32> {
        Some(2)
    }

    fn log_likelihood(&self, z: u32, rate: f64) -> f64 {
        let mean = rate * self.dt;
        match z {
            0 => -mean,
            1 if mean > 0.0 => math::ln(-math::exp_m1(-mean)),
            _ => f64::NEG_INFINITY,
        }
    }

    fn sample(&self, rate: f64, rng: &mut dyn Rng) -> u32 {
        poisson_sample(rate * self.dt, rng).min(1)
    }

    fn outcome_count(&self, _max_rate: f64, _tail: f64) -> u32 {
        2
    }
}

/// OTTO's hit model: categories `0..K`, where `K - 1` means "`K - 1` hits or more" of a
/// Poisson count with mean `rate * dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruncatedSensor {
    dt: f64,
    categories: u32,
}

impl TruncatedSensor {
    /// A truncated counter with `categories >= 2` outcomes over `dt` seconds.
    ///
    /// # Errors
    /// `dt` not a finite positive number, or fewer than two categories.
    pub fn new(dt: f64, categories: u32) -> Result<Self, ParamError> {
        if categories < 2 {
            return Err(ParamError::new("categories", categories, "must be >= 2"));
        }
        Ok(Self {
            dt: positive("dt", dt)?,
            categories,
        })
    }
}

impl Sensor for TruncatedSensor {
    fn dt(&self) -> f64 {
        self.dt
    }

    fn categories(&self) -> Option<u32> {
        Some(self.categories)
    }

    fn log_likelihood(&self, z: u32, rate: f64) -> f64 {
        let mean = rate * self.dt;
        let last = self.categories - 1;
        if z < last {
            poisson_log_pmf(z, mean)
        } else if z == last {
            poisson_tail_log(last, mean)
        } else {
            f64::NEG_INFINITY
        }
    }

    fn sample(&self, rate: f64, rng: &mut dyn Rng) -> u32 {
        poisson_sample(rate * self.dt, rng).min(self.categories - 1)
    }

    fn outcome_count(&self, _max_rate: f64, _tail: f64) -> u32 {
        self.categories
    }
}

#[cfg(test)]
#[allow(
    clippy::disallowed_methods,
    reason = "the platform's libm as an independent reference"
)]
mod tests {
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;

    use super::*;

    fn sensors() -> Vec<Box<dyn Sensor>> {
        vec![
            Box::new(PoissonSensor::new(5.0).unwrap()),
            Box::new(BinarySensor::new(5.0).unwrap()),
            Box::new(TruncatedSensor::new(5.0, 4).unwrap()),
        ]
    }

    #[test]
    fn likelihoods_sum_to_one() {
        for s in sensors() {
            for rate in [0.0, 1e-4, 0.05, 0.4, 2.2] {
                let n = s.outcome_count(rate, 1e-16);
                let total: f64 = (0..n).map(|z| s.likelihood(z, rate)).sum();
                assert!((total - 1.0).abs() < 1e-12, "{s:?} rate {rate}: {total}");
            }
        }
    }

    #[test]
    fn outcome_count_bounds_the_tail() {
        let s = PoissonSensor::new(5.0).unwrap();
        let n = s.outcome_count(2.2, 1e-12);
        assert!(poisson_tail_log(n, 11.0) <= 1e-12_f64.ln());
        assert!(poisson_tail_log(n - 1, 11.0) > 1e-12_f64.ln());
    }

    /// Found by fuzzing: a mean count past `u32::MAX` overflowed the walk's start.
    #[test]
    fn outcome_count_saturates_where_no_u32_count_bounds_the_tail() {
        let s = PoissonSensor::new(1e3).unwrap();
        for rate in [4.3e6, 1e300, f64::INFINITY, f64::NAN] {
            assert_eq!(s.outcome_count(rate, 1e-12), u32::MAX, "rate {rate}");
        }
        // Where a count can, the walk runs and stops a few standard deviations (1e3) above
        // the mean.
        let n = s.outcome_count(1e3, 1e-12);
        assert!(n > 1_000_000 && n < 1_010_000, "{n}");
    }

    #[test]
    fn binary_and_truncated_are_coarsenings_of_poisson() {
        let p = PoissonSensor::new(2.0).unwrap();
        let b = BinarySensor::new(2.0).unwrap();
        let t = TruncatedSensor::new(2.0, 3).unwrap();
        let rate = 0.8;
        let p0 = p.likelihood(0, rate);
        let p1 = p.likelihood(1, rate);
        assert!((b.likelihood(0, rate) - p0).abs() < 1e-15);
        assert!((b.likelihood(1, rate) - (1.0 - p0)).abs() < 1e-15);
        assert!((t.likelihood(1, rate) - p1).abs() < 1e-15);
        assert!((t.likelihood(2, rate) - (1.0 - p0 - p1)).abs() < 1e-15);
        assert_eq!(t.log_likelihood(3, rate), f64::NEG_INFINITY);
    }

    #[test]
    fn sampling_is_seeded_and_matches_the_mean() {
        let s = PoissonSensor::new(5.0).unwrap();
        let draw = |seed| {
            let mut rng = Pcg64Mcg::seed_from_u64(seed);
            (0..20_000)
                .map(|_| s.sample(0.6, &mut rng))
                .collect::<Vec<_>>()
        };
        let a = draw(7);
        assert_eq!(a, draw(7));
        let mean = a.iter().map(|&z| f64::from(z)).sum::<f64>() / a.len() as f64;
        // mean 3, sd of the mean sqrt(3 / 20000) = 0.012: 5 sd tolerance.
        assert!((mean - 3.0).abs() < 0.06, "{mean}");
        let t = TruncatedSensor::new(5.0, 3).unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        assert!((0..1000).all(|_| t.sample(5.0, &mut rng) <= 2));
    }

    #[test]
    fn bad_parameters_are_rejected() {
        assert_eq!(
            PoissonSensor::new(0.0).unwrap_err().to_string(),
            "dt must be > 0, got 0"
        );
        assert_eq!(
            TruncatedSensor::new(1.0, 1).unwrap_err().to_string(),
            "categories must be >= 2, got 1"
        );
    }
}
