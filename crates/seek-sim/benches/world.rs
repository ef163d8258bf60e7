//! The puff world's cost per simulated second (SPEC section 12), for the developed plume of
//! `configs/robustness.toml` (150 live puffs on average: a puff a second living 150 s, wind
//! meandering) and for a larger one (10 puffs a second: 1,500 live), and its spin-up.
//!
//! `world/advance-100s/*` steps the world 100 simulated seconds with a measurement window of
//! 5 s every 11 s (a BLMPC-like rhythm of a measurement after a few steps), so the cost per
//! simulated second is the time over 100. `world/spin-up/*` is the exact draw of the
//! developed plume at the episode's start.

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use seek_core::Cell;
use seek_sim::{PuffParams, World};

fn params(puff_rate: f64) -> PuffParams {
    PuffParams {
        puff_rate,
        wind: [0.0, 1.0],
        meander: 0.3,
        meander_time: 30.0,
        puff_lifetime: 150.0,
        growth: 0.05,
        ..PuffParams::default()
    }
}

fn bench(c: &mut Criterion) {
    let source = Cell::new(50, 10);
    let mut group = c.benchmark_group("world");
    for (name, rate) in [("robustness", 1.0), ("dense", 10.0)] {
        let world = params(rate).validate().expect("valid");
        group.bench_function(format!("spin-up/{name}"), |b| {
            b.iter(|| world.begin(source, ChaCha8Rng::seed_from_u64(1)));
        });
        group.bench_function(format!("advance-100s/{name}"), |b| {
            b.iter_batched(
                || world.begin(source, ChaCha8Rng::seed_from_u64(1)),
                |mut run| {
                    let mut noise = ChaCha8Rng::seed_from_u64(2);
                    let mut hits = 0;
                    for k in 0..9 {
                        let from = f64::from(k) * 11.0 + 6.0;
                        hits += run.measure(Cell::new(50, 40 + k as usize), from, 5.0, &mut noise);
                    }
                    run.measure(Cell::new(50, 50), 99.0, 1.0, &mut noise);
                    hits
                },
                criterion::BatchSize::SmallInput,
            );
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
