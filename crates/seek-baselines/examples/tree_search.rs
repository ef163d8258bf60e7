//! Tools for choosing the tree search's parameters on OTTO's isotropic cases (SPEC section
//! 10), with the episode simulator directly.
//!
//! ```sh
//! # Fit the "steps" leaf to the steps space-aware infotaxis actually takes: least squares
//! # of the steps left on [1, D, H, 2^(H - 1) - 1/2] at every decision of its episodes.
//! cargo run --release -p seek-baselines --example tree_search -- calibrate --case isotropic-53 --episodes 2000
//! # Compare variants with space-aware infotaxis on the same sources (paired differences).
//! cargo run --release -p seek-baselines --example tree_search -- compare --case isotropic-19 \
//!     --episodes 1000 --variant 'depth = 2' --variant 'depth = 2, offset = 2.0'
//! ```
//!
//! Options: `--case isotropic-19|isotropic-53`, `--episodes N` (default 1000), `--seed S`
//! (default 7, away from the committed runs' seeds), `--threads T` (default 1); each
//! `--variant` is the inside of a TOML inline table of `tree-search` parameters, or
//! `'rollout = M'`: one step of policy improvement over space-aware infotaxis by `M`
//! simulated searches per move (an experiment, not a policy of the crate: its decisions cost
//! milliseconds at isotropic-19 and a tenth of a second at isotropic-53).

use std::sync::{Arc, Mutex};
use std::time::Instant;

use seek_baselines::{SpaceAwareInfotaxis, TreeSearchParams};
use seek_bayes::ObservationModel;
use seek_core::{Cell, Connectivity, Grid, Motion};
use seek_field::{PlumeParams, TruncatedSensor};
use seek_policy::{Plan, Policy, SearchState};
use seek_sim::{
    EpisodeSeeds, InitialMeasurement, Placement, Scenario, SourcePlacement, run_episode,
};

type Error = Box<dyn std::error::Error + Send + Sync>;

fn scenario(case: &str) -> Result<Scenario, Error> {
    let (n, lambda, r_dt, k, cap) = match case {
        "isotropic-19" => (19, 1.0, 1.0, 3, 642),
        "isotropic-53" => (53, 3.0, 2.0, 4, 2188),
        other => return Err(format!("unknown case {other}").into()),
    };
    let grid = Grid::new(n, n)?;
    let model = ObservationModel::new(
        grid,
        Arc::new(PlumeParams::isotropic(lambda, r_dt, 1.0).validate()?),
        Arc::new(TruncatedSensor::new(1.0, k)?),
    )?;
    Ok(
        Scenario::new(Arc::new(model), Motion::new(Connectivity::Four, false))
            .with_start(Placement::Center)
            .with_source(SourcePlacement::Posterior)
            .with_initial_measurement(InitialMeasurement::Positive)
            .with_max_steps(cap)
            .validate()?,
    )
}

/// Space-aware infotaxis recording `(D, H bits)` of the belief at every decision.
#[derive(Debug, Default)]
struct Recorder {
    features: Mutex<Vec<(f64, f64)>>,
}

impl Policy for Recorder {
    fn plan(&self, s: &SearchState<'_>, rng: &mut dyn rand::Rng) -> seek_policy::Result<Plan> {
        let d = s.posterior.mean_distance(s.robot, true);
        let h = s.posterior.entropy_bits();
        self.features.lock().expect("lock").push((d, h));
        SpaceAwareInfotaxis::default().plan(s, rng)
    }
}

/// One step of policy improvement by rollout (Bertsekas): each move's expected steps to the
/// source estimated by `rollouts` simulated searches that take the move and then follow
/// space-aware infotaxis, the source of each drawn from the belief. The same random streams
/// for every move (common random numbers), so the comparison between moves is paired, and
/// space-aware infotaxis's own move is left only for one fewer steps beyond the 95% interval
/// of the paired differences.
#[derive(Debug)]
struct Rollout {
    rollouts: u64,
    cap: usize,
}

