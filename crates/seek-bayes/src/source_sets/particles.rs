//! The particle filter's draws, resampling and moves (resample-move: Gilks & Berzuini,
//! J. R. Stat. Soc. B 63, 2001).

use rand::{Rng, RngExt};
use seek_core::math;

use super::belief::{MOVE_EVERY, SetEstimator, SourceSetBelief};
use crate::ObservationModel;

/// Half the side of the square a local move draws from: 3 cells.
const LOCAL_RADIUS: i64 = 3;

impl SourceSetBelief {
    /// `n` sets drawn from the prior (uniform over sets of distinct cells a source can be
    /// in), equal weights; their log targets are the prior's (zero) and the caller's to fill.
    pub(super) fn draw_from_prior(&mut self, n: usize, rng: &mut dyn Rng) {
        let free: Vec<u32> = (0..self.grid.len())
            .filter(|&i| self.cell_log[i].is_finite())
            .map(|i| u32::try_from(i).unwrap_or(u32::MAX))
            .collect();
        let k = self.unfound;
        self.sets.clear();
        for _ in 0..n {
            let first = self.sets.len();
            while self.sets.len() < first + k {
                let c = free[rng.random_range(0..free.len())];
                if !self.sets[first..].contains(&c) {
                    self.sets.push(c);
                }
            }
        }
        self.weights = vec![1.0 / n as f64; n];
        self.log_target = (0..n)
            .map(|s| {
                self.sets[s * k..(s + 1) * k]
                    .iter()
                    .map(|&c| self.cell_log[c as usize])
                    .sum()
            })
            .collect();
    }

    /// The log target of set `s`: its cells' prior and search factors and every measurement.
    pub(super) fn log_target_of(&self, model: &ObservationModel, s: usize) -> f64 {
        let k = self.unfound;
        self.log_target_with(model, &self.sets[s * k..(s + 1) * k])
    }

    fn log_target_with(&self, model: &ObservationModel, set: &[u32]) -> f64 {
        let mut t: f64 = set.iter().map(|&c| self.cell_log[c as usize]).sum();
        if t == f64::NEG_INFINITY {
            return t;
        }
        for m in &self.history {
            t += m.log_likelihood(model, self.grid, set);
            if t == f64::NEG_INFINITY {
                break;
            }
        }
        t
    }

    /// Resamples and moves when the effective sample size `1 / sum w^2` is under half the
    /// particles, or [`MOVE_EVERY`] measurements after the last move.
    pub(super) fn rejuvenate_if_degenerate(&mut self, model: &ObservationModel, rng: &mut dyn Rng) {
        let SetEstimator::Particles(n) = self.estimator else {
            return;
        };
        let ess = 1.0 / self.weights.iter().map(|w| w * w).sum::<f64>();
        if ess < 0.5 * n as f64 || self.since_move >= MOVE_EVERY {
            self.rejuvenate(model, rng);
        }
    }

    /// Systematic resampling to `n` equal-weight particles, then one move per particle.
    pub(super) fn rejuvenate(&mut self, model: &ObservationModel, rng: &mut dyn Rng) {
        let SetEstimator::Particles(n) = self.estimator else {
            return;
        };
        self.since_move = 0;
        self.resample(n, rng);
        self.move_particles(model, rng);
    }

    /// Systematic resampling (one uniform draw) to `n` particles of equal weight.
    pub(super) fn resample(&mut self, n: usize, rng: &mut dyn Rng) {
        let k = self.unfound;
        let u0: f64 = rng.random::<f64>();
        let mut sets = Vec::with_capacity(n * k);
        let mut log_target = Vec::with_capacity(n);
        let mut acc = 0.0;
        let mut s = 0;
        let last = self.weights.len() - 1;
        for j in 0..n {
            let u = (j as f64 + u0) / n as f64;
            while s < last && acc + self.weights[s] <= u {
                acc += self.weights[s];
                s += 1;
            }
            sets.extend_from_slice(&self.sets[s * k..(s + 1) * k]);
            log_target.push(self.log_target[s]);
        }
        self.sets = sets;
        self.log_target = log_target;
        self.weights = vec![1.0 / n as f64; n];
    }

    /// One Metropolis-Hastings move per particle, of one of its sources chosen at random: to
    /// a cell of the square of side `2 LOCAL_RADIUS + 1` around it or, with probability one
    /// half, anywhere on the grid (both proposals symmetric; a cell off the grid or already
    /// in the set is a rejection). The target is the posterior itself, so the weights stay
    /// equal.
    pub(super) fn move_particles(&mut self, model: &ObservationModel, rng: &mut dyn Rng) {
        let k = self.unfound;
        let grid = self.grid;
        let mut proposal = vec![0u32; k];
        for s in 0..self.weights.len() {
            let j = rng.random_range(0..k);
            let here = grid.cell(self.sets[s * k + j] as usize);
            let target = if rng.random::<bool>() {
                let dx = rng.random_range(-LOCAL_RADIUS..=LOCAL_RADIUS);
                let dy = rng.random_range(-LOCAL_RADIUS..=LOCAL_RADIUS);
                grid.cell_at(here.x as i64 + dx, here.y as i64 + dy)
            } else {
                Some(grid.cell(rng.random_range(0..grid.len())))
            };
            let u: f64 = rng.random::<f64>();
            let Some(target) = target else { continue };
            let c = u32::try_from(grid.index(target)).unwrap_or(u32::MAX);
            let set = &self.sets[s * k..(s + 1) * k];
            if set.contains(&c) || !self.cell_log[c as usize].is_finite() {
                continue;
            }
            proposal.copy_from_slice(set);
            proposal[j] = c;
            let t = self.log_target_with(model, &proposal);
            let current = self.log_target[s];
            if t > f64::NEG_INFINITY && (t >= current || u < math::exp(t - current)) {
                self.sets[s * k + j] = c;
                self.log_target[s] = t;
            }
        }
    }
}
