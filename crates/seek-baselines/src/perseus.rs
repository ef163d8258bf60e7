//! `perseus`: a point-based value iteration of the search's Bellman equation (Perseus,
//! Spaan & Vlassis, JAIR 2005), solved once per scenario on beliefs the search reaches and
//! then used one step ahead (or, with `decision = "plan"`, followed plan by plan).
//!
//! The search is a POMDP whose cost is the number of steps: with the robot in cell `x` and
//! the belief `b` over the source (the robot's cell is observed, only the source is hidden),
//!
//! ```text
//! V(x, b) = min over the successors x' of x of
//!           1 + sum_z min_i sum_s b(s) m_x'(s) L(z | x', s) alpha_{x', i}(s),
//! m_x'(s) = 1 - detection [s = x']        (arriving on the source finds it: no cost left)
//! ```
//!
//! where `V(x', .)` is represented, as in every point-based solver, by a set of alpha
//! vectors per robot cell: `V(x', b) = min_i b . alpha_{x', i}`, each alpha the expected
//! steps of one conditional plan for every source cell. A backup at a belief point builds
//! the alpha of "take the best step, then the best plan of the next set for each outcome":
//!
//! ```text
//! alpha(s) = 1 + m_x'(s) sum_z L(z | x', s) alpha_{x', i*_z}(s)
//! ```
//!
//! Perseus backs up belief points drawn at random until every point's value has improved
//! (or kept) over the last stage, which keeps the sets small. Each alpha is the exact cost
//! of a plan the robot can follow, so every value is an upper bound on the optimal one and
//! only falls from stage to stage. The first stage's alpha of a cell is the cost of an
//! open-loop sweep of the grid from it (first up its column to row 0, across to column 0,
//! then row by row, back and forth): the first visit of each cell, in steps.
//!
//! The belief points are every belief of `episodes` searches per round simulated in belief
//! space from the uniform prior over every cell but the start: the first measurement drawn
//! from the predictive (conditioned on a hit with `first_measurement = "positive"`, the
//! isotropic benchmark's protocol), the steps by space-aware infotaxis in the first round
//! and by the solution so far in each later one (belief expansion: the points come to hold
//! the beliefs the policy itself meets), a uniformly drawn step with probability
//! `exploration`, the source found on arrival with probability `detection * b(x')` and
//! otherwise the outcomes drawn from the predictive. Each round adds its points and runs
//! up to `stages` stages on all of them. The draws come from ChaCha8 streams of `seed` (one
//! per round, and one per round, stage and cell), and each cell's stage depends only on the
//! last stage's sets, so the solution, hence every decision, is the same on every machine
//! and thread count.
//!
//! The solve runs on the first decision the policy is asked for and is kept for the
//! policy's life (every episode of a run row shares it); a later episode with another
//! start, grid, sensor or field is refused. Its cost grows with the grid's cells squared
//! (the likelihood table, `outcomes x cells x cells` doubles, and every backup's dot
//! products), so the grid is limited to [`MAX_CELLS`] cells.
//!
//! With `frame = "offset"` the sets are one, over the source's offset from the robot and
//! shared by every cell (`perseus_offset.rs`, after Heinonen et al., PRE 2023): the same
//! points, backups and policy, every point teaching the one set, plans valued as if the
//! grid had no walls; for a likelihood that depends on the offset only (checked), grids up
//! to [`MAX_OFFSET_CELLS`] cells. There `backup = "cell"` searches each successor's best
//! plan among the alphas best at the points of its cell only, not the whole set, and
//! `decision = "cell"` searches a decision's the same way, among the alphas best at the
//! last stage's points of each successor's cell.
//!
//! With `decision = "plan"`, in either frame, a decision takes the first step of the best
//! plan at the belief, `argmin_i b . alpha_i` (point-based value iteration's own policy, an
//! alpha's action the first step of its plan) instead of looking one step ahead on the
//! sets; in the offset frame, of the best plan whose first step stays on the grid at the
//! robot's cell. The step is read from the alpha: with detection 1 a plan costs exactly 1
//! at the cell it steps to (found there) and at least 2 at every other successor, so the
//! rule needs `scenario.detection = 1` and refuses any other before the solve.
//!
//! With `continuations = true` (offset frame, `decision` `"full"` or `"plan"`) the solve
//! also records how each alpha was made, and a decision searches the set closed under its
//! plans' continuations (`perseus_offset/plans.rs`), so that a plan taken still has its
//! continuations after the step; the solve itself is the same to the bit.

