//! The first measurement of the isotropic benchmark, conditioned on a hit.

use rand::{Rng, RngExt};

use seek_bayes::ObservationModel;

use crate::scenario::Scenario;
use crate::{Error, Result};

/// The distribution of a first measurement conditioned on at least one hit, with the source
/// anywhere in an unbounded plane around the robot (SPEC section 10, OTTO's protocol):
/// `P(h) ~ sum_{r >= 1} p(h | R(r)) 2 pi r` for `h = 1..n`, where `R(r)` is the field's rate at
/// distance `r` along the x axis and the sum runs over integer `r` until the terms vanish
/// (at most `1000 gamma`-like ranges: it stops when a shell adds less than `1e-17` of the total).
///
/// Returns `P(h)` for `h = 0..n` with `P(0) = 0`; `None` if the field is not translation
/// invariant or no hit is possible.
#[must_use]
pub fn positive_first_hit_distribution(model: &ObservationModel) -> Option<Vec<f64>> {
    let field = model.field();
    field.rate_at_offset(1, 0)?;
    let n = model.outcome_count().max(2) as usize;
    let sensor = model.sensor();
    let mut weights = vec![0.0; n];
    let mut r: i64 = 1;
    loop {
        let rate = field.rate_at_offset(r, 0)?;
        let shell = 2.0 * std::f64::consts::PI * r as f64;
        let mut added = 0.0;
        for (h, w) in weights.iter_mut().enumerate().skip(1) {
            let t = sensor.likelihood(h as u32, rate) * shell;
            *w += t;
            added += t;
        }
        let total: f64 = weights.iter().sum();
        if (added <= 1e-17 * total && r > 1) || r >= 10_000_000 || (rate == 0.0 && r > 1) {
            break;
        }
        r += 1;
    }
    let total: f64 = weights.iter().sum();
    if !(total > 0.0) {
        return None;
    }
    Some(weights.into_iter().map(|w| w / total).collect())
}

/// Draws the first measurement conditioned on `z >= 1` from `p(z | rate)`.
///
/// # Errors
/// [`Error::Episode`] when no hit is possible at `rate` (a source placed where the start
/// cannot sense it, so "positive" cannot be honoured).
pub(crate) fn positive_sample(
    model: &ObservationModel,
    rate: f64,
    rng: &mut dyn Rng,
) -> Result<u32> {
    let sensor = model.sensor();
    let n = model.outcome_count().max(2);
    let weights: Vec<f64> = (1..n).map(|z| sensor.likelihood(z, rate)).collect();
    categorical(&weights, rng)
        .map(|i| i as u32 + 1)
        .ok_or_else(|| {
            Error::Episode(format!(
                "scenario.initial_measurement = \"positive\": no hit is possible at the start (rate {rate} at the source's distance)"
            ))
        })
}

/// The first measurement of SPEC section 10, conditioned on a hit in an unbounded plane.
///
/// # Errors
/// [`Error::Episode`] when the field gives no hit at any distance.
pub(crate) fn positive_first_hit(scenario: &Scenario, rng: &mut dyn Rng) -> Result<u32> {
    positive_first_hit_distribution(&scenario.model)
        .and_then(|p| categorical(&p, rng))
        .map(|h| h as u32)
        .ok_or_else(|| {
            Error::Episode(
                "scenario.initial_measurement = \"positive\": the field gives no hit at any distance"
                    .into(),
            )
        })
}

/// Index drawn with probability proportional to `weights` (inverse CDF); `None` if all zero.
fn categorical(weights: &[f64], rng: &mut dyn Rng) -> Option<usize> {
    let total: f64 = weights.iter().sum();
    if !(total > 0.0) {
        return None;
    }
    let u = rng.random::<f64>() * total;
    let mut acc = 0.0;
    for (i, &w) in weights.iter().enumerate() {
        acc += w;
        if acc > u {
            return Some(i);
        }
    }
    weights.iter().rposition(|&w| w > 0.0)
}
