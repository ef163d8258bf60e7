//! [`SourceSetBelief`]: the sets, their weights, and the three updates.

use rand::Rng;
use seek_core::{Cell, Grid, math};

use crate::{Error, ObservationModel, Posterior, Result};

/// The most sets the exact belief enumerates: 2,000,000 (`C(n, K)` sets of `K` cells among
/// `n`; 16 MB of cells and weights for pairs). Beyond it, [`SetEstimator::Particles`].
pub const EXACT_SET_LIMIT: u64 = 2_000_000;

/// The most sources a belief holds: 8.
pub const MAX_SOURCES: usize = 8;

/// The fewest particles: 10.
pub const MIN_PARTICLES: usize = 10;

/// The most particles: 1,000,000.
pub const MAX_PARTICLES: usize = 1_000_000;

/// The share of the particle filter's marginal spread over every cell a source can still be
/// in, for the policies: 0.1% ([`SourceSetBelief::marginal`]).
pub const PARTICLE_FLOOR: f64 = 1e-3;

/// Measurements after which the particle filter moves its particles even when their weights
/// have not degenerated: 20 (a population collapsed onto one set keeps equal weights, and
/// would otherwise never move again).
pub const MOVE_EVERY: usize = 20;

/// How the belief over source sets is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetEstimator {
    /// Every set with its probability (up to [`EXACT_SET_LIMIT`] sets).
    Exact,
    /// A resample-move particle filter with this many sets.
    Particles(usize),
}

/// One measurement as the belief remembers it, for the particle filter's moves and for
/// sources found later.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Measurement {
    pub(super) at: Cell,
    pub(super) z: u32,
    /// The likelihood exponent it was taken with.
    pub(super) temper: f64,
    /// The rate the found sources give at `at`.
    pub(super) known_rate: f64,
}

/// The joint posterior over the cells of `K` sources whose rates superpose (see the module
/// documentation).
///
/// # Example
/// ```
/// use std::sync::Arc;
/// use rand::SeedableRng;
/// use seek_bayes::{ObservationModel, SetEstimator, SourceSetBelief};
/// use seek_core::{Cell, Grid};
/// use seek_field::{PlumeParams, PoissonSensor};
///
/// let grid = Grid::new(9, 9)?;
/// let model = ObservationModel::new(
///     grid,
///     Arc::new(PlumeParams::default().validate()?),
///     Arc::new(PoissonSensor::new(5.0)?),
/// )?;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
/// let start = Cell::new(4, 4);
/// let mut belief = SourceSetBelief::new(grid, 2, &[start], SetEstimator::Exact, &mut rng)?;
/// assert_eq!(belief.sets(), 80 * 79 / 2);
/// belief.update(&model, start, 3, 1.0, &mut rng)?;
/// let occupancy = belief.occupancy();
/// assert!((occupancy.iter().sum::<f64>() - 2.0).abs() < 1e-12);
/// // A source found at (4, 5): one left to look for.
/// belief.found_at(&model, Cell::new(4, 5), &mut rng)?;
/// assert_eq!((belief.unfound(), belief.found()), (1, &[Cell::new(4, 5)][..]));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct SourceSetBelief {
    pub(super) grid: Grid,
    pub(super) estimator: SetEstimator,
    /// Sources not found yet: the length of every set.
    pub(super) unfound: usize,
    pub(super) found: Vec<Cell>,
    /// Per cell, the log of its prior and search factor: 0 for a cell never searched, `j
    /// ln(1 - p)` after `j` visits that did not find a source, `-inf` for an excluded cell, a
    /// found source's and a cell searched with certain detection.
    pub(super) cell_log: Vec<f64>,
    /// `exp(cell_log)`, kept beside it: the marginal's floor, formed after every visit.
    cell_factor: Vec<f64>,
    pub(super) history: Vec<Measurement>,
    /// The sets, `unfound` cell indices each (ascending for the exact belief).
    pub(super) sets: Vec<u32>,
    /// Their probabilities, summing to one.
    pub(super) weights: Vec<f64>,
    /// Particles only: each set's log target (prior, searches and every measurement), for
    /// the moves.
    pub(super) log_target: Vec<f64>,
    /// Particles only: measurements since the particles last moved.
    pub(super) since_move: usize,
}

