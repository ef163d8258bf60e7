//! The deterministic tie rule every scored baseline shares.
//!
//! Candidates are the robot's successors in [`Motion::moves`](seek_core::Motion::moves)
//! order. A policy gives each a score (lower is better) and the chance `p_end` of finding
//! the source on arriving there; the chosen candidate is
//!
//! 0. a candidate that finds the source with certainty (`p_end >= 1 - 1e-10`, OTTO's forced
//!    move) is taken before any other: with every entropy zero, the scores cannot say so,
//!    and entrotaxis, which scores only the measurement, would otherwise walk past it;
//! 1. among those whose score is within `tolerance * max(max_k |score_k|, unit)` of the
//!    best score, where `unit` is `1` for the entropy-based scores (nats, bits: quantities
//!    of order one, whose rounding and outcome cut-off errors are absolute, about `1e-13`,
//!    even when every score is near zero) and `0` for the expected rate (any scale),
//! 2. among those whose `p_end` is within `tolerance * max_k p_end_k` of the largest `p_end`
//!    (among equally good moves, the one likelier to end the search now: this is what makes
//!    every policy step onto a neighbouring cell that certainly holds the source, where the
//!    entropy-based scores are all zero),
//! 3. the first in move order.
//!
//! The tolerance is relative so that floating-point noise in mirror-symmetric situations
//! (about `1e-16` of the scores) never decides; the default is [`DEFAULT_TIE_TOLERANCE`].

use seek_core::{Cell, ParamError};
use seek_policy::{Plan, PlanInfo, SearchState};

/// The default relative tie tolerance, `1e-12`.
pub const DEFAULT_TIE_TOLERANCE: f64 = 1e-12;

/// A move with at least this chance of finding the source is taken outright (OTTO's
/// `p_end > 1 - EPSILON` forced move, `EPSILON = 1e-10`).
const CERTAIN_END: f64 = 1.0 - 1e-10;

/// The largest tie tolerance a configuration may ask for.
const MAX_TIE_TOLERANCE: f64 = 1e-3;

/// Checks a `tie_tolerance` parameter: finite and in `[0, 1e-3]`.
pub(crate) fn check_tie_tolerance(value: f64) -> Result<f64, ParamError> {
    if (0.0..=MAX_TIE_TOLERANCE).contains(&value) {
        Ok(value)
    } else {
        Err(ParamError::new(
            "tie_tolerance",
            value,
            "must be in [0, 1e-3]",
        ))
    }
}

/// One candidate step and its score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Scored {
    /// The cell the step leads to.
    pub(crate) cell: Cell,
    /// The policy's objective; lower is better. NaN counts as `+inf`.
    pub(crate) score: f64,
    /// Probability of finding the source on arrival.
    pub(crate) p_end: f64,
}

fn finite_or_inf(v: f64) -> f64 {
    if v.is_nan() { f64::INFINITY } else { v }
}

/// The index of the chosen candidate under the rule of this module, with the score unit
/// `unit`; `None` for no candidates.
pub(crate) fn choose(candidates: &[Scored], tolerance: f64, unit: f64) -> Option<usize> {
    if let Some(i) = candidates.iter().position(|c| c.p_end >= CERTAIN_END) {
        return Some(i);
    }
    let best = candidates
        .iter()
        .map(|c| finite_or_inf(c.score))
        .fold(f64::INFINITY, f64::min);
    let scale = candidates
        .iter()
        .map(|c| finite_or_inf(c.score).abs())
        .filter(|v| v.is_finite())
        .fold(unit, f64::max);
    let ties = |c: &Scored| {
        let s = finite_or_inf(c.score);
        s == best || s - best <= tolerance * scale
    };
    let best_end = candidates
        .iter()
        .filter(|c| ties(c))
        .map(|c| c.p_end)
        .fold(0.0, f64::max);
    candidates
        .iter()
        .position(|c| ties(c) && best_end - c.p_end <= tolerance * best_end)
        .or_else(|| (!candidates.is_empty()).then_some(0))
}

