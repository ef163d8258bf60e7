//! Unknown source parameters (SPEC section 13): the release rate and the wind direction
//! estimated with the source's cell.
//!
//! The state is the grid times the parameter levels, `(theta, q, w)`, and eq. (9) holds on
//! that product:
//! `pi_k(theta, l) = pi_{k-1}(theta, l) p_{theta,l}(z | x) / sum_{theta',l'} pi_{k-1}(theta', l') p_{theta',l'}(z | x)`.
//! It is stored as a weight per level and the conditional posterior of the cell given the
//! level, `pi(theta, l) = w_l pi(theta | l)`, so that each conditional takes eq. (9) with its
//! level's model (the same update, with the same underflow and log-space guarantees, as a
//! [`Posterior`]) and the weights take the evidence: `w_l <- w_l p_hat_l(z | x) / sum`.
//!
//! The release-rate axis scales one kernel: for a field linear in its release rate,
//! `R_q = (q / q_0) R_{q_0}`, so each wind level's kernel is evaluated once and the others
//! are that one scaled, and the expected-rate map needs one convolution per wind level:
//! `T(x) = sum_w (K_w * sum_q w_{q,w} (q / q_0) pi(. | q, w))(x)`.

use std::sync::Arc;

use faer::Mat;
use seek_core::{Cell, Grid, math};
use seek_field::{Field, Sensor};

use crate::kernels::{Engine, scale_in_place};
use crate::map::GridMap;
use crate::model::ObservationModel;
use crate::posterior::{Posterior, cannot_underflow};
use crate::{Error, Result};

/// The most levels a source-term model may have (release levels times wind levels): each
/// level holds a rate kernel of `(2W-1) x (2H-1)` doubles, 323 kB on a 101 x 101 grid.
pub const MAX_LEVELS: usize = 1024;

/// The memory the likelihood tables of all levels may take together (bytes): each level
/// caches the tables of as many outcomes as fit, rarer outcomes are computed when they
/// occur (16 x 9 levels on 101 x 101: 11 outcomes cached per level).
pub const TABLE_BUDGET: usize = 512 << 20;

/// One axis of the unknown parameters: the levels a parameter may take, or the one value it
/// is known to have.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The levels, in increasing order (one value when the parameter is known).
    pub values: Vec<f64>,
    /// Whether the levels are spaced evenly in `ln` (a log-uniform prior): the planning
    /// level is then the one nearest the posterior mean of `ln q`.
    pub log_spaced: bool,
}

impl Axis {
    /// A known value.
    #[must_use]
    pub fn known(value: f64) -> Self {
        Self {
            values: vec![value],
            log_spaced: false,
        }
    }

    /// Whether the parameter is unknown (more than one level).
    #[must_use]
    pub fn is_unknown(&self) -> bool {
        self.values.len() > 1
    }

    fn check(&self, name: &str) -> Result<()> {
        if self.values.is_empty() {
            return Err(Error::SourceTerms(format!("{name} has no levels")));
        }
        if let Some(v) = self.values.iter().find(|v| !v.is_finite()) {
            return Err(Error::SourceTerms(format!(
                "{name} levels must be finite, got {v}"
            )));
        }
        if self.values.windows(2).any(|p| !(p[0] < p[1])) {
            return Err(Error::SourceTerms(format!(
                "{name} levels must increase, got {:?}",
                self.values
            )));
        }
        if self.log_spaced && self.values[0] <= 0.0 {
            return Err(Error::SourceTerms(format!(
                "{name} levels of a log-uniform prior must be > 0, got {}",
                self.values[0]
            )));
        }
        Ok(())
    }
}

/// The observation models of every level of the unknown parameters: one
/// [`ObservationModel`] per `(release rate, wind angle)`, level `a * R + r` for wind level
/// `a` and release level `r`.
#[derive(Debug)]
pub struct SourceTermModel {
    grid: Grid,
    release_rate: Axis,
    wind_angle: Axis,
    levels: Vec<ObservationModel>,
    /// `q_r / q_0` per level when each wind level's kernels are one scaled, so that the
    /// expected-rate map convolves once per wind level; `None` when every level has its own.
    release_scale: Option<Vec<f64>>,
}

