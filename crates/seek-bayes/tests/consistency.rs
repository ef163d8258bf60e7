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
    /// one of 200 seeded replicates over random grids, sources, fields and sensors. (Lemma 1
    /// is checked apart, below: here it would follow from `pi_k(theta*) > 0.99`, since the
    /// total variation of `p_hat_k` from `p_theta*` is at most `1 - pi_k(theta*)`.)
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

/// Replicates of Lemma 1's check and of its companion (the same replicates).
const LEMMA_1_REPLICATES: u64 = 200;
/// Measurements per replicate before Lemma 1 is judged: a fixed count, not a stopping rule
/// on the posterior, so the check does not hold by construction.
const LEMMA_1_MEASUREMENTS: usize = 5000;
/// Lemma 1's tolerance on the total variation `0.5 sum_z |p_hat_k(z | x) - p_theta*(z | x)|`.
const LEMMA_1_TOLERANCE: f64 = 0.01;

/// One replicate of Lemma 1's check: a world in which the measurements cannot identify
/// theta*, so Theorem 1 does not apply and Lemma 1 is not a consequence of it.
#[derive(Debug)]
struct MirrorCase {
    model: ObservationModel,
    /// theta*, off the axis.
    source: Cell,
    /// theta*'s mirror image across the axis: the same rate as theta* at every axis cell.
    mirror: Cell,
    /// The axis column `x = (w - 1) / 2`: every measurement is on it but at row 0.
    axis: usize,
}

impl MirrorCase {
    /// The axis cell at row 0: on the axis, so `p_theta*` and `p_mirror` agree there, and
    /// never measured.
    fn probe(&self) -> Cell {
        Cell::new(self.axis, 0)
    }

    /// The case in a line (the model's own `Debug` holds its tables).
    fn describe(&self) -> String {
        let grid = self.model.grid();
        format!(
            "{}x{} grid, {:?}, {:?}, theta* {}",
            grid.width(),
            grid.height(),
            self.model.field(),
            self.model.sensor(),
            self.source
        )
    }
}

/// Replicate `i`: a grid of odd width 3 to 7 and height 3 to 7; a field symmetric under the
/// mirror `x -> w - 1 - x` (a plume without wind or with wind along the axis, travel distance
/// 1 to 6 cells, or an exponential decay of length 1 to 3) scaled, like
/// [`informative_model`], to a largest mean count of 1 to 5 per measurement (1.5 for the
/// binary sensor); a random sensor; theta* off the axis. Flatter fields are as valid but
/// slow: one of 200 replicates with lengths up to 8 was still at 0.03 after 3000
/// measurements.
fn mirror_case(i: u64) -> MirrorCase {
    let mut rng = ChaCha8Rng::seed_from_u64(0x1e_0001 ^ i);
    let w = [3, 5, 7][rng.random_range(0..3)];
    let h = rng.random_range(3..=7usize);
    let grid = Grid::new(w, h).unwrap();
    let spec = if rng.random::<bool>() {
        loop {
            let diffusivity: f64 = rng.random_range(0.5..4.0);
            let lifetime: f64 = rng.random_range(20.0..3000.0);
            let vy: f64 = if rng.random::<bool>() {
                0.0
            } else {
                rng.random_range(-0.5..0.5)
            };
            let gamma =
                (diffusivity * lifetime / (1.0 + vy * vy * lifetime / (4.0 * diffusivity))).sqrt();
            if (1.0..=6.0).contains(&gamma) {
                break FieldSpec::Plume(PlumeParams {
                    release_rate: 1.0,
                    lifetime,
                    diffusivity,
                    wind: [0.0, vy],
                    wind_angle: 0.0,
                    sensor_size: rng.random_range(0.2..0.5),
                });
            }
        }
    } else {
        FieldSpec::Exponential(ExponentialParams {
            release_rate: 1.0,
            length: rng.random_range(1.0..3.0),
        })
    };
    let dt = rng.random_range(0.5..10.0);
    let sensor: Arc<dyn seek_field::Sensor> = match rng.random_range(0..3) {
        0 => Arc::new(seek_field::PoissonSensor::new(dt).unwrap()),
        1 => Arc::new(seek_field::BinarySensor::new(dt).unwrap()),
        _ => Arc::new(seek_field::TruncatedSensor::new(dt, rng.random_range(2..6)).unwrap()),
    };
    let unit = ObservationModel::new(grid, spec.build().unwrap(), sensor.clone()).unwrap();
    let m: f64 = rng.random_range(1.0..5.0);
    let m = if sensor.categories() == Some(2) {
        m.min(1.5)
    } else {
        m
    };
    let scale = m / (unit.max_rate() * sensor.dt());
    let spec = match spec {
        FieldSpec::Plume(p) => FieldSpec::Plume(PlumeParams {
            release_rate: scale,
            ..p
        }),
        FieldSpec::Exponential(p) => FieldSpec::Exponential(ExponentialParams {
            release_rate: scale,
            ..p
        }),
    };
    let model = ObservationModel::new(grid, spec.build().unwrap(), sensor).unwrap();
    let axis = (w - 1) / 2;
    let x = loop {
        let x = rng.random_range(0..w);
        if x != axis {
            break x;
        }
    };
    let source = Cell::new(x, rng.random_range(0..h));
    MirrorCase {
        model,
        source,
        mirror: Cell::new(w - 1 - x, source.y),
        axis,
    }
}

