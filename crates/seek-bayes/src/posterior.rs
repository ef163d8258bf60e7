//! The posterior `pi_k(theta)` over source cells and its update, eq. (9).

use faer::MatRef;
use rand::{Rng, RngExt};
use seek_core::{Cell, Grid, math};

use crate::kernels::{
    Engine, MulAssignRows, ScaleInPlace, dot, mul_into_sum, scale_in_place, scale_into,
};
use crate::model::ObservationModel;
use crate::table::GridRows;
use crate::{Error, Result};

/// Evidence below this takes the log-space path: the linear-space product would lose
/// precision to subnormals or underflow to zero.
const MIN_LINEAR_EVIDENCE: f64 = 1e-280;

/// Whether `likelihood` can never send eq. (9) to the log-space path, so that the prior
/// need not be kept: the evidence `sum pi l` is at least `min l` (the posterior sums to
/// one), and a tabulated likelihood knows its smallest entry.
pub(crate) fn cannot_underflow(likelihood: &GridRows<'_>, mass: f64) -> bool {
    matches!(likelihood, GridRows::Window { table, .. } if table.min() * mass >= 2.0 * MIN_LINEAR_EVIDENCE)
}

/// The posterior distribution `pi_k(theta)` of the source cell: `W x H` probabilities,
/// non-negative and summing to one, stored contiguously in grid index order
/// (`y * W + x`) and viewed as a `faer` matrix (entry `(x, y)`) by [`Posterior::as_mat`].
///
/// Every method that could break that leaves the posterior unchanged and returns an error
/// instead.
///
/// Precision: probabilities are doubles. A cell whose probability falls below the smallest
/// normal double (`2.2e-308`) becomes zero and no later evidence revives it; every other
/// cell is exact to rounding, so the order of measurements does not change the posterior
/// unless such a cell would have mattered later (which measurements drawn from the model
/// make vanishingly unlikely).
#[derive(Debug)]
pub struct Posterior {
    grid: Grid,
    probs: Vec<f64>,
    /// Work space of the update (the unnormalised product), kept to avoid an allocation per
    /// measurement; not part of the value.
    scratch: Vec<f64>,
}

impl Clone for Posterior {
    fn clone(&self) -> Self {
        Self {
            grid: self.grid,
            probs: self.probs.clone(),
            scratch: Vec::new(),
        }
    }

    /// Copies into the existing probabilities (no allocation for a posterior of the same
    /// grid): the source-term episode copies its marginal after every update.
    fn clone_from(&mut self, source: &Self) {
        self.grid = source.grid;
        self.probs.clone_from(&source.probs);
    }
}

impl PartialEq for Posterior {
    fn eq(&self, other: &Self) -> bool {
        self.grid == other.grid && self.probs == other.probs
    }
}

impl Posterior {
    /// The uniform prior `pi_0 = 1 / |X|` (Assumption 3).
    #[must_use]
    pub fn uniform(grid: Grid) -> Self {
        let p = 1.0 / grid.len() as f64;
        Self {
            grid,
            probs: vec![p; grid.len()],
            scratch: Vec::new(),
        }
    }

    /// Uniform over every cell but `excluded` (for example the start cell, where the source
    /// is known not to be).
    ///
    /// # Errors
    /// A cell outside the grid, or every cell excluded.
    pub fn uniform_except(grid: Grid, excluded: &[Cell]) -> Result<Self> {
        let mut weights = vec![1.0; grid.len()];
        for &c in excluded {
            weights[grid.index(grid.check(c)?)] = 0.0;
        }
        Self::from_weights(grid, &weights)
    }