use std::sync::{Arc, OnceLock};

use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use seek_bayes::ObservationModel;
use seek_core::{Cell, Grid, Motion};
use seek_policy::{Plan, Policy, SearchState};

mod file;
mod log;
mod parallel;
mod rounds;

pub(crate) use parallel::{cores, in_parallel};
use rounds::Checkpoints;

use crate::choice::{best_step, one_step};
use crate::perseus_offset::{OffsetSets, Stages};
pub use crate::perseus_params::{Backup, Decision, FirstMeasurement, Frame, PerseusParams};
pub(crate) use crate::perseus_points::fnv1a;
use crate::perseus_points::normalised;

/// The largest grid the solver takes (cells): the likelihood table of a 40 x 40 grid with
/// four outcomes holds 10 million doubles, and every backup costs `cells` multiply-adds per
/// outcome, successor and alpha vector.
pub const MAX_CELLS: usize = 1600;

/// The largest grid the solver takes in the offset frame (cells): isotropic-53's 2,809 and
/// a little more; the belief points, `cells` doubles each, are then what fills memory.
pub const MAX_OFFSET_CELLS: usize = 4096;

/// The most measurement outcomes the solver tabulates.
pub(crate) const MAX_OUTCOMES: u32 = 8;

/// The sets' values converge when no belief point's value falls by more than this (steps)
/// over a stage; the solve then stops before `stages`.
const CONVERGED: f64 = 1e-9;

/// The policy: one step ahead on the solved value sets (module docs).
#[derive(Debug)]
pub struct Perseus {
    params: PerseusParams,
    solution: OnceLock<Result<Arc<Solution>, String>>,
}

impl Perseus {
    /// The policy of checked `params`, not yet solved.
    pub(crate) fn with_params(params: PerseusParams) -> Self {
        Self {
            params,
            solution: OnceLock::new(),
        }
    }

    /// The solution for the scenario of `state`, solved on first use.
    ///
    /// # Errors
    /// A grid over [`MAX_CELLS`], a sensor with more than eight outcomes, or a
    /// state whose scenario is not the one solved for.
    pub fn solution(&self, state: &SearchState<'_>) -> seek_policy::Result<Arc<Solution>> {
        let solved = self
            .solution
            .get_or_init(|| self.solve_or_read(state).map(Arc::new));
        let solution = solved
            .as_ref()
            .map_err(|e| seek_policy::Error::InvalidPlan(e.clone()))?;
        solution.check(state)?;
        Ok(Arc::clone(solution))
    }

    /// The solution of `solution = "path"` when the file exists, else a solve (written
    /// there when the key is given). A solve that cannot be written is kept and used, and
    /// the failure said on the standard error: a run does not lose it for want of a file.
    fn solve_or_read(&self, state: &SearchState<'_>) -> Result<Solution, String> {
        let params = &self.params;
        if params.decision == Decision::Plan && state.detection != 1.0 {
            return Err(format!(
                "perseus: decision = \"plan\" reads each plan's first step from its value, which needs scenario.detection = 1; this one's {}",
                state.detection
            ));
        }
        let Some(path) = &params.solution else {
            let unsolved = Solution::unsolved(params, state)?;
            return Solution::solve_on(unsolved, params, state, None, None);
        };
        let (solution, later) = if path.exists() {
            match file::read(path, params, state)? {
                file::Kept::Whole(solution) => return Ok(solution),
                file::Kept::Fewer(solution) => {
                    eprintln!("{}", file::going_on(path, &solution, params));
                    (solution, None)
                }
                file::Kept::Later(solution, later) => {
                    eprintln!("{}", file::going_on_later(path, &later, params));
                    (solution, Some(later))
                }
            }
        } else {
            (Solution::unsolved(params, state)?, None)
        };
        let mut checkpoints = Checkpoints::to_file(path);
        let solution = Solution::solve_on(solution, params, state, later, Some(&mut checkpoints))?;
        if let Err(e) = file::write(&solution, path, params) {
            eprintln!("{e}; the run goes on with the solve in memory");
        }
        Ok(solution)
    }
}

