//! Perseus in the source's offset from the robot (`frame = "offset"`): one set of alpha
//! vectors shared by every robot cell, each alpha a value of the offset `d = s - x` of the
//! source `s` from the robot `x`, as Heinonen et al. (PRE 2023) and Loisy & Heinonen (EPJ E
//! 2023) solve these searches.
//!
//! Where the field's likelihood depends on the source's offset only (a plume with or
//! without wind, no walls in the field), a conditional plan "step by `delta`, then follow
//! plan `i_z` after outcome `z`" has a cost that depends on the offset only too, in a world
//! without walls:
//!
//! ```text
//! alpha(d) = 1 + m(d') sum_z L(z | d') alpha_{i_z}(d'),   d' = d - delta,
//! m(d') = 1 - detection [d' = 0]
//! ```
//!
//! and the value of a belief `b` with the robot at `x` is `V(x, b) = min_i sum_s b(s)
//! alpha_i(s - x)`. Every belief point, wherever its robot stands, then teaches the one set:
//! the data each cell's own set lacks in the exact frame. The price is the walls: a plan
//! is valued as if it could step off the grid, and the steps of a backup are the robot's
//! legal steps at the point only. The offsets span `(2W - 1) x (2H - 1)` (every offset of
//! a source from a robot on the grid); a backup's continuation that would leave that range
//! (only a plan that has left the grid reaches it) is valued at the largest first-visit
//! step of the initial plans, so such plans are never preferred.
//!
//! The initial set is the plans "walk to the offset `c` (along x, then along y), then
//! spiral out" (one step along +x, one along +y, two along -x, two along -y, three along
//! +x, ...) for every `c` of even coordinates, each offset valued at the step the plan
//! first enters it; they stay in every stage's set, so that a belief no point resembles is
//! still valued no worse than walking to some offset and spiralling (without them a search
//! could loop by a wall on beliefs whose plans all leave the grid). Every later alpha is
//! the exact cost, in the world without walls, of a plan built from them (but for the
//! continuations out of range above), so the values only fall from stage to stage.
//!
//! A stage is Perseus's (Spaan & Vlassis, JAIR 2005) on the one set: belief points drawn in
//! turn from those whose value has not yet improved on the last stage's, each backed up
//! (the backup kept, or else the last stage's best alpha there) and every point's value
//! lowered by it, until every point has improved or kept its value. The draws come from one
//! ChaCha8 stream per round and stage; the points' values are computed in parallel chunks
//! and gathered in point order, so the sets are the same on every thread count.
//!
//! Such a stage costs the set's size squared times the cells: every backup searches the
//! whole set for each successor and outcome, and lowers every point's value. With
//! `backup = "cell"` a backup searches, for a successor `x'`, only the alphas that were
//! best at the belief points whose robot stands at `x'` (the whole set where none does),
//! and lowers only the values of the points still to improve (a point that has improved
//! keeps that value for the stage: an upper bound of its value under the stage's set). A
//! point whose backup is worse keeps the alpha its value came from. Every alpha is still
//! the cost of a plan, so the values stay upper bounds that only fall; the backups are
//! those of a smaller search, not Perseus's.
//!
//! A decision searches the whole set for each successor and outcome too, its cost the
//! set's size. With `decision = "cell"` it searches, for a successor `x'`, the alphas best
//! at the last stage's points whose robot stands at `x'` (the whole set where none does):
//! the points per cell instead of the set's size, and, where a successor's belief is one of
//! the points there, the plan the whole set would pick. With `continuations = true` a
//! decision searches instead every plan the set's plans continue with, recomputed from the
//! links the solve records (`plans.rs`).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use seek_bayes::ObservationModel;
use seek_core::{Cell, Grid, Motion};

use crate::PerseusParams;
use crate::perseus::Backup;
pub(crate) use plans::Plans;
use search::Candidates;

/// Relative tolerance of the check that the field's likelihood depends on the offset only.
const INVARIANCE_TOLERANCE: f64 = 1e-12;

