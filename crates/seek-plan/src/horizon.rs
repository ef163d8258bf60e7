//! The planning horizon `I_k` of eq. (10) and the cut that keeps a window within the budget.

use serde::{Deserialize, Serialize};

use seek_bayes::Posterior;
use seek_policy::{Costs, Error, Result};

/// The unit of the entropy `H(pi_k)` in eq. (10) (config key `horizon_entropy`).
///
/// The paper names no base. Bits reproduce its steps per measurement on a 101 x 101 grid
/// (Table I: 254.7 / 76.4 = 3.3 and 275.7 / 65.1 = 4.2) far better than nats (SPEC
/// section 5), so bits are the default.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EntropyUnit {
    /// `H = -sum pi log2 pi` (`"bits"`, the default).
    #[default]
    Bits,
    /// `H = -sum pi ln pi` (`"nats"`).
    Nats,
}

impl EntropyUnit {
    /// `H(pi)` in this unit.
    #[must_use]
    pub fn entropy(self, posterior: &Posterior) -> f64 {
        match self {
            Self::Bits => posterior.entropy_bits(),
            Self::Nats => posterior.entropy(),
        }
    }
}

/// Eq. (10) with the clamp of SPEC section 5:
/// `I_k = clamp(floor(kappa * S / H(pi_k)), 1, max_horizon)`.
///
/// `entropy` is `H(pi_k)` in the unit the caller chose; `H = 0` (a posterior certain of the
/// source) gives `max_horizon`. `max_horizon` must be at least 1.
///
/// # Example
/// ```
/// use seek_plan::planning_horizon;
///
/// // A uniform prior on 101 x 101 cells has H = log2(10201) = 13.3 bits:
/// // floor(10 * 5 / 13.3) = 3 steps before the next measurement.
/// assert_eq!(planning_horizon(10.0, 5.0, 10201f64.log2(), 40), 3);
/// assert_eq!(planning_horizon(10.0, 5.0, 0.0, 40), 40);
/// ```
#[must_use]
pub fn planning_horizon(
    kappa: f64,
    measurement_cost: f64,
    entropy: f64,
    max_horizon: usize,
) -> usize {
    let max_horizon = max_horizon.max(1);
    if !(entropy > 0.0) {
        return max_horizon;
    }
    let raw = (kappa * measurement_cost / entropy).floor();
    if !(raw < max_horizon as f64) {
        // Also catches an infinite ratio (entropy subnormal).
        return max_horizon;
    }
    if raw < 1.0 { 1 } else { raw as usize }
}

/// Slack on budget comparisons, seconds: a plan that overruns by rounding alone is feasible.
const BUDGET_SLACK: f64 = 1e-9;

/// The most steps a planning window may take within `budget_left` (problem 11's cost
/// constraint `sum of step costs + measurement costs <= C_k`, with `C_k` the budget left).
///
/// Every step costs `move_time` (staying included), and a window closes with a measurement
/// of `measurement_time`, so a window of `I` steps costs `I * move_time + measurement_time`;
/// the measurement that opened the window has been paid already. When the budget cannot pay
/// even one step and the closing measurement, the window is the episode's last: it may spend
/// the whole budget on steps (no measurement could follow them anyway). `None` (no budget)
/// and a zero `move_time` put no limit on the steps (`usize::MAX`).
///
/// # Errors
/// [`Error::Infeasible`] when not even one step fits.
///
/// # Example
/// ```
/// use seek_plan::steps_within_budget;
/// use seek_policy::Costs;
///
/// let costs = Costs { move_time: 1.0, measurement_time: 5.0 };
/// assert_eq!(steps_within_budget(costs, Some(8.0))?, 3); // 3 steps + a measurement
/// assert_eq!(steps_within_budget(costs, Some(4.0))?, 4); // the last window: steps only
/// assert!(steps_within_budget(costs, Some(0.5)).is_err());
/// assert_eq!(steps_within_budget(costs, None)?, usize::MAX);
/// # Ok::<(), seek_policy::Error>(())
/// ```
pub fn steps_within_budget(costs: Costs, budget_left: Option<f64>) -> Result<usize> {
    let Some(budget) = budget_left else {
        return Ok(usize::MAX);
    };
    let fits = |budget: f64| -> usize {
        if !(budget + BUDGET_SLACK >= costs.move_time) {
            0
        } else if !(costs.move_time > 0.0) {
            usize::MAX
        } else {
            let n = ((budget + BUDGET_SLACK) / costs.move_time).floor();
            if n >= usize::MAX as f64 {
                usize::MAX
            } else {
                n as usize
            }
        }
    };
    let with_measurement = fits(budget - costs.measurement_time);
    if with_measurement >= 1 {
        return Ok(with_measurement);
    }
    match fits(budget) {
        0 => Err(Error::Infeasible {
            needed: costs.move_time,
            budget,
        }),
        n => Ok(n),
    }
}

