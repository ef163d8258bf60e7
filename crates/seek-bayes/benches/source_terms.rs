//! The update of eq. (9) on the product of a 101 x 101 grid and 16 release x 9 wind levels
//! (SPEC section 13, issue 13) beside 144 single-parameter updates and 144 plain passes
//! over one grid, and the expected-rate map over every level (one FFT per wind level) beside
//! 144 single maps. Results are written up in `docs/performance.md`.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use seek_bayes::{Axis, JointPosterior, ObservationModel, Posterior, SourceTermModel};
use seek_core::{Cell, Grid};
use seek_field::{Field, PlumeParams, PoissonSensor};

const N: usize = 101;

fn levels() -> (Axis, Axis) {
    let rates = (0..16)
        .map(|i| 0.1 * seek_core::math::powf(100.0, f64::from(i) / 15.0))
        .collect();
    let angles = (0..9).map(|i| -0.6 + 0.15 * f64::from(i)).collect();
    (
        Axis {
            values: rates,
            log_spaced: true,
        },
        Axis {
            values: angles,
            log_spaced: false,
        },
    )
}

fn plume(q: f64, a: f64) -> Arc<dyn Field> {
    Arc::new(
        PlumeParams {
            release_rate: q,
            wind: [0.0, 1.0],
            wind_angle: a,
            ..PlumeParams::default()
        }
        .validate()
        .unwrap(),
    )
}

/// A belief and its model, per level.
type Singles = Vec<(ObservationModel, Posterior)>;

/// The joint model, a joint belief and 144 single beliefs (one per level) after the same
/// few measurements, and the measurement the bench takes.
fn setup() -> (SourceTermModel, JointPosterior, Singles, (Cell, u32)) {
    let grid = Grid::new(N, N).unwrap();
    let sensor = Arc::new(PoissonSensor::new(5.0).unwrap());
    let (rates, angles) = levels();
    let mut fields = Vec::new();
    for &a in &angles.values {
        for &q in &rates.values {
            fields.push(plume(q, a));
        }
    }
    let model =
        SourceTermModel::new(grid, sensor.clone(), rates, angles, fields.clone(), true).unwrap();
    let history = [
        (Cell::new(85, 95), 0),
        (Cell::new(84, 95), 1),
        (Cell::new(80, 90), 0),
    ];
    let mut joint = JointPosterior::uniform_except(&model, &[]).unwrap();
    let mut singles = Vec::new();
    for f in fields {
        let m = ObservationModel::new(grid, f, sensor.clone()).unwrap();
        let mut p = Posterior::uniform(grid);
        for &(at, z) in &history {
            p.update(&m, at, z).unwrap();
        }
        singles.push((m, p));
    }
    for &(at, z) in &history {
        joint.update(&model, at, z).unwrap();
    }
    let next = (Cell::new(70, 80), 1);
    // Build the likelihood tables outside the timing.
    joint.clone().update(&model, next.0, next.1).unwrap();
    for (m, p) in &singles {
        p.clone().update(m, next.0, next.1).unwrap();
    }
    (model, joint, singles, next)
}

fn update(c: &mut Criterion) {
    let (model, joint, singles, (at, z)) = setup();
    let (plain_model, plain) = (&singles[0].0, &singles[0].1);
    let mut group = c.benchmark_group("source_terms_update_101");
    group.sample_size(30);
    group.bench_function("joint_16x9", |b| {
        b.iter_batched_ref(
            || joint.clone(),
            |j| black_box(j.update(&model, at, z).unwrap()),
            BatchSize::LargeInput,
        );
    });
    group.bench_function("eq9_x144_independent", |b| {
        b.iter_batched_ref(
            || singles.iter().map(|(_, p)| p.clone()).collect::<Vec<_>>(),
            |ps| {
                for (p, (m, _)) in ps.iter_mut().zip(&singles) {
                    black_box(p.update(m, at, z).unwrap());
                }
            },
            BatchSize::LargeInput,
        );
    });
    group.bench_function("eq9_x144_one_grid", |b| {
        b.iter_batched_ref(
            || plain.clone(),
            |p| {
                for _ in 0..144 {
                    black_box(p.update(plain_model, at, z).unwrap());
                }
            },
            BatchSize::LargeInput,
        );
    });
    group.bench_function("plain_pass_x144_one_grid", |b| {
        b.iter_batched_ref(
            || plain.to_vec(),
            |v| {
                for _ in 0..144 {
                    let s = black_box(1.000_000_1);
                    for x in v.iter_mut() {
                        *x *= s;
                    }
                    black_box(&v);
                }
            },
            BatchSize::LargeInput,
        );
    });
    group.finish();

    let mut group = c.benchmark_group("source_terms_expected_rate_map_101");
    group.sample_size(10);
    group.bench_function("joint_16x9_fft_per_wind_level", |b| {
        b.iter(|| black_box(joint.expected_rate_map(&model).unwrap()));
    });
    group.bench_function("single_x144", |b| {
        b.iter(|| {
            for (m, p) in &singles {
                black_box(p.expected_rate_map(m).unwrap());
            }
        });
    });
    group.finish();
}

criterion_group!(benches, update);
criterion_main!(benches);