/// The sets' values converge when no belief point's value falls by more than this (steps)
/// over [`CALM_STAGES`] stages in a row (a stage whose first drawn point's backup improves
/// nothing keeps every value, by chance: the set is small and each point drawn ends it).
const CONVERGED: f64 = 1e-9;

/// Stages in a row without a fall that end the solve.
const CALM_STAGES: usize = 10;

/// Relative tolerance of the check that a file's progress is its set's.
const PROGRESS_TOLERANCE: f64 = 1e-9;

/// Which stages a round runs: `from` on (0 for a round's first solve), of round `round`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Stages {
    pub(crate) round: usize,
    pub(crate) from: usize,
}

/// The shared alpha-vector set over offsets, and the offset likelihoods.
#[derive(Debug)]
pub(crate) struct OffsetSets {
    grid: Grid,
    /// Offset grid width `2W - 1`.
    ow: usize,
    /// Offsets, `(2W - 1)(2H - 1)`.
    len: usize,
    detection: f64,
    outcomes: usize,
    /// `L(z | d)` at `[z * len + index(d)]`.
    likelihood: Vec<f64>,
    /// The alpha vectors, concatenated (`len` values each).
    alphas: Vec<f64>,
    /// The value of a continuation outside the offset range.
    outside: f64,
    /// The initial plans, the set's first alphas in every stage.
    initial: usize,
    /// For each robot cell, the alphas best at the last stage's points there (increasing
    /// indices): what a decision with `decision = "cell"` searches.
    by_cell: Vec<Vec<usize>>,
    /// Where the last round's stages stand, what a solve of more stages goes on from.
    progress: Progress,
    /// With `continuations = true`, the plans behind the set, whose closure decisions
    /// search.
    plans: Option<Plans>,
}

/// Where a round's stages stand after its last stage: what a solve of more stages of the
/// same round needs beyond the set to go on as if it had never stopped.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct Progress {
    /// Each belief point's best alpha (its index in the set) and value, in point order: with
    /// `backup = "cell"` the first value that improved on the stage before, which the set
    /// alone does not give back.
    pub(crate) bests: Vec<(usize, f64)>,
    /// Stages in a row, at the end, that lowered no point's value by more than
    /// [`CONVERGED`]; the solve stops at [`CALM_STAGES`].
    pub(crate) calm: usize,
}

impl Progress {
    /// Whether the stages stopped because the values converged.
    pub(crate) fn converged(&self) -> bool {
        self.calm >= CALM_STAGES
    }
}

impl OffsetSets {
    /// The offset likelihoods of `model` and the initial plans.
    ///
    /// # Errors
    /// A field whose likelihood is not a function of the source's offset from the robot
    /// (to [`INVARIANCE_TOLERANCE`]).
    pub(crate) fn new(model: &ObservationModel, detection: f64) -> Result<Self, String> {
        let grid = model.grid();
        let (w, h) = (grid.width(), grid.height());
        let (ow, oh) = (2 * w - 1, 2 * h - 1);
        let len = ow * oh;
        let outcomes = model.outcome_count() as usize;
        let mut likelihood = vec![f64::NAN; outcomes * len];
        // The four corners' likelihoods cover every offset.
        let corners = [
            Cell::new(0, 0),
            Cell::new(w - 1, 0),
            Cell::new(0, h - 1),
            Cell::new(w - 1, h - 1),
        ];
        for z in 0..outcomes {
            for &at in &corners {
                let rows = model.likelihoods(z as u32, at);
                for y in 0..h {
                    let base = z * len + row_start(w, h, at, y);
                    likelihood[base..base + w].copy_from_slice(rows.row(y));
                }
            }
        }
        let sets = Self {
            grid,
            ow,
            len,
            detection,
            outcomes,
            likelihood,
            alphas: Vec::new(),
            outside: 0.0,
            initial: 0,
            by_cell: vec![Vec::new(); grid.len()],
            progress: Progress::default(),
            plans: None,
        };
        // Every robot cell's likelihood must be the table's, shifted.
        for at in grid.cells() {
            if let Some((z, source, got, want)) = sets.mismatch(model, at) {
                return Err(format!(
                    "perseus: frame = \"offset\" needs a likelihood that depends only on the source's offset from the robot; outcome {z} with the robot at ({}, {}) and the source at ({}, {}) is {got}, at the same offset from a corner {want}",
                    at.x, at.y, source.x, source.y
                ));
            }
        }
        let (alphas, outside) = initial_set(w, h);
        Ok(Self {
            initial: alphas.len() / len,
            alphas,
            outside,
            ..sets
        })
    }