impl SourceTermModel {
    /// The models of the levels `release_rate x wind_angle` of `fields`, given in level
    /// order (`fields[a * R + r]` the field at wind level `a` and release level `r`), every
    /// one translation invariant. With `linear_in_release_rate` (the field's rate is
    /// proportional to its release rate, as the plume's, eq. 16), each wind level's kernel
    /// is evaluated once, at the first release level, and scaled for the others; otherwise
    /// every level's field is tabulated.
    ///
    /// # Errors
    /// [`Error::SourceTerms`] for an empty, unordered or non-finite axis, a count of fields
    /// other than the levels', more than [`MAX_LEVELS`] levels or no unknown parameter;
    /// [`Error::NotTranslationInvariant`] for a field that is not; the errors of
    /// [`ObservationModel::new`].
    pub fn new(
        grid: Grid,
        sensor: Arc<dyn Sensor>,
        release_rate: Axis,
        wind_angle: Axis,
        fields: Vec<Arc<dyn Field>>,
        linear_in_release_rate: bool,
    ) -> Result<Self> {
        release_rate.check("release_rate")?;
        wind_angle.check("wind_angle")?;
        let (nr, na) = (release_rate.values.len(), wind_angle.values.len());
        let count = nr.saturating_mul(na);
        if count > MAX_LEVELS {
            return Err(Error::SourceTerms(format!(
                "{nr} x {na} = {count} levels, at most {MAX_LEVELS} are allowed"
            )));
        }
        if count < 2 {
            return Err(Error::SourceTerms(
                "no parameter is unknown: give a prior with at least 2 levels".into(),
            ));
        }
        if fields.len() != count {
            return Err(Error::SourceTerms(format!(
                "{} fields for {nr} x {na} levels",
                fields.len()
            )));
        }
        if fields.iter().any(|f| !f.is_translation_invariant()) {
            return Err(Error::NotTranslationInvariant);
        }
        let table_bytes = (2 * grid.width() - 1) * (2 * grid.height() - 1) * 8;
        let cached = u32::try_from((TABLE_BUDGET / (count * table_bytes)).max(1)).unwrap_or(1);
        let scaled = linear_in_release_rate && nr > 1;
        let mut levels = Vec::with_capacity(count);
        let mut scales = Vec::with_capacity(count);
        for a in 0..na {
            let first = a * nr;
            let base = ObservationModel::with_cache_limit(
                grid,
                Arc::clone(&fields[first]),
                Arc::clone(&sensor),
                cached,
            )?;
            let mut others = Vec::with_capacity(nr - 1);
            for r in 1..nr {
                let field = Arc::clone(&fields[first + r]);
                others.push(if scaled {
                    base.with_scaled_kernel(field, scales_of(&release_rate)[r], cached)?
                } else {
                    ObservationModel::with_cache_limit(grid, field, Arc::clone(&sensor), cached)?
                });
            }
            levels.push(base);
            levels.extend(others);
            scales.extend(scales_of(&release_rate));
        }
        Ok(Self {
            grid,
            release_rate,
            wind_angle,
            levels,
            release_scale: scaled.then_some(scales),
        })
    }

    /// The grid.
    #[must_use]
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The release-rate axis.
    #[must_use]
    pub fn release_rate(&self) -> &Axis {
        &self.release_rate
    }

    /// The wind-angle axis.
    #[must_use]
    pub fn wind_angle(&self) -> &Axis {
        &self.wind_angle
    }

    /// How many levels: release levels times wind levels.
    #[must_use]
    pub fn level_count(&self) -> usize {
        self.levels.len()
    }

    /// The model of level `l` (`a * R + r`).
    ///
    /// # Panics
    /// For `l >= level_count()`.
    #[must_use]
    pub fn level(&self, l: usize) -> &ObservationModel {
        &self.levels[l]
    }

    /// `(release rate, wind angle)` of level `l`.
    #[must_use]
    pub fn level_values(&self, l: usize) -> (f64, f64) {
        let nr = self.release_rate.values.len();
        (
            self.release_rate.values[l % nr],
            self.wind_angle.values[l / nr],
        )
    }