impl Rollout {
    /// Steps of one simulated search from the state `s` that first steps to `next`.
    fn simulate(
        &self,
        s: &SearchState<'_>,
        next: Cell,
        rng: &mut rand_pcg::Pcg64,
    ) -> seek_policy::Result<usize> {
        let source = s.posterior.sample(rng);
        let mut posterior = s.posterior.clone();
        let mut visits = s.visits.clone();
        let base = SpaceAwareInfotaxis::default();
        let mut at = next;
        for step in 1..=self.cap {
            if at == source {
                return Ok(step);
            }
            posterior
                .observe_absence(at, 1.0)
                .map_err(|e| seek_policy::Error::InvalidPlan(e.to_string()))?;
            visits.visit(at);
            let z = s.model.sensor().sample(s.model.rate(source, at), rng);
            posterior
                .update(s.model, at, z)
                .map_err(|e| seek_policy::Error::InvalidPlan(e.to_string()))?;
            let state = SearchState::new(s.model, s.motion, &posterior, at, &visits)?;
            at = base.plan(&state, rng)?.steps[0];
        }
        Ok(self.cap)
    }
}

impl Policy for Rollout {
    fn plan(&self, s: &SearchState<'_>, rng: &mut dyn rand::Rng) -> seek_policy::Result<Plan> {
        let seed = rng.next_u64();
        let grid = s.posterior.grid();
        // The base policy's own move, and every move's rollouts on the same streams.
        let own = SpaceAwareInfotaxis::default().plan(s, rng)?.steps[0];
        let runs = |next: Cell| -> seek_policy::Result<Vec<f64>> {
            (0..self.rollouts)
                .map(|m| {
                    let mut r = rand_pcg::Pcg64::new(u128::from(seed), u128::from(m) * 2 + 1);
                    Ok(self.simulate(s, next, &mut r)? as f64)
                })
                .collect()
        };
        let base = runs(own)?;
        let mut best = (0.0, own);
        for (_, next) in s.motion.successors(grid, s.robot) {
            if next == own {
                continue;
            }
            let diff: Vec<f64> = runs(next)?.iter().zip(&base).map(|(a, b)| a - b).collect();
            let (dm, dci) = mean_ci(&diff);
            // Leave the base policy's move only for one better beyond the estimate's noise.
            if dm + dci < 0.0 && dm < best.0 {
                best = (dm, next);
            }
        }
        Ok(Plan::new(vec![best.1]))
    }
}

fn arg<T: std::str::FromStr>(args: &[String], key: &str) -> Option<T> {
    args.iter()
        .position(|a| a == key)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
}

/// Solves the normal equations `A x = b` (symmetric positive definite) by Gaussian
/// elimination with partial pivoting.
fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> [f64; N] {
    for c in 0..N {
        let p = (c..N)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap_or(c);
        a.swap(c, p);
        b.swap(c, p);
        let pivot = a[c];
        for r in c + 1..N {
            let f = a[r][c] / pivot[c];
            for (x, p) in a[r][c..].iter_mut().zip(&pivot[c..]) {
                *x -= f * p;
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; N];
    for r in (0..N).rev() {
        let s: f64 = (r + 1..N).map(|k| a[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / a[r][r];
    }
    x
}

fn calibrate(scenario: &Scenario, case: &str, episodes: u64, seed: u64) -> Result<(), Error> {
    let rec = Recorder::default();
    let mut rows: Vec<([f64; 4], f64)> = Vec::new();
    for e in 0..episodes {
        let seeds = EpisodeSeeds::derive(seed, case, "space-aware-infotaxis", e);
        let r = run_episode(scenario, &rec, seeds)?;
        let feats = std::mem::take(&mut *rec.features.lock().expect("lock"));
        let total = r.trajectory_length as f64;
        for (k, (d, h)) in feats.into_iter().enumerate() {
            rows.push((
                [1.0, d, h, seek_core::math::exp2(h - 1.0) - 0.5],
                total - k as f64,
            ));
        }
    }
    let fit = |cols: &[usize]| -> (Vec<f64>, f64) {
        let n = cols.len();
        let mut a = [[0.0; 4]; 4];
        let mut b = [0.0; 4];
        for (x, y) in &rows {
            for i in 0..n {
                b[i] += x[cols[i]] * y;
                for j in 0..n {
                    a[i][j] += x[cols[i]] * x[cols[j]];
                }
            }
        }
        for (i, row) in a.iter_mut().enumerate().skip(n) {
            row[i] = 1.0;
        }
        let coef = solve(a, b);
        let sse: f64 = rows
            .iter()
            .map(|(x, y)| {
                let p: f64 = (0..n).map(|i| coef[i] * x[cols[i]]).sum();
                (y - p).powi(2)
            })
            .sum();
        (coef[..n].to_vec(), (sse / rows.len() as f64).sqrt())
    };
    println!("{case}: {} decisions of {episodes} episodes", rows.len());
    for (name, cols) in [
        ("1, D", &[0, 1][..]),
        ("1, D, H", &[0, 1, 2][..]),
        ("1, D, 2^(H-1)-1/2", &[0, 1, 3][..]),
        ("1, D, H, 2^(H-1)-1/2", &[0, 1, 2, 3][..]),
        ("D, 2^(H-1)-1/2", &[1, 3][..]),
    ] {
        let (c, rmse) = fit(cols);
        println!("  [{name}]: coefficients {c:.4?}, rms residual {rmse:.3}");
    }
    Ok(())
}

/// Steps of every episode of `policy`.
fn steps(
    scenario: &Scenario,
    case: &str,
    policy: &dyn Policy,
    episodes: u64,
    seed: u64,
    threads: u64,
) -> Result<Vec<f64>, Error> {
    std::thread::scope(|scope| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                scope.spawn(move || -> Result<Vec<(u64, f64)>, Error> {
                    (t..episodes)
                        .step_by(threads as usize)
                        .map(|e| {
                            let seeds = EpisodeSeeds::derive(seed, case, "compare", e);
                            let r = run_episode(scenario, policy, seeds)?;
                            Ok((e, r.trajectory_length as f64))
                        })
                        .collect()
                })
            })
            .collect();
        let mut all = Vec::new();
        for h in handles {
            all.extend(h.join().expect("worker")?);
        }
        all.sort_by_key(|(e, _)| *e);
        Ok(all.into_iter().map(|(_, s)| s).collect())
    })
}

fn mean_ci(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0).max(1.0);
    (m, 1.96 * (v / n).sqrt())
}