#[cfg(test)]
#[allow(
    clippy::disallowed_methods,
    reason = "the platform's libm as an independent reference"
)]
mod tests {
    use super::*;

    #[test]
    fn eq10_by_hand() {
        // kappa S = 50: 50 / 13.3 = 3.76 -> 3; 50 / 2.5 = 20; 50 / 2.6 = 19.2 -> 19.
        assert_eq!(planning_horizon(10.0, 5.0, 13.3, 40), 3);
        assert_eq!(planning_horizon(10.0, 5.0, 2.5, 40), 20);
        assert_eq!(planning_horizon(10.0, 5.0, 2.6, 40), 19);
        // Below one step the clamp gives 1; above max_horizon, max_horizon.
        assert_eq!(planning_horizon(10.0, 5.0, 60.0, 40), 1);
        assert_eq!(planning_horizon(10.0, 5.0, 1.0, 40), 40);
        assert_eq!(planning_horizon(10.0, 5.0, 1e-300, 40), 40);
        // Certainty: H = 0 gives the largest window.
        assert_eq!(planning_horizon(10.0, 5.0, 0.0, 40), 40);
        assert_eq!(planning_horizon(1.0, 5.0, 5.0, 7), 1);
        assert_eq!(planning_horizon(1.0, 5.0, 2.4, 7), 2);
    }

    #[test]
    fn bits_and_nats_give_different_horizons() {
        let grid = seek_core::Grid::new(101, 101).unwrap();
        let pi = Posterior::uniform(grid);
        let bits = EntropyUnit::Bits.entropy(&pi);
        let nats = EntropyUnit::Nats.entropy(&pi);
        assert!((bits - 10201f64.log2()).abs() < 1e-9);
        assert!((nats - 10201f64.ln()).abs() < 1e-9);
        assert_eq!(planning_horizon(10.0, 5.0, bits, 40), 3); // 50 / 13.32
        assert_eq!(planning_horizon(10.0, 5.0, nats, 40), 5); // 50 / 9.23
    }

    #[test]
    fn budget_cut() {
        let costs = Costs::default(); // 1 s per step, 5 s per measurement
        assert_eq!(steps_within_budget(costs, None).unwrap(), usize::MAX);
        assert_eq!(steps_within_budget(costs, Some(100.0)).unwrap(), 95);
        assert_eq!(steps_within_budget(costs, Some(6.0)).unwrap(), 1);
        // Rounding does not lose a step that fits.
        assert_eq!(steps_within_budget(costs, Some(6.0 - 1e-12)).unwrap(), 1);
        // No room for the closing measurement: the last window walks on.
        assert_eq!(steps_within_budget(costs, Some(5.5)).unwrap(), 5);
        assert_eq!(steps_within_budget(costs, Some(1.0)).unwrap(), 1);
        assert_eq!(
            steps_within_budget(costs, Some(0.25)).unwrap_err(),
            Error::Infeasible {
                needed: 1.0,
                budget: 0.25
            }
        );
        let slow = Costs {
            move_time: 2.5,
            measurement_time: 5.0,
        };
        assert_eq!(steps_within_budget(slow, Some(12.4)).unwrap(), 2);
        let free = Costs {
            move_time: 0.0,
            measurement_time: 5.0,
        };
        assert_eq!(steps_within_budget(free, Some(1.0)).unwrap(), usize::MAX);
    }
}