    /// The first outcome and source where `model`'s likelihood with the robot at `at`
    /// differs from the table's by more than [`INVARIANCE_TOLERANCE`], with both values.
    fn mismatch(&self, model: &ObservationModel, at: Cell) -> Option<(usize, Cell, f64, f64)> {
        let (w, h) = (self.grid.width(), self.grid.height());
        for z in 0..self.outcomes {
            let rows = model.likelihoods(z as u32, at);
            let l = self.lik(z);
            for y in 0..h {
                let base = row_start(w, h, at, y);
                for (x, (&got, &want)) in rows.row(y).iter().zip(&l[base..base + w]).enumerate() {
                    if (got - want).abs() > INVARIANCE_TOLERANCE * want.abs().max(got.abs()) {
                        return Some((z, Cell::new(x, y), got, want));
                    }
                }
            }
        }
        None
    }

    /// Whether `model`'s likelihood with the robot at `at` is the table's.
    pub(crate) fn same_likelihood(&self, model: &ObservationModel, at: Cell) -> bool {
        model.outcome_count() as usize == self.outcomes && self.mismatch(model, at).is_none()
    }

    /// `L(z | .)` over the offsets.
    fn lik(&self, z: usize) -> &[f64] {
        &self.likelihood[z * self.len..(z + 1) * self.len]
    }

    /// Alpha vectors in the set.
    pub(crate) fn alpha_count(&self) -> usize {
        self.alphas.len() / self.len
    }

    /// The offset likelihoods, `L(z | d)` at `[z * len + index(d)]`.
    pub(crate) fn likelihood(&self) -> &[f64] {
        &self.likelihood
    }

    /// What a solution file keeps: the alphas, concatenated, the decisions' per-cell lists
    /// and where the stages stand (the rest is rebuilt from the model).
    pub(crate) fn kept(&self) -> (&[f64], &[Vec<usize>], &Progress) {
        (&self.alphas, &self.by_cell, &self.progress)
    }

    /// The solved sets read back into these initial ones.
    ///
    /// # Errors
    /// Alphas that are not whole vectors over the offsets or do not begin with these
    /// initial plans, per-cell lists not one per robot cell of increasing alpha indices, or
    /// a progress naming an alpha beyond the set.
    pub(crate) fn restore(
        &mut self,
        alphas: Vec<f64>,
        by_cell: Vec<Vec<usize>>,
        progress: Progress,
    ) -> Result<(), String> {
        let head = self.initial * self.len;
        if alphas.len() % self.len != 0 || alphas.len() < head {
            return Err(format!(
                "{} alpha values are not whole vectors of {} offsets holding the {} initial plans",
                alphas.len(),
                self.len,
                self.initial
            ));
        }
        if alphas[..head]
            .iter()
            .zip(&self.alphas[..head])
            .any(|(a, b)| a.to_bits() != b.to_bits())
        {
            return Err("its first alphas are not this grid's initial plans".into());
        }
        let count = alphas.len() / self.len;
        if by_cell.len() != self.grid.len()
            || by_cell.iter().any(|list| {
                list.windows(2).any(|w| w[0] >= w[1]) || list.last().is_some_and(|&i| i >= count)
            })
        {
            return Err(format!(
                "its decisions' lists are not one per cell ({} cells) of increasing indices below {count}",
                self.grid.len()
            ));
        }
        if progress.bests.iter().any(|&(i, _)| i >= count) {
            return Err(format!(
                "its points' best alphas are not all below the set's {count}"
            ));
        }
        self.alphas = alphas;
        self.by_cell = by_cell;
        self.progress = progress;
        Ok(())
    }

