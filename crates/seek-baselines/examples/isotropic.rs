//! OTTO's isotropic benchmark (SPEC section 10) for infotaxis and space-aware infotaxis,
//! run with the episode simulator: mean steps to find the source with a 95% confidence
//! interval, and the time per decision (inside `Policy::plan`, and per step of the whole
//! loop).
//!
//! ```sh
//! cargo run --release -p seek-baselines --example isotropic -- --episodes 10000 --threads 2
//! ```
//!
//! Options: `--episodes N` (default 1000), `--threads T` (default 1), `--seed S` (default
//! 2022), `--case isotropic-19|isotropic-53` (default both), `--policy infotaxis|space-aware-infotaxis`
//! (default both). The `seek` runner's `configs/otto-isotropic-*.toml` describe the same
//! scenarios.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use seek_baselines::{Infotaxis, SpaceAwareInfotaxis};
use seek_bayes::ObservationModel;
use seek_core::{Connectivity, Grid, Motion};
use seek_field::{PlumeParams, TruncatedSensor};
use seek_policy::{Plan, Policy, SearchState};
use seek_sim::{
    EpisodeResult, EpisodeSeeds, InitialMeasurement, Placement, Scenario, SourcePlacement,
    run_episode,
};

/// One isotropic case.
struct Case {
    name: &'static str,
    n: usize,
    lambda: f64,
    r_dt: f64,
    categories: u32,
    step_cap: usize,
}

const CASES: [Case; 2] = [
    Case {
        name: "isotropic-19",
        n: 19,
        lambda: 1.0,
        r_dt: 1.0,
        categories: 3,
        step_cap: 642,
    },
    Case {
        name: "isotropic-53",
        n: 53,
        lambda: 3.0,
        r_dt: 2.0,
        categories: 4,
        step_cap: 2188,
    },
];

fn scenario(case: &Case) -> Result<Scenario, Box<dyn std::error::Error>> {
    let grid = Grid::new(case.n, case.n)?;
    let model = ObservationModel::new(
        grid,
        Arc::new(PlumeParams::isotropic(case.lambda, case.r_dt, 1.0).validate()?),
        Arc::new(TruncatedSensor::new(1.0, case.categories)?),
    )?;
    Ok(
        Scenario::new(Arc::new(model), Motion::new(Connectivity::Four, false))
            .with_start(Placement::Center)
            .with_source(SourcePlacement::Posterior)
            .with_initial_measurement(InitialMeasurement::Positive)
            .with_max_steps(case.step_cap)
            .validate()?,
    )
}

/// A policy that counts its decisions and the time spent in them.
#[derive(Debug)]
struct Timed<P> {
    inner: P,
    decisions: AtomicU64,
    nanos: AtomicU64,
}

impl<P: Policy> Policy for Timed<P> {
    fn plan(&self, s: &SearchState<'_>, rng: &mut dyn rand::Rng) -> seek_policy::Result<Plan> {
        let t = Instant::now();
        let plan = self.inner.plan(s, rng);
        let dt = u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.nanos.fetch_add(dt, Ordering::Relaxed);
        self.decisions.fetch_add(1, Ordering::Relaxed);
        plan
    }
}

fn timed<P>(inner: P) -> Timed<P> {
    Timed {
        inner,
        decisions: AtomicU64::new(0),
        nanos: AtomicU64::new(0),
    }
}

/// Mean and 95% confidence half-width (normal approximation) of `xs`.
fn mean_ci(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (mean, 1.96 * (var / n).sqrt())
}

fn arg<T: std::str::FromStr>(args: &[String], key: &str) -> Option<T> {
    args.iter()
        .position(|a| a == key)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let episodes: u64 = arg(&args, "--episodes").unwrap_or(1000);
    let threads: u64 = arg(&args, "--threads").unwrap_or(1).max(1);
    let seed: u64 = arg(&args, "--seed").unwrap_or(2022);
    let only_case: Option<String> = arg(&args, "--case");
    let only_policy: Option<String> = arg(&args, "--policy");
    println!(
        "| case | policy | episodes | found | mean steps (95% CI) | mean steps, found | decisions | us / decision (plan) | us / step (whole loop) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for case in CASES
        .iter()
        .filter(|c| only_case.as_deref().is_none_or(|n| n == c.name))
    {
        let scenario = scenario(case)?;
        let policies: [(&str, Box<dyn PolicyStats>); 2] = [
            ("infotaxis", Box::new(timed(Infotaxis::default()))),
            (
                "space-aware-infotaxis",
                Box::new(timed(SpaceAwareInfotaxis::default())),
            ),
        ];
        for (name, policy) in policies
            .iter()
            .filter(|(n, _)| only_policy.as_deref().is_none_or(|p| p == *n))
        {
            let clock = Instant::now();
            let results: Vec<EpisodeResult> = std::thread::scope(|scope| {
                let handles: Vec<_> = (0..threads)
                    .map(|t| {
                        let (scenario, policy) = (&scenario, &policy);
                        scope.spawn(move || {
                            (t..episodes)
                                .step_by(threads as usize)
                                .map(|e| {
                                    let seeds = EpisodeSeeds::derive(seed, case.name, name, e);
                                    run_episode(scenario, policy.as_policy(), seeds)
                                        .expect("episode")
                                })
                                .collect::<Vec<_>>()
                        })
                    })
                    .collect();
                handles
                    .into_iter()
                    .flat_map(|h| h.join().expect("worker"))
                    .collect()
            });
            let wall = clock.elapsed();
            let steps: Vec<f64> = results.iter().map(|r| r.trajectory_length as f64).collect();
            let found_steps: Vec<f64> = results
                .iter()
                .filter(|r| r.found)
                .map(|r| r.trajectory_length as f64)
                .collect();
            let (m, ci) = mean_ci(&steps);
            let (mf, cif) = mean_ci(&found_steps);
            let (decisions, nanos) = policy.stats();
            let total_steps: f64 = steps.iter().sum();
            let loop_us: f64 = results.iter().map(|r| r.wall_us as f64).sum::<f64>();
            println!(
                "| {} | {name} | {} | {:.4} | {m:.3} ± {ci:.3} | {mf:.3} ± {cif:.3} | {decisions} | {:.2} | {:.2} |",
                case.name,
                results.len(),
                found_steps.len() as f64 / results.len() as f64,
                nanos as f64 / 1e3 / decisions as f64,
                loop_us / total_steps,
            );
            eprintln!(
                "{} {name}: {} episodes in {:.1} s on {threads} threads",
                case.name,
                results.len(),
                wall.as_secs_f64()
            );
        }
    }
    Ok(())
}

/// A timed policy behind one object type.
trait PolicyStats: Send + Sync {
    fn as_policy(&self) -> &dyn Policy;
    fn stats(&self) -> (u64, u64);
}

impl<P: Policy> PolicyStats for Timed<P> {
    fn as_policy(&self) -> &dyn Policy {
        self
    }
    fn stats(&self) -> (u64, u64) {
        (
            self.decisions.load(Ordering::Relaxed),
            self.nanos.load(Ordering::Relaxed),
        )
    }
}