/// What the solve found: the value sets of every robot cell, and how it got there.
#[derive(Debug)]
pub struct Solution {
    grid: Grid,
    start: Cell,
    detection: f64,
    outcomes: usize,
    /// `L(z | at, s)` at `[(z * n + at) * n + s]`.
    likelihood: Vec<f64>,
    /// The alpha vectors of each robot cell, concatenated (`n` values each); empty in the
    /// offset frame.
    alphas: Vec<Vec<f64>>,
    /// The offset frame's shared set.
    offset: Option<OffsetSets>,
    /// Belief points the solve used.
    pub belief_points: usize,
    /// Stages run (fewer than asked when the values converged).
    pub stages: usize,
    /// The mean over the simulated searches' first belief points of their value: the
    /// expected steps the solution promises from the start.
    pub start_value: f64,
    /// `start_value` after each stage.
    pub stage_values: Vec<f64>,
    /// Whether the last round's stages stopped because the values converged (the cell
    /// frame; the offset frame's sets keep their own count).
    converged: bool,
    /// FNV-1a of the belief points' cells and bits, what a solve of more stages checks its
    /// points against.
    points_hash: u64,
}

impl Solution {
    /// The solve's starting point for the scenario of `state`: its tables and the initial
    /// sets, no stage run (what a solution file is checked against and filled into).
    pub(crate) fn unsolved(
        params: &PerseusParams,
        state: &SearchState<'_>,
    ) -> Result<Self, String> {
        let model = state.model;
        let grid = model.grid();
        let n = grid.len();
        let frame = params.frame;
        let limit = match frame {
            Frame::Cell => MAX_CELLS,
            Frame::Offset => MAX_OFFSET_CELLS,
        };
        if n > limit {
            return Err(format!(
                "perseus: the grid has {n} cells, more than the {limit} the solver takes in the {} frame",
                if frame.is_cell() { "cell" } else { "offset" }
            ));
        }
        let outcomes = model.outcome_count();
        if outcomes > MAX_OUTCOMES {
            return Err(format!(
                "perseus: the sensor has {outcomes} outcomes, more than the {MAX_OUTCOMES} the solver tabulates"
            ));
        }
        let outcomes = outcomes as usize;
        let offset = match frame {
            Frame::Cell => None,
            Frame::Offset => {
                let mut sets = OffsetSets::new(model, state.detection)?;
                if params.continuations {
                    sets.keep_plans();
                }
                Some(sets)
            }
        };
        // The offset frame has its own table.
        let tabulated = if offset.is_some() { 0 } else { n };
        let mut likelihood = vec![0.0; outcomes * tabulated * tabulated];
        for z in 0..outcomes {
            for at in grid.cells().take(tabulated) {
                let rows = model.likelihoods(z as u32, at);
                let base = (z * n + grid.index(at)) * n;
                for y in 0..grid.height() {
                    let w = grid.width();
                    likelihood[base + y * w..base + (y + 1) * w].copy_from_slice(rows.row(y));
                }
            }
        }
        Ok(Self {
            grid,
            start: state.robot,
            detection: state.detection,
            outcomes,
            likelihood,
            alphas: if offset.is_some() {
                Vec::new()
            } else {
                grid.cells()
                    .map(|x| sweep_alpha(grid, state.motion, x))
                    .collect::<Result<_, _>>()?
            },
            offset,
            belief_points: 0,
            stages: 0,
            start_value: 0.0,
            stage_values: Vec::new(),
            converged: false,
            points_hash: 0,
        })
    }

    /// Whether the last round's stages stopped because the values converged: a solve of
    /// more stages would stop where this one did.
    pub(crate) fn converged(&self) -> bool {
        match &self.offset {
            Some(sets) => sets.kept().2.converged(),
            None => self.converged,
        }
    }