impl SourceSetBelief {
    /// The uniform prior over sets of `sources` distinct cells of `grid` outside `excluded`
    /// (the robot's start), held as `estimator` says; a particle filter draws its sets with
    /// `rng`.
    ///
    /// # Errors
    /// `sources` outside `1..=MAX_SOURCES` or not below the cells left, an exact belief of
    /// more than [`EXACT_SET_LIMIT`] sets, a particle count outside
    /// `MIN_PARTICLES..=MAX_PARTICLES`, or an excluded cell off the grid.
    pub fn new(
        grid: Grid,
        sources: usize,
        excluded: &[Cell],
        estimator: SetEstimator,
        rng: &mut dyn Rng,
    ) -> Result<Self> {
        let mut cell_log = vec![0.0; grid.len()];
        for &cell in excluded {
            grid.check(cell)?;
            cell_log[grid.index(cell)] = f64::NEG_INFINITY;
        }
        let free = cell_log.iter().filter(|l| l.is_finite()).count();
        if !(1..=MAX_SOURCES).contains(&sources) || sources >= free.max(1) {
            return Err(Error::SourceSets(format!(
                "the number of sources must be in 1..={MAX_SOURCES} and below the {free} cells a source can be in, got {sources}"
            )));
        }
        let cell_factor = cell_log.iter().map(|&l| math::exp(l)).collect();
        let mut belief = Self {
            grid,
            estimator,
            unfound: sources,
            found: Vec::new(),
            cell_log,
            cell_factor,
            history: Vec::new(),
            sets: Vec::new(),
            weights: Vec::new(),
            log_target: Vec::new(),
            since_move: 0,
        };
        match estimator {
            SetEstimator::Exact => {
                let count = exact_set_count(free, sources);
                if count > EXACT_SET_LIMIT {
                    return Err(Error::SourceSets(format!(
                        "the exact belief holds at most {EXACT_SET_LIMIT} sets, and {sources} sources among {free} cells make {count}: use particles"
                    )));
                }
                belief.enumerate_sets();
            }
            SetEstimator::Particles(n) => {
                if !(MIN_PARTICLES..=MAX_PARTICLES).contains(&n) {
                    return Err(Error::SourceSets(format!(
                        "particles must be in {MIN_PARTICLES}..={MAX_PARTICLES}, got {n}"
                    )));
                }
                belief.draw_from_prior(n, rng);
            }
        }
        Ok(belief)
    }

    /// The grid.
    #[must_use]
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// How the belief is held.
    #[must_use]
    pub fn estimator(&self) -> SetEstimator {
        self.estimator
    }

    /// Sources not found yet.
    #[must_use]
    pub fn unfound(&self) -> usize {
        self.unfound
    }

    /// The sources found so far, in the order they were found.
    #[must_use]
    pub fn found(&self) -> &[Cell] {
        &self.found
    }

    /// Sets held: every one for the exact belief, the particles otherwise.
    #[must_use]
    pub fn sets(&self) -> usize {
        self.weights.len()
    }

