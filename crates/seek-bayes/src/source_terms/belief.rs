//! The belief over cells and levels, and its updates.

use faer::Mat;
use seek_core::{Cell, math};

use super::levels::{Axis, SourceTermModel};
use crate::kernels::{Engine, scale_in_place};
use crate::map::GridMap;
use crate::posterior::{Posterior, cannot_underflow};
use crate::{Error, Result};

/// The belief over the product of the grid and the parameter levels: a weight per level and
/// the posterior of the cell given the level, with the location marginal kept up to date.
#[derive(Debug, Clone, PartialEq)]
pub struct JointPosterior {
    /// `pi(theta | l)` up to the factor `masses[l]`: a visit that did not find the source
    /// scales one cell of each (`O(levels)`), and the next measurement's update, which
    /// normalises by the actual product sum, makes them distributions again.
    conditionals: Vec<Posterior>,
    /// `sum_theta` of each conditional as stored (1 after a measurement).
    masses: Vec<f64>,
    weights: Vec<f64>,
    marginal: Posterior,
}

impl JointPosterior {
    /// Uniform over the levels and, given each, over every cell but `excluded`
    /// (Assumption 3 on the product).
    ///
    /// # Errors
    /// A cell outside the grid, or every cell excluded.
    pub fn uniform_except(model: &SourceTermModel, excluded: &[Cell]) -> Result<Self> {
        let location = Posterior::uniform_except(model.grid, excluded)?;
        let n = model.level_count();
        Ok(Self {
            conditionals: vec![location.clone(); n],
            masses: vec![1.0; n],
            weights: vec![1.0 / n as f64; n],
            marginal: location,
        })
    }

    /// The location marginal `pi(theta) = sum_l pi(theta, l)`: what policies plan on.
    #[must_use]
    pub fn marginal(&self) -> &Posterior {
        &self.marginal
    }

    /// The weight of every level, `sum_theta pi(theta, l)`, in level order.
    #[must_use]
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `pi(theta | l)` for one cell.
    ///
    /// # Panics
    /// For `l` beyond the levels.
    #[must_use]
    pub fn conditional_prob(&self, cell: Cell, l: usize) -> f64 {
        self.conditionals[l].prob(cell) / self.masses[l]
    }

    /// `pi(theta, l)`.
    #[must_use]
    pub fn prob(&self, cell: Cell, l: usize) -> f64 {
        self.weights[l] * self.conditional_prob(cell, l)
    }

    /// The marginal of the release levels, `sum_{theta, w} pi(theta, q, w)` per level `q`.
    #[must_use]
    pub fn release_rate_marginal(&self, model: &SourceTermModel) -> Vec<f64> {
        let nr = model.release_rate.values.len();
        let mut m = vec![0.0; nr];
        for (l, w) in self.weights.iter().enumerate() {
            m[l % nr] += w;
        }
        m
    }

    /// The marginal of the wind levels.
    #[must_use]
    pub fn wind_angle_marginal(&self, model: &SourceTermModel) -> Vec<f64> {
        let nr = model.release_rate.values.len();
        let mut m = vec![0.0; model.wind_angle.values.len()];
        for (l, w) in self.weights.iter().enumerate() {
            m[l / nr] += w;
        }
        m
    }

    /// The posterior mean of the release rate.
    #[must_use]
    pub fn release_rate_mean(&self, model: &SourceTermModel) -> f64 {
        mean(
            &model.release_rate.values,
            &self.release_rate_marginal(model),
        )
    }

    /// The posterior mean of the wind angle (radians).
    #[must_use]
    pub fn wind_angle_mean(&self, model: &SourceTermModel) -> f64 {
        mean(&model.wind_angle.values, &self.wind_angle_marginal(model))
    }

    /// The level whose model a policy plans with: on each axis the level nearest the
    /// posterior mean (of `ln q` for a log-spaced axis), the lower one on a tie.
    #[must_use]
    pub fn planning_level(&self, model: &SourceTermModel) -> usize {
        let nr = model.release_rate.values.len();
        let r = nearest_to_mean(&model.release_rate, &self.release_rate_marginal(model));
        let a = nearest_to_mean(&model.wind_angle, &self.wind_angle_marginal(model));
        a * nr + r
    }

    /// Entropy of the levels' distribution, nats (the parameters' share of the joint
    /// entropy: `H(theta, l) = H(l) + sum_l w_l H(theta | l)`).
    #[must_use]
    pub fn level_entropy(&self) -> f64 {
        let h: f64 = self
            .weights
            .iter()
            .filter(|&&w| w > 0.0)
            .map(|&w| -w * math::ln(w))
            .sum();
        h.max(0.0)
    }

    /// Eq. (9) on the product for the measurement `z` taken at `at`; returns the log
    /// evidence `ln sum_{theta, l} pi(theta, l) p_{theta,l}(z | at)`.
    ///
    /// # Errors
    /// A cell outside the grid, an outcome the sensor cannot produce, a model of another
    /// grid or of another number of levels, or a measurement impossible under every cell and
    /// level of positive probability; the belief is then unchanged.
    pub fn update(&mut self, model: &SourceTermModel, at: Cell, z: u32) -> Result<f64> {
        self.update_tempered(model, at, z, 1.0)
    }

