//! Time per decision of every baseline on fixed beliefs, wall and CPU, for side-by-side
//! comparison with another implementation timed the same way on the same beliefs (see
//! `docs/performance.md`). The machine this runs on may be shared: CPU time (the thread's
//! time on a core, from Linux's `/proc/thread-self/schedstat`; wall time elsewhere) is the
//! figure to compare.
//!
//! Beliefs: OTTO's isotropic protocol after a first hit `h0 = 1` at the centre ("start"),
//! and after five further moves (+x, +x, +y, +y, +x) with hits 0, 1, 0, 0, 1 ("5 steps"), as
//! in `benches/decision.rs`.
//!
//! ```sh
//! cargo run --release -p seek-baselines --example decision_time
//! ```

use std::sync::Arc;
use std::time::{Duration, Instant};

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::{Entrotaxis, ExpectedRate, Infotaxis, SpaceAwareInfotaxis};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{PlumeParams, TruncatedSensor};
use seek_policy::{Costs, Policy, SearchState};

/// Nanoseconds this thread has run on a CPU, if the kernel says.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// Best (smallest) wall and CPU time per call over `repeats` runs of `n` calls.
fn time(n: u32, repeats: u32, mut f: impl FnMut()) -> (Duration, Option<Duration>) {
    let (mut wall, mut cpu) = (Duration::MAX, None::<Duration>);
    for _ in 0..repeats {
        let (w0, c0) = (Instant::now(), thread_cpu_ns());
        for _ in 0..n {
            f();
        }
        wall = wall.min(w0.elapsed() / n);
        if let (Some(c0), Some(c1)) = (c0, thread_cpu_ns()) {
            let c = Duration::from_nanos((c1 - c0) / u64::from(n));
            cpu = Some(cpu.map_or(c, |b| b.min(c)));
        }
    }
    (wall, cpu)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let policies: [(&str, Box<dyn Policy>); 4] = [
        ("infotaxis", Box::new(Infotaxis::default())),
        (
            "space-aware-infotaxis",
            Box::new(SpaceAwareInfotaxis::default()),
        ),
        ("entrotaxis", Box::new(Entrotaxis::default())),
        ("expected-rate", Box::new(ExpectedRate::default())),
    ];
    println!("| case | belief | policy | wall us / decision | CPU us / decision |");
    println!("|---|---|---|---|---|");
    for (name, n, lambda, r_dt, k, calls) in [
        ("isotropic-19", 19, 1.0, 1.0, 3, 20_000),
        ("isotropic-53", 53, 3.0, 2.0, 4, 4_000),
    ] {
        let grid = Grid::new(n, n)?;
        let model = ObservationModel::new(
            grid,
            Arc::new(PlumeParams::isotropic(lambda, r_dt, 1.0).validate()?),
            Arc::new(TruncatedSensor::new(1.0, k)?),
        )?;
        let c = grid.center();
        for belief in ["start", "5 steps"] {
            let mut pi = Posterior::uniform_except(grid, &[c])?;
            pi.update(&model, c, 1)?;
            let mut robot = c;
            if belief == "5 steps" {
                for (dx, dy, z) in [(1, 0, 0), (2, 0, 1), (2, 1, 0), (2, 2, 0), (3, 2, 1)] {
                    robot = Cell::new(c.x + dx, c.y + dy);
                    pi.observe_absence(robot, 1.0)?;
                    pi.update(&model, robot, z)?;
                }
            }
            let visits = VisitCounts::new(grid);
            let motion = Motion::new(Connectivity::Four, false);
            let state = SearchState::new(&model, motion, &pi, robot, &visits)?
                .with_costs(Costs {
                    move_time: 1.0,
                    measurement_time: 1.0,
                })
                .with_measurements_taken(1);
            let mut rng = Pcg64Mcg::seed_from_u64(1);
            for (pname, policy) in &policies {
                policy.plan(&state, &mut rng)?; // builds the model's tables
                let (wall, cpu) = time(calls, 7, || {
                    std::hint::black_box(policy.plan(&state, &mut rng).expect("plan"));
                });
                let cpu = cpu.map_or("n/a".to_string(), |c| {
                    format!("{:.2}", c.as_secs_f64() * 1e6)
                });
                println!(
                    "| {name} | {belief} | {pname} | {:.2} | {cpu} |",
                    wall.as_secs_f64() * 1e6
                );
            }
        }
    }
    Ok(())
}
