//! Detection functions `beta(x, m)` of optimal search theory (section II, eq. 2).

use std::fmt::Debug;

use seek_core::{Cell, ParamError};

/// The detection function `beta(x, m)`: the probability of failing to detect a target in
/// cell `x` on the first `m - 1` visits and detecting it on the `m`-th (section II).
///
/// The planner calls it with `m >= 1`, where `m - 1` counts the robot's earlier visits of
/// `x`: its whole trajectory so far and the earlier steps of the plan being evaluated.
pub trait DetectionFunction: Send + Sync + Debug {
    /// `beta(cell, m)` for the `m`-th visit, `m >= 1`.
    fn beta(&self, cell: Cell, m: u32) -> f64;
}

/// Independent visits that each detect with probability `alpha`:
/// `beta(x, m) = alpha (1 - alpha)^(m - 1)` (section II; the paper's choice, `alpha = 0.5`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometric {
    alpha: f64,
}

impl Geometric {
    /// Detection probability `alpha` per visit, in `(0, 1]`.
    ///
    /// # Errors
    /// An `alpha` outside `(0, 1]`, naming the key `alpha`.
    pub fn new(alpha: f64) -> Result<Self, ParamError> {
        if alpha > 0.0 && alpha <= 1.0 {
            Ok(Self { alpha })
        } else {
            Err(ParamError::new("alpha", alpha, "must be in (0, 1]"))
        }
    }

    /// The detection probability per visit.
    #[must_use]
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
}

impl DetectionFunction for Geometric {
    fn beta(&self, _cell: Cell, m: u32) -> f64 {
        let misses = m.saturating_sub(1);
        // powi takes an i32; beyond that the value underflows to zero anyway (alpha < 1).
        let misses = i32::try_from(misses).unwrap_or(i32::MAX);
        self.alpha * (1.0 - self.alpha).powi(misses)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometric_by_hand() {
        let beta = Geometric::new(0.5).unwrap();
        let c = Cell::new(0, 0);
        assert_eq!(beta.beta(c, 1), 0.5);
        assert_eq!(beta.beta(c, 2), 0.25);
        assert_eq!(beta.beta(c, 3), 0.125);
        assert_eq!(beta.beta(c, 11), 0.5f64.powi(11));
        // The probabilities of detecting on visit 1, 2, ... sum to one.
        let total: f64 = (1..200).map(|m| beta.beta(c, m)).sum();
        assert!((total - 1.0).abs() < 1e-15);
        let sure = Geometric::new(1.0).unwrap();
        assert_eq!(sure.beta(c, 1), 1.0);
        assert_eq!(sure.beta(c, 2), 0.0);
        let rare = Geometric::new(0.1).unwrap();
        assert!((rare.beta(c, 3) - 0.1 * 0.81).abs() < 1e-16);
        assert_eq!(rare.beta(c, u32::MAX), 0.0);
    }

    #[test]
    fn alpha_is_checked() {
        assert_eq!(
            Geometric::new(2.0).unwrap_err().to_string(),
            "alpha must be in (0, 1], got 2"
        );
        assert!(Geometric::new(0.0).is_err());
        assert!(Geometric::new(f64::NAN).is_err());
    }
}