    /// Checks that the progress read from a file is that of these sets on `points`: one best
    /// per point, each value the named alpha's at the point (to [`PROGRESS_TOLERANCE`]).
    /// A stage ends when every point's value is at most its kept one, so a kept value below
    /// what its alpha gives would never end it.
    ///
    /// # Errors
    /// The first point whose kept value is not its alpha's, with both.
    pub(crate) fn check_progress(&self, points: &[(usize, Vec<f64>)]) -> Result<(), String> {
        let bests = &self.progress.bests;
        if bests.len() != points.len() {
            return Err(format!(
                "its progress holds {} points' bests for {} belief points",
                bests.len(),
                points.len()
            ));
        }
        for (k, ((x, b), &(i, kept))) in points.iter().zip(bests).enumerate() {
            let alpha = &self.alphas[i * self.len..(i + 1) * self.len];
            let value = self.dot_at(b, alpha, self.grid.cell(*x));
            if (value - kept).abs() > PROGRESS_TOLERANCE * value.abs().max(1.0) {
                return Err(format!(
                    "its progress is not its set's: belief point {k} keeps the value {kept}, its alpha {i} gives {value}"
                ));
            }
        }
        Ok(())
    }

    /// `V(x, b)`.
    pub(crate) fn value_at(&self, x: Cell, b: &[f64]) -> f64 {
        self.argmin(b, x).1
    }

    /// For each outcome `z` in turn, the weights `b(s) m(s - next) L(z | s - next)` of the
    /// step to `next`, with `next`, pushed onto `queries`.
    fn push_weights(&self, next: Cell, b: &[f64], queries: &mut Vec<(Cell, Vec<f64>)>) {
        let (gw, gh) = (self.grid.width(), self.grid.height());
        for z in 0..self.outcomes {
            let l = self.lik(z);
            let mut w = vec![0.0; self.grid.len()];
            for y in 0..gh {
                let base = row_start(gw, gh, next, y);
                for ((w, b), l) in w[y * gw..(y + 1) * gw]
                    .iter_mut()
                    .zip(&b[y * gw..(y + 1) * gw])
                    .zip(&l[base..base + gw])
                {
                    *w = b * l;
                }
            }
            w[self.grid.index(next)] *= 1.0 - self.detection;
            queries.push((next, w));
        }
    }

    /// `Q(x')` for each successor `x'` of `nexts` in turn: one step there, then the best
    /// plan for each outcome, at the belief `b`, the plans searched in the whole set (for
    /// every successor and outcome in one pass over it), or with `decision = "cell"` among
    /// the alphas best at the last stage's points of the successor's cell (the whole set
    /// where none stands).
    pub(crate) fn step_values(&self, nexts: &[Cell], b: &[f64], decision: Backup) -> Vec<f64> {
        let mut queries = Vec::with_capacity(nexts.len() * self.outcomes);
        for &next in nexts {
            self.push_weights(next, b, &mut queries);
        }
        let found: Vec<(usize, f64)> = match decision {
            Backup::Full => {
                let queries: Vec<(Cell, &[f64])> =
                    queries.iter().map(|(x, w)| (*x, &w[..])).collect();
                self.best_of_set(&queries, self.decision_set(), 0)
            }
            Backup::Cell => queries
                .iter()
                .map(|(x, w)| self.best_among(w, *x, &self.by_cell[self.grid.index(*x)]))
                .collect(),
        };
        // Each successor's summed from 1 in outcome order, as before `decision` existed.
        found
            .chunks_exact(self.outcomes)
            .map(|mine| mine.iter().fold(1.0, |q, (_, v)| q + v))
            .collect()
    }