    /// The sets with their probabilities, as cells (for tests and for a look inside).
    pub fn iter(&self) -> impl Iterator<Item = (Vec<Cell>, f64)> + '_ {
        let k = self.unfound.max(1);
        self.sets
            .chunks(k)
            .zip(&self.weights)
            .map(|(set, &w)| (set.iter().map(|&i| self.grid.cell(i as usize)).collect(), w))
    }

    /// The occupancy marginal `m(c)`: the probability that an unfound source is in cell `c`,
    /// in row-major order (`y * W + x`); it sums to [`SourceSetBelief::unfound`].
    #[must_use]
    pub fn occupancy(&self) -> Vec<f64> {
        let mut m = vec![0.0; self.grid.len()];
        if self.unfound == 0 {
            return m;
        }
        for (set, &w) in self.sets.chunks(self.unfound).zip(&self.weights) {
            for &i in set {
                m[i as usize] += w;
            }
        }
        m
    }

    /// The occupancy marginal divided by the number of unfound sources: the distribution
    /// policies plan on. With every source found, the uniform posterior.
    ///
    /// The particle filter's marginal is mixed with [`PARTICLE_FLOOR`] of the prior and
    /// search factors (every cell a source can still be in, a searched cell by its `(1 -
    /// p)^j`): the exact marginal is positive on every such cell, a few thousand particles
    /// leave most cells at zero, and a policy far from every particle would see no cell
    /// worth a step (BLMPC's rewards are then zero to rounding, and it circles).
    ///
    /// # Errors
    /// None in practice (the weights are a distribution); the [`Posterior`] constructor's.
    pub fn marginal(&self) -> Result<Posterior> {
        if self.unfound == 0 {
            return Ok(Posterior::uniform(self.grid));
        }
        let mut m = self.occupancy();
        if let SetEstimator::Particles(_) = self.estimator {
            let total: f64 = self.cell_factor.iter().sum();
            if total > 0.0 {
                let k = self.unfound as f64;
                for (mi, fi) in m.iter_mut().zip(&self.cell_factor) {
                    *mi = (1.0 - PARTICLE_FLOOR) * *mi / k + PARTICLE_FLOOR * fi / total;
                }
            }
        }
        Posterior::from_weights(self.grid, &m)
    }

    /// The measurement `z` at `at` with likelihood exponent `temper` (eq. 9, the rates of a
    /// set's sources and of the found ones superposed); the particle filter may then
    /// resample and move with `rng`.
    ///
    /// # Errors
    /// A temper outside `(0, 1]`, a cell off the grid, or a measurement impossible under every
    /// set (the belief is then unchanged).
    pub fn update(
        &mut self,
        model: &ObservationModel,
        at: Cell,
        z: u32,
        temper: f64,
        rng: &mut dyn Rng,
    ) -> Result<()> {
        if !(temper > 0.0 && temper <= 1.0) {
            return Err(Error::Temper(temper));
        }
        self.grid.check(at)?;
        let known_rate = self.found.iter().map(|&f| model.rate(f, at)).sum();
        let measurement = Measurement {
            at,
            z,
            temper,
            known_rate,
        };
        let k = self.unfound.max(1);
        let log_likelihoods: Vec<f64> = if self.unfound == 0 {
            vec![0.0; self.weights.len()]
        } else {
            self.sets
                .chunks(k)
                .map(|set| measurement.log_likelihood(model, self.grid, set))
                .collect()
        };
        if !self.reweight(&log_likelihoods) {
            return Err(Error::ImpossibleMeasurement { z, at });
        }
        self.history.push(measurement);
        self.since_move += 1;
        if let SetEstimator::Particles(_) = self.estimator {
            for (t, l) in self.log_target.iter_mut().zip(&log_likelihoods) {
                *t += l;
            }
            self.rejuvenate_if_degenerate(model, rng);
        }
        Ok(())
    }

    /// A visit of `cell` that did not find a source, with detection probability
    /// `detection`: every set holding `cell` is weighted by `1 - detection`.
    ///
    /// # Errors
    /// A detection outside `[0, 1]`, a cell off the grid, or a belief certain that a source
    /// is in `cell` (unchanged then).
    pub fn observe_absence(
        &mut self,
        model: &ObservationModel,
        cell: Cell,
        detection: f64,
        rng: &mut dyn Rng,
    ) -> Result<()> {
        if !(0.0..=1.0).contains(&detection) {
            return Err(Error::Detection(detection));
        }
        self.grid.check(cell)?;
        if detection == 0.0 || self.unfound == 0 {
            return Ok(());
        }
        let i = u32::try_from(self.grid.index(cell)).unwrap_or(u32::MAX);
        let factor = math::ln(1.0 - detection);
        let log_factors: Vec<f64> = self
            .sets
            .chunks(self.unfound)
            .map(|set| if set.contains(&i) { factor } else { 0.0 })
            .collect();
        if !self.reweight(&log_factors) {
            return Err(Error::Contradiction { cell });
        }
        self.cell_log[i as usize] += factor;
        self.cell_factor[i as usize] = math::exp(self.cell_log[i as usize]);
        if let SetEstimator::Particles(_) = self.estimator {
            for (t, l) in self.log_target.iter_mut().zip(&log_factors) {
                *t += l;
            }
            self.rejuvenate_if_degenerate(model, rng);
        }
        Ok(())
    }

    /// A source found at `cell`: the sets holding it are kept with `cell` taken out, and its
    /// rate joins every measurement's known rate, earlier ones included. A particle filter
    /// left with no particle holding `cell` draws new ones from the prior, weighs them by
    /// everything so far and moves them.
    ///
    /// # Errors
    /// A cell off the grid, no source left to find, or an exact belief in which no set of
    /// positive probability holds `cell` (unchanged then).
    pub fn found_at(
        &mut self,
        model: &ObservationModel,
        cell: Cell,
        rng: &mut dyn Rng,
    ) -> Result<()> {
        self.grid.check(cell)?;
        if self.unfound == 0 {
            return Err(Error::SourceSets(format!(
                "a source found at {cell}, but every source was found"
            )));
        }
        let i = u32::try_from(self.grid.index(cell)).unwrap_or(u32::MAX);
        let k = self.unfound;
        let mut sets = Vec::with_capacity(self.sets.len());
        let mut weights = Vec::with_capacity(self.weights.len());
        let mut log_target = Vec::new();
        for (s, (set, &w)) in self.sets.chunks(k).zip(&self.weights).enumerate() {
            if w > 0.0 && set.contains(&i) {
                sets.extend(set.iter().copied().filter(|&c| c != i));
                weights.push(w);
                if let Some(&t) = self.log_target.get(s) {
                    log_target.push(t);
                }
            }
        }
        let total: f64 = weights.iter().sum();
        let exact = self.estimator == SetEstimator::Exact;
        if exact && !(total > 0.0) {
            return Err(Error::Contradiction { cell });
        }
        self.unfound = k - 1;
        self.found.push(cell);
        self.cell_log[i as usize] = f64::NEG_INFINITY;
        self.cell_factor[i as usize] = 0.0;
        for m in &mut self.history {
            m.known_rate += model.rate(cell, m.at);
        }
        if self.unfound == 0 {
            self.sets.clear();
            self.weights = vec![1.0];
            self.log_target = vec![0.0];
            return Ok(());
        }
        if let SetEstimator::Particles(n) = self.estimator {
            if total > 0.0 {
                // The target of every kept set changes by the found source's rate in every
                // measurement: recomputed rather than corrected.
                self.sets = sets;
                self.weights = weights.iter().map(|w| w / total).collect();
                self.log_target = (0..self.weights.len())
                    .map(|s| self.log_target_of(model, s))
                    .collect();
                self.resample(n, rng);
                self.move_particles(model, rng);
            } else {
                self.draw_from_prior(n, rng);
                self.log_target = (0..n).map(|s| self.log_target_of(model, s)).collect();
                self.weights = normalised_exp(&self.log_target);
                self.rejuvenate(model, rng);
            }
        } else {
            self.sets = sets;
            self.weights = weights.iter().map(|w| w / total).collect();
        }
        Ok(())
    }

    /// Multiplies every weight by `exp(log_factor)` and normalises; `false` (and unchanged)
    /// when nothing would be left.
    fn reweight(&mut self, log_factors: &[f64]) -> bool {
        let top = log_factors
            .iter()
            .zip(&self.weights)
            .filter(|&(_, &w)| w > 0.0)
            .map(|(&l, _)| l)
            .fold(f64::NEG_INFINITY, f64::max);
        if top == f64::NEG_INFINITY {
            return false;
        }
        let new: Vec<f64> = self
            .weights
            .iter()
            .zip(log_factors)
            .map(|(&w, &l)| w * math::exp(l - top))
            .collect();
        let total: f64 = new.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return false;
        }
        self.weights = new.into_iter().map(|w| w / total).collect();
        true
    }

    /// The exact belief's sets: every `unfound`-subset of the cells a source can be in, in
    /// lexicographic order of cell indices, with equal weights.
    fn enumerate_sets(&mut self) {
        let free: Vec<u32> = (0..self.grid.len())
            .filter(|&i| self.cell_log[i].is_finite())
            .map(|i| u32::try_from(i).unwrap_or(u32::MAX))
            .collect();
        let k = self.unfound;
        let mut pick: Vec<usize> = (0..k).collect();
        self.sets.clear();
        loop {
            self.sets.extend(pick.iter().map(|&p| free[p]));
            // The next combination: the last index that can move, moves; the rest follow it.
            let Some(j) = (0..k).rev().find(|&j| pick[j] < free.len() - k + j) else {
                break;
            };
            pick[j] += 1;
            for l in j + 1..k {
                pick[l] = pick[l - 1] + 1;
            }
        }
        let count = self.sets.len() / k;
        self.weights = vec![1.0 / count as f64; count];
    }
}

