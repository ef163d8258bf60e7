//! The expected-rate map `T(x) = E_{theta ~ pi} R_theta(x)`: the terminal reward of
//! problem (11) and the objective of the expected-rate baseline.

use seek_core::Cell;

use crate::map::GridMap;
use crate::model::ObservationModel;
use crate::posterior::Posterior;
use crate::{Error, Result};

/// Below this many cells the direct sum beats the FFT.
pub(crate) const FFT_MIN_CELLS: usize = 256;

impl Posterior {
    /// `T(at) = sum_theta pi(theta) R_theta(at)` for one cell.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn expected_rate(&self, model: &ObservationModel, at: Cell) -> Result<f64> {
        self.grid().check(at)?;
        Ok(self.weighted_sum(&model.rates(at)))
    }

    /// `T(x)` for every cell: by FFT convolution with the rate kernel when the field is
    /// translation invariant (and the grid has at least 256 cells), by the direct sum
    /// otherwise. The two agree to `1e-9` of the map's largest value (see the tests).
    ///
    /// # Errors
    /// A model of another grid.
    pub fn expected_rate_map(&self, model: &ObservationModel) -> Result<GridMap> {
        if model.is_translation_invariant() && self.grid().len() >= FFT_MIN_CELLS {
            self.expected_rate_map_fft(model)
        } else {
            self.expected_rate_map_direct(model)
        }
    }

    /// `T(x)` for every cell by the direct sum over sources, `O((W H)^2)`.
    ///
    /// # Errors
    /// A model of another grid.
    pub fn expected_rate_map_direct(&self, model: &ObservationModel) -> Result<GridMap> {
        self.check_model(model)?;
        Ok(GridMap::from_fn(self.grid(), |at| {
            self.weighted_sum(&model.rates(at))
        }))
    }

    /// `T(x)` for every cell by FFT convolution, `O(W H log(W H))`.
    ///
    /// # Errors
    /// [`Error::NotTranslationInvariant`] for a field that is not, or a model of another grid.
    pub fn expected_rate_map_fft(&self, model: &ObservationModel) -> Result<GridMap> {
        self.check_model(model)?;
        let fft = model.fft().ok_or(Error::NotTranslationInvariant)?;
        Ok(GridMap::from_mat(
            self.grid(),
            fft.correlate(|y| self.row(y)),
        ))
    }
}
