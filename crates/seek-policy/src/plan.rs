//! What a policy returns.

use seek_core::{Cell, Grid, Motion};

use crate::{Error, Result};

/// Diagnostics a policy may attach to its plan (recorded in traces).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanInfo {
    /// The planning horizon used (BLMPC's `I_k`, eq. 10).
    pub horizon: Option<usize>,
    /// The value of the objective at the plan (BLMPC's `J_k`, problem 11).
    pub objective: Option<f64>,
    /// Whether the solver proved the plan optimal (a bounded search may not).
    pub proven_optimal: Option<bool>,
    /// Search nodes expanded.
    pub nodes: Option<u64>,
}

/// The steps to take before the next measurement: cells `x_1, ..., x_I`, each one step of
/// the motion model from the one before (the first from the robot's cell).
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The cells to visit, in order.
    pub steps: Vec<Cell>,
    /// Diagnostics.
    pub info: PlanInfo,
}

impl Plan {
    /// A plan without diagnostics.
    #[must_use]
    pub fn new(steps: Vec<Cell>) -> Self {
        Self {
            steps,
            info: PlanInfo::default(),
        }
    }

    /// With diagnostics.
    #[must_use]
    pub fn with_info(mut self, info: PlanInfo) -> Self {
        self.info = info;
        self
    }

    /// Checks that the plan is non-empty and that every step is a cell of `grid` one move of
    /// `motion` from the one before, the first from `from`. Where plans enter the simulator
    /// they are checked with this before any step is taken, so a plan from an outside policy
    /// can never move the robot off the grid (or corrupt a visit count).
    ///
    /// # Errors
    /// [`Error::InvalidPlan`] naming the first bad step.
    pub fn check(&self, grid: Grid, motion: Motion, from: Cell) -> Result<()> {
        if self.steps.is_empty() {
            return Err(Error::InvalidPlan("no steps".into()));
        }
        let mut at = from;
        for (i, &next) in self.steps.iter().enumerate() {
            if grid.check(next).is_err() {
                return Err(Error::InvalidPlan(format!(
                    "step {i}: {next} is outside the {} x {} grid",
                    grid.width(),
                    grid.height()
                )));
            }
            if !motion.is_step(at, next) {
                return Err(Error::InvalidPlan(format!(
                    "step {i}: {at} -> {next} is not a move"
                )));
            }
            at = next;
        }
        Ok(())
    }
}