impl Measurement {
    /// `temper ln p(z | known + sum_{c in set} R_c(at))`.
    pub(super) fn log_likelihood(&self, model: &ObservationModel, grid: Grid, set: &[u32]) -> f64 {
        let rate = self.known_rate
            + set
                .iter()
                .map(|&c| model.rate(grid.cell(c as usize), self.at))
                .sum::<f64>();
        let l = model.sensor().log_likelihood(self.z, rate);
        if l == f64::NEG_INFINITY {
            l
        } else {
            self.temper * l
        }
    }
}

/// `exp(l - max l)`, normalised; all zero when every `l` is `-inf`.
pub(super) fn normalised_exp(log_weights: &[f64]) -> Vec<f64> {
    let top = log_weights
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    if top == f64::NEG_INFINITY {
        return vec![0.0; log_weights.len()];
    }
    let w: Vec<f64> = log_weights.iter().map(|&l| math::exp(l - top)).collect();
    let total: f64 = w.iter().sum();
    w.into_iter().map(|x| x / total).collect()
}

/// `C(n, k)`, saturating.
fn exact_set_count(n: usize, k: usize) -> u64 {
    let mut c: u64 = 1;
    for j in 0..k as u64 {
        c = c.saturating_mul(n as u64 - j) / (j + 1);
    }
    c
}

#[cfg(test)]
mod unit {
    use super::exact_set_count;

    #[test]
    fn set_counts() {
        assert_eq!(exact_set_count(121, 2), 7_260);
        assert_eq!(exact_set_count(121, 3), 287_980);
        assert_eq!(exact_set_count(10_200, 2), 52_014_900);
        assert_eq!(exact_set_count(5, 1), 5);
    }
}