    /// The alpha of the best legal step from `x` at `b` and the best next plan for each
    /// outcome (module docs), the plans searched among `candidates[next]` for a successor
    /// `next` where given and not empty, else in the whole set.
    fn backup(
        &self,
        x: Cell,
        b: &[f64],
        motion: Motion,
        candidates: Option<&Candidates>,
    ) -> ((isize, isize), Vec<usize>, Vec<f64>) {
        // Every successor's and outcome's weights, then their best alphas: in one parallel
        // pass over the set, or among each successor cell's candidates.
        let successors: Vec<Cell> = motion.successors(self.grid, x).map(|(_, c)| c).collect();
        let mut queries = Vec::with_capacity(successors.len() * self.outcomes);
        for &next in &successors {
            self.push_weights(next, b, &mut queries);
        }
        let found = match candidates {
            None => self.argmins(&queries),
            Some(candidates) => self.candidate_bests(&queries, candidates),
        };
        let mut best: Option<(f64, Cell, Vec<usize>)> = None;
        for (k, &next) in successors.iter().enumerate() {
            let mine = &found[k * self.outcomes..(k + 1) * self.outcomes];
            let q = 1.0 + mine.iter().map(|(_, v)| v).sum::<f64>();
            if best.as_ref().is_none_or(|(bq, _, _)| q < *bq) {
                best = Some((q, next, mine.iter().map(|(i, _)| *i).collect()));
            }
        }
        let (_, next, choice) = best.expect("every cell has a successor");
        let step = (
            next.x as isize - x.x as isize,
            next.y as isize - x.y as isize,
        );
        let children: Vec<&[f64]> = choice
            .iter()
            .map(|&i| &self.alphas[i * self.len..(i + 1) * self.len])
            .collect();
        let alpha = self.continue_with(step, &children);
        (step, choice, alpha)
    }

    /// The alpha of the plan "step by `(dx, dy)`, then follow `children[z]` after outcome
    /// `z`" (module docs).
    fn continue_with(&self, (dx, dy): (isize, isize), children: &[&[f64]]) -> Vec<f64> {
        let (gw, gh) = (self.grid.width() as isize, self.grid.height() as isize);
        let ow = self.ow as isize;
        let oh = 2 * gh - 1;
        let centre = ((gh - 1) * ow + (gw - 1)) as usize;
        let mut alpha = vec![self.outside; self.len];
        for oy in 0..oh {
            let sy = oy - dy;
            if !(0..oh).contains(&sy) {
                continue;
            }
            for ox in 0..ow {
                let sx = ox - dx;
                if !(0..ow).contains(&sx) {
                    continue;
                }
                let from = (sy * ow + sx) as usize;
                let mut v = 0.0;
                for (z, child) in children.iter().enumerate() {
                    v += self.likelihood[z * self.len + from] * child[from];
                }
                if from == centre {
                    v *= 1.0 - self.detection;
                }
                alpha[(oy * ow + ox) as usize] = 1.0 + v;
            }
        }
        alpha
    }

