//! Unit-level checks of the estimator against hand computations.

#![allow(
    clippy::disallowed_methods,
    reason = "the platform's libm as an independent reference"
)]

use std::sync::Arc;

use seek_bayes::{Error, GridMap, ObservationModel, Posterior};
use seek_core::{Cell, Grid};
use seek_field::{
    BinarySensor, ExponentialParams, Field, PlumeParams, PoissonSensor, Sensor, TruncatedSensor,
};

fn plume_model(w: usize, h: usize, wind: [f64; 2]) -> ObservationModel {
    ObservationModel::new(
        Grid::new(w, h).unwrap(),
        Arc::new(PlumeParams::default().with_wind(wind).validate().unwrap()),
        Arc::new(PoissonSensor::new(5.0).unwrap()),
    )
    .unwrap()
}

/// The same plume, hidden behind a field that does not declare translation invariance,
/// so the estimator takes its general (direct) paths.
#[derive(Debug)]
struct Opaque<F>(F);

impl<F: Field> Field for Opaque<F> {
    fn rate(&self, source: Cell, at: Cell) -> f64 {
        self.0.rate(source, at)
    }
    fn rate_at_offset(&self, _dx: i64, _dy: i64) -> Option<f64> {
        None
    }
}

#[test]
fn update_is_bayes_rule_computed_by_hand() {
    let model = plume_model(5, 4, [0.3, 0.0]);
    let grid = model.grid();
    let weights: Vec<f64> = (0..grid.len()).map(|i| 1.0 + (i % 7) as f64).collect();
    let mut pi = Posterior::from_weights(grid, &weights).unwrap();
    let prior = pi.clone();
    let at = Cell::new(1, 2);
    let z = 3;
    let sensor = PoissonSensor::new(5.0).unwrap();
    let log_evidence = pi.update(&model, at, z).unwrap();
    let unnorm: Vec<f64> = grid
        .cells()
        .map(|c| prior.prob(c) * sensor.likelihood(z, model.field().rate(c, at)))
        .collect();
    let total: f64 = unnorm.iter().sum();
    for (c, u) in grid.cells().zip(&unnorm) {
        assert!((pi.prob(c) - u / total).abs() < 1e-15, "{c}");
    }
    assert!((log_evidence - total.ln()).abs() < 1e-13);
}

#[test]
fn general_and_tabulated_paths_agree() {
    let plume = PlumeParams::default()
        .with_wind([0.0, 1.0])
        .validate()
        .unwrap();
    let grid = Grid::new(9, 7).unwrap();
    let sensor: Arc<dyn Sensor> = Arc::new(TruncatedSensor::new(1.0, 4).unwrap());
    let fast = ObservationModel::new(grid, Arc::new(plume), sensor.clone()).unwrap();
    let slow = ObservationModel::new(grid, Arc::new(Opaque(plume)), sensor).unwrap();
    assert!(fast.is_translation_invariant() && !slow.is_translation_invariant());
    let (mut a, mut b) = (Posterior::uniform(grid), Posterior::uniform(grid));
    for (k, z) in [0, 3, 1, 2, 0, 0, 3].into_iter().enumerate() {
        let at = Cell::new(k % 9, (3 * k) % 7);
        a.update(&fast, at, z).unwrap();
        b.update(&slow, at, z).unwrap();
    }
    for c in grid.cells() {
        assert!((a.prob(c) - b.prob(c)).abs() < 1e-14);
    }
    let ta = a.expected_rate_map(&fast).unwrap();
    let tb = b.expected_rate_map(&slow).unwrap();
    assert!(ta.max_abs_diff(&tb) < 1e-12 * ta.argmax().1);
}

