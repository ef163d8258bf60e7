//! Theorem 1 on the product of the grid and the parameter levels (SPEC section 13): with the
//! true release rate and wind angle on a level, the joint posterior concentrates on the true
//! cell and level; the companion, where the levels cannot be told apart, must fail. And the
//! update keeps the estimator's numerical guarantees on the product.

mod common;

use std::sync::Arc;

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seek_bayes::{Axis, JointPosterior, SourceTermModel};
use seek_core::{Cell, Connectivity, Grid, Motion};
use seek_field::{Field, PlumeParams, PoissonSensor};

use common::config;

/// Measurements allowed per replicate before the claim is judged.
const MAX_MEASUREMENTS: usize = 20_000;
/// The consistency threshold, as for Theorem 1 on the grid.
const THRESHOLD: f64 = 0.99;

/// A plume model over `rates x angles`, wind `wind` before the turn.
fn model(
    grid: Grid,
    wind: [f64; 2],
    lifetime: f64,
    rates: &[f64],
    angles: &[f64],
) -> SourceTermModel {
    let mut fields: Vec<Arc<dyn Field>> = Vec::new();
    for &a in angles {
        for &q in rates {
            let p = PlumeParams {
                release_rate: q,
                wind,
                wind_angle: a,
                lifetime,
                ..PlumeParams::default()
            };
            fields.push(Arc::new(p.validate().unwrap()));
        }
    }
    SourceTermModel::new(
        grid,
        Arc::new(PoissonSensor::new(5.0).unwrap()),
        Axis {
            values: rates.to_vec(),
            log_spaced: true,
        },
        Axis {
            values: angles.to_vec(),
            log_spaced: false,
        },
        fields,
        true,
    )
    .unwrap()
}

/// Measures `n` times (at most) from the truth `(source, level)` along a random walk, until
/// `pi(source, level) > THRESHOLD`; returns the final joint posterior.
fn run(m: &SourceTermModel, source: Cell, level: usize, seed: u64, n: usize) -> JointPosterior {
    let grid = m.grid();
    let motion = Motion::new(Connectivity::Four, true);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut pi = JointPosterior::uniform_except(m, &[]).unwrap();
    let mut at = grid.cell(rng.random_range(0..grid.len()));
    let truth = m.level(level);
    for _ in 0..n {
        if pi.prob(source, level) > THRESHOLD {
            break;
        }
        let z = truth.sensor().sample(truth.rate(source, at), &mut rng);
        pi.update(m, at, z).unwrap();
        let options: Vec<Cell> = motion.successors(grid, at).map(|(_, c)| c).collect();
        at = options[rng.random_range(0..options.len())];
    }
    pi
}

/// A replicate: grid, wind, lifetime, the levels' spread, the true cell and level, a seed.
fn replicate() -> impl Strategy<Value = (Arc<SourceTermModel>, Cell, usize, u64)> {
    (
        5usize..12,
        5usize..12,
        0.3f64..1.5,
        20.0f64..400.0,
        0.2f64..0.6,
        any::<u64>(),
    )
        .prop_flat_map(|(w, h, speed, lifetime, spread, seed)| {
            let grid = Grid::new(w, h).unwrap();
            let rates = [0.5, 1.0, 2.0, 4.0];
            let angles = [-spread, 0.0, spread];
            let m = Arc::new(model(grid, [0.0, speed], lifetime, &rates, &angles));
            let levels = m.level_count();
            (Just(m), 0..w, 0..h, 0..levels, Just(seed))
        })
        .prop_map(|(m, x, y, level, seed)| (m, Cell::new(x, y), level, seed))
}

proptest! {
    #![proptest_config(config(100))]

    /// Theorem 1 on the product: with the truth on a level, the measurements drawn from it
    /// at random-walk locations, `pi(theta*, l*)` exceeds 0.99 within 20,000 measurements,
    /// in every one of 100 seeded replicates over grids, winds, lifetimes, level spreads,
    /// sources and true levels.
    #[test]
    fn theorem_1_on_the_product_of_cells_and_levels((m, source, level, seed) in replicate()) {
        let pi = run(&m, source, level, seed, MAX_MEASUREMENTS);
        prop_assert!(pi.prob(source, level) > THRESHOLD,
            "pi(theta*, l*) = {} at level {:?}", pi.prob(source, level), m.level_values(level));
        let total: f64 = (0..m.level_count())
            .map(|l| m.grid().cells().map(|c| pi.prob(c, l)).sum::<f64>())
            .sum();
        prop_assert!((total - 1.0).abs() < 1e-9, "total {total}");
    }
}

/// The companion: without wind, turning the wind changes nothing, so the wind levels cannot
/// be told apart (the product's Assumption 4 fails) and the true level's share stays at one
/// over the number of wind levels however many measurements come. The cell and the release
/// rate still concentrate; the claim "concentrates on the true level" must fail in every
/// replicate.
#[test]
fn companion_levels_that_cannot_be_told_apart_do_not_concentrate() {
    let grid = Grid::new(9, 9).unwrap();
    let angles = [-0.4, 0.0, 0.4];
    let m = model(grid, [0.0, 0.0], 200.0, &[0.5, 1.0, 2.0], &angles);
    let mut failed = 0;
    for seed in 0..20 {
        let source = Cell::new((seed % 9) as usize, (seed / 3 % 9) as usize);
        let level = 1 + 3 * (seed as usize % 3); // release 1.0, each wind level in turn
        let pi = run(&m, source, level, seed, 3000);
        let share = pi.prob(source, level);
        let cell: f64 = (0..m.level_count()).map(|l| pi.prob(source, l)).sum();
        assert!(
            cell > THRESHOLD,
            "seed {seed}: the cell still concentrates, {cell}"
        );
        if share <= THRESHOLD {
            failed += 1;
            assert!(
                (share - cell / 3.0).abs() < 1e-6,
                "seed {seed}: share {share} of {cell}"
            );
        }
    }
    assert_eq!(failed, 20, "the claim must fail in every replicate");
}

proptest! {
    #![proptest_config(config(64))]

    /// Extreme counts (up to 10^6 hits where the model expects a few) never make the
    /// product's belief NaN, negative or unnormalised, and a measurement impossible under
    /// no level is taken; the log evidence is finite.
    #[test]
    fn extreme_counts_keep_the_joint_belief_a_distribution(
        zs in proptest::collection::vec(prop_oneof![0u32..5, 1000u32..1_000_000], 1..12),
        cells in proptest::collection::vec((0usize..7, 0usize..6), 12),
    ) {
        let grid = Grid::new(7, 6).unwrap();
        let m = model(grid, [0.0, 1.0], 100.0, &[0.1, 1.0, 10.0], &[-0.5, 0.5]);
        let mut pi = JointPosterior::uniform_except(&m, &[]).unwrap();
        for (z, (x, y)) in zs.iter().zip(&cells) {
            let at = Cell::new(*x, *y);
            let le = pi.update(&m, at, *z).unwrap();
            prop_assert!(le.is_finite(), "log evidence {le}");
            pi.observe_absence(at, 0.5).unwrap();
        }
        let mut total = 0.0;
        for l in 0..m.level_count() {
            for c in grid.cells() {
                let p = pi.prob(c, l);
                prop_assert!(p.is_finite() && p >= 0.0, "{p}");
                total += p;
            }
        }
        prop_assert!((total - 1.0).abs() < 1e-9, "total {total}");
        let w: f64 = pi.weights().iter().sum();
        prop_assert!((w - 1.0).abs() < 1e-12, "weights {w}");
    }
}
