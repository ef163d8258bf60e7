//! The observation model `p_theta(z | x)` on a grid, with the tables that make it fast.

use std::sync::{Arc, OnceLock};

use seek_core::{Cell, Grid, math};
use seek_field::{Field, Sensor};

use crate::fft::FftConvolver;
use crate::table::{GridRows, OffsetTable};
use crate::{Error, Result};

/// Probability mass left out when outcomes of an unbounded sensor are enumerated
/// (predictive distributions, expected entropies): outcomes `0..n` are used, with
/// `P(z >= n) <= OUTCOME_TAIL` at the largest rate on the grid.
pub const OUTCOME_TAIL: f64 = 1e-12;

/// The largest mean count per measurement, at the largest rate on the grid, of a sensor with
/// unbounded counts: its outcomes `0..n` are enumerated with `n` a few standard deviations
/// above the mean, so a mean of `1e6` already means about a million outcomes per sum (the
/// paper's plume gives a mean of at most a few counts).
pub const MAX_MEAN_COUNT: f64 = 1e6;

/// At most this many per-outcome likelihood tables are cached; rarer outcomes are computed
/// when they occur.
const MAX_CACHED_OUTCOMES: u32 = 256;

/// A grid, a field and a sensor: `p_theta(z | x) = sensor(z | R_theta(x))` for every source
/// cell `theta` and measurement cell `x`.
///
/// For a translation-invariant field the model tabulates `R` once over all offsets
/// ([`OffsetTable`], `(2W-1) x (2H-1)`), and the likelihood `p(z | R)` and its logarithm per
/// outcome `z` the first time `z` is needed; tables are shared by every posterior and
/// policy that uses the model, across threads. A field that is not translation invariant
/// is evaluated where needed.
#[derive(Debug)]
pub struct ObservationModel {
    grid: Grid,
    field: Arc<dyn Field>,
    sensor: Arc<dyn Sensor>,
    kernel: Option<OffsetTable>,
    max_rate: f64,
    outcomes: u32,
    likelihood_tables: Vec<OnceLock<OffsetTable>>,
    log_likelihood_tables: Vec<OnceLock<OffsetTable>>,
    entropy_term_tables: Vec<OnceLock<OffsetTable>>,
    distance_term_tables: Vec<OnceLock<OffsetTable>>,
    fft: OnceLock<FftConvolver>,
}

impl ObservationModel {
    /// Builds the model and, for a translation-invariant field, its rate kernel.
    ///
    /// # Errors
    /// [`Error::InvalidRate`] if the field gives a negative, NaN or infinite rate anywhere
    /// on the grid; [`Error::MeanCountTooLarge`] if the sensor's counts are unbounded and
    /// their mean at the largest rate exceeds [`MAX_MEAN_COUNT`].
    pub fn new(grid: Grid, field: Arc<dyn Field>, sensor: Arc<dyn Sensor>) -> Result<Self> {
        let origin = Cell::new(grid.width() - 1, grid.height() - 1);
        let valid = |v: f64| v.is_finite() && v >= 0.0;
        let (kernel, max_rate) = if field.is_translation_invariant() {
            let kernel = OffsetTable::from_fn(grid, |dx, dy| {
                field.rate_at_offset(dx, dy).unwrap_or(f64::NAN)
            });
            if let Some((dx, dy, value)) = kernel.find(valid) {
                // Report the offset as a pair of cells of the doubled grid.
                let at = origin;
                let source_cell = Cell::new(
                    (origin.x as i64 + dx) as usize,
                    (origin.y as i64 + dy) as usize,
                );
                return Err(Error::InvalidRate {
                    source_cell,
                    at,
                    value,
                });
            }
            let max = kernel.max();
            (Some(kernel), max)
        } else {
            let mut max = 0.0_f64;
            for at in grid.cells() {
                for source_cell in grid.cells() {
                    let value = field.rate(source_cell, at);
                    if !valid(value) {
                        return Err(Error::InvalidRate {
                            source_cell,
                            at,
                            value,
                        });
                    }
                    max = max.max(value);
                }
            }
            (None, max)
        };
        Self::from_kernel(grid, field, sensor, kernel, max_rate, MAX_CACHED_OUTCOMES)
    }

