//! The belief over several sources (SPEC section 15, issue 15): one measurement, one
//! absence update and one find (which resamples and moves every particle over the 30
//! measurements so far) of the particle filter on 101 x 101 (two and three sources, 4,000
//! particles), and one update of
//! the exact belief over pairs on 21 x 21 (97,020 pairs), beside one update of the
//! single-source grid posterior on 101 x 101. Results: `docs/performance.md`.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use seek_bayes::{ObservationModel, Posterior, SetEstimator, SourceSetBelief};
use seek_core::{Cell, Grid};
use seek_field::{PlumeParams, PoissonSensor, Sensor};

fn model(n: usize) -> ObservationModel {
    ObservationModel::new(
        Grid::new(n, n).unwrap(),
        Arc::new(PlumeParams::default().validate().unwrap()),
        Arc::new(PoissonSensor::new(5.0).unwrap()),
    )
    .unwrap()
}

/// A belief after a walk of `steps` cells along the diagonal from (n - 1, 0) toward (0, n -
/// 1), measuring the superposed rate of `sources`; the walk's next cell and measurement.
fn walked(
    model: &ObservationModel,
    sources: &[Cell],
    estimator: SetEstimator,
    steps: usize,
) -> (SourceSetBelief, ChaCha8Rng, Cell, u32) {
    let n = model.grid().width();
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let start = Cell::new(n - 1, 0);
    let mut belief =
        SourceSetBelief::new(model.grid(), sources.len(), &[start], estimator, &mut rng).unwrap();
    let sensor = PoissonSensor::new(5.0).unwrap();
    let mut at = start;
    let mut z = 0;
    for i in 0..=steps {
        at = Cell::new(n - 1 - i * (n - 1) / (steps + 1), i * (n - 1) / (steps + 1));
        let rate: f64 = sources.iter().map(|&s| model.rate(s, at)).sum();
        z = sensor.sample(rate, &mut rng);
        if i < steps {
            if i > 0 {
                belief.observe_absence(model, at, 1.0, &mut rng).unwrap();
            }
            belief.update(model, at, z, 1.0, &mut rng).unwrap();
        }
    }
    (belief, rng, at, z)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("source-sets");
    let big = model(101);
    for sources in [
        vec![Cell::new(15, 85), Cell::new(60, 40)],
        vec![Cell::new(15, 85), Cell::new(60, 40), Cell::new(30, 20)],
    ] {
        let k = sources.len();
        let (belief, rng, at, z) = walked(&big, &sources, SetEstimator::Particles(4_000), 30);
        group.bench_function(format!("particles-4000/k-{k}/101/update"), |b| {
            b.iter_batched(
                || (belief.clone(), rng.clone()),
                |(mut belief, mut rng)| {
                    belief.update(&big, at, z, 1.0, &mut rng).unwrap();
                    black_box(belief)
                },
                BatchSize::LargeInput,
            );
        });
        // A find resamples and moves every particle, each move replaying the 30
        // measurements so far: the cost of a rejuvenation.
        group.bench_function(
            format!("particles-4000/k-{k}/101/found-resample-move"),
            |b| {
                b.iter_batched(
                    || (belief.clone(), rng.clone()),
                    |(mut belief, mut rng)| {
                        belief.found_at(&big, sources[0], &mut rng).unwrap();
                        black_box(belief)
                    },
                    BatchSize::LargeInput,
                );
            },
        );
        group.bench_function(format!("particles-4000/k-{k}/101/absence"), |b| {
            b.iter_batched(
                || (belief.clone(), rng.clone()),
                |(mut belief, mut rng)| {
                    belief.observe_absence(&big, at, 1.0, &mut rng).unwrap();
                    black_box(belief)
                },
                BatchSize::LargeInput,
            );
        });
    }
    let small = model(21);
    let (belief, rng, at, z) = walked(
        &small,
        &[Cell::new(3, 17), Cell::new(12, 8)],
        SetEstimator::Exact,
        10,
    );
    group.bench_function("exact/k-2/21/update", |b| {
        b.iter_batched(
            || (belief.clone(), rng.clone()),
            |(mut belief, mut rng)| {
                belief.update(&small, at, z, 1.0, &mut rng).unwrap();
                black_box(belief)
            },
            BatchSize::LargeInput,
        );
    });
    let posterior = Posterior::uniform(big.grid());
    group.bench_function("grid-posterior/k-1/101/update", |b| {
        b.iter_batched(
            || posterior.clone(),
            |mut p| {
                p.update(&big, Cell::new(50, 50), 6).unwrap();
                black_box(p)
            },
            BatchSize::LargeInput,
        );
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