    /// The point mass on `cell`.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn point_mass(grid: Grid, cell: Cell) -> Result<Self> {
        let mut weights = vec![0.0; grid.len()];
        weights[grid.index(grid.check(cell)?)] = 1.0;
        Self::from_weights(grid, &weights)
    }

    /// A prior proportional to `weights`, given in grid index order (`y * W + x`).
    ///
    /// # Errors
    /// [`Error::Prior`] for a wrong length, an entry that is negative, NaN or infinite, or a
    /// zero total.
    pub fn from_weights(grid: Grid, weights: &[f64]) -> Result<Self> {
        if weights.len() != grid.len() {
            return Err(Error::Prior(format!(
                "has {} entries, the grid {} x {} has {} cells",
                weights.len(),
                grid.width(),
                grid.height(),
                grid.len()
            )));
        }
        if let Some((i, &w)) = weights
            .iter()
            .enumerate()
            .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
        {
            return Err(Error::Prior(format!(
                "weight at {} must be finite and >= 0, got {w}",
                grid.cell(i)
            )));
        }
        let total: f64 = weights.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return Err(Error::Prior(format!(
                "weights must have a positive finite sum, got {total}"
            )));
        }
        let probs = weights.iter().map(|w| w / total).collect();
        Ok(Self {
            grid,
            probs,
            scratch: Vec::new(),
        })
    }

    /// The grid.
    #[must_use]
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// `pi(cell)`.
    #[must_use]
    #[inline]
    pub fn prob(&self, cell: Cell) -> f64 {
        self.probs[self.grid.index(cell)]
    }

    /// The probabilities of row `y`, for `x = 0..W`.
    #[must_use]
    #[inline]
    pub fn row(&self, y: usize) -> &[f64] {
        let w = self.grid.width();
        &self.probs[y * w..(y + 1) * w]
    }

    /// The matrix (rows `x`, columns `y`).
    #[must_use]
    pub fn as_mat(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.probs, self.grid.width(), self.grid.height())
    }

    /// The probabilities in grid index order (`y * W + x`).
    #[must_use]
    pub fn to_vec(&self) -> Vec<f64> {
        (0..self.grid.height())
            .flat_map(|y| self.row(y).iter().copied())
            .collect()
    }

    /// The sum of all probabilities (one, up to rounding).
    #[must_use]
    pub fn total(&self) -> f64 {
        (0..self.grid.height())
            .map(|y| self.row(y).iter().sum::<f64>())
            .sum()
    }

    /// An error unless `model` is of this posterior's grid.
    pub(crate) fn check_model(&self, model: &ObservationModel) -> Result<()> {
        crate::check_same_grid(self.grid, model.grid())
    }

    /// Bayes' rule for the measurement `z` taken at `at`, eq. (9):
    /// `pi_k(theta) = pi_{k-1}(theta) p_theta(z | at) / sum_theta' pi_{k-1}(theta') p_theta'(z | at)`.
    ///
    /// Returns the log evidence `ln p_hat_{k-1}(z | at)`. Computed in linear space with the
    /// model's likelihood table when the evidence is comfortably above underflow, and in log
    /// space otherwise, so extreme counts never produce an all-zero or NaN posterior.
    ///
    /// # Errors
    /// A cell outside the grid, an outcome the sensor cannot produce, a model of another
    /// grid, or a measurement impossible under every source with positive probability; the
    /// posterior is then unchanged.
    pub fn update(&mut self, model: &ObservationModel, at: Cell, z: u32) -> Result<f64> {
        self.check_model(model)?;
        self.grid.check(at)?;
        model.check_outcome(z)?;
        let likelihood = model.likelihoods(z, at);
        if cannot_underflow(&likelihood, 1.0) {
            return Ok(self.update_in_place(Engine::widest(), &likelihood));
        }
        if let Some(log_evidence) = self.update_via_scratch(&likelihood) {
            return Ok(log_evidence);
        }
        self.update_in_log_space(&model.log_likelihoods(z, at), z, at)
    }

    /// Eq. (9) with the likelihood raised to `temper` in `(0, 1]` (SPEC section 12's remedy
    /// for a wrong model): `pi_k ~ pi_{k-1} p(z | theta)^temper`, computed in log space. A
    /// tempered update trusts each measurement less, so one hit the model thinks all but
    /// impossible cannot all but zero the true cell; `temper = 1` is [`Posterior::update`]
    /// itself (the same code, the same bits). Returns the log of the tempered evidence.
    ///
    /// # Errors
    /// As [`Posterior::update`], and [`Error::Temper`] for a `temper` outside `(0, 1]`.
    pub fn update_tempered(
        &mut self,
        model: &ObservationModel,
        at: Cell,
        z: u32,
        temper: f64,
    ) -> Result<f64> {
        if temper == 1.0 {
            return self.update(model, at, z);
        }
        if !(temper > 0.0 && temper < 1.0) {
            return Err(Error::Temper(temper));
        }
        self.check_model(model)?;
        self.grid.check(at)?;
        model.check_outcome(z)?;
        let log_likelihood = model.log_likelihoods(z, at);
        let (w, h) = (self.grid.width(), self.grid.height());
        let mut tempered = Vec::with_capacity(self.grid.len());
        for y in 0..h {
            tempered.extend(log_likelihood.row(y).iter().map(|&ll| temper * ll));
        }
        debug_assert_eq!(tempered.len(), w * h);
        let rows = GridRows::Dense {
            grid: self.grid,
            values: tempered,
        };
        self.update_in_log_space(&rows, z, at)
    }

    /// Eq. (9) in two in-place passes: the product `pi l` formed over the prior and summed,
    /// then scaled by one over the sum. For a likelihood that cannot make the evidence
    /// underflow. Same products, summation order and scaling as
    /// [`Posterior::update_via_scratch`], so the same result to the bit; only the memory
    /// traffic differs (two arrays, not three). Bit-identical on every [`Engine`].
    fn update_in_place(&mut self, engine: Engine, likelihood: &GridRows<'_>) -> f64 {
        let evidence = engine.run(MulAssignRows {
            probs: &mut self.probs,
            width: self.grid.width(),
            likelihood,
        });
        debug_assert!(evidence.is_finite() && evidence > MIN_LINEAR_EVIDENCE);
        engine.run(ScaleInPlace {
            v: &mut self.probs,
            s: 1.0 / evidence,
        });
        math::ln(evidence)
    }

    /// The first pass of [`Posterior::update_in_place`] alone: the product `pi l` formed
    /// over the prior and summed, left unnormalised (the source-term belief scales it later,
    /// in the pass that also forms its marginal). Returns the evidence.
    pub(crate) fn mul_assign(&mut self, engine: Engine, likelihood: &GridRows<'_>) -> f64 {
        let evidence = engine.run(MulAssignRows {
            probs: &mut self.probs,
            width: self.grid.width(),
            likelihood,
        });
        debug_assert!(evidence.is_finite() && evidence > MIN_LINEAR_EVIDENCE);
        evidence
    }

    /// The probabilities in grid index order.
    pub(crate) fn probs(&self) -> &[f64] {
        &self.probs
    }

    /// The probabilities, to be changed by code of this crate that keeps them a
    /// distribution.
    pub(crate) fn probs_mut(&mut self) -> &mut [f64] {
        &mut self.probs
    }

    /// Eq. (9) through the scratch space: one pass writes the unnormalised product there and
    /// sums it, a second scales it back into the posterior. The prior is untouched until the
    /// evidence is known to be safe; `None` (posterior unchanged) when it is not, so the
    /// log-space path can start from the prior.
    fn update_via_scratch(&mut self, likelihood: &GridRows<'_>) -> Option<f64> {
        let (w, h) = (self.grid.width(), self.grid.height());
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.resize(self.grid.len(), 0.0);
        let mut evidence = 0.0;
        for (y, (out, prior)) in scratch
            .chunks_exact_mut(w)
            .zip(self.probs.chunks_exact(w))
            .enumerate()
            .take(h)
        {
            evidence += mul_into_sum(prior, likelihood.row(y), out);
        }
        let safe = evidence.is_finite() && evidence > MIN_LINEAR_EVIDENCE;
        if safe {
            scale_into(&scratch, 1.0 / evidence, &mut self.probs);
        }
        self.scratch = scratch;
        safe.then(|| math::ln(evidence))
    }

    /// Eq. (9) with log-likelihoods: `pi ~ exp(ln pi + ln p - max)`.
    fn update_in_log_space(
        &mut self,
        log_likelihood: &GridRows<'_>,
        z: u32,
        at: Cell,
    ) -> Result<f64> {
        let (w, h) = (self.grid.width(), self.grid.height());
        let mut log_post = vec![f64::NEG_INFINITY; self.grid.len()];
        let mut max = f64::NEG_INFINITY;
        for y in 0..h {
            for ((slot, &p), &ll) in log_post[y * w..(y + 1) * w]
                .iter_mut()
                .zip(self.row(y))
                .zip(log_likelihood.row(y))
            {
                if p > 0.0 && ll > f64::NEG_INFINITY {
                    *slot = math::ln(p) + ll;
                    max = max.max(*slot);
                }
            }
        }
        if !max.is_finite() {
            return Err(Error::ImpossibleMeasurement { z, at });
        }
        let total: f64 = log_post.iter().map(|&v| math::exp(v - max)).sum();
        for (p, &v) in self.probs.iter_mut().zip(&log_post) {
            *p = math::exp(v - max);
        }
        scale_in_place(&mut self.probs, 1.0 / total);
        Ok(max + math::ln(total))
    }

    /// `sum_theta pi(theta) f(theta)` for a grid-shaped `f`.
    #[must_use]
    pub fn weighted_sum(&self, f: &GridRows<'_>) -> f64 {
        (0..self.grid.height())
            .map(|y| dot(self.row(y), f.row(y)))
            .sum()
    }

    /// The search-theory update for a visit of `cell` that did not find the source, with
    /// detection probability `detection` (SPEC section 1):
    /// `pi(cell) <- pi(cell) (1 - p) / (1 - p pi(cell))`, every other cell divided by
    /// `1 - p pi(cell)`. With `p = 1` the cell is zeroed.
    ///
    /// # Errors
    /// A detection probability outside `[0, 1]`, a cell outside the grid, or a posterior that
    /// is certain the source is in `cell` (nothing would be left); unchanged then.
    pub fn observe_absence(&mut self, cell: Cell, detection: f64) -> Result<()> {
        if !(0.0..=1.0).contains(&detection) {
            return Err(Error::Detection(detection));
        }
        self.grid.check(cell)?;
        let before = self.prob(cell);
        if detection == 0.0 || before == 0.0 {
            return Ok(());
        }
        let i = self.grid.index(cell);
        self.probs[i] = before * (1.0 - detection);
        // Normalise by the actual total rather than 1 - p pi(cell): exact even when
        // pi(cell) rounds to one.
        let total = self.total();
        if !(total > 0.0 && total.is_finite()) {
            self.probs[i] = before;
            return Err(Error::Contradiction { cell });
        }
        scale_in_place(&mut self.probs, 1.0 / total);
        Ok(())
    }

    /// Shannon entropy `H(pi) = -sum pi ln pi`, in nats.
    #[must_use]
    pub fn entropy(&self) -> f64 {
        let mut h = 0.0;
        for y in 0..self.grid.height() {
            for &p in self.row(y) {
                if p > 0.0 {
                    h -= p * math::ln(p);
                }
            }
        }
        h.max(0.0)
    }

    /// Shannon entropy in bits.
    #[must_use]
    pub fn entropy_bits(&self) -> f64 {
        self.entropy() / std::f64::consts::LN_2
    }

    /// `ln p_hat(z | at) = ln sum_theta pi(theta) p_theta(z | at)`, the log marginal
    /// likelihood of Lemma 1, accurate even where the likelihood underflows.
    ///
    /// # Errors
    /// A cell outside the grid, an outcome the sensor cannot produce, a model of another grid.
    pub fn log_marginal_likelihood(
        &self,
        model: &ObservationModel,
        at: Cell,
        z: u32,
    ) -> Result<f64> {
        self.check_model(model)?;
        self.grid.check(at)?;
        model.check_outcome(z)?;
        let direct = self.weighted_sum(&model.likelihoods(z, at));
        if direct > MIN_LINEAR_EVIDENCE {
            return Ok(math::ln(direct));
        }
        let ll = model.log_likelihoods(z, at);
        let mut max = f64::NEG_INFINITY;
        for y in 0..self.grid.height() {
            for (&p, &l) in self.row(y).iter().zip(ll.row(y)) {
                if p > 0.0 {
                    max = max.max(math::ln(p) + l);
                }
            }
        }
        if !max.is_finite() {
            return Ok(f64::NEG_INFINITY);
        }
        let mut total = 0.0;
        for y in 0..self.grid.height() {
            for (&p, &l) in self.row(y).iter().zip(ll.row(y)) {
                if p > 0.0 {
                    total += math::exp(math::ln(p) + l - max);
                }
            }
        }
        Ok(max + math::ln(total))
    }

    /// The marginal likelihood `p_hat(z | at) = sum_theta pi(theta) p_theta(z | at)` (Lemma 1).
    ///
    /// # Errors
    /// As [`Posterior::log_marginal_likelihood`].
    pub fn marginal_likelihood(&self, model: &ObservationModel, at: Cell, z: u32) -> Result<f64> {
        Ok(math::exp(self.log_marginal_likelihood(model, at, z)?))
    }

    /// The predictive distribution `p_hat(. | at)` over outcomes
    /// `0..model.outcome_count()`.
    ///
    /// # Errors
    /// A cell outside the grid or a model of another grid.
    pub fn predictive(&self, model: &ObservationModel, at: Cell) -> Result<Vec<f64>> {
        self.check_model(model)?;
        self.grid.check(at)?;
        Ok((0..model.outcome_count())
            .map(|z| self.weighted_sum(&model.likelihoods(z, at)))
            .collect())
    }

    /// The most probable cell (maximum a posteriori), the first in index order among equals.
    #[must_use]
    pub fn map_cell(&self) -> Cell {
        let mut best = (Cell::new(0, 0), f64::NEG_INFINITY);
        for y in 0..self.grid.height() {
            for (x, &p) in self.row(y).iter().enumerate() {
                if p > best.1 {
                    best = (Cell::new(x, y), p);
                }
            }
        }
        best.0
    }

    /// Draws a cell from the posterior with the injected generator (inverse CDF in index
    /// order).
    pub fn sample(&self, rng: &mut dyn Rng) -> Cell {
        let u: f64 = rng.random::<f64>() * self.total();
        let mut acc = 0.0;
        let mut last = self.map_cell();
        for y in 0..self.grid.height() {
            for (x, &p) in self.row(y).iter().enumerate() {
                if p > 0.0 {
                    acc += p;
                    last = Cell::new(x, y);
                    if acc > u {
                        return last;
                    }
                }
            }
        }
        last
    }

    /// Mean distance from `from` to the source, `sum_theta pi(theta) d(theta, from)`, with
    /// `d` Manhattan (`manhattan = true`) or Euclidean.
    #[must_use]
    pub fn mean_distance(&self, from: Cell, manhattan: bool) -> f64 {
        let mut total = 0.0;
        for y in 0..self.grid.height() {
            for (x, &p) in self.row(y).iter().enumerate() {
                let c = Cell::new(x, y);
                let d = if manhattan {
                    c.manhattan(from) as f64
                } else {
                    c.euclidean(from)
                };
                total += p * d;
            }
        }
        total
    }

    /// Mean Manhattan distance from the nearest of `cells` to the source,
    /// `sum_theta pi(theta) min_c |theta - c|_1` (a team's distance from the source; for one
    /// cell, [`Posterior::mean_distance`] with `manhattan = true`). Empty `cells` count 0.
    #[must_use]
    pub fn mean_distance_to_nearest(&self, cells: &[Cell]) -> f64 {
        let mut total = 0.0;
        for y in 0..self.grid.height() {
            for (x, &p) in self.row(y).iter().enumerate() {
                let c = Cell::new(x, y);
                let d = cells.iter().map(|&r| c.manhattan(r)).min().unwrap_or(0);
                total += p * d as f64;
            }
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use seek_field::{PlumeParams, PoissonSensor};

    use super::*;

    /// The in-place path, on the machine's widest engine (AVX-512 here, where the CPU has
    /// it), its 4-lane one and the portable one, and the scratch path give the same posterior
    /// and evidence, to the bit, over a sequence of
    /// measurements with rare counts, on a grid whose rows end in partial vectors.
    #[test]
    fn in_place_update_matches_the_scratch_path_bit_for_bit() {
        let grid = Grid::new(23, 17).unwrap();
        let model = ObservationModel::new(
            grid,
            Arc::new(PlumeParams::default().validate().unwrap()),
            Arc::new(PoissonSensor::new(5.0).unwrap()),
        )
        .unwrap();
        let measurements: Vec<(Cell, u32)> = [0, 3, 1, 0, 7, 2, 0, 0, 12, 1]
            .into_iter()
            .enumerate()
            .map(|(k, z)| (Cell::new((5 * k) % 23, (3 * k + 1) % 17), z))
            .collect();
        let mut fast = Posterior::uniform(grid);
        let mut portable = fast.clone();
        let mut four = fast.clone();
        let mut slow = fast.clone();
        for (k, &(at, z)) in measurements.iter().enumerate() {
            let likelihood = model.likelihoods(z, at);
            assert!(cannot_underflow(&likelihood, 1.0), "z = {z}");
            let a = fast.update_in_place(Engine::widest(), &likelihood);
            let b = portable.update_in_place(Engine::portable(), &likelihood);
            let d = four.update_in_place(Engine::new(), &likelihood);
            let c = slow.update_via_scratch(&likelihood).unwrap();
            for e in [a, b, d] {
                assert_eq!(e.to_bits(), c.to_bits(), "evidence of measurement {k}");
            }
            for other in [&fast, &portable, &four] {
                assert!(
                    other
                        .probs
                        .iter()
                        .zip(&slow.probs)
                        .all(|(x, y)| x.to_bits() == y.to_bits())
                );
            }
        }
        // `update` takes the in-place path here, and gives the same result.
        let mut via_update = Posterior::uniform(grid);
        for &(at, z) in &measurements {
            via_update.update(&model, at, z).unwrap();
        }
        assert_eq!(via_update, slow);
    }

    #[test]
    fn the_mean_distance_to_the_nearest_cell() {
        // Mass 1/2 at (3, 0), 1/4 at (6, 6), 1/4 at (5, 2) on 7 x 7; cells (0, 0) and (5, 0):
        // nearest distances 2 (from (5, 0)), 7 and 2, so 1 + 1.75 + 0.5 = 3.25.
        let grid = Grid::new(7, 7).unwrap();
        let mut w = vec![0.0; grid.len()];
        w[grid.index(Cell::new(3, 0))] = 0.5;
        w[grid.index(Cell::new(6, 6))] = 0.25;
        w[grid.index(Cell::new(5, 2))] = 0.25;
        let pi = Posterior::from_weights(grid, &w).unwrap();
        let two = [Cell::new(0, 0), Cell::new(5, 0)];
        assert_eq!(pi.mean_distance_to_nearest(&two), 3.25);
        assert_eq!(pi.mean_distance_to_nearest(&[]), 0.0);
        // One cell: the Manhattan mean distance, to the bit, on a spread belief.
        let spread: Vec<f64> = (0..grid.len()).map(|i| 1.0 + (i % 5) as f64).collect();
        let pi = Posterior::from_weights(grid, &spread).unwrap();
        for c in [Cell::new(0, 0), Cell::new(3, 4), Cell::new(6, 1)] {
            assert_eq!(pi.mean_distance_to_nearest(&[c]), pi.mean_distance(c, true));
        }
    }
}
