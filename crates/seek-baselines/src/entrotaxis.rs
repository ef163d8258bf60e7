//! `entrotaxis` (Hutchinson, Oh & Chen, Information Fusion 2018).

use rand::Rng;
use serde::{Deserialize, Serialize};

use seek_core::{ParamError, math};
use seek_policy::{Plan, Policy, SearchState};

use crate::Lookahead;
use crate::choice::{DEFAULT_TIE_TOLERANCE, best_step, check_tie_tolerance};

/// Parameters of [`Entrotaxis`] (`kind = "entrotaxis"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EntrotaxisParams {
    /// Relative tolerance under which two candidates' scores tie (see the crate docs'
    /// tie rule); default `1e-12`, at most `1e-3`.
    pub tie_tolerance: f64,
}

impl Default for EntrotaxisParams {
    fn default() -> Self {
        Self {
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }
}

impl EntrotaxisParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// A tie tolerance outside `[0, 1e-3]`.
    pub fn validate(self) -> Result<Entrotaxis, ParamError> {
        Ok(Entrotaxis {
            tie_tolerance: check_tie_tolerance(self.tie_tolerance)?,
        })
    }
}

/// Moves to the candidate `x'` whose predictive measurement distribution `p_hat(. | x')` has
/// the largest entropy `-sum_z p_hat(z | x') ln p_hat(z | x')` (SPEC section 6): where the
/// outcome is most uncertain. The plan's objective is minus that entropy (nats).
///
/// The measurement is only taken if arriving at `x'` did not find the source, so `p_hat` is
/// computed, as in [`Infotaxis`](crate::Infotaxis), on the belief conditioned on not finding
/// the source at `x'` (Hutchinson et al. have no detection on arrival; with the candidate's
/// own probability left in, a belief certain of a neighbour would make every predictive the
/// same). A candidate where the source is certainly found (`p_end = 1`) has an empty
/// predictive and entropy `0`.
#[derive(Debug, Clone, PartialEq)]
pub struct Entrotaxis {
    tie_tolerance: f64,
}

impl Default for Entrotaxis {
    fn default() -> Self {
        Self {
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }
}

impl Entrotaxis {
    /// The objective of the candidate `cell`: minus the predictive entropy, nats.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn score(look: &Lookahead<'_>, cell: seek_core::Cell) -> seek_bayes::Result<f64> {
        Ok(Self::objective(&look.predictive(cell)?))
    }

    /// The objective from a candidate's [`Forecast`](crate::Forecast): minus the entropy of
    /// its predictive distribution.
    #[must_use]
    pub fn objective(forecast: &crate::Forecast) -> f64 {
        let h: f64 = forecast
            .predictive()
            .iter()
            .filter(|&&p| p > 0.0)
            .map(|&p| -p * math::ln(p))
            .sum();
        -h
    }
}

impl Policy for Entrotaxis {
    fn plan(&self, state: &SearchState<'_>, _rng: &mut dyn Rng) -> seek_policy::Result<Plan> {
        let look = Lookahead::new(state.model, state.posterior, state.detection)?;
        best_step(state, self.tie_tolerance, 1.0, |cells| {
            Ok(look
                .predictives(cells)?
                .iter()
                .map(Self::objective)
                .collect())
        })
    }
}
