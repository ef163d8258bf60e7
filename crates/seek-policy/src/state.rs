//! What a robot knows when it decides.

use seek_bayes::{
    GridMap, JointPosterior, ObservationModel, Posterior, SourceTermModel, check_same_grid,
};
use seek_core::{Cell, Motion, VisitCounts};

use crate::Result;

/// Time costs of the search (SPEC section 7): a step takes `move_time` seconds (staying
/// included), a measurement `measurement_time` seconds (the sensor's `dt`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Costs {
    /// Seconds per step.
    pub move_time: f64,
    /// Seconds per measurement.
    pub measurement_time: f64,
}

impl Default for Costs {
    /// The paper's: 1 s per step, 5 s per measurement.
    fn default() -> Self {
        Self {
            move_time: 1.0,
            measurement_time: 5.0,
        }
    }
}

/// Everything a policy may use to decide: what the robot has learnt and where it is.
/// The true source is not here.
///
/// Build it with [`SearchState::new`], which checks once that the posterior, the visit
/// counts and the robot's cell belong to the model's grid, and the `with_*` methods for
/// the rest (defaults: certain detection, the paper's costs, no budget, nothing taken yet).
/// The fields stay public, for reading and for code that fills them in directly; such a
/// state can be checked with [`SearchState::check`].
///
/// # Example
/// ```
/// use std::sync::Arc;
/// use seek_bayes::{ObservationModel, Posterior};
/// use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
/// use seek_field::{PlumeParams, PoissonSensor};
/// use seek_policy::SearchState;
///
/// let grid = Grid::new(9, 9)?;
/// let model = ObservationModel::new(
///     grid,
///     Arc::new(PlumeParams::default().validate()?),
///     Arc::new(PoissonSensor::new(5.0)?),
/// )?;
/// let posterior = Posterior::uniform(grid);
/// let mut visits = VisitCounts::new(grid);
/// visits.visit(Cell::new(4, 4));
/// let motion = Motion::new(Connectivity::Four, true);
/// let state = SearchState::new(&model, motion, &posterior, Cell::new(4, 4), &visits)?
///     .with_measurements_taken(1);
/// assert_eq!(state.successors().count(), 5);
///
/// let elsewhere = Posterior::uniform(Grid::new(5, 5)?);
/// assert!(SearchState::new(&model, motion, &elsewhere, Cell::new(4, 4), &visits).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy)]
pub struct SearchState<'a> {
    /// Grid, field and sensor models with their tables.
    pub model: &'a ObservationModel,
    /// The move set.
    pub motion: Motion,
    /// The current posterior `pi_k`, updated with the latest measurement.
    pub posterior: &'a Posterior,
    /// The robot's cell (where the latest measurement was taken).
    pub robot: Cell,
    /// Visits of every cell over the whole trajectory so far, the current cell included.
    pub visits: &'a VisitCounts,
    /// Probability of finding the source on arriving in its cell (`detection`).
    pub detection: f64,
    /// Time costs.
    pub costs: Costs,
    /// Search time left before the episode's limit (seconds), if any.
    pub budget_left: Option<f64>,
    /// Steps taken so far.
    pub steps_taken: usize,
    /// Measurements taken so far.
    pub measurements_taken: usize,
    /// The belief over the source's cell and its unknown parameters (SPEC section 13), when
    /// the release rate or the wind direction is estimated too; `None` when they are known.
    /// Then `posterior` is its location marginal and `model` the model of its planning
    /// level ([`JointPosterior::planning_level`]).
    pub source_terms: Option<SourceTerms<'a>>,
}

/// The belief over the unknown source parameters with its models.
#[derive(Debug, Clone, Copy)]
pub struct SourceTerms<'a> {
    /// The model of every level.
    pub model: &'a SourceTermModel,
    /// The belief over cells and levels.
    pub belief: &'a JointPosterior,
}