    /// The model of the same grid and sensor for `field`, whose rates are this model's
    /// multiplied by `scale`: for a translation-invariant field linear in its release rate,
    /// `R_q = q R_1`, without evaluating the field again (the levels of an unknown release
    /// rate, SPEC section 13). `field` must be that scaled field; it is kept for what reads
    /// the field itself, the kernel is this one scaled. At most `cached_outcomes` outcomes
    /// get likelihood tables (many models share a memory budget).
    ///
    /// # Errors
    /// [`Error::NotTranslationInvariant`] for a model without a kernel;
    /// [`Error::InvalidRate`] for a `scale` that is negative, NaN or infinite;
    /// [`Error::MeanCountTooLarge`] as [`ObservationModel::new`].
    pub fn with_scaled_kernel(
        &self,
        field: Arc<dyn Field>,
        scale: f64,
        cached_outcomes: u32,
    ) -> Result<Self> {
        let base = self.kernel.as_ref().ok_or(Error::NotTranslationInvariant)?;
        if !(scale.is_finite() && scale >= 0.0) {
            let origin = Cell::new(self.grid.width() - 1, self.grid.height() - 1);
            return Err(Error::InvalidRate {
                source_cell: origin,
                at: origin,
                value: scale,
            });
        }
        let kernel = OffsetTable::from_fn(self.grid, |dx, dy| scale * base.get(dx, dy));
        let max_rate = kernel.max();
        Self::from_kernel(
            self.grid,
            field,
            Arc::clone(&self.sensor),
            Some(kernel),
            max_rate,
            cached_outcomes,
        )
    }

    /// [`ObservationModel::new`] with at most `cached_outcomes` likelihood tables per kind.
    ///
    /// # Errors
    /// As [`ObservationModel::new`].
    pub fn with_cache_limit(
        grid: Grid,
        field: Arc<dyn Field>,
        sensor: Arc<dyn Sensor>,
        cached_outcomes: u32,
    ) -> Result<Self> {
        let mut model = Self::new(grid, field, sensor)?;
        let cached = if model.kernel.is_some() {
            model.outcomes.min(cached_outcomes) as usize
        } else {
            0
        };
        for tables in [
            &mut model.likelihood_tables,
            &mut model.log_likelihood_tables,
            &mut model.entropy_term_tables,
            &mut model.distance_term_tables,
        ] {
            tables.truncate(cached);
        }
        Ok(model)
    }

    /// The model from its parts, once the kernel (if any) is known to be valid.
    fn from_kernel(
        grid: Grid,
        field: Arc<dyn Field>,
        sensor: Arc<dyn Sensor>,
        kernel: Option<OffsetTable>,
        max_rate: f64,
        cached_outcomes: u32,
    ) -> Result<Self> {
        let mean = max_rate * sensor.dt();
        if sensor.categories().is_none() && !(mean <= MAX_MEAN_COUNT) {
            return Err(Error::MeanCountTooLarge {
                mean,
                limit: MAX_MEAN_COUNT,
            });
        }
        let outcomes = sensor.outcome_count(max_rate, OUTCOME_TAIL).max(1);
        let cached = if kernel.is_some() {
            outcomes.min(cached_outcomes) as usize
        } else {
            0
        };
        Ok(Self {
            grid,
            field,
            sensor,
            kernel,
            max_rate,
            outcomes,
            likelihood_tables: (0..cached).map(|_| OnceLock::new()).collect(),
            log_likelihood_tables: (0..cached).map(|_| OnceLock::new()).collect(),
            entropy_term_tables: (0..cached).map(|_| OnceLock::new()).collect(),
            distance_term_tables: (0..cached).map(|_| OnceLock::new()).collect(),
            fft: OnceLock::new(),
        })
    }

