//! The lookahead's entry points: one decision's [`Lookahead`] and what it forecasts at a
//! candidate cell.

use std::cell::OnceCell;

use seek_bayes::internal::Engine;
use seek_bayes::{ObservationModel, Posterior, Result};
use seek_core::Cell;

use super::outcomes::xlnx;
use super::passes::{Marginals, Mass, XLnX};

/// The one-step lookahead of one decision: a posterior, its model and the detection
/// probability, with `pi ln pi` cached for every candidate the decision examines.
///
/// # Example
/// ```
/// use std::sync::Arc;
/// use seek_baselines::Lookahead;
/// use seek_bayes::{ObservationModel, Posterior};
/// use seek_core::{Cell, Grid};
/// use seek_field::{PlumeParams, TruncatedSensor};
///
/// let grid = Grid::new(19, 19)?;
/// let model = ObservationModel::new(
///     grid,
///     Arc::new(PlumeParams::isotropic(1.0, 1.0, 1.0).validate()?),
///     Arc::new(TruncatedSensor::new(1.0, 3)?),
/// )?;
/// let mut pi = Posterior::uniform_except(grid, &[grid.center()])?;
/// pi.update(&model, grid.center(), 1)?;
/// let look = Lookahead::new(&model, &pi, 1.0)?;
/// let east = Cell::new(10, 9);
/// let f = look.forecast(east)?;
/// // The outcome weights are the predictive distribution, scaled by 1 - p_end.
/// let total: f64 = f.outcomes.iter().map(|o| o.weight).sum();
/// assert!((total - (1.0 - f.p_end)).abs() < 1e-12);
/// // Infotaxis' objective, with and without the per-outcome entropies.
/// let change = look.entropy_change(east)?;
/// assert!((f.expected_entropy() - pi.entropy() - change).abs() < 1e-12);
/// assert!(change < 0.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Lookahead<'a> {
    pub(super) model: &'a ObservationModel,
    pub(super) posterior: &'a Posterior,
    pub(super) detection: f64,
    p_ln_p: OnceCell<(Vec<f64>, f64)>,
    mass: OnceCell<f64>,
    marginals: OnceCell<(Vec<f64>, Vec<f64>)>,
    pub(super) engine: Engine,
}

/// What one outcome `z` of the measurement at a candidate cell would lead to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutcomeForecast {
    /// The measurement outcome.
    pub z: u32,
    /// `S0 = (1 - p_end) p_hat(z | x')`: the probability of not finding the source at the
    /// candidate and then measuring `z`.
    pub weight: f64,
    /// Entropy (nats) of the belief after not finding the source and measuring `z`
    /// (`0` when `weight` is `0`, and for [`Lookahead::predictive`], which does not
    /// compute it).
    pub entropy: f64,
    /// Mean Manhattan distance from the candidate to the source under that belief
    /// ([`Lookahead::forecast`]; `None` for [`Lookahead::predictive`]).
    pub mean_distance: Option<f64>,
}

impl OutcomeForecast {
    /// [`OutcomeForecast::entropy`] in bits.
    #[must_use]
    pub fn entropy_bits(&self) -> f64 {
        self.entropy / std::f64::consts::LN_2
    }
}

/// The lookahead at one candidate cell: the chance of ending the search on arrival and what
/// every measurement outcome would lead to otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Forecast {
    /// The candidate cell `x'`.
    pub cell: Cell,
    /// `p_end = detection * pi(x')`, the probability of finding the source on arrival.
    pub p_end: f64,
    /// Outcomes `0, 1, ...` in order, up to where the mass left is negligible.
    pub outcomes: Vec<OutcomeForecast>,
    /// Probability (already scaled by `1 - p_end`) of the outcomes not enumerated: at most
    /// `OUTCOME_TAIL (1 - p_end)` plus what [`ObservationModel::outcome_count`] cut off.
    pub omitted: f64,
}

impl Forecast {
    /// The infotaxis objective `(1 - p_end) sum_z p_hat(z | x') H_z` (nats): the expected
    /// entropy after the move and its measurement, the source-found branch counting as zero
    /// entropy.
    #[must_use]
    pub fn expected_entropy(&self) -> f64 {
        self.outcomes.iter().map(|o| o.weight * o.entropy).sum()
    }

    /// The predictive distribution `p_hat(z | x')` of the measurement given that the source
    /// was not found at `x'`, over [`Forecast::outcomes`] (empty when `p_end = 1`).
    #[must_use]
    pub fn predictive(&self) -> Vec<f64> {
        let mass: f64 = self.outcomes.iter().map(|o| o.weight).sum::<f64>() + self.omitted;
        if mass > 0.0 {
            self.outcomes.iter().map(|o| o.weight / mass).collect()
        } else {
            Vec::new()
        }
    }
}