#[test]
fn extreme_counts_take_the_log_path_and_stay_a_distribution() {
    let model = plume_model(21, 21, [0.0, 0.0]);
    let mut pi = Posterior::uniform(model.grid());
    // 10^6 hits where the plume predicts about one: every likelihood underflows.
    let at = Cell::new(3, 3);
    pi.update(&model, at, 1_000_000).unwrap();
    assert!((pi.total() - 1.0).abs() < 1e-12);
    // The most likely source for an enormous count is the cell of the largest rate.
    assert_eq!(pi.map_cell(), at);
    assert!(pi.to_vec().iter().all(|p| p.is_finite() && *p >= 0.0));
}

#[test]
fn impossible_measurements_leave_the_posterior_unchanged() {
    // A field that is zero away from the source: a hit far away is impossible.
    let grid = Grid::new(6, 6).unwrap();
    let field = ExponentialParams {
        release_rate: 1.0,
        length: 1e-3,
    }
    .validate()
    .unwrap();
    let model = ObservationModel::new(
        grid,
        Arc::new(field),
        Arc::new(BinarySensor::new(1.0).unwrap()),
    )
    .unwrap();
    let mut pi = Posterior::point_mass(grid, Cell::new(5, 5)).unwrap();
    let before = pi.clone();
    let err = pi.update(&model, Cell::new(0, 0), 1).unwrap_err();
    assert!(
        matches!(err, Error::ImpossibleMeasurement { z: 1, .. }),
        "{err}"
    );
    assert_eq!(pi, before);
    let err = pi.update(&model, Cell::new(0, 0), 2).unwrap_err();
    assert_eq!(
        err.to_string(),
        "measurement 2 is not an outcome of a sensor with 2 categories"
    );
    assert!(pi.update(&model, Cell::new(6, 0), 0).is_err());
    assert_eq!(pi, before);
}

#[test]
fn entropy_terms_are_l_ln_l_on_both_paths() {
    // Binary sensor on a field that vanishes away from the source: some likelihoods are 0,
    // where the term is 0 (the limit of p ln p), never NaN.
    let grid = Grid::new(7, 5).unwrap();
    let field = ExponentialParams {
        release_rate: 1.0,
        length: 1e-3,
    }
    .validate()
    .unwrap();
    let sensor: Arc<dyn Sensor> = Arc::new(BinarySensor::new(1.0).unwrap());
    let plume = PlumeParams::default()
        .with_wind([0.2, 0.5])
        .validate()
        .unwrap();
    let truncated: Arc<dyn Sensor> = Arc::new(TruncatedSensor::new(2.0, 4).unwrap());
    for (fast, slow) in [
        (
            ObservationModel::new(grid, Arc::new(field), sensor.clone()).unwrap(),
            ObservationModel::new(grid, Arc::new(Opaque(field)), sensor).unwrap(),
        ),
        (
            ObservationModel::new(grid, Arc::new(plume), truncated.clone()).unwrap(),
            ObservationModel::new(grid, Arc::new(Opaque(plume)), truncated).unwrap(),
        ),
    ] {
        assert!(fast.entropy_term_table(0).is_some() && slow.entropy_term_table(0).is_none());
        let at = Cell::new(2, 3);
        for z in 0..fast.outcome_count() {
            let (l, a, b) = (
                fast.likelihoods(z, at),
                fast.entropy_terms(z, at),
                slow.entropy_terms(z, at),
            );
            for c in grid.cells() {
                let p = l.get(c);
                let expected = if p > 0.0 { p * p.ln() } else { 0.0 };
                assert!((a.get(c) - expected).abs() < 1e-15, "{c} z={z}");
                assert_eq!(a.get(c), b.get(c));
            }
        }
    }
}

