//! `tree-search`: an expectimax search over moves and measurement outcomes a few steps deep
//! in belief space, with a space-aware estimate of the steps left at its leaves.
//!
//! Space-aware infotaxis (Loisy & Eloy, Proc. R. Soc. A 2022) looks one step ahead and
//! scores the beliefs it may reach by `log2(D + 2^(H - 1) - 1/2)`, the logarithm of a proxy
//! for the number of steps left (`D` the mean Manhattan distance to the source, `H` the
//! entropy in bits). This policy solves the Bellman equation of the search, "one step costs
//! one, finding the source ends it", exactly for `depth` steps and puts an estimate of the
//! steps left at the leaves:
//!
//! ```text
//! Q_d(b, x') = 1 + sum_z w_z V_{d-1}(b_{x',z}),        w_z = (1 - p_end) p_hat(z | x')
//! V_d(b)     = min over the successors x'' of x' of Q_d(b, x''),
//! V_0(b)     = offset + distance_weight * D + bits_weight * H
//!                     + entropy_weight * (2^(H - 1) - 1/2), at least 0        (value = "steps")
//! ```
//!
//! where `b_{x',z}` is the belief after moving to `x'`, not finding the source there and
//! measuring `z`, and the source-found branch counts zero. With `value = "log2"` (the
//! default; the linear leaf above measured worse on the isotropic benchmark) the leaf is
//! space-aware infotaxis's own `log2(D + 2^(H - 1) - 1/2)`, so that `depth = 1` is exactly
//! space-aware infotaxis (the unit step cost shifts every candidate alike).
//!
//! The last level never materialises a posterior: [`Lookahead::forecasts`] gives every
//! outcome's weight, `D_z` and `H_z` from the model's cached table sums. Only the inner nodes
//! (moves and outcomes above the last level) copy and update a posterior. A branch whose
//! probability along the path is below `prune` is valued by the leaf estimate where it
//! stands instead of being expanded: the cut changes `Q` by at most `prune` times the
//! spread of the values, and bounds the decision's cost.
//!
//! The search is deterministic (no random draw) and its sums run in a fixed order, so a
//! decision is the same on every thread count; ties at the root follow the crate's rule.

use rand::Rng;
use serde::{Deserialize, Serialize};

use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Motion, ParamError, math};
use seek_policy::{Plan, Policy, SearchState};

use crate::choice::{DEFAULT_TIE_TOLERANCE, best_step, check_tie_tolerance};
use crate::{Forecast, Lookahead, OutcomeForecast, space_aware_value};

/// The deepest search a configuration may ask for: at isotropic-53 a depth of 3 costs a few
/// milliseconds per decision, and every level multiplies it by about 16.
const MAX_DEPTH: u32 = 4;

/// What the leaves of [`TreeSearch`] are worth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LeafValue {
    /// An estimate of the steps left, `offset + distance_weight * D + bits_weight * H +
    /// entropy_weight * (2^(H - 1) - 1/2)`, at least `0`: with the default weights
    /// `(0, 1, 0, 1)` the proxy inside space-aware infotaxis's logarithm, exact for a
    /// known source (`H = 0`).
    Steps,
    /// Space-aware infotaxis's value `log2(D + 2^(H - 1) - 1/2)` ([`space_aware_value`]);
    /// the weights are ignored.
    Log2,
}

/// Parameters of [`TreeSearch`] (`kind = "tree-search"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TreeSearchParams {
    /// Moves searched ahead, `1..=4`; default `2`.
    pub depth: u32,
    /// The leaf value; default `"log2"` (the `"steps"` leaf measured worse, see
    /// `docs/results/isotropic.md`).
    pub value: LeafValue,
    /// Constant term of the `"steps"` leaf (the cost of not having found the source yet);
    /// default `0`.
    pub offset: f64,
    /// Weight of the mean Manhattan distance in the `"steps"` leaf; default `1`.
    pub distance_weight: f64,
    /// Weight of the entropy `H` (bits) in the `"steps"` leaf; default `0`.
    pub bits_weight: f64,
    /// Weight of `2^(H - 1) - 1/2` in the `"steps"` leaf; default `1`.
    pub entropy_weight: f64,
    /// A branch whose probability along the path is below this is valued by the leaf
    /// estimate instead of being expanded; in `[0, 1)`, default `1e-3`.
    pub prune: f64,
    /// Relative tolerance under which two root candidates' values tie (the crate's tie
    /// rule); default `1e-12`, at most `1e-3`.
    pub tie_tolerance: f64,
}

