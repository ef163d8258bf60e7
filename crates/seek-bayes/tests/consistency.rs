//! Theorem 1 (consistency of the estimator under non-i.i.d. measurements) and Lemma 1
//! (convergence of the marginal likelihood), checked over many seeded replicates, each with
//! a companion case where the claim must fail.

mod common;

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion};
use std::sync::Arc;

use common::config;
use seek_field::{ExponentialParams, Field, PlumeParams};

/// One of the two field models, with its parameters.
#[derive(Debug, Clone, Copy)]
enum FieldSpec {
    Plume(PlumeParams),
    Exponential(ExponentialParams),
}

impl FieldSpec {
    fn build(&self) -> Result<Arc<dyn Field>, seek_field::ParamError> {
        Ok(match *self {
            Self::Plume(p) => Arc::new(p.validate()?),
            Self::Exponential(p) => Arc::new(p.validate()?),
        })
    }
}

/// Measurements allowed per replicate before the claim is judged.
const MAX_MEASUREMENTS: usize = 20_000;
/// The consistency threshold of the issue.
const THRESHOLD: f64 = 0.99;

/// How the next measurement location is chosen: both depend on the past, so the
/// measurements are neither independent nor identically distributed.
#[derive(Debug, Clone, Copy)]
enum Rule {
    /// A random walk (4-neighbours or stay).
    RandomWalk,
    /// Step toward the current MAP cell with probability 0.7, else a random step: the
    /// location depends on past measurements through the posterior.
    ChaseMap,
}

fn next_location(rule: Rule, grid: Grid, at: Cell, pi: &Posterior, rng: &mut ChaCha8Rng) -> Cell {
    let motion = Motion::new(Connectivity::Four, true);
    let options: Vec<Cell> = motion.successors(grid, at).map(|(_, c)| c).collect();
    match rule {
        Rule::ChaseMap if rng.random::<f64>() < 0.7 => {
            let goal = pi.map_cell();
            *options.iter().min_by_key(|c| c.manhattan(goal)).unwrap()
        }
        _ => options[rng.random_range(0..options.len())],
    }
}

/// `0.5 sum_z |p_hat(z | x) - p_theta*(z | x)|` over the enumerated outcomes.
fn total_variation(model: &ObservationModel, pi: &Posterior, source: Cell, at: Cell) -> f64 {
    let p_hat = pi.predictive(model, at).unwrap();
    let rate = model.rate(source, at);
    0.5 * p_hat
        .iter()
        .enumerate()
        .map(|(z, p)| (p - model.sensor().likelihood(z as u32, rate)).abs())
        .sum::<f64>()
}

/// A random field and sensor, with the source's release rate scaled so the largest mean
/// count per measurement is `m`: informative, not saturated (a binary sensor that always
/// reads 1 satisfies Assumption 4 only in the limit of astronomically many measurements).
fn informative_model(w: usize, h: usize) -> impl Strategy<Value = ObservationModel> {
    let fields = prop_oneof![
        common::plume().prop_map(FieldSpec::Plume),
        (0.3f64..8.0).prop_map(|length| FieldSpec::Exponential(ExponentialParams {
            release_rate: 1.0,
            length
        })),
    ];
    (fields, common::sensor(), 1.0f64..5.0).prop_map(move |(spec, sensor, m)| {
        let grid = Grid::new(w, h).unwrap();
        let unit = ObservationModel::new(grid, spec.build().unwrap(), sensor.clone()).unwrap();
        let m = if sensor.categories() == Some(2) {
            m.min(1.5)
        } else {
            m
        };
        let scale = m / (unit.max_rate() * sensor.dt());
        let spec = match spec {
            FieldSpec::Plume(p) => FieldSpec::Plume(PlumeParams {
                release_rate: p.release_rate * scale,
                ..p
            }),
            FieldSpec::Exponential(p) => FieldSpec::Exponential(ExponentialParams {
                release_rate: p.release_rate * scale,
                ..p
            }),
        };
        ObservationModel::new(grid, spec.build().unwrap(), sensor).unwrap()
    })
}

/// A random small grid with a random model, source, location rule and seed.
fn replicate() -> impl Strategy<Value = (ObservationModel, Cell, Rule, u64)> {
    (4usize..10, 4usize..10).prop_flat_map(|(w, h)| {
        (
            informative_model(w, h),
            0..w,
            0..h,
            any::<bool>(),
            any::<u64>(),
        )
            .prop_map(|(model, sx, sy, chase, seed)| {
                let rule = if chase {
                    Rule::ChaseMap
                } else {
                    Rule::RandomWalk
                };
                (model, Cell::new(sx, sy), rule, seed)
            })
    })
}