    /// Perseus's stages on `points` (robot cell, normalised belief) until the values
    /// converge or `params.stages` ran (drawing from `params.seed`'s streams); the mean
    /// stage's index in the round, the set's size after it and the mean value of the
    /// `firsts` points then go to `after_stage`, which pauses the round there (its progress
    /// kept, as at its end) when it returns `true`. From
    /// stage `at.from` on, where that is not 0, with the set and progress of a solve that
    /// ran the stages before it on these points: the same stages to the bit as had it not
    /// stopped. Returns the stages run.
    pub(crate) fn solve_round(
        &mut self,
        params: &PerseusParams,
        at: Stages,
        motion: Motion,
        points: &[(usize, Vec<f64>)],
        firsts: &[usize],
        mut after_stage: impl FnMut(usize, usize, f64) -> bool,
    ) -> usize {
        let restrict = params.backup == Backup::Cell;
        let round = at.round;
        // Each point's best alpha of the set, its index and value (or, going on, the last
        // stage's).
        let (mut bests, mut calm) = if at.from == 0 {
            (self.bests(points, &self.alphas), 0)
        } else {
            let progress = std::mem::take(&mut self.progress);
            debug_assert_eq!(progress.bests.len(), points.len());
            (progress.bests, progress.calm)
        };
        let mut values: Vec<f64> = bests.iter().map(|&(_, v)| v).collect();
        // The initial plans stay in every stage's set, so that no belief is valued worse
        // than they value it (module docs).
        let initial = self.alphas[..self.initial * self.len].to_vec();
        let initial_bests = self.bests(points, &initial);
        let mut run = 0;
        let first = if calm < CALM_STAGES {
            at.from
        } else {
            params.stages
        };
        for stage in first..params.stages {
            let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
            rng.set_stream((1 << 63) | ((round as u64) << 32) | stage as u64);
            // Perseus's stage over the backed-up alphas, as without the initial plans;
            // they join the set, and the points' values, at the stage's end.
            // With `backup = "cell"`, the alphas best at some point of each robot cell.
            let candidates = restrict.then(|| self.pack(self.candidates(points, &bests)));
            let mut set = initial.clone();
            let mut links = self.plans.as_ref().map(Plans::begin_stage);
            let mut new_bests = vec![(0, f64::INFINITY); points.len()];
            let mut todo: Vec<usize> = (0..points.len()).collect();
            while !todo.is_empty() {
                let k = todo[rng.random_range(0..todo.len())];
                let (x, b) = &points[k];
                let x = self.grid.cell(*x);
                let (step, choice, mut alpha) = self.backup(x, b, motion, candidates.as_ref());
                let at;
                if self.dot_at(b, &alpha, x) > values[k] {
                    // The backup is worse here than the last stage's best: keep that one
                    // (an initial plan is in the set already). With `backup = "cell"` the
                    // point's value is that of the alpha it names, which is kept.
                    let i = if restrict {
                        bests[k].0
                    } else {
                        self.argmin(b, x).0
                    };
                    alpha = self.alphas[i * self.len..(i + 1) * self.len].to_vec();
                    if i >= self.initial {
                        at = set.len() / self.len;
                        set.extend_from_slice(&alpha);
                        if let (Some(links), Some(plans)) = (&mut links, &self.plans) {
                            links.copy(plans, i);
                        }
                    } else {
                        at = i;
                    }
                } else {
                    at = set.len() / self.len;
                    set.extend_from_slice(&alpha);
                    if let (Some(links), Some(plans)) = (&mut links, &self.plans) {
                        links.made(plans, step, &choice);
                    }
                }
                if restrict {
                    // Only the points still to improve: the others keep the first value
                    // that improved on their last stage's.
                    for (&j, a) in todo.iter().zip(self.values_of(points, &todo, &alpha)) {
                        if a < new_bests[j].1 {
                            new_bests[j] = (at, a);
                        }
                    }
                } else {
                    let by_alpha = self.bests(points, &alpha);
                    for (best, (_, a)) in new_bests.iter_mut().zip(by_alpha) {
                        if a < best.1 {
                            *best = (at, a);
                        }
                    }
                }
                todo.retain(|&j| new_bests[j].1 > values[j]);
            }
            for (best, initial) in new_bests.iter_mut().zip(&initial_bests) {
                if initial.1 < best.1 {
                    *best = *initial;
                }
            }
            let new_values: Vec<f64> = new_bests.iter().map(|&(_, v)| v).collect();
            let fall = values
                .iter()
                .zip(&new_values)
                .map(|(old, new)| old - new)
                .fold(0.0, f64::max);
            self.alphas = set;
            if let (Some(links), Some(plans)) = (links, &mut self.plans) {
                plans.end_stage(links);
            }
            values = new_values;
            bests = new_bests;
            run += 1;
            let start_value =
                firsts.iter().map(|&i| values[i]).sum::<f64>() / firsts.len().max(1) as f64;
            let pause = after_stage(stage, self.alpha_count(), start_value);
            if fall <= CONVERGED {
                calm += 1;
                if calm == CALM_STAGES {
                    break;
                }
            } else {
                calm = 0;
            }
            if pause {
                break;
            }
        }
        self.by_cell = self.candidates(points, &bests);
        self.progress = Progress { bests, calm };
        run
    }

    /// For each robot cell, the indices (increasing, each once) of the alphas `bests` names
    /// as best at the points whose robot stands there.
    fn candidates(&self, points: &[(usize, Vec<f64>)], bests: &[(usize, f64)]) -> Vec<Vec<usize>> {
        let mut lists = vec![Vec::new(); self.grid.len()];
        for ((x, _), &(i, _)) in points.iter().zip(bests) {
            lists[*x].push(i);
        }
        for list in &mut lists {
            list.sort_unstable();
            list.dedup();
        }
        lists
    }
}