impl<'a> Lookahead<'a> {
    /// The lookahead of one decision.
    ///
    /// # Errors
    /// A posterior of another grid than the model's, or a detection probability outside
    /// `[0, 1]`.
    pub fn new(
        model: &'a ObservationModel,
        posterior: &'a Posterior,
        detection: f64,
    ) -> Result<Self> {
        if !(0.0..=1.0).contains(&detection) {
            return Err(seek_bayes::Error::Detection(detection));
        }
        let (a, b) = (model.grid(), posterior.grid());
        if a != b {
            return Err(seek_bayes::Error::GridMismatch {
                left: a.width(),
                left_h: a.height(),
                right: b.width(),
                right_h: b.height(),
            });
        }
        Ok(Self {
            model,
            posterior,
            detection,
            p_ln_p: OnceCell::new(),
            mass: OnceCell::new(),
            marginals: OnceCell::new(),
            engine: Engine::new(),
        })
    }

    /// `pi ln pi` in grid index order (`0` where `pi = 0`) and its sum, built on first use.
    pub(super) fn p_ln_p(&self) -> (&[f64], f64) {
        let (v, t) = self.p_ln_p.get_or_init(|| {
            let grid = self.posterior.grid();
            let mut out = Vec::with_capacity(grid.len());
            let t = self.engine.run(XLnX {
                posterior: self.posterior,
                out: &mut out,
            });
            (out, t)
        });
        (v, *t)
    }

    /// The posterior's row and column sums, built on first use.
    pub(super) fn marginals(&self) -> (&[f64], &[f64]) {
        let (r, c) = self.marginals.get_or_init(|| {
            self.engine.run(Marginals {
                posterior: self.posterior,
            })
        });
        (r, c)
    }

    /// `sum pi` over every cell but `cell`, in grid order.
    pub(super) fn mass_except(&self, cell: Cell) -> f64 {
        let grid = self.posterior.grid();
        (0..grid.height())
            .map(|y| {
                let row = self.posterior.row(y);
                if y == cell.y {
                    row[..cell.x].iter().sum::<f64>() + row[cell.x + 1..].iter().sum::<f64>()
                } else {
                    row.iter().sum::<f64>()
                }
            })
            .sum()
    }

    /// `sum pi`, built on first use.
    pub(super) fn mass(&self) -> f64 {
        *self.mass.get_or_init(|| {
            self.engine.run(Mass {
                posterior: self.posterior,
            })
        })
    }

    /// Weights, updated entropies and mean Manhattan distances of every outcome at each of
    /// `cells` (space-aware infotaxis), four candidates per pass.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn forecasts(&self, cells: &[Cell]) -> Result<Vec<Forecast>> {
        let runs = self.run::<4, 1, true, true>(cells)?;
        Ok(cells
            .iter()
            .zip(runs)
            .map(|(&cell, run)| Forecast {
                cell,
                p_end: run.p_end,
                outcomes: run
                    .outcomes
                    .iter()
                    .map(|o| OutcomeForecast {
                        z: o.z,
                        weight: o.weight(),
                        entropy: o.entropy(),
                        mean_distance: Some(o.mean_distance()),
                    })
                    .collect(),
                omitted: run.left.max(0.0),
            })
            .collect())
    }

    /// [`Lookahead::forecasts`] of one cell.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn forecast(&self, cell: Cell) -> Result<Forecast> {
        Ok(self.forecasts(&[cell])?.remove(0))
    }

    /// Only the weights `(1 - p_end) p_hat(z | x')` of every outcome at each of `cells`
    /// (entrotaxis): one multiply-add per cell, outcome and candidate, four candidates per
    /// pass. The entropies of the returned outcomes are `0`.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn predictives(&self, cells: &[Cell]) -> Result<Vec<Forecast>> {
        let runs = self.run::<4, 4, false, false>(cells)?;
        Ok(cells
            .iter()
            .zip(runs)
            .map(|(&cell, run)| Forecast {
                cell,
                p_end: run.p_end,
                outcomes: run
                    .outcomes
                    .iter()
                    .map(|o| OutcomeForecast {
                        z: o.z,
                        weight: o.weight(),
                        entropy: 0.0,
                        mean_distance: None,
                    })
                    .collect(),
                omitted: run.left.max(0.0),
            })
            .collect())
    }

    /// [`Lookahead::predictives`] of one cell.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn predictive(&self, cell: Cell) -> Result<Forecast> {
        Ok(self.predictives(&[cell])?.remove(0))
    }

    /// The infotaxis objective less the current entropy (nats),
    /// `(1 - p_end) sum_z p_hat(z | x') H_z - H(pi)`, at each of `cells`: OTTO's `delta`, the
    /// expected change of entropy, by the identity of the module docs (two multiply-adds per
    /// cell, outcome and candidate, four candidates per pass, no logarithm of the
    /// posterior). It differs from the per-outcome sum by at most the omitted outcomes'
    /// share, below `1e-10`.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn entropy_changes(&self, cells: &[Cell]) -> Result<Vec<f64>> {
        let runs = self.run::<4, 2, true, false>(cells)?;
        Ok(cells
            .iter()
            .zip(runs)
            .map(|(&cell, run)| {
                let sum: f64 = run
                    .outcomes
                    .iter()
                    .map(|o| xlnx(o.weight()) - (o.rest.s2 + o.own_s2))
                    .sum();
                sum + xlnx(self.posterior.prob(cell)) - xlnx(run.keep)
            })
            .collect())
    }

    /// [`Lookahead::entropy_changes`] of one cell.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn entropy_change(&self, cell: Cell) -> Result<f64> {
        Ok(self.entropy_changes(&[cell])?[0])
    }
}
