//! The optimal search on grids small enough to solve by brute force, and how far the
//! benchmark's policies are from it.
//!
//! The isotropic-19 physics (lambda = 1, R dt = 1, three hit categories) on a `W x H` grid,
//! the robot at the centre, the source drawn from the belief after a first measurement
//! conditioned on a hit (the benchmark's protocol, SPEC section 10). For each grid it prints:
//!
//! - the optimal expected steps `V*` by the Bellman equation over every move and outcome,
//!   `V_d(b, x) = min_x' [1 + (1 - p_end) sum_z p(z | x') V_(d-1)(b', x')]`, solved `depth`
//!   steps deep and bracketed at the leaves by two bounds of the steps left: below, the
//!   belief's mean Manhattan distance from the robot (no search walks less); above, the
//!   steps of a fixed sweep that walks to the nearest unvisited cell with mass until none is
//!   left (a plan the robot can follow). The two values bracket `V*`; where they agree to
//!   `1e-9` the optimum is exact.
//! - each policy's own expected steps, by the same recursion following its decisions (every
//!   outcome of every step, no sampling), with the probability still searching at `depth`
//!   steps counted at its lower bound (the mass left is printed).
//!
//! A branch whose probability along its path is below `CUT` is valued by its bounds where
//! it stands (the optimum's bracket stays a bracket; a policy's value stays a lower bound,
//! and the probability so cut is printed as open). Posteriors are memoised on the robot's
//! cell and the multiset of measurements, which determine them (every measured cell is
//! also a visited one) and the probability of reaching them, whatever the order.
//!
//! Environment: `DEPTH` (default 9) steps of the Bellman recursion, `FOLLOW_DEPTH` (40)
//! steps of a policy, `CUT` (`1e-7`). The results are in `docs/results/isotropic.md`.
//!
//! ```sh
//! cargo run --release -p seek-baselines --example optimal_gap -- 3x2 3x3 4x3
//! cargo run --release -p seek-baselines --example optimal_gap -- 4x4
//! ```

use std::collections::HashMap;
use std::sync::Arc;
use std::time::Instant;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::{
    FirstMeasurement, InfotaxisParams, PerseusParams, SpaceAwareInfotaxisParams, TreeSearchParams,
};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{PlumeParams, TruncatedSensor};
use seek_policy::{Policy, SearchState};

type Error = Box<dyn std::error::Error>;

const MOTION: Motion = Motion::new(Connectivity::Four, false);

/// Outcomes below this probability are not branched on (the predictive's round-off).
const NEGLIGIBLE: f64 = 1e-15;

/// A node of the search: the robot's cell and the sorted measurements `cell * Z + z`.
type Key = (u16, Vec<u16>);

struct Search<'m> {
    model: &'m ObservationModel,
    outcomes: u16,
    memo: HashMap<Key, (f64, f64)>,
    /// A branch reached with a smaller probability than this is valued by its bounds.
    cut: f64,
}

