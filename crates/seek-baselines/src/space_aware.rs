//! `space-aware-infotaxis` (Loisy & Eloy, Proc. R. Soc. A 2022), as OTTO defines it.

use rand::Rng;
use serde::{Deserialize, Serialize};

use seek_core::{ParamError, math};
use seek_policy::{Plan, Policy, SearchState};

use crate::Lookahead;
use crate::choice::{DEFAULT_TIE_TOLERANCE, best_step, check_tie_tolerance};

/// Parameters of [`SpaceAwareInfotaxis`] (`kind = "space-aware-infotaxis"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpaceAwareInfotaxisParams {
    /// Relative tolerance under which two candidates' scores tie (see the crate docs'
    /// tie rule); default `1e-12`, at most `1e-3`.
    pub tie_tolerance: f64,
}

impl Default for SpaceAwareInfotaxisParams {
    fn default() -> Self {
        Self {
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }
}

impl SpaceAwareInfotaxisParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// A tie tolerance outside `[0, 1e-3]`.
    pub fn validate(self) -> Result<SpaceAwareInfotaxis, ParamError> {
        Ok(SpaceAwareInfotaxis {
            tie_tolerance: check_tie_tolerance(self.tie_tolerance)?,
        })
    }
}

/// The value Loisy & Eloy give a belief with mean Manhattan distance `d` to the source and
/// entropy `h_bits` (bits): `J = log2(d + 2^(h_bits - 1) - 1/2)`, and the raw argument where
/// it is not positive (as OTTO's `_space_aware_infotaxis`; it is `0` exactly for a point mass
/// on the candidate itself, and never negative for a belief).
#[must_use]
pub fn space_aware_value(d: f64, h_bits: f64) -> f64 {
    let v = d + math::exp2(h_bits - 1.0) - 0.5;
    if v > 0.0 { math::log2(v) } else { v }
}

/// Moves to the candidate `x'` that minimises (SPEC section 6)
///
/// ```text
/// sum_z (1 - p_end) p_hat(z | x') J(D_z, H_z),   J(D, H) = log2(D + 2^(H - 1) - 1/2),
/// ```
///
/// with `D_z` the mean Manhattan distance from `x'` to the source and `H_z` the entropy in
/// bits of the belief after not finding the source at `x'` and measuring `z`; the
/// source-found branch counts `0` (OTTO's `J(s^Omega) = 0`), and `J` is applied through
/// [`space_aware_value`]. This is OTTO's `_space_aware_infotaxis` with the same conditioning
/// on non-detection. The plan's objective is the sum.
#[derive(Debug, Clone, PartialEq)]
pub struct SpaceAwareInfotaxis {
    tie_tolerance: f64,
}

impl Default for SpaceAwareInfotaxis {
    fn default() -> Self {
        Self {
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }
}

impl SpaceAwareInfotaxis {
    /// The objective of the candidate `cell`.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn score(look: &Lookahead<'_>, cell: seek_core::Cell) -> seek_bayes::Result<f64> {
        Ok(Self::objective(&look.forecast(cell)?))
    }

    /// The objective from a candidate's [`Forecast`](crate::Forecast) (with distances).
    #[must_use]
    pub fn objective(forecast: &crate::Forecast) -> f64 {
        forecast
            .outcomes
            .iter()
            .filter(|o| o.weight > 0.0)
            .map(|o| o.weight * space_aware_value(o.mean_distance.unwrap_or(0.0), o.entropy_bits()))
            .sum()
    }
}

impl Policy for SpaceAwareInfotaxis {
    fn plan(&self, state: &SearchState<'_>, _rng: &mut dyn Rng) -> seek_policy::Result<Plan> {
        let look = Lookahead::new(state.model, state.posterior, state.detection)?;
        best_step(state, self.tie_tolerance, 1.0, |cells| {
            Ok(look.forecasts(cells)?.iter().map(Self::objective).collect())
        })
    }
}
