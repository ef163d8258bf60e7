//! Shared fixtures of the integration tests: models for every sensor, search states, and
//! brute-force objectives computed with the estimator's own update.

#![allow(
    clippy::disallowed_methods,
    reason = "the platform's libm as an independent reference"
)]
#![allow(dead_code, unreachable_pub)]

use std::sync::Arc;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::space_aware_value;
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{
    BinarySensor, ExponentialParams, Field, PlumeParams, PoissonSensor, Sensor, TruncatedSensor,
};
use seek_policy::SearchState;

/// The sensor models of SPEC section 3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorKind {
    Poisson,
    Binary,
    Truncated,
}

pub const SENSORS: [SensorKind; 3] = [
    SensorKind::Poisson,
    SensorKind::Binary,
    SensorKind::Truncated,
];

pub fn sensor(kind: SensorKind, dt: f64) -> Arc<dyn Sensor> {
    match kind {
        SensorKind::Poisson => Arc::new(PoissonSensor::new(dt).unwrap()),
        SensorKind::Binary => Arc::new(BinarySensor::new(dt).unwrap()),
        SensorKind::Truncated => Arc::new(TruncatedSensor::new(dt, 4).unwrap()),
    }
}

/// A field hidden behind a wrapper that does not declare translation invariance, so the
/// estimator (and the lookahead) take their general paths.
#[derive(Debug)]
pub struct Opaque<F>(pub F);

/// A shared field behind [`Opaque`].
pub fn opaque(field: Arc<dyn Field>) -> Arc<dyn Field> {
    Arc::new(Opaque(field))
}

impl<F: std::ops::Deref<Target = dyn Field> + Send + Sync + std::fmt::Debug> Field for Opaque<F> {
    fn rate(&self, source: Cell, at: Cell) -> f64 {
        self.0.rate(source, at)
    }
    fn rate_at_offset(&self, _dx: i64, _dy: i64) -> Option<f64> {
        None
    }
}

/// A windy plume (not symmetric) at the paper's scale.
pub fn windy_plume() -> Arc<dyn Field> {
    Arc::new(
        PlumeParams {
            release_rate: 1.0,
            lifetime: 400.0,
            diffusivity: 1.0,
            wind: [0.3, -0.2],
            wind_angle: 0.0,
            sensor_size: 1.0,
        }
        .validate()
        .unwrap(),
    )
}

pub fn exponential() -> Arc<dyn Field> {
    Arc::new(
        ExponentialParams {
            release_rate: 0.8,
            length: 3.0,
        }
        .validate()
        .unwrap(),
    )
}

pub fn model(w: usize, h: usize, field: Arc<dyn Field>, kind: SensorKind) -> ObservationModel {
    ObservationModel::new(Grid::new(w, h).unwrap(), field, sensor(kind, 2.0)).unwrap()
}

/// OTTO's isotropic model: `N x N`, `lambda`, `R dt`, `K` categories, `dt = 1`.
pub fn isotropic(n: usize, lambda: f64, r_dt: f64, k: u32) -> ObservationModel {
    ObservationModel::new(
        Grid::new(n, n).unwrap(),
        Arc::new(
            PlumeParams::isotropic(lambda, r_dt, 1.0)
                .validate()
                .unwrap(),
        ),
        Arc::new(TruncatedSensor::new(1.0, k).unwrap()),
    )
    .unwrap()
}

/// A posterior after `n` measurements simulated from a source drawn with `seed`, and a
/// visit (absence) of every measurement cell.
pub fn measured_posterior(model: &ObservationModel, seed: u64, n: usize) -> Posterior {
    let grid = model.grid();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let source = grid.cell(rand::RngExt::random_range(&mut rng, 0..grid.len()));
    let mut pi = Posterior::uniform(grid);
    for _ in 0..n {
        let at = grid.cell(rand::RngExt::random_range(&mut rng, 0..grid.len()));
        if at == source {
            continue;
        }
        pi.observe_absence(at, 1.0).unwrap();
        let z = model.sensor().sample(model.rate(source, at), &mut rng);
        pi.update(model, at, z).unwrap();
    }
    pi
}

/// A search state at `robot` with `motion` and `detection`.
pub fn state<'a>(
    model: &'a ObservationModel,
    posterior: &'a Posterior,
    visits: &'a VisitCounts,
    robot: Cell,
    motion: Motion,
    detection: f64,
) -> SearchState<'a> {
    SearchState::new(model, motion, posterior, robot, visits)
        .expect("a test state of one grid")
        .with_detection(detection)
}

pub fn four(stay: bool) -> Motion {
    Motion::new(Connectivity::Four, stay)
}

pub fn eight(stay: bool) -> Motion {
    Motion::new(Connectivity::Eight, stay)
}

/// One outcome `z` of the brute-force objectives at a cell: its weight
/// `(1 - p_end) p_hat(z)`, the updated belief's entropy (nats) and mean Manhattan distance
/// to the cell, and its terms of the infotaxis, entrotaxis and space-aware objectives, which
/// sum to [`brute_force`]'s.
#[derive(Debug, Clone, Copy)]
pub struct OutcomeTerms {
    pub z: u32,
    pub weight: f64,
    pub entropy: f64,
    pub mean_distance: f64,
    pub info: f64,
    pub entro: f64,
    pub sai: f64,
}

/// Brute-force objectives at `cell`, outcome by outcome (those of predictive probability
/// zero left out): each updated belief built with `Posterior::observe_absence` and
/// `Posterior::update`, its entropy and mean distance computed directly. Empty when the
/// source is certainly found on arrival.
pub fn brute_force_terms(
    model: &ObservationModel,
    pi: &Posterior,
    cell: Cell,
    detection: f64,
) -> Vec<OutcomeTerms> {
    let p_end = detection * pi.prob(cell);
    let mut q = pi.clone();
    if q.observe_absence(cell, detection).is_err() {
        return Vec::new();
    }
    let mut terms = Vec::new();
    for z in 0..model.outcome_count() {
        let p_hat = q.marginal_likelihood(model, cell, z).unwrap();
        if p_hat == 0.0 {
            continue;
        }
        let mut post = q.clone();
        post.update(model, cell, z).unwrap();
        let h = post.entropy();
        let d = post.mean_distance(cell, true);
        terms.push(OutcomeTerms {
            z,
            weight: (1.0 - p_end) * p_hat,
            entropy: h,
            mean_distance: d,
            info: (1.0 - p_end) * p_hat * h,
            entro: p_hat * p_hat.ln(),
            sai: (1.0 - p_end) * p_hat * space_aware_value(d, h / std::f64::consts::LN_2),
        });
    }
    terms
}

/// Brute-force objectives at `cell`: `(infotaxis, entrotaxis, space-aware)` exactly as the
/// policy docs define them, over every outcome (see [`brute_force_terms`]).
pub fn brute_force(
    model: &ObservationModel,
    pi: &Posterior,
    cell: Cell,
    detection: f64,
) -> (f64, f64, f64) {
    brute_force_terms(model, pi, cell, detection)
        .iter()
        .fold((0.0, 0.0, 0.0), |(i, e, s), t| {
            (i + t.info, e + t.entro, s + t.sai)
        })
}