/// The index in the offset grid of the offset of grid cell `(0, y)` from the robot `at`:
/// row `y`'s offsets from `at` are the `W` entries from there.
#[inline(always)]
fn row_start(w: usize, h: usize, at: Cell, y: usize) -> usize {
    (y + h - 1 - at.y) * (2 * w - 1) + (w - 1 - at.x)
}

/// The initial set (module docs): for every offset `c` of even coordinates, the plan that
/// walks to `c` (along x, then along y) and spirals out from there, each offset valued at
/// the step the plan first enters it; the robot's own offset, never entered again, and
/// every continuation outside the range at the largest of those values, also returned.
fn initial_set(w: usize, h: usize) -> (Vec<f64>, f64) {
    let (ow, oh) = (2 * w - 1, 2 * h - 1);
    let (wi, hi) = (w as isize - 1, h as isize - 1);
    // The spiral over the offsets of any two offsets.
    let (sw, sh) = (2 * ow - 1, 2 * oh - 1);
    let spiral = spiral_alpha(ow, oh);
    let spiral_at =
        |dx: isize, dy: isize| spiral[((dy + 2 * hi) * sw as isize + dx + 2 * wi) as usize];
    debug_assert_eq!(spiral.len(), sw * sh);
    let mut set = Vec::new();
    for cy in (-hi..=hi).filter(|c| c % 2 == 0) {
        for cx in (-wi..=wi).filter(|c| c % 2 == 0) {
            let walk = (cx.abs() + cy.abs()) as f64;
            let mut alpha = vec![0.0; ow * oh];
            for dy in -hi..=hi {
                for dx in -wi..=wi {
                    let on_x = dy == 0 && dx * cx >= 0 && dx.abs() <= cx.abs();
                    let on_y = dx == cx && dy * cy >= 0 && dy.abs() <= cy.abs();
                    alpha[((dy + hi) * ow as isize + dx + wi) as usize] = if on_x {
                        dx.abs() as f64
                    } else if on_y {
                        (cx.abs() + dy.abs()) as f64
                    } else {
                        walk + spiral_at(dx - cx, dy - cy)
                    };
                }
            }
            set.push(alpha);
        }
    }
    let outside = set.iter().flatten().copied().fold(0.0, f64::max);
    let centre = (h - 1) * ow + (w - 1);
    for alpha in &mut set {
        alpha[centre] = outside;
    }
    (set.concat(), outside)
}

/// The square spiral's first-visit step of every offset (module docs).
fn spiral_alpha(w: usize, h: usize) -> Vec<f64> {
    let (ow, oh) = (2 * w as isize - 1, 2 * h as isize - 1);
    let (cx, cy) = (w as isize - 1, h as isize - 1);
    let unit = [(1, 0), (0, 1), (-1, 0), (0, -1)];
    let mut alpha = vec![f64::NAN; (ow * oh) as usize];
    let mut left = alpha.len();
    let (mut x, mut y) = (0_isize, 0_isize);
    let mut t = 0_usize;
    let visit = |x: isize, y: isize, t: usize, alpha: &mut Vec<f64>, left: &mut usize| {
        let (ix, iy) = (x + cx, y + cy);
        if (0..ow).contains(&ix) && (0..oh).contains(&iy) {
            let i = (iy * ow + ix) as usize;
            if alpha[i].is_nan() {
                alpha[i] = t as f64;
                *left -= 1;
            }
        }
    };
    visit(x, y, t, &mut alpha, &mut left);
    let mut run = 1;
    let mut dir = 0;
    while left > 0 {
        for _ in 0..2 {
            let (dx, dy) = unit[dir % 4];
            for _ in 0..run {
                x += dx;
                y += dy;
                t += 1;
                visit(x, y, t, &mut alpha, &mut left);
            }
            dir += 1;
        }
        run += 1;
    }
    alpha
}

mod plans;
mod search;
#[cfg(test)]
mod tests;