    /// The grid.
    #[must_use]
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The field model.
    #[must_use]
    pub fn field(&self) -> &Arc<dyn Field> {
        &self.field
    }

    /// The sensor model.
    #[must_use]
    pub fn sensor(&self) -> &Arc<dyn Sensor> {
        &self.sensor
    }

    /// Whether the field is translation invariant (and the model holds one rate kernel).
    #[must_use]
    pub fn is_translation_invariant(&self) -> bool {
        self.kernel.is_some()
    }

    /// The rate kernel `R(source - at)` of a translation-invariant field.
    #[must_use]
    pub fn kernel(&self) -> Option<&OffsetTable> {
        self.kernel.as_ref()
    }

    /// `R_theta(x)` for `theta = source`, `x = at`.
    #[must_use]
    pub fn rate(&self, source: Cell, at: Cell) -> f64 {
        match &self.kernel {
            Some(k) => {
                let (dx, dy) = at.offset_to(source);
                k.get(dx, dy)
            }
            None => self.field.rate(source, at),
        }
    }

    /// The largest rate between any two cells of the grid.
    #[must_use]
    pub fn max_rate(&self) -> f64 {
        self.max_rate
    }

    /// How many outcomes `0..n` sums over measurements enumerate: all of a categorical
    /// sensor's, and for counts all but [`OUTCOME_TAIL`] of the probability at the largest rate.
    #[must_use]
    pub fn outcome_count(&self) -> u32 {
        self.outcomes
    }

    /// Checks that `z` is an outcome of the sensor.
    ///
    /// # Errors
    /// [`Error::InvalidOutcome`] for `z >= K` of a categorical sensor.
    pub fn check_outcome(&self, z: u32) -> Result<()> {
        match self.sensor.categories() {
            Some(k) if z >= k => Err(Error::InvalidOutcome { z, categories: k }),
            _ => Ok(()),
        }
    }