fn main() -> Result<(), Error> {
    let args: Vec<String> = std::env::args().collect();
    let case: String = arg(&args, "--case").unwrap_or_else(|| "isotropic-19".into());
    let episodes: u64 = arg(&args, "--episodes").unwrap_or(1000);
    let seed: u64 = arg(&args, "--seed").unwrap_or(7);
    let threads: u64 = arg(&args, "--threads").unwrap_or(1).max(1);
    let scenario = scenario(&case)?;
    match args.get(1).map(String::as_str) {
        Some("calibrate") => calibrate(&scenario, &case, episodes, seed),
        Some("compare") => {
            let variants: Vec<String> = args
                .windows(2)
                .filter(|w| w[0] == "--variant")
                .map(|w| w[1].clone())
                .collect();
            let t = Instant::now();
            let base = steps(
                &scenario,
                &case,
                &SpaceAwareInfotaxis::default(),
                episodes,
                seed,
                threads,
            )?;
            let (m, ci) = mean_ci(&base);
            println!(
                "{case} space-aware-infotaxis: {m:.3} ± {ci:.3} ({:.1} s)",
                t.elapsed().as_secs_f64()
            );
            for v in variants {
                let (label, policy): (String, Box<dyn Policy>) =
                    if let Some(m) = v.strip_prefix("rollout = ") {
                        let rollouts = m.trim().parse()?;
                        let cap = 4 * scenario.max_steps();
                        (v.clone(), Box::new(Rollout { rollouts, cap }))
                    } else {
                        let table: toml::Table = toml::from_str(&format!("p = {{ {v} }}"))?;
                        let params: TreeSearchParams = table["p"].clone().try_into()?;
                        (
                            format!("tree-search {{ {v} }}"),
                            Box::new(params.validate()?),
                        )
                    };
                let t = Instant::now();
                let s = steps(&scenario, &case, policy.as_ref(), episodes, seed, threads)?;
                let (m, ci) = mean_ci(&s);
                let diff: Vec<f64> = s.iter().zip(&base).map(|(a, b)| a - b).collect();
                let (dm, dci) = mean_ci(&diff);
                println!(
                    "{case} {label}: {m:.3} ± {ci:.3}, paired difference {dm:+.3} ± {dci:.3} ({:+.1}%) ({:.1} s)",
                    100.0 * dm / mean_ci(&base).0,
                    t.elapsed().as_secs_f64()
                );
            }
            Ok(())
        }
        _ => Err("usage: tree_search calibrate|compare [options]".into()),
    }
}