    /// Perseus' stages on the points so far, until the values converge or `stages` ran;
    /// from stage `at.from` on where that is not 0 (the sets then those of the stages
    /// before, from which every point's value follows). After each stage its index in the
    /// round, the sets' size and the start's value go to `after_stage`, which pauses the
    /// round there when it returns `true`.
    fn solve_round(
        &mut self,
        params: &PerseusParams,
        at: Stages,
        motion: Motion,
        beliefs: &[(usize, Vec<f64>)],
        firsts: &[usize],
        mut after_stage: impl FnMut(usize, usize, f64) -> bool,
    ) {
        let n = self.grid.len();
        let mut by_cell: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (i, (x, _)) in beliefs.iter().enumerate() {
            by_cell[*x].push(i);
        }
        let round = at.round;
        let mut values: Vec<f64> = beliefs.iter().map(|(x, b)| self.value_at(*x, b)).collect();
        self.converged = false;
        for stage in at.from..params.stages {
            // Each cell's stage reads only the last stage's sets: the cells run on scoped
            // threads of their own (never the caller's thread pool, whose other jobs may be
            // episodes waiting for this very solve), each cell with its own stream, and are
            // gathered in cell order.
            let improved = in_parallel(n, |x| {
                let points = &by_cell[x];
                (!points.is_empty()).then(|| {
                    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
                    rng.set_stream(((round as u64) << 48) | ((stage as u64) << 24) | x as u64);
                    self.improve_cell(x, points, beliefs, &values, motion, &mut rng)
                })
            });
            let mut fall: f64 = 0.0;
            for (x, cell) in improved.into_iter().enumerate() {
                let Some((set, new_values)) = cell else {
                    continue;
                };
                for (&i, v) in by_cell[x].iter().zip(new_values) {
                    fall = fall.max(values[i] - v);
                    values[i] = v;
                }
                self.alphas[x] = set;
            }
            self.stages += 1;
            let start_value =
                firsts.iter().map(|&i| values[i]).sum::<f64>() / firsts.len().max(1) as f64;
            self.stage_values.push(start_value);
            let pause = after_stage(stage, self.alpha_count(), start_value);
            if fall <= CONVERGED {
                self.converged = true;
                break;
            }
            if pause {
                break;
            }
        }
    }

    /// The decision on the sets at `state` (the policy's rule): one step ahead, or with
    /// `decision = "plan"` the first step of the best plan.
    pub(crate) fn decide(
        &self,
        state: &SearchState<'_>,
        tie_tolerance: f64,
        decision: Decision,
    ) -> seek_policy::Result<Plan> {
        let b = normalised(state.posterior);
        let grid = state.model.grid();
        if decision == Decision::Plan {
            let (next, value) = match &self.offset {
                Some(sets) => sets.plan_step(state.robot, &b, state.motion),
                None => self.plan_step(grid.index(state.robot), &b, state.motion),
            };
            return Ok(one_step(next, Some(value)));
        }
        let mut w = vec![0.0; grid.len()];
        best_step(state, tie_tolerance, 1.0, |cells| {
            Ok(match &self.offset {
                Some(sets) => sets.step_values(cells, &b, decision.searched()),
                None => cells
                    .iter()
                    .map(|&c| self.step_value(grid.index(c), &b, &mut w))
                    .collect(),
            })
        })
    }

    /// One Perseus stage at robot cell `x`: the new set, and every point's value under it.
    fn improve_cell(
        &self,
        x: usize,
        points: &[usize],
        beliefs: &[(usize, Vec<f64>)],
        old_values: &[f64],
        motion: Motion,
        rng: &mut ChaCha8Rng,
    ) -> (Vec<f64>, Vec<f64>) {
        let n = self.grid.len();
        let mut set: Vec<f64> = Vec::new();
        let mut values = vec![f64::INFINITY; points.len()];
        let mut todo: Vec<usize> = (0..points.len()).collect();
        while !todo.is_empty() {
            let k = todo[rng.random_range(0..todo.len())];
            let b = &beliefs[points[k]].1;
            let mut alpha = self.backup(x, b, motion);
            if dot(b, &alpha) > old_values[points[k]] {
                // The backup is worse here than the last stage's best: keep that one.
                alpha = self.best_alpha(x, b).to_vec();
            }
            for (j, &i) in points.iter().enumerate() {
                values[j] = values[j].min(dot(&beliefs[i].1, &alpha));
            }
            set.extend_from_slice(&alpha);
            todo.retain(|&j| values[j] > old_values[points[j]]);
        }
        debug_assert_eq!(set.len() % n, 0);
        (set, values)
    }

