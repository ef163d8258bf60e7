use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seek_core::{Cell, Grid};
use seek_field::{PlumeParams, PoissonSensor, Sensor};

use super::*;
use crate::{Error, ObservationModel, Posterior};

const DT: f64 = 5.0;

fn model(grid: Grid) -> ObservationModel {
    ObservationModel::new(
        grid,
        Arc::new(PlumeParams::default().validate().unwrap()),
        Arc::new(PoissonSensor::new(DT).unwrap()),
    )
    .unwrap()
}

/// Poisson's pmf written out, `e^-mu mu^z / z!` with `mu = rate dt`: the tests' own
/// likelihood, not the sensor's.
fn poisson(z: u32, rate: f64) -> f64 {
    let mu = rate * DT;
    let factorial: f64 = (1..=z).map(f64::from).product();
    seek_core::math::exp(-mu) * mu.powi(z as i32) / factorial
}

/// Total variation between two occupancy marginals, each divided by what it sums to.
fn total_variation(a: &[f64], b: &[f64]) -> f64 {
    let (sa, sb): (f64, f64) = (a.iter().sum(), b.iter().sum());
    0.5 * a
        .iter()
        .zip(b)
        .map(|(x, y)| (x / sa - y / sb).abs())
        .sum::<f64>()
}

#[test]
fn one_source_is_the_grid_posterior() {
    let grid = Grid::new(6, 5).unwrap();
    let model = model(grid);
    let start = Cell::new(1, 1);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut sets = SourceSetBelief::new(grid, 1, &[start], SetEstimator::Exact, &mut rng).unwrap();
    let mut posterior = Posterior::uniform_except(grid, &[start]).unwrap();
    for (step, (x, y, z)) in [(1, 1, 4), (2, 1, 7), (3, 2, 2), (3, 3, 9), (4, 3, 5)]
        .into_iter()
        .enumerate()
    {
        let at = Cell::new(x, y);
        sets.update(&model, at, z, 1.0, &mut rng).unwrap();
        posterior.update(&model, at, z).unwrap();
        if step % 2 == 1 {
            sets.observe_absence(&model, at, 0.6, &mut rng).unwrap();
            posterior.observe_absence(at, 0.6).unwrap();
        }
    }
    let occupancy = sets.occupancy();
    for c in grid.cells() {
        assert!(
            (occupancy[grid.index(c)] - posterior.prob(c)).abs() < 1e-12,
            "{c}"
        );
    }
}

#[test]
fn two_sources_against_the_joint_by_hand() {
    let grid = Grid::new(3, 2).unwrap();
    let model = model(grid);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let start = Cell::new(0, 0);
    let mut belief =
        SourceSetBelief::new(grid, 2, &[start], SetEstimator::Exact, &mut rng).unwrap();
    let data = [
        (Cell::new(0, 0), 9),
        (Cell::new(1, 0), 12),
        (Cell::new(2, 1), 6),
    ];
    for &(at, z) in &data {
        belief.update(&model, at, z, 1.0, &mut rng).unwrap();
    }
    belief
        .observe_absence(&model, Cell::new(1, 0), 1.0, &mut rng)
        .unwrap();
    // By hand: every pair of distinct cells outside the start and the searched (1, 0).
    let cells: Vec<Cell> = grid
        .cells()
        .filter(|&c| c != start && c != Cell::new(1, 0))
        .collect();
    let mut joint = Vec::new();
    for (a, &p) in cells.iter().enumerate() {
        for &q in &cells[a + 1..] {
            let w: f64 = data
                .iter()
                .map(|&(at, z)| poisson(z, model.rate(p, at) + model.rate(q, at)))
                .product();
            joint.push(((p, q), w));
        }
    }
    let total: f64 = joint.iter().map(|(_, w)| w).sum();
    assert_eq!(belief.iter().filter(|(_, w)| *w > 0.0).count(), joint.len());
    for (set, w) in belief.iter().filter(|(_, w)| *w > 0.0) {
        let by_hand = joint
            .iter()
            .find(|((p, q), _)| set == [*p, *q])
            .map(|(_, w)| w / total)
            .unwrap();
        assert!((w - by_hand).abs() < 1e-12 * by_hand.max(1e-300), "{set:?}");
    }
    // A source found at (2, 1): the other's belief is the pairs holding (2, 1), with the
    // found source's rate known in every measurement.
    let found = Cell::new(2, 1);
    belief.found_at(&model, found, &mut rng).unwrap();
    let held: f64 = joint
        .iter()
        .filter(|((p, q), _)| *p == found || *q == found)
        .map(|(_, w)| w)
        .sum();
    let occupancy = belief.occupancy();
    for ((p, q), w) in &joint {
        if *p == found || *q == found {
            let other = if *p == found { *q } else { *p };
            assert!((occupancy[grid.index(other)] - w / held).abs() < 1e-12);
        }
    }
    assert_eq!(occupancy[grid.index(found)], 0.0);
    // The next measurement counts the found source's rate: against the pairs by hand.
    belief
        .update(&model, Cell::new(2, 0), 8, 1.0, &mut rng)
        .unwrap();
    let next: Vec<(Cell, f64)> = joint
        .iter()
        .filter(|((p, q), _)| *p == found || *q == found)
        .map(|((p, q), w)| {
            let other = if *p == found { *q } else { *p };
            let at = Cell::new(2, 0);
            (
                other,
                w * poisson(8, model.rate(other, at) + model.rate(found, at)),
            )
        })
        .collect();
    let total: f64 = next.iter().map(|(_, w)| w).sum();
    let occupancy = belief.occupancy();
    for (other, w) in next {
        assert!((occupancy[grid.index(other)] - w / total).abs() < 1e-12);
    }
}