/// Runs replicate `i` of [`mirror_case`]: `LEMMA_1_MEASUREMENTS` measurements drawn from
/// theta*, at locations on the axis (rows 1 and up) chosen adaptively: a step toward the row
/// of the current MAP cell with probability 0.3, else a random step along the axis or a
/// stay (a walk that mostly chases the MAP cell measures mostly at one row, from which the
/// cells on one circle around it cannot be told apart, and converges slowly). Returns the case, the posterior, and the next location.
fn lemma_1_replicate(i: u64) -> (MirrorCase, Posterior, Cell) {
    let case = mirror_case(i);
    let (model, grid) = (&case.model, case.model.grid());
    let mut rng = ChaCha8Rng::seed_from_u64(0x1e_0002 ^ i);
    let mut pi = Posterior::uniform(grid);
    let mut row = rng.random_range(1..grid.height());
    for _ in 0..LEMMA_1_MEASUREMENTS {
        let at = Cell::new(case.axis, row);
        let z = model.sensor().sample(model.rate(case.source, at), &mut rng);
        pi.update(model, at, z).unwrap();
        let goal = pi.map_cell().y.max(1);
        row = if rng.random::<f64>() < 0.3 {
            match row.cmp(&goal) {
                std::cmp::Ordering::Less => row + 1,
                std::cmp::Ordering::Greater => row - 1,
                std::cmp::Ordering::Equal => row,
            }
        } else {
            let options: Vec<usize> = [row - 1, row, row + 1]
                .into_iter()
                .filter(|r| (1..grid.height()).contains(r))
                .collect();
            options[rng.random_range(0..options.len())]
        };
    }
    let next = Cell::new(case.axis, row);
    (case, pi, next)
}

/// Lemma 1: `p_hat_k(. | x) -> p_theta*(. | x)` where the measurements inform it, even where
/// they cannot identify theta* (no Assumption 4). In each of 200 seeded replicates of
/// [`mirror_case`], after 5000 adaptive measurements on the axis, the total variation of
/// `p_hat_k` from `p_theta*` is below 0.01 both at the next location measured (the lemma as
/// the paper states it) and at the axis cell of row 0, which is never measured; meanwhile
/// theta* and its mirror image hold the same mass, so `pi_k(theta*) <= 1/2` and the
/// convergence is not Theorem 1's.
#[test]
fn lemma_1_marginal_likelihood_converges_without_identifiability() {
    let mut worst: f64 = 0.0;
    let mut failed = Vec::new();
    for i in 0..LEMMA_1_REPLICATES {
        let (case, pi, next) = lemma_1_replicate(i);
        let m = &case.model;
        let at_next = total_variation(m, &pi, case.source, next);
        let at_probe = total_variation(m, &pi, case.source, case.probe());
        worst = worst.max(at_next).max(at_probe);
        if !(at_next < LEMMA_1_TOLERANCE && at_probe < LEMMA_1_TOLERANCE) {
            failed.push(format!(
                "replicate {i} ({}): TV {at_next:.2e} at the next location {next}, \
                 {at_probe:.2e} at the probe {}",
                case.describe(),
                case.probe()
            ));
        }
        assert!(
            (pi.prob(case.source) - pi.prob(case.mirror)).abs() < 1e-9
                && pi.prob(case.source) < 0.5 + 1e-9,
            "replicate {i}: pi(theta*) = {}, pi(mirror) = {}",
            pi.prob(case.source),
            pi.prob(case.mirror)
        );
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
    eprintln!("largest total variation on the axis: {worst:.2e}");
}

/// The companion that must fail: the same replicates, judged at theta* itself (off the
/// axis, never measured), where theta* and its mirror image predict different counts. The
/// predictive there tends to the even mixture of the two, not to `p_theta*`, so the total
/// variation stays above 0.01 in most replicates (all 200 when written).
#[test]
fn lemma_1_check_fails_off_the_measured_axis() {
    let mut failed = 0;
    for i in 0..LEMMA_1_REPLICATES {
        let (case, pi, _) = lemma_1_replicate(i);
        if total_variation(&case.model, &pi, case.source, case.source) >= LEMMA_1_TOLERANCE {
            failed += 1;
        }
    }
    assert!(
        10 * failed >= 9 * LEMMA_1_REPLICATES,
        "only {failed} of {LEMMA_1_REPLICATES} replicates failed off the axis"
    );
    eprintln!("{failed} of {LEMMA_1_REPLICATES} replicates failed off the axis");
}