#[test]
fn distance_terms_are_l_times_manhattan_distance_on_both_paths() {
    let grid = Grid::new(7, 5).unwrap();
    let plume = PlumeParams::default()
        .with_wind([0.2, 0.5])
        .validate()
        .unwrap();
    let sensor: Arc<dyn Sensor> = Arc::new(TruncatedSensor::new(2.0, 4).unwrap());
    let fast = ObservationModel::new(grid, Arc::new(plume), sensor.clone()).unwrap();
    let slow = ObservationModel::new(grid, Arc::new(Opaque(plume)), sensor).unwrap();
    assert!(fast.distance_term_table(0).is_some() && slow.distance_term_table(0).is_none());
    for at in [Cell::new(2, 3), Cell::new(6, 0)] {
        for z in 0..fast.outcome_count() {
            let (l, a, b) = (
                fast.likelihoods(z, at),
                fast.distance_terms(z, at),
                slow.distance_terms(z, at),
            );
            for c in grid.cells() {
                let d = (c.x.abs_diff(at.x) + c.y.abs_diff(at.y)) as f64;
                assert_eq!(a.get(c), l.get(c) * d, "{c} z={z}");
                assert_eq!(a.get(c), b.get(c), "{c} z={z}");
            }
        }
    }
}

#[test]
fn absence_update_follows_search_theory() {
    let grid = Grid::new(3, 3).unwrap();
    let weights = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
    let mut pi = Posterior::from_weights(grid, &weights).unwrap();
    let prior = pi.clone();
    let cell = Cell::new(2, 1);
    let p = 0.7;
    pi.observe_absence(cell, p).unwrap();
    let q = prior.prob(cell);
    for c in grid.cells() {
        let expected = if c == cell {
            q * (1.0 - p) / (1.0 - p * q)
        } else {
            prior.prob(c) / (1.0 - p * q)
        };
        assert!((pi.prob(c) - expected).abs() < 1e-15);
    }
    pi.observe_absence(cell, 1.0).unwrap();
    assert_eq!(pi.prob(cell), 0.0);
    assert!((pi.total() - 1.0).abs() < 1e-15);
    let mut certain = Posterior::point_mass(grid, cell).unwrap();
    assert_eq!(
        certain.observe_absence(cell, 1.0).unwrap_err(),
        Error::Contradiction { cell }
    );
    assert_eq!(certain.prob(cell), 1.0);
    assert!(certain.observe_absence(cell, 1.5).is_err());
}

#[test]
fn entropy_of_known_distributions() {
    let grid = Grid::new(8, 4).unwrap();
    let uniform = Posterior::uniform(grid);
    assert!((uniform.entropy() - 32.0_f64.ln()).abs() < 1e-13);
    assert!((uniform.entropy_bits() - 5.0).abs() < 1e-13);
    assert_eq!(
        Posterior::point_mass(grid, Cell::new(3, 3))
            .unwrap()
            .entropy(),
        0.0
    );
    let mut w = vec![0.0; 32];
    w[0] = 1.0;
    w[5] = 3.0;
    let two = Posterior::from_weights(grid, &w).unwrap();
    let expected = -(0.25_f64 * 0.25_f64.ln() + 0.75 * 0.75_f64.ln());
    assert!((two.entropy() - expected).abs() < 1e-15);
}

#[test]
fn marginal_likelihood_is_the_mixture_of_likelihoods() {
    let model = plume_model(7, 7, [0.0, 0.5]);
    let grid = model.grid();
    let mut pi = Posterior::uniform(grid);
    pi.update(&model, Cell::new(2, 2), 1).unwrap();
    let at = Cell::new(5, 1);
    let sensor = PoissonSensor::new(5.0).unwrap();
    let predictive = pi.predictive(&model, at).unwrap();
    for (z, &p) in predictive.iter().enumerate() {
        let z = z as u32;
        let by_hand: f64 = grid
            .cells()
            .map(|c| pi.prob(c) * sensor.likelihood(z, model.rate(c, at)))
            .sum();
        assert!((p - by_hand).abs() < 1e-15);
        assert!((pi.marginal_likelihood(&model, at, z).unwrap() - by_hand).abs() < 1e-15);
    }
    let total: f64 = predictive.iter().sum();
    assert!((total - 1.0).abs() < 1e-11, "{total}");
    // Deep in the tail the log form stays finite where the linear form underflows.
    let ll = pi.log_marginal_likelihood(&model, at, 5_000).unwrap();
    assert!(ll.is_finite() && ll < -1e4);
}