    /// The alpha vector of the best step from `x` at belief `b` and the best next plan for
    /// each outcome.
    fn backup(&self, x: usize, b: &[f64], motion: Motion) -> Vec<f64> {
        let n = self.grid.len();
        let mut best: Option<(f64, usize, Vec<usize>)> = None;
        let mut w = vec![0.0; n];
        for (_, next) in motion.successors(self.grid, self.grid.cell(x)) {
            let xn = self.grid.index(next);
            let mut choice = Vec::with_capacity(self.outcomes);
            let q = self.step(xn, b, &mut w, |i| choice.push(i));
            if best.as_ref().is_none_or(|(bq, _, _)| q < *bq) {
                best = Some((q, xn, choice));
            }
        }
        let (_, xn, choice) = best.expect("every cell has a successor");
        let mut alpha = vec![0.0; n];
        for (z, &i) in choice.iter().enumerate() {
            let l = self.lik(z, xn);
            let a = &self.alphas[xn][i * n..(i + 1) * n];
            for s in 0..n {
                alpha[s] += l[s] * a[s];
            }
        }
        alpha[xn] *= 1.0 - self.detection;
        for v in &mut alpha {
            *v += 1.0;
        }
        alpha
    }

    /// `L(z | at, .)`.
    fn lik(&self, z: usize, at: usize) -> &[f64] {
        let n = self.grid.len();
        &self.likelihood[(z * n + at) * n..(z * n + at + 1) * n]
    }

    /// The first step of the best plan of cell `x`'s set at the belief `b`, and its value
    /// `b . alpha`: the successor where the plan's alpha is least, 1 exactly (the source
    /// found there on the first step, detection 1; every other successor costs at least 2,
    /// the first step and one more).
    fn plan_step(&self, x: usize, b: &[f64], motion: Motion) -> (Cell, f64) {
        let (i, value) = self.argmin(x, b);
        let n = self.grid.len();
        let alpha = &self.alphas[x][i * n..(i + 1) * n];
        let next = motion
            .successors(self.grid, self.grid.cell(x))
            .map(|(_, c)| c)
            .min_by(|a, c| alpha[self.grid.index(*a)].total_cmp(&alpha[self.grid.index(*c)]))
            .expect("every cell has a successor");
        debug_assert_eq!(alpha[self.grid.index(next)], 1.0);
        (next, value)
    }

    /// The index and value `w . alpha` of the best alpha of cell `x` for the weights `w`.
    fn argmin(&self, x: usize, w: &[f64]) -> (usize, f64) {
        let n = self.grid.len();
        let mut best = (0, f64::INFINITY);
        for (i, a) in self.alphas[x].chunks_exact(n).enumerate() {
            let v = dot(w, a);
            if v < best.1 {
                best = (i, v);
            }
        }
        best
    }

    fn best_alpha(&self, x: usize, b: &[f64]) -> &[f64] {
        let n = self.grid.len();
        let (i, _) = self.argmin(x, b);
        &self.alphas[x][i * n..(i + 1) * n]
    }

    /// `V(x, b)`: the expected steps left of the best plan of the set.
    fn value_at(&self, x: usize, b: &[f64]) -> f64 {
        match &self.offset {
            Some(sets) => sets.value_at(self.grid.cell(x), b),
            None => self.argmin(x, b).1,
        }
    }

    /// `Q(x')`: one step to `next`, then the best plan for each outcome, at the belief `b`.
    fn step_value(&self, next: usize, b: &[f64], w: &mut [f64]) -> f64 {
        self.step(next, b, w, |_| {})
    }

    /// `Q(x')` as [`Solution::step_value`], handing `chosen` the best alpha's index in the
    /// next cell's set for each outcome in turn (the backup's plan).
    fn step(&self, next: usize, b: &[f64], w: &mut [f64], mut chosen: impl FnMut(usize)) -> f64 {
        let mut q = 1.0;
        for z in 0..self.outcomes {
            let l = self.lik(z, next);
            for ((w, b), l) in w.iter_mut().zip(b).zip(l) {
                *w = b * l;
            }
            w[next] *= 1.0 - self.detection;
            let (i, v) = self.argmin(next, w);
            q += v;
            chosen(i);
        }
        q
    }