/// One replicate of the estimator check: `K` sources on 7 x 7 (1,128 pairs, 15,180 triples
/// outside the start), a 16-step random walk measuring the superposed rate at every cell
/// and searching it with detection 1; the occupancy marginals of the exact belief and of a
/// particle filter of `particles` sets after the same data. Returns their total variation.
fn replicate(k: usize, particles: usize, seed: u64) -> f64 {
    let grid = Grid::new(7, 7).unwrap();
    let model = model(grid);
    let mut world = ChaCha8Rng::seed_from_u64(seed);
    let start = Cell::new(world.random_range(0..7), world.random_range(0..7));
    let mut sources = Vec::new();
    while sources.len() < k {
        let c = Cell::new(world.random_range(0..7), world.random_range(0..7));
        if c != start && !sources.contains(&c) {
            sources.push(c);
        }
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xfeed);
    let mut exact = SourceSetBelief::new(grid, k, &[start], SetEstimator::Exact, &mut rng).unwrap();
    let mut filter = SourceSetBelief::new(
        grid,
        k,
        &[start],
        SetEstimator::Particles(particles),
        &mut rng,
    )
    .unwrap();
    let sensor = PoissonSensor::new(DT).unwrap();
    let mut at = start;
    for step in 0..16 {
        if step > 0 {
            let (dx, dy) = [(1, 0), (-1, 0), (0, 1), (0, -1)][world.random_range(0..4)];
            let next = grid
                .cell_at(at.x as i64 + dx, at.y as i64 + dy)
                .unwrap_or(at);
            if sources.contains(&next) {
                continue;
            }
            at = next;
            exact.observe_absence(&model, at, 1.0, &mut rng).unwrap();
            filter.observe_absence(&model, at, 1.0, &mut rng).unwrap();
        }
        let rate: f64 = sources.iter().map(|&s| model.rate(s, at)).sum();
        let z = sensor.sample(rate, &mut world);
        exact.update(&model, at, z, 1.0, &mut rng).unwrap();
        filter.update(&model, at, z, 1.0, &mut rng).unwrap();
    }
    total_variation(&filter.occupancy(), &exact.occupancy())
}

/// The estimator check of issue 15: with 20,000 particles the occupancy marginal is within
/// total variation 0.05 of the exact joint's in every one of 40 seeded replicates, for two
/// and for three sources.
#[test]
fn particle_filter_matches_the_exact_joint() {
    for k in [2, 3] {
        let tv: Vec<f64> = (0..40).map(|seed| replicate(k, 20_000, seed)).collect();
        let worst = tv.iter().copied().fold(0.0, f64::max);
        eprintln!(
            "K = {k}: worst {worst:.4}, mean {:.4}",
            tv.iter().sum::<f64>() / 40.0
        );
        assert!(
            worst <= 0.05,
            "K = {k}: worst total variation {worst}: {tv:?}"
        );
    }
}