#[test]
fn expected_rate_map_matches_the_definition() {
    for wind in [[0.0, 0.0], [0.0, 1.0], [-0.6, 0.4]] {
        let model = plume_model(23, 17, wind);
        let grid = model.grid();
        let mut pi = Posterior::uniform(grid);
        pi.update(&model, Cell::new(4, 12), 2).unwrap();
        pi.update(&model, Cell::new(18, 3), 0).unwrap();
        let fft = pi.expected_rate_map_fft(&model).unwrap();
        let by_hand = GridMap::from_fn(grid, |x| {
            grid.cells()
                .map(|t| pi.prob(t) * model.field().rate(t, x))
                .sum()
        });
        let scale = by_hand.argmax().1;
        assert!(fft.max_abs_diff(&by_hand) <= 1e-12 * scale, "{wind:?}");
        let direct = pi.expected_rate_map_direct(&model).unwrap();
        assert!(direct.max_abs_diff(&by_hand) <= 1e-13 * scale);
        assert!(
            (pi.expected_rate(&model, Cell::new(9, 9)).unwrap() - by_hand.get(Cell::new(9, 9)))
                .abs()
                < 1e-14
        );
    }
}

#[test]
fn map_and_sampling() {
    use rand::SeedableRng;
    let grid = Grid::new(4, 4).unwrap();
    let mut w = vec![1.0; 16];
    w[9] = 5.0;
    w[13] = 5.0;
    let pi = Posterior::from_weights(grid, &w).unwrap();
    assert_eq!(pi.map_cell(), grid.cell(9)); // first of the tie
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    let n = 40_000;
    let hits = (0..n)
        .filter(|_| pi.sample(&mut rng) == grid.cell(13))
        .count();
    // p = 5/24; sd of the frequency sqrt(p (1 - p) / n) = 0.002: 5 sd.
    assert!((hits as f64 / n as f64 - 5.0 / 24.0).abs() < 0.01);
}

#[test]
fn priors_are_validated() {
    let grid = Grid::new(2, 2).unwrap();
    let e = Posterior::from_weights(grid, &[1.0, -1.0, 0.0, 0.0]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "prior weight at (1, 0) must be finite and >= 0, got -1"
    );
    assert!(Posterior::from_weights(grid, &[0.0; 4]).is_err());
    assert!(Posterior::from_weights(grid, &[1.0; 3]).is_err());
    assert!(Posterior::uniform_except(grid, &[Cell::new(0, 0)]).is_ok());
}

/// Found by fuzzing (a release rate of `1e300`): a sensor with unbounded counts whose mean at
/// the largest rate is too large to enumerate its outcomes is refused with its mean, not
/// left to overflow or to enumerate billions of outcomes; bounded sensors take any rate.
#[test]
fn a_mean_count_too_large_to_enumerate_is_refused() {
    let grid = Grid::new(3, 2).unwrap();
    let field = |release_rate: f64| -> Arc<dyn Field> {
        Arc::new(
            seek_field::ExponentialParams {
                release_rate,
                length: 1.0,
            }
            .validate()
            .unwrap(),
        )
    };
    let poisson: Arc<dyn seek_field::Sensor> = Arc::new(PoissonSensor::new(1.0).unwrap());
    for rate in [2e6, 1e300] {
        let e = ObservationModel::new(grid, field(rate), poisson.clone()).unwrap_err();
        assert!(
            matches!(e, seek_bayes::Error::MeanCountTooLarge { mean, .. } if mean == rate),
            "{e}"
        );
        assert!(e.to_string().contains("<= 1000000"), "{e}");
        let binary: Arc<dyn seek_field::Sensor> =
            Arc::new(seek_field::BinarySensor::new(1.0).unwrap());
        assert!(ObservationModel::new(grid, field(rate), binary).is_ok());
    }
    let at_limit = ObservationModel::new(grid, field(seek_bayes::MAX_MEAN_COUNT), poisson).unwrap();
    assert!(at_limit.outcome_count() > 1_000_000);
}