impl<'a> SearchState<'a> {
    /// The state of a robot at `robot` with belief `posterior` and trajectory `visits`,
    /// checked once: the posterior and the visits are of the model's grid and the robot is
    /// on it. Detection is certain, the costs are [`Costs::default`], there is no budget
    /// and nothing has been taken yet; the `with_*` methods change that.
    ///
    /// # Errors
    /// A grid mismatch or a robot off the grid, as [`SearchState::check`].
    pub fn new(
        model: &'a ObservationModel,
        motion: Motion,
        posterior: &'a Posterior,
        robot: Cell,
        visits: &'a VisitCounts,
    ) -> Result<Self> {
        let state = Self {
            model,
            motion,
            posterior,
            robot,
            visits,
            detection: 1.0,
            costs: Costs::default(),
            budget_left: None,
            steps_taken: 0,
            measurements_taken: 0,
            source_terms: None,
        };
        state.check()?;
        Ok(state)
    }

    /// With the probability of finding the source on arriving in its cell.
    #[must_use]
    pub fn with_detection(mut self, detection: f64) -> Self {
        self.detection = detection;
        self
    }

    /// With these time costs.
    #[must_use]
    pub fn with_costs(mut self, costs: Costs) -> Self {
        self.costs = costs;
        self
    }

    /// With the search time left before the episode's limit (seconds).
    #[must_use]
    pub fn with_budget_left(mut self, budget_left: Option<f64>) -> Self {
        self.budget_left = budget_left;
        self
    }

    /// With the steps taken so far.
    #[must_use]
    pub fn with_steps_taken(mut self, steps: usize) -> Self {
        self.steps_taken = steps;
        self
    }

    /// With a belief over unknown source parameters (`posterior` should be its location
    /// marginal).
    #[must_use]
    pub fn with_source_terms(mut self, source_terms: Option<SourceTerms<'a>>) -> Self {
        self.source_terms = source_terms;
        self
    }

    /// With the measurements taken so far.
    #[must_use]
    pub fn with_measurements_taken(mut self, measurements: usize) -> Self {
        self.measurements_taken = measurements;
        self
    }

    /// Checks that the posterior and the visit counts are of the model's grid and that the
    /// robot is on it: what [`SearchState::new`] checks, for a state filled in field by
    /// field.
    ///
    /// # Errors
    /// [`seek_bayes::Error::GridMismatch`] (model grid first) or a cell off the grid.
    pub fn check(&self) -> Result<()> {
        let grid = self.model.grid();
        check_same_grid(grid, self.posterior.grid())?;
        check_same_grid(grid, self.visits.grid())?;
        grid.check(self.robot)?;
        Ok(())
    }
}

impl SearchState<'_> {
    /// The expected-rate map `T(x) = sum_theta pi(theta) R_theta(x)` over the posterior with
    /// the model. With unknown source parameters that is the location marginal with the
    /// planning level's model, not the full expectation over cells and levels
    /// ([`JointPosterior::expected_rate_map`]): averaged over wind directions, the plumes of
    /// different directions blur `T` and BLMPC lingers between them (SPEC section 13's
    /// departure, measured in `docs/source-terms.md`).
    ///
    /// # Errors
    /// A model of another grid.
    pub fn expected_rate_map(&self) -> seek_bayes::Result<GridMap> {
        self.posterior.expected_rate_map(self.model)
    }

    /// `T(at)` for one cell, as [`SearchState::expected_rate_map`].
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn expected_rate(&self, at: Cell) -> seek_bayes::Result<f64> {
        self.posterior.expected_rate(self.model, at)
    }

    /// The cells one step reaches from the robot's, in the tie-breaking order of
    /// [`Motion::moves`].
    pub fn successors(&self) -> impl Iterator<Item = Cell> + '_ {
        self.motion
            .successors(self.model.grid(), self.robot)
            .map(|(_, cell)| cell)
    }
}
