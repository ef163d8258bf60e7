//! `infotaxis` (Vergassola, Villermaux & Shraiman, Nature 2007), as OTTO defines it.

use rand::Rng;
use serde::{Deserialize, Serialize};

use seek_core::ParamError;
use seek_policy::{Plan, Policy, SearchState};

use crate::Lookahead;
use crate::choice::{DEFAULT_TIE_TOLERANCE, best_step, check_tie_tolerance};

/// Parameters of [`Infotaxis`] (`kind = "infotaxis"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InfotaxisParams {
    /// Relative tolerance under which two candidates' scores tie (see the crate docs'
    /// tie rule); default `1e-12`, at most `1e-3`.
    pub tie_tolerance: f64,
}

impl Default for InfotaxisParams {
    fn default() -> Self {
        Self {
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }
}

impl InfotaxisParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// A tie tolerance outside `[0, 1e-3]`.
    pub fn validate(self) -> Result<Infotaxis, ParamError> {
        Ok(Infotaxis {
            tie_tolerance: check_tie_tolerance(self.tie_tolerance)?,
        })
    }
}

/// Moves to the candidate `x'` that minimises the expected entropy after the move and its
/// measurement (SPEC section 6),
///
/// ```text
/// (1 - p_end) sum_z p_hat(z | x') H(pi | x', z),    p_end = detection * pi(x'),
/// ```
///
/// where `p_hat` and the updated belief are computed on the belief conditioned on not finding
/// the source at `x'` (the source-found branch has zero entropy). This is OTTO's `_infotaxis`
/// (`heuristicpolicy.py`, one step ahead) with the same conditioning. Like OTTO, the score
/// is the expected change of entropy (the expected entropy less the current one, which
/// changes no decision); OTTO measures it in bits, which scales every score alike. The
/// plan's objective is that change, in nats.
#[derive(Debug, Clone, PartialEq)]
pub struct Infotaxis {
    tie_tolerance: f64,
}

impl Default for Infotaxis {
    fn default() -> Self {
        Self {
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }
}

impl Infotaxis {
    /// The objective of the candidate `cell`: the expected entropy after the move less the
    /// current entropy (nats; [`Lookahead::entropy_change`]), which ranks candidates as the
    /// expected entropy does.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn score(look: &Lookahead<'_>, cell: seek_core::Cell) -> seek_bayes::Result<f64> {
        look.entropy_change(cell)
    }
}

impl Policy for Infotaxis {
    fn plan(&self, state: &SearchState<'_>, _rng: &mut dyn Rng) -> seek_policy::Result<Plan> {
        let look = Lookahead::new(state.model, state.posterior, state.detection)?;
        best_step(state, self.tie_tolerance, 1.0, |cells| {
            Ok(look.entropy_changes(cells)?)
        })
    }
}