impl Search<'_> {
    fn grid(&self) -> Grid {
        self.model.grid()
    }

    fn child_history(&self, history: &[u16], at: Cell, z: usize) -> Vec<u16> {
        let code = self.grid().index(at) as u16 * self.outcomes + z as u16;
        let mut h = history.to_vec();
        let i = h.partition_point(|&c| c <= code);
        h.insert(i, code);
        h
    }

    /// The steps of the nearest-unvisited sweep from `at`: every cell with mass is reached,
    /// and the source is found on the first arrival in its cell.
    fn sweep(&self, pi: &Posterior, at: Cell) -> f64 {
        let grid = self.grid();
        let mut left: Vec<Cell> = grid.cells().filter(|&c| pi.prob(c) > 0.0).collect();
        let (mut here, mut t, mut cost) = (at, 0usize, 0.0);
        while !left.is_empty() {
            let (i, _) = left
                .iter()
                .enumerate()
                .min_by_key(|(_, c)| here.manhattan(**c))
                .expect("a cell is left");
            let target = left[i];
            // Walk x first, then y, crediting every cell with mass first reached on the way.
            while here != target {
                let (dx, dy) = here.offset_to(target);
                here = if dx != 0 {
                    Cell::new((here.x as i64 + dx.signum()) as usize, here.y)
                } else {
                    Cell::new(here.x, (here.y as i64 + dy.signum()) as usize)
                };
                t += 1;
                if let Some(j) = left.iter().position(|&c| c == here) {
                    cost += pi.prob(here) * t as f64;
                    left.swap_remove(j);
                }
            }
        }
        cost
    }

    /// `(below, above)`: bounds of the optimal expected steps from `(pi, at)`.
    fn optimum(
        &mut self,
        pi: &Posterior,
        at: Cell,
        history: &[u16],
        depth: u32,
        reach: f64,
    ) -> (f64, f64) {
        if depth == 0 || reach < self.cut {
            return (pi.mean_distance(at, true), self.sweep(pi, at));
        }
        let key = (self.grid().index(at) as u16, history.to_vec());
        if let Some(&v) = self.memo.get(&key) {
            return v;
        }
        let mut best = (f64::INFINITY, f64::INFINITY);
        for (_, next) in MOTION.successors(self.grid(), at) {
            let p_end = pi.prob(next);
            let mut q = (1.0, 1.0);
            if p_end < 1.0 - 1e-12 {
                let mut absent = pi.clone();
                absent.observe_absence(next, 1.0).expect("mass is left");
                let predictive = absent.predictive(self.model, next).expect("on the grid");
                for (z, &pz) in predictive.iter().enumerate() {
                    if pz <= NEGLIGIBLE {
                        continue;
                    }
                    let mut child = absent.clone();
                    child
                        .update(self.model, next, z as u32)
                        .expect("possible outcome");
                    let h = self.child_history(history, next, z);
                    let w = (1.0 - p_end) * pz;
                    let (lo, hi) = self.optimum(&child, next, &h, depth - 1, reach * w);
                    q.0 += (1.0 - p_end) * pz * lo;
                    q.1 += (1.0 - p_end) * pz * hi;
                }
            }
            best = (best.0.min(q.0), best.1.min(q.1));
        }
        self.memo.insert(key, best);
        best
    }

    /// `(expected steps counting the searches open after `depth` steps at their lower bound,
    /// the probability of those open searches)` for `policy` from `(pi, at)`.
    // The recursion's state is passed down as it changes: the belief, the cell, the visits
    // and the history, with the depth and the path's probability.
    #[allow(clippy::too_many_arguments)]
    fn follow(
        &mut self,
        policy: &dyn Policy,
        pi: &Posterior,
        at: Cell,
        visits: &VisitCounts,
        history: &[u16],
        depth: u32,
        reach: f64,
    ) -> Result<(f64, f64), Error> {
        if depth == 0 || reach < self.cut {
            return Ok((pi.mean_distance(at, true), 1.0));
        }
        let key = (self.grid().index(at) as u16, history.to_vec());
        if let Some(&v) = self.memo.get(&key) {
            return Ok(v);
        }
        let steps_taken = history.len() - 1;
        let state = SearchState::new(self.model, MOTION, pi, at, visits)?
            .with_steps_taken(steps_taken)
            .with_measurements_taken(steps_taken + 1);
        let plan = policy.plan(&state, &mut Pcg64Mcg::seed_from_u64(0))?;
        let next = plan.steps[0];
        let p_end = pi.prob(next);
        let (mut value, mut open) = (1.0, 0.0);
        if p_end < 1.0 - 1e-12 {
            let mut absent = pi.clone();
            absent.observe_absence(next, 1.0)?;
            let predictive = absent.predictive(self.model, next)?;
            let mut seen = visits.clone();
            seen.visit(next);
            for (z, &pz) in predictive.iter().enumerate() {
                if pz <= NEGLIGIBLE {
                    continue;
                }
                let mut child = absent.clone();
                child.update(self.model, next, z as u32)?;
                let h = self.child_history(history, next, z);
                let w = (1.0 - p_end) * pz;
                let (v, o) = self.follow(policy, &child, next, &seen, &h, depth - 1, reach * w)?;
                value += (1.0 - p_end) * pz * v;
                open += (1.0 - p_end) * pz * o;
            }
        }
        self.memo.insert(key, (value, open));
        Ok((value, open))
    }
}