    /// [`JointPosterior::update`] with the likelihood raised to `temper` in `(0, 1]`, as
    /// [`Posterior::update_tempered`].
    ///
    /// # Errors
    /// As [`JointPosterior::update`], and [`Error::Temper`] for a `temper` outside `(0, 1]`.
    pub fn update_tempered(
        &mut self,
        model: &SourceTermModel,
        at: Cell,
        z: u32,
        temper: f64,
    ) -> Result<f64> {
        self.check_model(model)?;
        self.marginal.grid().check(at)?;
        model.levels[0].check_outcome(z)?;
        if !(temper > 0.0 && temper <= 1.0) {
            return Err(Error::Temper(temper));
        }
        // First pass over every living level: the product with the likelihood, summed. A
        // level the fast path takes is left unnormalised (`pending` holds one over its
        // evidence) until the second pass, which scales it and adds it to the marginal.
        let n = self.weights.len();
        let mut log_weights = vec![f64::NEG_INFINITY; n];
        let mut pending = vec![1.0; n];
        for l in 0..n {
            if self.weights[l] == 0.0 {
                continue;
            }
            let level = &model.levels[l];
            let conditional = &mut self.conditionals[l];
            let mut mass = self.masses[l];
            // The likelihood only where the fast path may take it (a tempered update forms
            // its own in log space).
            let fast = (temper == 1.0)
                .then(|| level.likelihoods(z, at))
                .filter(|likelihood| cannot_underflow(likelihood, mass));
            let log_evidence = if let Some(likelihood) = fast {
                let evidence = conditional.mul_assign(Engine::widest(), &likelihood);
                pending[l] = 1.0 / evidence;
                Some(math::ln(evidence))
            } else {
                // The posterior's own update, with its underflow and log-space paths, on the
                // conditional made a distribution first (a rare path: the likelihood can
                // underflow, or a temper).
                if mass != 1.0 {
                    scale_in_place(conditional.probs_mut(), 1.0 / mass);
                    self.masses[l] = 1.0;
                    mass = 1.0;
                }
                impossible_to_none(conditional.update_tempered(level, at, z, temper))?
            };
            // The evidence of a stored conditional of mass m is m p_hat_l(z | at).
            if let Some(le) = log_evidence {
                log_weights[l] = math::ln(self.weights[l] / mass) + le;
            }
        }
        let max = log_weights
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max);
        if !max.is_finite() {
            // Every level refused the measurement, so none was changed.
            return Err(Error::ImpossibleMeasurement { z, at });
        }
        let total: f64 = log_weights.iter().map(|&v| math::exp(v - max)).sum();
        for (w, &v) in self.weights.iter_mut().zip(&log_weights) {
            *w = math::exp(v - max) / total;
        }
        self.normalise_and_marginalise(&pending);
        self.masses.fill(1.0);
        Ok(max + math::ln(total))
    }

    /// The search-theory update for a visit of `cell` that did not find the source, on the
    /// product: every level's conditional as [`Posterior::observe_absence`], its weight by
    /// the probability of not finding the source there given the level, `1 - p pi(cell | l)`.
    ///
    /// # Errors
    /// A detection probability outside `[0, 1]`, a cell outside the grid, or a belief certain
    /// the source is in `cell`; unchanged then.
    pub fn observe_absence(&mut self, cell: Cell, detection: f64) -> Result<()> {
        if !(0.0..=1.0).contains(&detection) {
            return Err(Error::Detection(detection));
        }
        let grid = self.marginal.grid();
        grid.check(cell)?;
        if detection == 0.0 || self.marginal.prob(cell) == 0.0 {
            return Ok(());
        }
        let i = grid.index(cell);
        // The new mass of each conditional and the levels' new weights, before any change.
        let mut masses = Vec::with_capacity(self.masses.len());
        let mut weights = Vec::with_capacity(self.weights.len());
        for ((c, &m), &w) in self
            .conditionals
            .iter()
            .zip(&self.masses)
            .zip(&self.weights)
        {
            let p = c.probs()[i];
            let mut left = m - detection * p;
            // Most of the level's mass in this cell: sum what is left rather than trust the
            // difference.
            if !(left >= 0.5 * m) {
                left = c
                    .probs()
                    .iter()
                    .enumerate()
                    .map(|(j, &q)| if j == i { q * (1.0 - detection) } else { q })
                    .sum();
            }
            masses.push(left);
            weights.push(w * (left / m));
        }
        let total: f64 = weights.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return Err(Error::Contradiction { cell });
        }
        self.marginal.observe_absence(cell, detection)?;
        for (c, ((w, m), (nw, nm))) in self.conditionals.iter_mut().zip(
            self.weights
                .iter_mut()
                .zip(self.masses.iter_mut())
                .zip(weights.into_iter().zip(masses)),
        ) {
            c.probs_mut()[i] *= 1.0 - detection;
            *w = nw / total;
            *m = nm;
        }
        Ok(())
    }

    /// `T(at) = sum_{theta, l} pi(theta, l) R_{theta,l}(at)`.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn expected_rate(&self, model: &SourceTermModel, at: Cell) -> Result<f64> {
        let mut t = 0.0;
        for (l, (c, &w)) in self.conditionals.iter().zip(&self.weights).enumerate() {
            if w > 0.0 {
                t += w / self.masses[l] * c.expected_rate(&model.levels[l], at)?;
            }
        }
        Ok(t)
    }

    /// `T(x)` for every cell, the expectation over cells and levels: one FFT convolution per
    /// wind level when the release levels share their kernels, one per level otherwise.
    ///
    /// # Errors
    /// A model of another grid or of another number of levels.
    pub fn expected_rate_map(&self, model: &SourceTermModel) -> Result<GridMap> {
        self.check_model(model)?;
        let grid = model.grid;
        let (w, h) = (grid.width(), grid.height());
        let mut total = Mat::<f64>::zeros(w, h);
        let mut add = |map: Mat<f64>| total += map;
        match (&model.release_scale, model.levels[0].fft()) {
            (Some(scales), Some(_)) if grid.len() >= crate::expected_rate::FFT_MIN_CELLS => {
                let nr = model.release_rate.values.len();
                let mut mixed = vec![0.0; grid.len()];
                for a in 0..model.wind_angle.values.len() {
                    mixed.fill(0.0);
                    let group = a * nr..(a + 1) * nr;
                    for (((c, &w), &mass), &scale) in self.conditionals[group.clone()]
                        .iter()
                        .zip(&self.weights[group.clone()])
                        .zip(&self.masses[group.clone()])
                        .zip(&scales[group])
                    {
                        let s = w / mass * scale;
                        if s > 0.0 {
                            for (m, &p) in mixed.iter_mut().zip(c.probs()) {
                                *m += s * p;
                            }
                        }
                    }
                    let fft = model.levels[a * nr]
                        .fft()
                        .ok_or(Error::NotTranslationInvariant)?;
                    add(fft.correlate(|y| &mixed[y * w..(y + 1) * w]));
                }
            }
            _ => {
                for (l, (c, &wt)) in self.conditionals.iter().zip(&self.weights).enumerate() {
                    if wt > 0.0 {
                        let wt = wt / self.masses[l];
                        let map = c.expected_rate_map(&model.levels[l])?;
                        add(Mat::from_fn(w, h, |x, y| wt * map.get(Cell::new(x, y))));
                    }
                }
            }
        }
        Ok(GridMap::from_mat(grid, total))
    }

    fn check_model(&self, model: &SourceTermModel) -> Result<()> {
        crate::check_same_grid(self.marginal.grid(), model.grid)?;
        if model.level_count() != self.weights.len() {
            return Err(Error::SourceTerms(format!(
                "a belief over {} levels given a model of {}",
                self.weights.len(),
                model.level_count()
            )));
        }
        Ok(())
    }

    /// Scales each conditional by its `pending` factor and forms the marginal
    /// `sum_l w_l pi(. | l)` in the same pass, then normalises the marginal.
    fn normalise_and_marginalise(&mut self, pending: &[f64]) {
        let marginal = self.marginal.probs_mut();
        marginal.fill(0.0);
        for ((c, &w), &s) in self.conditionals.iter_mut().zip(&self.weights).zip(pending) {
            let probs = c.probs_mut();
            if s != 1.0 {
                for p in probs.iter_mut() {
                    *p *= s;
                }
            }
            if w > 0.0 {
                for (m, &p) in marginal.iter_mut().zip(probs.iter()) {
                    *m += w * p;
                }
            }
        }
        let total: f64 = marginal.iter().sum();
        scale_in_place(marginal, 1.0 / total);
    }
}

/// `Ok(None)` for a measurement this level makes impossible (its weight becomes zero).
fn impossible_to_none(r: Result<f64>) -> Result<Option<f64>> {
    match r {
        Ok(v) => Ok(Some(v)),
        Err(Error::ImpossibleMeasurement { .. }) => Ok(None),
        Err(e) => Err(e),
    }
}

fn mean(values: &[f64], weights: &[f64]) -> f64 {
    values.iter().zip(weights).map(|(v, w)| v * w).sum()
}

/// The level of `axis` nearest the posterior mean under `weights` (of `ln v` for a
/// log-spaced axis), the lower on a tie.
fn nearest_to_mean(axis: &Axis, weights: &[f64]) -> usize {
    let scale = |v: f64| if axis.log_spaced { math::ln(v) } else { v };
    let m: f64 = axis
        .values
        .iter()
        .zip(weights)
        .map(|(&v, w)| scale(v) * w)
        .sum();
    let mut best = 0;
    for (i, &v) in axis.values.iter().enumerate() {
        if (scale(v) - m).abs() < (scale(axis.values[best]) - m).abs() {
            best = i;
        }
    }
    best
}