/// The companion that must fail: 50 particles are too few, over 0.05 in at least 36 of 40.
#[test]
fn particle_filter_check_fails_with_too_few_particles() {
    let tv: Vec<f64> = (0..40).map(|seed| replicate(2, 50, seed)).collect();
    let over = tv.iter().filter(|&&t| t > 0.05).count();
    let least = tv.iter().copied().fold(1.0, f64::min);
    eprintln!("50 particles: {over} of 40 over 0.05, the least {least:.4}");
    assert!(over >= 36, "only {over} of 40 over 0.05");
}

#[test]
fn the_filter_is_seeded() {
    let grid = Grid::new(9, 9).unwrap();
    let model = model(grid);
    let run = |seed: u64| {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut b = SourceSetBelief::new(
            grid,
            2,
            &[Cell::new(0, 0)],
            SetEstimator::Particles(500),
            &mut rng,
        )
        .unwrap();
        for x in 0..9 {
            b.update(&model, Cell::new(x, 4), 7 + (x as u32 % 3), 1.0, &mut rng)
                .unwrap();
        }
        b.occupancy()
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn bad_input_is_refused() {
    let grid = Grid::new(4, 4).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let mut err =
        |k, e| SourceSetBelief::new(grid, k, &[Cell::new(0, 0)], e, &mut rng).unwrap_err();
    assert!(matches!(err(0, SetEstimator::Exact), Error::SourceSets(m) if m.contains("got 0")));
    assert!(matches!(err(15, SetEstimator::Exact), Error::SourceSets(m) if m.contains("15 cells")));
    assert!(
        matches!(err(2, SetEstimator::Particles(5)), Error::SourceSets(m) if m.contains("got 5"))
    );
    let big = Grid::new(101, 101).unwrap();
    let e = SourceSetBelief::new(big, 2, &[], SetEstimator::Exact, &mut rng).unwrap_err();
    assert!(e.to_string().contains("52025100"), "{e}");
    let model = model(grid);
    let mut one = SourceSetBelief::new(grid, 1, &[], SetEstimator::Exact, &mut rng).unwrap();
    one.found_at(&model, Cell::new(2, 2), &mut rng).unwrap();
    assert_eq!(one.unfound(), 0);
    assert!(one.found_at(&model, Cell::new(1, 2), &mut rng).is_err());
}

/// The policies' marginal: the exact belief's is its occupancy over the sources left; the
/// filter's is mixed with `PARTICLE_FLOOR` of the prior, so every cell a source can be in is
/// positive, and the start (excluded) and a cell searched with certainty stay at zero.
#[test]
fn the_marginal_of_the_filter_has_a_floor() {
    let grid = Grid::new(15, 15).unwrap();
    let model = model(grid);
    let start = Cell::new(0, 0);
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut exact = SourceSetBelief::new(grid, 2, &[start], SetEstimator::Exact, &mut rng).unwrap();
    let mut filter =
        SourceSetBelief::new(grid, 2, &[start], SetEstimator::Particles(40), &mut rng).unwrap();
    for b in [&mut exact, &mut filter] {
        b.update(&model, Cell::new(3, 3), 9, 1.0, &mut rng).unwrap();
        b.observe_absence(&model, Cell::new(1, 0), 1.0, &mut rng)
            .unwrap();
    }
    let e = exact.marginal().unwrap();
    let occupancy = exact.occupancy();
    for c in grid.cells() {
        assert!((e.prob(c) - occupancy[grid.index(c)] / 2.0).abs() < 1e-15);
    }
    let f = filter.marginal().unwrap();
    let occupancy = filter.occupancy();
    let free = (grid.len() - 2) as f64;
    for c in grid.cells() {
        let p = f.prob(c);
        if c == start || c == Cell::new(1, 0) {
            assert_eq!(p, 0.0, "{c}");
        } else {
            let expected =
                (1.0 - PARTICLE_FLOOR) * occupancy[grid.index(c)] / 2.0 + PARTICLE_FLOOR / free;
            assert!((p - expected).abs() < 1e-15, "{c}: {p} vs {expected}");
        }
    }
    // 40 particles hold at most 80 of the 223 cells: without the floor most would be zero.
    assert!(occupancy.iter().filter(|&&m| m == 0.0).count() > 100);
}
