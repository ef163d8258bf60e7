//! Benchmarks of the estimator on 51^2 .. 401^2 grids: the update of eq. (9) beside one
//! plain pass over the same array, the entropy, and the expected-rate map by direct sum and
//! by FFT. Results are written up in `docs/performance.md`.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BatchSize, BenchmarkId, Criterion, criterion_group, criterion_main};
use pulp::{Simd, WithSimd};
use seek_bayes::internal::Engine;
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Grid};
use seek_field::{PlumeParams, PoissonSensor};

const SIZES: [usize; 4] = [51, 101, 201, 401];

/// The paper's no-wind plume with a posterior after a few measurements.
fn setup(n: usize) -> (ObservationModel, Posterior) {
    let grid = Grid::new(n, n).unwrap();
    let model = ObservationModel::new(
        grid,
        Arc::new(PlumeParams::default().validate().unwrap()),
        Arc::new(PoissonSensor::new(5.0).unwrap()),
    )
    .unwrap();
    let mut pi = Posterior::uniform(grid);
    for (k, z) in [0, 1, 0, 2, 0].into_iter().enumerate() {
        pi.update(&model, Cell::new((k * 7) % n, (k * 11) % n), z)
            .unwrap();
    }
    (model, pi)
}

/// Measurements a robot walking a diagonal would take with the source at `(n/4, 3n/4)`.
fn measurements(model: &ObservationModel, n: usize, count: usize) -> Vec<(Cell, u32)> {
    use rand::SeedableRng;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
    let source = Cell::new(n / 4, 3 * n / 4);
    (0..count)
        .map(|k| {
            let at = Cell::new((3 * k) % n, (n - 1) - (2 * k) % n);
            (at, model.sensor().sample(model.rate(source, at), &mut rng))
        })
        .collect()
}

/// `x *= s` over a slice, compiled for the instruction set of the estimator's [`Engine`],
/// which runs the update's passes: the plain pass in the update's own instruction set.
struct Scale<'a> {
    v: &'a mut [f64],
    s: f64,
}

impl WithSimd for Scale<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let s = simd.splat_f64s(self.s);
        let (head, tail) = S::as_mut_simd_f64s(self.v);
        for x in head {
            *x = simd.mul_f64s(*x, s);
        }
        for x in tail {
            *x *= self.s;
        }
    }
}

/// The update of eq. (9) over a realistic sequence of 100 measurements, beside 100 plain
/// passes over the same array: `plain_pass` reads and writes every cell once (scaling,
/// vectorised by the compiler for the baseline instruction set), `plain_pass_engine` the
/// same in the instruction set the update runs in (`Engine::widest`: AVX-512 or AVX2 where
/// the CPU has it),
/// `product_pass` multiplies every cell by its likelihood (the unnormalised Bayes product);
/// the ratios are the cost of one update in plain passes.
fn update(c: &mut Criterion) {
    let mut group = c.benchmark_group("update_x100");
    for n in SIZES {
        let (model, pi) = setup(n);
        let seq = measurements(&model, n, 100);
        for &(_, z) in &seq {
            let _ = model.likelihood_table(z); // build the tables outside the timing
        }
        group.bench_with_input(BenchmarkId::new("eq9", n), &n, |b, _| {
            b.iter_batched_ref(
                || pi.clone(),
                |p| {
                    for &(at, z) in &seq {
                        black_box(p.update(&model, at, z).unwrap());
                    }
                },
                BatchSize::LargeInput,
            );
        });
        group.bench_with_input(BenchmarkId::new("plain_pass", n), &n, |b, _| {
            b.iter_batched_ref(
                || pi.to_vec(),
                |v| {
                    for _ in 0..seq.len() {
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
        group.bench_with_input(BenchmarkId::new("plain_pass_engine", n), &n, |b, _| {
            let engine = Engine::widest();
            b.iter_batched_ref(
                || pi.to_vec(),
                |v| {
                    for _ in 0..seq.len() {
                        engine.run(Scale {
                            v,
                            s: black_box(1.000_000_1),
                        });
                        black_box(&v);
                    }
                },
                BatchSize::LargeInput,
            );
        });
        // The unnormalised Bayes product alone: each cell times its likelihood, in place.
        let at = seq[0].0;
        let table = model.likelihood_table(seq[0].1).unwrap();
        let l: Vec<f64> = (0..n)
            .flat_map(|y| table.window_row(at, y).to_vec())
            .collect();
        group.bench_with_input(BenchmarkId::new("product_pass", n), &n, |b, _| {
            b.iter_batched_ref(
                || pi.to_vec(),
                |v| {
                    for _ in 0..seq.len() {
                        for (x, &w) in v.iter_mut().zip(&l) {
                            *x *= w;
                        }
                        black_box(&v);
                    }
                },
                BatchSize::LargeInput,
            );
        });
    }
    group.finish();
}

fn entropy(c: &mut Criterion) {
    let mut group = c.benchmark_group("entropy");
    for n in SIZES {
        let (_, pi) = setup(n);
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| black_box(black_box(&pi).entropy()));
        });
    }
    group.finish();
}

fn expected_rate_map(c: &mut Criterion) {
    let mut group = c.benchmark_group("expected_rate_map");
    group.sample_size(10);
    for n in SIZES {
        let (model, pi) = setup(n);
        let _ = pi.expected_rate_map_fft(&model).unwrap(); // plan the FFT once
        group.bench_with_input(BenchmarkId::new("fft", n), &n, |b, _| {
            b.iter(|| black_box(pi.expected_rate_map_fft(&model).unwrap()));
        });
        group.bench_with_input(BenchmarkId::new("direct", n), &n, |b, _| {
            b.iter(|| black_box(pi.expected_rate_map_direct(&model).unwrap()));
        });
    }
    group.finish();
}

criterion_group!(benches, update, entropy, expected_rate_map);
criterion_main!(benches);