proptest! {
    #![proptest_config(config(200))]

    /// Theorem 1: with measurement locations chosen adaptively and `z_k` drawn from the true
    /// source, `pi_k(theta*)` exceeds 0.99 within `MAX_MEASUREMENTS` measurements, in every
    /// one of 200 seeded replicates over random grids, sources, fields and sensors; and
    /// Lemma 1 along the way: the total-variation distance between `p_hat_k(. | x)` and
    /// `p_theta*(. | x)` at the next location falls below 0.01.
    #[test]
    fn theorem_1_consistency_under_adaptive_measurements((model, source, rule, seed) in replicate()) {
        let grid = model.grid();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut pi = Posterior::uniform(grid);
        let mut at = grid.cell(rng.random_range(0..grid.len()));
        let mut k = 0;
        while k < MAX_MEASUREMENTS && pi.prob(source) <= THRESHOLD {
            let z = model.sensor().sample(model.rate(source, at), &mut rng);
            pi.update(&model, at, z).unwrap();
            at = next_location(rule, grid, at, &pi, &mut rng);
            k += 1;
        }
        prop_assert!(pi.prob(source) > THRESHOLD,
            "pi(theta*) = {} after {k} measurements ({rule:?})", pi.prob(source));
        prop_assert!(total_variation(&model, &pi, source, at) < 0.01);
    }
}

/// A plume without wind on an odd square grid, every measurement at the centre: sources at
/// the same distance from the centre give the same likelihood, so Assumption 4 fails.
fn symmetric_case(seed: u64) -> (ObservationModel, Posterior, Cell, Cell) {
    let grid = Grid::new(9, 9).unwrap();
    let model = ObservationModel::new(
        grid,
        Arc::new(
            seek_field::PlumeParams {
                lifetime: 20.0,
                ..Default::default()
            }
            .validate()
            .unwrap(),
        ),
        Arc::new(seek_field::PoissonSensor::new(5.0).unwrap()),
    )
    .unwrap();
    let centre = grid.center();
    // (5, 6): offset (1, 2), one of the 8 cells at distance sqrt(5) from the centre.
    let source = Cell::new(5, 6);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pi = Posterior::uniform(grid);
    for _ in 0..4000 {
        let z = model.sensor().sample(model.rate(source, centre), &mut rng);
        pi.update(&model, centre, z).unwrap();
    }
    (model, pi, source, centre)
}

/// The companion of Theorem 1: without Assumption 4 the posterior does not concentrate on
/// theta*; it spreads evenly over the 8 cells the measurements cannot tell apart. Every
/// replicate must fail the 0.99 threshold (and land near 1/8).
#[test]
fn theorem_1_fails_without_assumption_4() {
    for seed in 0..50 {
        let (_, pi, source, centre) = symmetric_case(seed);
        let orbit: Vec<Cell> = pi
            .grid()
            .cells()
            .filter(|c| c.euclidean(centre) == source.euclidean(centre))
            .collect();
        assert_eq!(orbit.len(), 8);
        let orbit_mass: f64 = orbit.iter().map(|&c| pi.prob(c)).sum();
        assert!(
            pi.prob(source) < 0.2,
            "seed {seed}: pi(theta*) = {}",
            pi.prob(source)
        );
        assert!(
            orbit_mass > THRESHOLD,
            "seed {seed}: orbit mass {orbit_mass}"
        );
        for &c in &orbit {
            assert!(
                (pi.prob(c) - 0.125).abs() < 1e-9,
                "seed {seed}: {c} {}",
                pi.prob(c)
            );
        }
    }
}

/// Lemma 1 needs no identifiability: at the location measured, `p_hat_k(. | x)` still
/// converges to `p_theta*(. | x)` in the symmetric case; at a location never measured it
/// does not (the companion that must fail).
#[test]
fn lemma_1_marginal_likelihood_converges_where_measured() {
    for seed in 0..50 {
        let (model, pi, source, centre) = symmetric_case(seed);
        let prior = Posterior::uniform(model.grid());
        let before = total_variation(&model, &prior, source, centre);
        let after = total_variation(&model, &pi, source, centre);
        assert!(
            before > 0.05 && after < 1e-6,
            "seed {seed}: {before} -> {after}"
        );
        let elsewhere = total_variation(&model, &pi, source, Cell::new(6, 6));
        assert!(
            elsewhere > 0.05,
            "seed {seed}: unmeasured location TV {elsewhere}"
        );
    }
}