    /// Whether each wind level's kernels are one scaled (one convolution per wind level in
    /// the expected-rate map).
    #[must_use]
    pub fn shares_release_kernels(&self) -> bool {
        self.release_scale.is_some()
    }
}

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
            let likelihood = level.likelihoods(z, at);
            let log_evidence = if temper == 1.0 && cannot_underflow(&likelihood, mass) {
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

/// `q_r / q_0` for every release level.
fn scales_of(axis: &Axis) -> Vec<f64> {
    axis.values.iter().map(|q| q / axis.values[0]).collect()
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

#[cfg(test)]
mod tests {
    use super::*;
    use seek_field::{PlumeParams, PoissonSensor};

    fn plume(release_rate: f64, wind_angle: f64) -> Arc<dyn Field> {
        Arc::new(
            PlumeParams {
                release_rate,
                wind: [0.0, 1.0],
                wind_angle,
                ..PlumeParams::default()
            }
            .validate()
            .unwrap(),
        )
    }

    fn model(grid: Grid, linear: bool) -> SourceTermModel {
        let rates = Axis {
            values: vec![0.5, 1.0, 2.0],
            log_spaced: true,
        };
        let angles = Axis {
            values: vec![-0.3, 0.0, 0.3],
            log_spaced: false,
        };
        let mut fields = Vec::new();
        for &a in &angles.values {
            for &q in &rates.values {
                fields.push(plume(q, a));
            }
        }
        SourceTermModel::new(
            grid,
            Arc::new(PoissonSensor::new(5.0).unwrap()),
            rates,
            angles,
            fields,
            linear,
        )
        .unwrap()
    }

    #[test]
    fn scaled_kernels_are_the_fields_rates() {
        let grid = Grid::new(21, 21).unwrap();
        let m = model(grid, true);
        for l in 0..m.level_count() {
            let level = m.level(l);
            let (q, a) = m.level_values(l);
            let direct = plume(q, a);
            for (dx, dy) in [(0, 0), (3, -4), (-20, 20), (7, 1)] {
                let want = direct.rate_at_offset(dx, dy).unwrap();
                let got = level.kernel().unwrap().get(dx, dy);
                assert!((got - want).abs() <= 1e-13 * want, "level {l} ({dx},{dy})");
            }
        }
    }

    #[test]
    fn the_joint_update_is_bayes_rule_on_the_product() {
        // Against eq. (9) written out cell by cell and level by level.
        let grid = Grid::new(9, 7).unwrap();
        let m = model(grid, true);
        let mut joint = JointPosterior::uniform_except(&m, &[Cell::new(4, 3)]).unwrap();
        let mut brute: Vec<Vec<f64>> = (0..m.level_count())
            .map(|l| grid.cells().map(|c| joint.prob(c, l)).collect::<Vec<f64>>())
            .collect();
        for (at, z) in [
            (Cell::new(4, 3), 0),
            (Cell::new(4, 4), 3),
            (Cell::new(2, 4), 1),
        ] {
            joint.update(&m, at, z).unwrap();
            let mut total = 0.0;
            for (l, row) in brute.iter_mut().enumerate() {
                let level = m.level(l);
                for (i, p) in row.iter_mut().enumerate() {
                    let rate = level.field().rate(grid.cell(i), at);
                    *p *= level.sensor().likelihood(z, rate);
                    total += *p;
                }
            }
            for row in &mut brute {
                for p in row.iter_mut() {
                    *p /= total;
                }
            }
        }
        for (l, row) in brute.iter().enumerate() {
            for (i, &want) in row.iter().enumerate() {
                let got = joint.prob(grid.cell(i), l);
                assert!(
                    (got - want).abs() <= 1e-12 * want.max(1e-300),
                    "l {l} i {i}"
                );
            }
        }
        let marginal: f64 = grid.cells().map(|c| joint.marginal().prob(c)).sum();
        assert!((marginal - 1.0).abs() < 1e-12);
        let c = Cell::new(2, 2);
        let want: f64 = (0..m.level_count()).map(|l| joint.prob(c, l)).sum();
        assert!((joint.marginal().prob(c) - want).abs() <= 1e-12 * want);
    }

    #[test]
    fn the_expected_rate_map_is_the_full_expectation() {
        let grid = Grid::new(21, 17).unwrap();
        for linear in [true, false] {
            let m = model(grid, linear);
            assert_eq!(m.shares_release_kernels(), linear);
            let mut joint = JointPosterior::uniform_except(&m, &[Cell::new(3, 3)]).unwrap();
            joint.update(&m, Cell::new(3, 3), 2).unwrap();
            joint.update(&m, Cell::new(10, 8), 0).unwrap();
            let map = joint.expected_rate_map(&m).unwrap();
            let top = map.argmax().1;
            for at in [
                Cell::new(0, 0),
                Cell::new(3, 3),
                Cell::new(20, 16),
                Cell::new(11, 2),
            ] {
                let mut want = 0.0;
                for l in 0..m.level_count() {
                    for theta in grid.cells() {
                        want += joint.prob(theta, l) * m.level(l).field().rate(theta, at);
                    }
                }
                assert!((map.get(at) - want).abs() <= 1e-9 * top, "{linear} {at}");
                let direct = joint.expected_rate(&m, at).unwrap();
                assert!((direct - want).abs() <= 1e-12 * top);
            }
        }
    }

    #[test]
    fn absence_zeroes_the_cell_on_every_level_and_moves_the_weights() {
        let grid = Grid::new(9, 9).unwrap();
        let m = model(grid, true);
        let mut joint = JointPosterior::uniform_except(&m, &[]).unwrap();
        joint.update(&m, Cell::new(4, 4), 4).unwrap();
        let before: Vec<f64> = joint.weights().to_vec();
        let cell = Cell::new(4, 4);
        let p: Vec<f64> = (0..m.level_count())
            .map(|l| joint.conditional_prob(cell, l))
            .collect();
        joint.observe_absence(cell, 1.0).unwrap();
        assert_eq!(joint.marginal().prob(cell), 0.0);
        let norm: f64 = before.iter().zip(&p).map(|(w, p)| w * (1.0 - p)).sum();
        for l in 0..m.level_count() {
            let want = before[l] * (1.0 - p[l]) / norm;
            assert!((joint.weights()[l] - want).abs() <= 1e-12, "level {l}");
            assert_eq!(joint.conditional_prob(cell, l), 0.0);
        }
        assert!(joint.observe_absence(cell, 1.5).is_err());
    }

    #[test]
    fn bad_models_and_measurements_are_refused_unchanged() {
        let grid = Grid::new(9, 9).unwrap();
        let sensor: Arc<dyn Sensor> = Arc::new(PoissonSensor::new(5.0).unwrap());
        let axis = |v: Vec<f64>| Axis {
            values: v,
            log_spaced: false,
        };
        let e = SourceTermModel::new(
            grid,
            Arc::clone(&sensor),
            axis(vec![2.0, 1.0]),
            Axis::known(0.0),
            vec![plume(2.0, 0.0), plume(1.0, 0.0)],
            true,
        )
        .unwrap_err();
        assert!(
            e.to_string().contains("release_rate levels must increase"),
            "{e}"
        );
        let e = SourceTermModel::new(
            grid,
            Arc::clone(&sensor),
            Axis::known(1.0),
            Axis::known(0.0),
            vec![plume(1.0, 0.0)],
            true,
        )
        .unwrap_err();
        assert!(e.to_string().contains("no parameter is unknown"), "{e}");
        let e = SourceTermModel::new(
            grid,
            sensor,
            axis(vec![0.0, 1.0]),
            Axis::known(0.0),
            vec![plume(1.0, 0.0)],
            true,
        )
        .unwrap_err();
        assert!(e.to_string().contains("1 fields for 2 x 1 levels"), "{e}");
        let m = model(grid, true);
        let mut joint = JointPosterior::uniform_except(&m, &[]).unwrap();
        let before = joint.clone();
        assert!(joint.update(&m, Cell::new(9, 0), 1).is_err());
        assert!(joint.update_tempered(&m, Cell::new(1, 0), 1, 0.0).is_err());
        let other = model(Grid::new(5, 5).unwrap(), true);
        assert!(joint.update(&other, Cell::new(1, 0), 1).is_err());
        assert_eq!(joint, before);
    }

    #[test]
    fn the_planning_level_follows_the_posterior_mean() {
        let grid = Grid::new(9, 9).unwrap();
        let m = model(grid, true);
        let joint = JointPosterior::uniform_except(&m, &[]).unwrap();
        // Uniform: the middle of both axes (ln 1 is the mean of ln 0.5 and ln 2).
        assert_eq!(m.level_values(joint.planning_level(&m)), (1.0, 0.0));
        assert!((joint.release_rate_mean(&m) - 3.5 / 3.0).abs() < 1e-15);
        assert!(joint.wind_angle_mean(&m).abs() < 1e-15);
        assert!((joint.level_entropy() - math::ln(9.0)).abs() < 1e-12);
    }
}