impl Default for TreeSearchParams {
    fn default() -> Self {
        Self {
            depth: 2,
            value: LeafValue::Log2,
            offset: 0.0,
            distance_weight: 1.0,
            bits_weight: 0.0,
            entropy_weight: 1.0,
            prune: 1e-3,
            tie_tolerance: DEFAULT_TIE_TOLERANCE,
        }
    }
}

/// `value` when it is finite and `>= 0`, else the error naming `name`.
fn non_negative(name: &'static str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ParamError::new(name, value, "must be finite and >= 0"))
    }
}

impl TreeSearchParams {
    /// Checks the parameters.
    ///
    /// # Errors
    /// A depth outside `1..=4`, a negative or non-finite weight, `prune` outside `[0, 1)`
    /// or a tie tolerance outside `[0, 1e-3]`; the error names the key and the value.
    pub fn validate(self) -> Result<TreeSearch, ParamError> {
        if !(1..=MAX_DEPTH).contains(&self.depth) {
            return Err(ParamError::new("depth", self.depth, "must be in [1, 4]"));
        }
        if !(0.0..1.0).contains(&self.prune) {
            return Err(ParamError::new("prune", self.prune, "must be in [0, 1)"));
        }
        Ok(TreeSearch {
            depth: self.depth,
            value: self.value,
            offset: non_negative("offset", self.offset)?,
            distance_weight: non_negative("distance_weight", self.distance_weight)?,
            bits_weight: non_negative("bits_weight", self.bits_weight)?,
            entropy_weight: non_negative("entropy_weight", self.entropy_weight)?,
            prune: self.prune,
            tie_tolerance: check_tie_tolerance(self.tie_tolerance)?,
        })
    }
}

/// Expectimax over moves and measurement outcomes, `depth` moves deep, with a space-aware
/// leaf value (see the module docs). The plan is one step; its objective is the root value
/// `Q_depth` of the chosen move (expected steps left with `value = "steps"`).
#[derive(Debug, Clone, PartialEq)]
pub struct TreeSearch {
    depth: u32,
    value: LeafValue,
    offset: f64,
    distance_weight: f64,
    bits_weight: f64,
    entropy_weight: f64,
    prune: f64,
    tie_tolerance: f64,
}

impl Default for TreeSearch {
    fn default() -> Self {
        TreeSearchParams::default()
            .validate()
            .expect("the default parameters are valid")
    }
}

/// What one search needs besides the node's belief.
struct Search<'s> {
    policy: &'s TreeSearch,
    model: &'s ObservationModel,
    motion: Motion,
    detection: f64,
}

impl TreeSearch {
    /// The leaf value of one outcome's belief (its mean distance and entropy).
    fn leaf(&self, o: &OutcomeForecast) -> f64 {
        let d = o.mean_distance.unwrap_or(0.0);
        let h = o.entropy_bits();
        match self.value {
            LeafValue::Steps => (self.offset
                + self.distance_weight * d
                + self.bits_weight * h
                + self.entropy_weight * (math::exp2(h - 1.0) - 0.5))
                .max(0.0),
            LeafValue::Log2 => space_aware_value(d, h),
        }
    }
}

impl Search<'_> {
    /// `Q_depth(b, x')` for each of `cells` (successors of the node's cell) under the
    /// belief `posterior`, reached with probability `reach`.
    fn q_values(
        &self,
        posterior: &Posterior,
        cells: &[Cell],
        depth: u32,
        reach: f64,
    ) -> seek_policy::Result<Vec<f64>> {
        let look = Lookahead::new(self.model, posterior, self.detection)?;
        let forecasts = look.forecasts(cells)?;
        forecasts
            .iter()
            .map(|f| self.q_value(posterior, f, depth, reach))
            .collect()
    }

    /// `Q_depth(b, x')` of one candidate from its forecast.
    fn q_value(
        &self,
        posterior: &Posterior,
        f: &Forecast,
        depth: u32,
        reach: f64,
    ) -> seek_policy::Result<f64> {
        let mut q = 1.0;
        for o in f.outcomes.iter().filter(|o| o.weight > 0.0) {
            let p = reach * o.weight;
            let v = if depth > 1 && p >= self.policy.prune {
                self.expand(posterior, f.cell, o.z, depth - 1, p)?
                    .unwrap_or_else(|| self.policy.leaf(o))
            } else {
                self.policy.leaf(o)
            };
            q += o.weight * v;
        }
        Ok(q)
    }

    /// `V_depth` of the belief after moving to `cell`, not finding the source and measuring
    /// `z`; `None` when that belief cannot be formed (a contradiction, which the outcome's
    /// positive weight rules out up to rounding) or `cell` has no successor.
    fn expand(
        &self,
        posterior: &Posterior,
        cell: Cell,
        z: u32,
        depth: u32,
        reach: f64,
    ) -> seek_policy::Result<Option<f64>> {
        let mut child = posterior.clone();
        if child.observe_absence(cell, self.detection).is_err()
            || child.update(self.model, cell, z).is_err()
        {
            return Ok(None);
        }
        let next: Vec<Cell> = self
            .motion
            .successors(self.model.grid(), cell)
            .map(|(_, c)| c)
            .collect();
        if next.is_empty() {
            return Ok(None);
        }
        let q = self.q_values(&child, &next, depth, reach)?;
        Ok(q.into_iter().reduce(f64::min))
    }
}