    /// `V(x, b)` at the robot's cell and belief of `state`: the expected steps left of the
    /// best plan of the sets.
    #[must_use]
    pub fn value(&self, state: &SearchState<'_>) -> f64 {
        self.value_at(self.grid.index(state.robot), &normalised(state.posterior))
    }

    /// Alpha vectors in all cells' sets.
    #[must_use]
    pub fn alpha_count(&self) -> usize {
        match &self.offset {
            Some(sets) => sets.alpha_count(),
            None => self.alphas.iter().map(|a| a.len() / self.grid.len()).sum(),
        }
    }

    /// Whether `state` is of the scenario solved for.
    fn check(&self, state: &SearchState<'_>) -> seek_policy::Result<()> {
        let refuse = |what: String| Err(seek_policy::Error::InvalidPlan(what));
        let model = state.model;
        if model.grid() != self.grid {
            return refuse(format!(
                "perseus: solved on a {} x {} grid, asked about a {} x {} one",
                self.grid.width(),
                self.grid.height(),
                model.grid().width(),
                model.grid().height()
            ));
        }
        if state.detection != self.detection {
            return refuse(format!(
                "perseus: solved with detection {}, asked with {}",
                self.detection, state.detection
            ));
        }
        if state.steps_taken == 0 {
            if state.robot != self.start {
                return refuse(format!(
                    "perseus: solved for searches starting at ({}, {}), asked about one starting at ({}, {}); one start per policy",
                    self.start.x, self.start.y, state.robot.x, state.robot.y
                ));
            }
            if !self.same_model(model) {
                return refuse(
                    "perseus: the field or sensor differs from the one solved for".into(),
                );
            }
        }
        Ok(())
    }

    fn same_model(&self, model: &ObservationModel) -> bool {
        if model.outcome_count() as usize != self.outcomes {
            return false;
        }
        if let Some(sets) = &self.offset {
            return sets.same_likelihood(model, self.start);
        }
        let at = self.grid.index(self.start);
        (0..self.outcomes).all(|z| {
            let rows = model.likelihoods(z as u32, self.start);
            let l = self.lik(z, at);
            (0..self.grid.height()).all(|y| {
                let w = self.grid.width();
                rows.row(y) == &l[y * w..(y + 1) * w]
            })
        })
    }
}

/// `a . b`, in index order.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// The cost of the open-loop sweep from `from` (module docs): the step at which it first
/// enters each cell.
fn sweep_alpha(grid: Grid, motion: Motion, from: Cell) -> Result<Vec<f64>, String> {
    let mut first = vec![f64::NAN; grid.len()];
    let mut path = vec![from];
    let mut at = from;
    while at.y > 0 {
        at = Cell::new(at.x, at.y - 1);
        path.push(at);
    }
    while at.x > 0 {
        at = Cell::new(at.x - 1, at.y);
        path.push(at);
    }
    for y in 0..grid.height() {
        let xs: Vec<usize> = if y % 2 == 0 {
            (0..grid.width()).collect()
        } else {
            (0..grid.width()).rev().collect()
        };
        for x in xs {
            let next = Cell::new(x, y);
            if next != at {
                path.push(next);
                at = next;
            }
        }
    }
    for pair in path.windows(2) {
        if !motion.is_step(pair[0], pair[1]) {
            return Err(format!(
                "perseus: the motion model cannot sweep the grid by single steps ({}, {}) -> ({}, {})",
                pair[0].x, pair[0].y, pair[1].x, pair[1].y
            ));
        }
    }
    for (t, cell) in path.iter().enumerate() {
        let i = grid.index(*cell);
        if first[i].is_nan() {
            first[i] = t as f64;
        }
    }
    Ok(first)
}

impl Policy for Perseus {
    fn plan(&self, state: &SearchState<'_>, _rng: &mut dyn Rng) -> seek_policy::Result<Plan> {
        self.solution(state)?
            .decide(state, self.params.tie_tolerance, self.params.decision)
    }
}