fn main() -> Result<(), Error> {
    let depth: u32 = std::env::var("DEPTH").map_or(Ok(9), |s| s.parse())?;
    let follow_depth: u32 = std::env::var("FOLLOW_DEPTH").map_or(Ok(40), |s| s.parse())?;
    let cut: f64 = std::env::var("CUT").map_or(Ok(1e-7), |s| s.parse())?;
    let sizes: Vec<String> = std::env::args().skip(1).collect();
    let sizes = if sizes.is_empty() {
        vec!["3x3".to_string()]
    } else {
        sizes
    };
    println!(
        "| grid | V* below | V* above | depth | policy | its expected steps | open at {follow_depth} steps | gap to V* above |"
    );
    println!("|---|---:|---:|---:|---|---:|---:|---:|");
    for size in sizes {
        let (w, h) = size
            .split_once('x')
            .ok_or_else(|| format!("a size is WxH, got {size}"))?;
        let grid = Grid::new(w.parse()?, h.parse()?)?;
        let model = ObservationModel::new(
            grid,
            Arc::new(PlumeParams::isotropic(1.0, 1.0, 1.0).validate()?),
            Arc::new(TruncatedSensor::new(1.0, 3)?),
        )?;
        let start = grid.center();
        let prior = Posterior::uniform_except(grid, &[start])?;
        let first = prior.predictive(&model, start)?;
        let hit: f64 = first[1..].iter().sum();
        let mut search = Search {
            model: &model,
            outcomes: model.outcome_count() as u16,
            memo: HashMap::new(),
            cut,
        };
        // The start's beliefs after each first hit, with their weights given a hit.
        let starts: Vec<(f64, Posterior, Vec<u16>)> = (1..first.len())
            .filter(|&z| first[z] > NEGLIGIBLE)
            .map(|z| {
                let mut pi = prior.clone();
                pi.update(&model, start, z as u32)
                    .expect("a hit is possible");
                (first[z] / hit, pi, search.child_history(&[], start, z))
            })
            .collect();
        let clock = Instant::now();
        let (mut lo, mut hi) = (0.0, 0.0);
        for (w, pi, history) in &starts {
            let (l, u) = search.optimum(pi, start, history, depth, *w);
            lo += w * l;
            hi += w * u;
        }
        eprintln!(
            "{size}: optimum in {:.1} s, {} nodes",
            clock.elapsed().as_secs_f64(),
            search.memo.len()
        );
        let perseus = PerseusParams {
            episodes: 1000,
            stages: 200,
            exploration: 0.3,
            first_measurement: FirstMeasurement::Positive,
            ..PerseusParams::default()
        };
        let policies: Vec<(&str, Box<dyn Policy>)> = vec![
            (
                "infotaxis",
                Box::new(InfotaxisParams::default().validate()?),
            ),
            (
                "space-aware infotaxis",
                Box::new(SpaceAwareInfotaxisParams::default().validate()?),
            ),
            (
                "tree search, depth 2",
                Box::new(TreeSearchParams::default().validate()?),
            ),
            (
                "tree search, depth 3",
                Box::new(
                    TreeSearchParams {
                        depth: 3,
                        ..TreeSearchParams::default()
                    }
                    .validate()?,
                ),
            ),
            ("perseus", Box::new(perseus.validate()?)),
        ];
        for (name, policy) in &policies {
            search.memo.clear();
            let (mut value, mut open) = (0.0, 0.0);
            for (w, pi, history) in &starts {
                let visits = VisitCounts::new(grid);
                let (v, o) = search.follow(
                    policy.as_ref(),
                    pi,
                    start,
                    &visits,
                    history,
                    follow_depth,
                    *w,
                )?;
                value += w * v;
                open += w * o;
            }
            println!(
                "| {size} | {lo:.5} | {hi:.5} | {depth} | {name} | {value:.5} | {open:.1e} | {:+.2}% |",
                100.0 * (value - hi) / hi
            );
        }
        search.memo.clear();
    }
    Ok(())
}