/// The one-step plan to the successor of the robot with the lowest score, under the rule of
/// this module with the score unit `unit`; `scores` gets the successors in move order and
/// returns their scores in the same order. The plan's objective is the chosen score.
///
/// # Errors
/// What `scores` returns, or [`seek_policy::Error::InvalidPlan`] when the robot has no
/// successor (a 1 x 1 grid without staying).
pub(crate) fn best_step(
    state: &SearchState<'_>,
    tolerance: f64,
    unit: f64,
    scores: impl FnOnce(&[Cell]) -> seek_policy::Result<Vec<f64>>,
) -> seek_policy::Result<Plan> {
    let cells: Vec<Cell> = state.successors().collect();
    if cells.is_empty() {
        return Err(seek_policy::Error::InvalidPlan(
            "the robot has no move".into(),
        ));
    }
    let values = scores(&cells)?;
    let candidates: Vec<Scored> = cells
        .iter()
        .zip(values)
        .map(|(&cell, score)| Scored {
            cell,
            score,
            p_end: state.detection * state.posterior.prob(cell),
        })
        .collect();
    let i = choose(&candidates, tolerance, unit).unwrap_or(0);
    Ok(one_step(candidates[i].cell, Some(candidates[i].score)))
}

/// A plan of one step, with horizon 1 and an optional objective value.
pub(crate) fn one_step(cell: Cell, objective: Option<f64>) -> Plan {
    Plan::new(vec![cell]).with_info(PlanInfo {
        horizon: Some(1),
        objective,
        ..PlanInfo::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(score: f64, p_end: f64) -> Scored {
        Scored {
            cell: Cell::new(0, 0),
            score,
            p_end,
        }
    }

    #[test]
    fn lowest_score_wins() {
        assert_eq!(
            choose(&[s(2.0, 0.0), s(1.0, 0.0), s(3.0, 0.0)], 1e-12, 0.0),
            Some(1)
        );
    }

    #[test]
    fn near_ties_go_to_the_first() {
        let a = 1.234_567_890_123;
        let noisy = a * (1.0 + 3e-16);
        assert_eq!(
            choose(&[s(9.0, 0.0), s(noisy, 0.0), s(a, 0.0)], 1e-12, 0.0),
            Some(1)
        );
        // Without tolerance the exact minimum decides.
        assert_eq!(
            choose(&[s(9.0, 0.0), s(noisy, 0.0), s(a, 0.0)], 0.0, 0.0),
            Some(2)
        );
    }

    #[test]
    fn a_unit_makes_near_zero_scores_tie() {
        let c = [s(0.0, 0.0), s(3e-13, 0.4)];
        assert_eq!(choose(&c, 1e-12, 0.0), Some(0));
        assert_eq!(choose(&c, 1e-12, 1.0), Some(1));
    }

    #[test]
    fn ties_prefer_the_likelier_end() {
        assert_eq!(
            choose(&[s(0.0, 0.0), s(0.0, 1.0), s(0.0, 0.0)], 1e-12, 0.0),
            Some(1)
        );
        // p_end only breaks ties: a better score wins over a larger p_end.
        assert_eq!(choose(&[s(1.0, 0.9), s(0.5, 0.1)], 1e-12, 0.0), Some(1));
    }

    #[test]
    fn a_certain_end_is_taken_outright() {
        assert_eq!(choose(&[s(0.0, 0.0), s(1.0, 1.0)], 1e-12, 0.0), Some(1));
        assert_eq!(
            choose(&[s(0.0, 0.0), s(1.0, 1.0 - 1e-9)], 1e-12, 0.0),
            Some(0)
        );
    }

    #[test]
    fn nan_scores_never_win() {
        assert_eq!(
            choose(&[s(f64::NAN, 0.5), s(4.0, 0.0)], 1e-12, 0.0),
            Some(1)
        );
        assert_eq!(choose(&[s(f64::NAN, 0.0)], 1e-12, 0.0), Some(0));
        assert_eq!(choose(&[], 1e-12, 0.0), None);
    }

    #[test]
    fn tolerance_is_checked() {
        assert!(check_tie_tolerance(0.0).is_ok());
        assert_eq!(
            check_tie_tolerance(0.5).unwrap_err().to_string(),
            "tie_tolerance must be in [0, 1e-3], got 0.5"
        );
        assert!(check_tie_tolerance(f64::NAN).is_err());
    }
}
