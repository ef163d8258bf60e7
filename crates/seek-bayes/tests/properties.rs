//! Property tests of the estimator: the posterior stays a distribution, the order of
//! measurements does not matter, uninformative measurements change nothing, and the FFT
//! and direct expected-rate maps agree.

mod common;

use std::sync::Arc;

use proptest::prelude::*;
use seek_bayes::{Error, ObservationModel, Posterior};
use seek_core::{Cell, Grid};
use seek_field::{Field, PoissonSensor, Sensor};

use common::{config, model, outcome, raw_count};

prop_compose! {
    /// A model on a random grid with a sequence of measurements (cell, raw count).
    fn case(max_len: usize)(w in 2usize..=12, h in 2usize..=12)
        (model in model(w, h),
         seq in prop::collection::vec((0..w, 0..h, raw_count()), 1..max_len))
        -> (ObservationModel, Vec<(Cell, u32)>)
    {
        let seq = seq.into_iter().map(|(x, y, z)| (Cell::new(x, y), outcome(&model, z))).collect();
        (model, seq)
    }
}

fn assert_distribution(pi: &Posterior) {
    let v = pi.to_vec();
    assert!(
        v.iter().all(|p| p.is_finite() && *p >= 0.0),
        "negative or non-finite entry"
    );
    let total: f64 = v.iter().sum();
    assert!((total - 1.0).abs() <= 1e-12, "sum {total}");
}

proptest! {
    #![proptest_config(config(256))]

    /// Over long random sequences, extreme counts included, the posterior stays
    /// non-negative and sums to one within 1e-12; a refused update changes nothing.
    #[test]
    fn posterior_stays_a_distribution((model, seq) in case(400)) {
        let mut pi = Posterior::uniform(model.grid());
        for (at, z) in seq {
            let before = pi.clone();
            match pi.update(&model, at, z) {
                Ok(log_evidence) => prop_assert!(log_evidence <= 1e-12 && !log_evidence.is_nan()),
                Err(Error::ImpossibleMeasurement { .. }) => prop_assert_eq!(&pi, &before),
                Err(e) => return Err(TestCaseError::fail(e.to_string())),
            }
            assert_distribution(&pi);
        }
    }

    /// Measurements are exchangeable given theta (Assumption 2): any order gives the same
    /// posterior. The counts are drawn from the model at a random true source, so that no
    /// cell's probability falls below the double-precision range (2.2e-308) in one order
    /// and not in the other; adversarial extreme counts are covered by the test above.
    #[test]
    fn order_of_measurements_does_not_matter(
        (model, seq) in case(80), sx in 0usize..12, sy in 0usize..12, seed in any::<u64>(),
    ) {
        use rand::SeedableRng;
        let grid = model.grid();
        let source = Cell::new(sx % grid.width(), sy % grid.height());
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
        let seq: Vec<(Cell, u32)> = seq
            .iter()
            .map(|&(at, _)| (at, model.sensor().sample(model.rate(source, at), &mut rng)))
            .collect();
        let mut shuffled = seq.clone();
        // Fisher-Yates with a splitmix stream from the seed.
        let mut s = seed;
        for i in (1..shuffled.len()).rev() {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let j = ((s ^ (s >> 31)).wrapping_mul(0xBF58_476D_1CE4_E5B9) % (i as u64 + 1)) as usize;
            shuffled.swap(i, j);
        }
        let run = |seq: &[(Cell, u32)]| {
            let mut pi = Posterior::uniform(grid);
            for &(at, z) in seq {
                pi.update(&model, at, z).unwrap();
            }
            pi
        };
        let (a, b) = (run(&seq), run(&shuffled));
        for (p, q) in a.to_vec().iter().zip(b.to_vec()) {
            prop_assert!((p - q).abs() <= 1e-12, "{p} vs {q}");
        }
    }

    /// FFT and direct expected-rate maps agree to 1e-9 of the map's largest value.
    #[test]
    fn fft_and_direct_expected_rate_maps_agree((model, seq) in case(12)) {
        let mut pi = Posterior::uniform(model.grid());
        for (at, z) in seq {
            let _ = pi.update(&model, at, z);
        }
        let fft = pi.expected_rate_map_fft(&model).unwrap();
        let direct = pi.expected_rate_map_direct(&model).unwrap();
        let scale = direct.argmax().1;
        prop_assert!(fft.max_abs_diff(&direct) <= 1e-9 * scale,
            "diff {} vs scale {scale}", fft.max_abs_diff(&direct));
    }
}

/// A field with the same rate everywhere: every measurement is equally likely under every
/// source.
#[derive(Debug)]
struct Flat(f64, bool);

impl Field for Flat {
    fn rate(&self, _: Cell, _: Cell) -> f64 {
        self.0
    }
    fn rate_at_offset(&self, _: i64, _: i64) -> Option<f64> {
        self.1.then_some(self.0)
    }
}

proptest! {
    #![proptest_config(config(128))]

    /// A measurement equally likely under every theta leaves the posterior unchanged, on
    /// the tabulated and the general paths, for any prior.
    #[test]
    fn uninformative_measurements_change_nothing(
        w in 1usize..10, h in 1usize..10, rate in 0.01f64..5.0, invariant: bool,
        weights in prop::collection::vec(0.0f64..1.0, 81), seq in prop::collection::vec((0usize..10, 0usize..10, 0u32..30), 1..20),
    ) {
        let grid = Grid::new(w, h).unwrap();
        let sensor: Arc<dyn Sensor> = Arc::new(PoissonSensor::new(2.0).unwrap());
        let model = ObservationModel::new(grid, Arc::new(Flat(rate, invariant)), sensor).unwrap();
        let mut weights: Vec<f64> = weights[..grid.len()].to_vec();
        weights[0] += 0.1;
        let mut pi = Posterior::from_weights(grid, &weights).unwrap();
        let prior = pi.clone();
        let k = seq.len();
        for (x, y, z) in seq {
            pi.update(&model, Cell::new(x % w, y % h), z).unwrap();
        }
        // Rounding only: per update, one rounding of the product, one of the scale, one of
        // its reciprocal, and at most one per cell in the evidence sum (a factor common to
        // every cell), so a relative error below `k (3 + |X|) eps` after `k` updates.
        let tol = k as f64 * (3.0 + grid.len() as f64) * f64::EPSILON;
        for (p, q) in pi.to_vec().iter().zip(prior.to_vec()) {
            prop_assert!((p - q).abs() <= tol * q, "{p} vs {q} after {k} updates");
        }
    }
}

/// SPEC section 4: sum = 1 to 1e-12 after 10^5 updates, with measurements drawn from a
/// true source (mostly uninformative far from it, so the posterior keeps most cells).
#[test]
fn hundred_thousand_updates_keep_the_sum() {
    use rand::SeedableRng;
    let grid = Grid::new(15, 15).unwrap();
    let model = ObservationModel::new(
        grid,
        Arc::new(seek_field::PlumeParams::default().validate().unwrap()),
        Arc::new(PoissonSensor::new(0.05).unwrap()),
    )
    .unwrap();
    let source = Cell::new(4, 11);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
    let mut pi = Posterior::uniform(grid);
    for k in 0..100_000usize {
        let at = grid.cell((k * 37) % grid.len());
        let z = model.sensor().sample(model.rate(source, at), &mut rng);
        pi.update(&model, at, z).unwrap();
    }
    assert_distribution(&pi);
    assert_eq!(pi.map_cell(), source);
}