impl TreeSearch {
    /// The search of one decision from `state`.
    fn search<'s>(&'s self, state: &SearchState<'s>) -> Search<'s> {
        Search {
            policy: self,
            model: state.model,
            motion: state.motion,
            detection: state.detection,
        }
    }

    /// The root values `Q_depth(b, x')` of the robot's successors, in move order: with
    /// `value = "steps"`, the expected number of steps left after taking each.
    ///
    /// # Errors
    /// A posterior of another grid than the model's.
    pub fn values(&self, state: &SearchState<'_>) -> seek_policy::Result<Vec<(Cell, f64)>> {
        let cells: Vec<Cell> = state.successors().collect();
        let q = self
            .search(state)
            .q_values(state.posterior, &cells, self.depth, 1.0)?;
        Ok(cells.into_iter().zip(q).collect())
    }
}

impl Policy for TreeSearch {
    fn plan(&self, state: &SearchState<'_>, _rng: &mut dyn Rng) -> seek_policy::Result<Plan> {
        let search = self.search(state);
        best_step(state, self.tie_tolerance, 1.0, |cells| {
            search.q_values(state.posterior, cells, self.depth, 1.0)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_are_checked_with_key_and_value() {
        let bad = |p: TreeSearchParams| p.validate().unwrap_err().to_string();
        let d = TreeSearchParams::default;
        assert_eq!(
            bad(TreeSearchParams { depth: 0, ..d() }),
            "depth must be in [1, 4], got 0"
        );
        assert_eq!(
            bad(TreeSearchParams { depth: 5, ..d() }),
            "depth must be in [1, 4], got 5"
        );
        assert_eq!(
            bad(TreeSearchParams { prune: 1.0, ..d() }),
            "prune must be in [0, 1), got 1"
        );
        assert_eq!(
            bad(TreeSearchParams {
                entropy_weight: -0.5,
                ..d()
            }),
            "entropy_weight must be finite and >= 0, got -0.5"
        );
        assert_eq!(
            bad(TreeSearchParams {
                distance_weight: f64::NAN,
                ..d()
            }),
            "distance_weight must be finite and >= 0, got NaN"
        );
        assert!(d().validate().is_ok());
    }

    #[test]
    fn toml_keys_parse_and_unknown_ones_are_refused() {
        let p: TreeSearchParams = toml::from_str("depth = 3\nvalue = \"log2\"").unwrap();
        assert_eq!(p.depth, 3);
        assert_eq!(p.value, LeafValue::Log2);
        assert!(toml::from_str::<TreeSearchParams>("horizon = 3").is_err());
        let e = toml::from_str::<TreeSearchParams>("value = \"exact\"").unwrap_err();
        assert!(e.to_string().contains("exact"), "{e}");
    }

    #[test]
    fn the_steps_leaf_is_the_distance_for_a_known_source() {
        let t = TreeSearchParams {
            value: LeafValue::Steps,
            ..TreeSearchParams::default()
        }
        .validate()
        .unwrap();
        // A point mass three steps away: H = 0, so 2^(H - 1) - 1/2 = 0.
        let o = OutcomeForecast {
            z: 0,
            weight: 1.0,
            entropy: 0.0,
            mean_distance: Some(3.0),
        };
        assert_eq!(t.leaf(&o), 3.0);
        // Two equally likely cells at distance 1 and 3: D = 2, H = 1 bit, 2 + 1 - 1/2.
        let o = OutcomeForecast {
            entropy: std::f64::consts::LN_2,
            mean_distance: Some(2.0),
            ..o
        };
        assert!((t.leaf(&o) - 2.5).abs() < 1e-15);
    }
}