    /// `R_theta(at)` for every source cell `theta`.
    #[must_use]
    pub fn rates(&self, at: Cell) -> GridRows<'_> {
        match &self.kernel {
            Some(table) => GridRows::Window { table, at },
            None => self.dense(|theta| self.field.rate(theta, at)),
        }
    }

    /// `p_theta(z | at)` for every source cell `theta`.
    #[must_use]
    pub fn likelihoods(&self, z: u32, at: Cell) -> GridRows<'_> {
        if let Some(table) = self.likelihood_table(z) {
            return GridRows::Window { table, at };
        }
        self.dense(|theta| self.sensor.likelihood(z, self.rate(theta, at)))
    }

    /// `ln p_theta(z | at)` for every source cell `theta` (`-inf` where impossible).
    #[must_use]
    pub fn log_likelihoods(&self, z: u32, at: Cell) -> GridRows<'_> {
        if let Some(table) = self.log_likelihood_table(z) {
            return GridRows::Window { table, at };
        }
        self.dense(|theta| self.sensor.log_likelihood(z, self.rate(theta, at)))
    }

    /// The cached table `p(z | R(offset))` of a translation-invariant field, built on first
    /// use; `None` for a field that is not, or an outcome too rare to cache.
    #[must_use]
    pub fn likelihood_table(&self, z: u32) -> Option<&OffsetTable> {
        let kernel = self.kernel.as_ref()?;
        let slot = self.likelihood_tables.get(z as usize)?;
        Some(slot.get_or_init(|| {
            OffsetTable::from_fn(self.grid, |dx, dy| {
                self.sensor.likelihood(z, kernel.get(dx, dy))
            })
        }))
    }

    /// The cached table `ln p(z | R(offset))`, as [`ObservationModel::likelihood_table`].
    #[must_use]
    pub fn log_likelihood_table(&self, z: u32) -> Option<&OffsetTable> {
        let kernel = self.kernel.as_ref()?;
        let slot = self.log_likelihood_tables.get(z as usize)?;
        Some(slot.get_or_init(|| {
            OffsetTable::from_fn(self.grid, |dx, dy| {
                self.sensor.log_likelihood(z, kernel.get(dx, dy))
            })
        }))
    }

    /// `p_theta(z | at) ln p_theta(z | at)` for every source cell `theta` (`0` where the
    /// likelihood is `0`): the per-source term of sums such as
    /// `sum_theta pi(theta) p ln p`, which give the entropy of an updated posterior without
    /// forming it (the baselines' lookahead).
    #[must_use]
    pub fn entropy_terms(&self, z: u32, at: Cell) -> GridRows<'_> {
        if let Some(table) = self.entropy_term_table(z) {
            return GridRows::Window { table, at };
        }
        self.dense(|theta| entropy_term(self.sensor.as_ref(), z, self.rate(theta, at)))
    }

    /// The cached table `p(z | R(offset)) ln p(z | R(offset))` (`0` where `p = 0`), as
    /// [`ObservationModel::likelihood_table`].
    #[must_use]
    pub fn entropy_term_table(&self, z: u32) -> Option<&OffsetTable> {
        let kernel = self.kernel.as_ref()?;
        let slot = self.entropy_term_tables.get(z as usize)?;
        Some(slot.get_or_init(|| {
            OffsetTable::from_fn(self.grid, |dx, dy| {
                entropy_term(self.sensor.as_ref(), z, kernel.get(dx, dy))
            })
        }))
    }

    /// `p_theta(z | at) |theta - at|_1` for every source cell `theta`: the per-source term of
    /// `sum_theta pi(theta) p |theta - at|_1`, the mean Manhattan distance to `at` of an
    /// updated posterior without forming it (space-aware infotaxis).
    #[must_use]
    pub fn distance_terms(&self, z: u32, at: Cell) -> GridRows<'_> {
        if let Some(table) = self.distance_term_table(z) {
            return GridRows::Window { table, at };
        }
        self.dense(|theta| {
            let d = (theta.x.abs_diff(at.x) + theta.y.abs_diff(at.y)) as f64;
            self.sensor.likelihood(z, self.rate(theta, at)) * d
        })
    }

    /// The cached table `p(z | R(offset)) |offset|_1`, as
    /// [`ObservationModel::likelihood_table`].
    #[must_use]
    pub fn distance_term_table(&self, z: u32) -> Option<&OffsetTable> {
        let kernel = self.kernel.as_ref()?;
        let slot = self.distance_term_tables.get(z as usize)?;
        Some(slot.get_or_init(|| {
            OffsetTable::from_fn(self.grid, |dx, dy| {
                self.sensor.likelihood(z, kernel.get(dx, dy)) * (dx.abs() + dy.abs()) as f64
            })
        }))
    }

    /// The FFT engine of the expected-rate map, planned on first use.
    pub(crate) fn fft(&self) -> Option<&FftConvolver> {
        let kernel = self.kernel.as_ref()?;
        Some(self.fft.get_or_init(|| FftConvolver::new(kernel)))
    }

    fn dense(&self, f: impl Fn(Cell) -> f64) -> GridRows<'_> {
        GridRows::Dense {
            grid: self.grid,
            values: self.grid.cells().map(f).collect(),
        }
    }
}

/// `p ln p` for `p = sensor(z | rate)`, `0` where `p = 0`.
fn entropy_term(sensor: &dyn Sensor, z: u32, rate: f64) -> f64 {
    let ln_p = sensor.log_likelihood(z, rate);
    if ln_p > f64::NEG_INFINITY {
        math::exp(ln_p) * ln_p
    } else {
        0.0
    }
}
