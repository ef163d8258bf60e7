//! The levels of the unknown parameters and the observation model of each.

use std::sync::Arc;

use seek_core::Grid;
use seek_field::{Field, Sensor};

use crate::model::ObservationModel;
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
    pub(super) grid: Grid,
    pub(super) release_rate: Axis,
    pub(super) wind_angle: Axis,
    pub(super) levels: Vec<ObservationModel>,
    /// `q_r / q_0` per level when each wind level's kernels are one scaled, so that the
    /// expected-rate map convolves once per wind level; `None` when every level has its own.
    pub(super) release_scale: Option<Vec<f64>>,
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

/// `q_r / q_0` for every release level.
fn scales_of(axis: &Axis) -> Vec<f64> {
    axis.values.iter().map(|q| q / axis.values[0]).collect()
}
