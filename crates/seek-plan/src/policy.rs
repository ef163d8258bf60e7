//! `BlmpcPolicy`: Algorithm 1's decision after each measurement.

use std::sync::Arc;

use rand::Rng;

use seek_bayes::GridMap;
use seek_core::{Cell, ParamError};
use seek_policy::{Plan, PlanInfo, Policy, Result, SearchState};

use crate::horizon::{planning_horizon, steps_within_budget};
use crate::params::{BlmpcParams, SolverKind};
use crate::problem::Problem;
use crate::reward::{Decision, DetectionReward, RewardTables, RewardTerm, TerminalReward};
use crate::solver::{BranchAndBound, Exhaustive, Solution, Solver};

impl BlmpcParams {
    /// Checks every parameter ([`BlmpcParams::check`]) and builds the policy: the paper's
    /// terms (detection reward with the geometric detection function of `alpha`, terminal
    /// reward `lambda T`) and the chosen solver.
    ///
    /// # Errors
    /// A [`ParamError`] naming the first key out of range and its value
    /// (`"alpha must be in (0, 1], got 2"`).
    pub fn validate(self) -> std::result::Result<BlmpcPolicy, ParamError> {
        let detection = self.check()?;
        let solver: Arc<dyn Solver> = match self.solver {
            SolverKind::BranchAndBound => Arc::new(BranchAndBound::bounded(self.safety_node_limit)),
            SolverKind::Exhaustive => Arc::new(Exhaustive),
            SolverKind::Bounded => Arc::new(BranchAndBound::bounded(self.node_limit)),
        };
        let terms: Vec<Arc<dyn RewardTerm>> = vec![
            Arc::new(DetectionReward::new(Arc::new(detection))),
            Arc::new(TerminalReward::new(self.lambda)),
        ];
        let team_solver: Arc<dyn Solver> = match self.solver {
            SolverKind::BranchAndBound => Arc::new(BranchAndBound::bounded(
                self.safety_node_limit.min(crate::team::TEAM_NODE_LIMIT),
            )),
            _ => Arc::clone(&solver),
        };
        Ok(BlmpcPolicy {
            params: self,
            terms,
            solver,
            team_solver,
        })
    }
}

/// The BLMPC policy (Algorithm 1, problem 11): after each measurement, pick the horizon
/// `I_k` of eq. (10), cut it to the budget, and return the plan of `I_k` steps that
/// maximises the sum of the reward terms.
///
/// Built by [`BlmpcParams::validate`] with the paper's terms (detection reward with the
/// geometric `beta`, terminal reward `lambda T`); [`BlmpcPolicy::with_term`] adds a term,
/// [`BlmpcPolicy::with_terms`] replaces them, [`BlmpcPolicy::with_solver`] swaps the solver.
/// Holds no per-episode state, so one value serves many episodes on many threads.
///
/// Every plan carries [`PlanInfo`]: `horizon` (steps planned), `objective` (`J_k` of the
/// plan), `proven_optimal`, `nodes` (search-tree nodes entered).
#[derive(Debug, Clone)]
pub struct BlmpcPolicy {
    params: BlmpcParams,
    terms: Vec<Arc<dyn RewardTerm>>,
    solver: Arc<dyn Solver>,
    team_solver: Arc<dyn Solver>,
}

impl BlmpcPolicy {
    /// The validated parameters.
    #[must_use]
    pub fn params(&self) -> &BlmpcParams {
        &self.params
    }

    /// The reward terms, summed into `J_k`.
    #[must_use]
    pub fn terms(&self) -> &[Arc<dyn RewardTerm>] {
        &self.terms
    }

    /// With one more reward term.
    #[must_use]
    pub fn with_term(mut self, term: impl RewardTerm + 'static) -> Self {
        self.terms.push(Arc::new(term));
        self
    }

    /// With these reward terms instead of the current ones.
    #[must_use]
    pub fn with_terms(mut self, terms: Vec<Arc<dyn RewardTerm>>) -> Self {
        self.terms = terms;
        self
    }

    /// With another solver.
    #[must_use]
    pub fn with_solver(mut self, solver: impl Solver + 'static) -> Self {
        self.solver = Arc::new(solver);
        self.team_solver = Arc::clone(&self.solver);
        self
    }

    /// `H(pi_k)` in the unit of `horizon_entropy`.
    #[must_use]
    pub fn entropy(&self, state: &SearchState<'_>) -> f64 {
        self.params.horizon_entropy.entropy(state.posterior)
    }

    /// The steps of the next window: eq. (10), cut by the budget.
    ///
    /// # Errors
    /// [`Error::Infeasible`](seek_policy::Error::Infeasible) when not even one step fits the budget.
    pub fn horizon(&self, state: &SearchState<'_>) -> Result<usize> {
        self.horizon_with_entropy(state, self.entropy(state))
    }

    fn horizon_with_entropy(&self, state: &SearchState<'_>, entropy: f64) -> Result<usize> {
        let p = &self.params;
        self.window(state, entropy, p.measurement_cost, p.max_horizon)
    }

    /// Eq. (10) with the measurement cost `cost` and the clamp `clamp`, cut by the budget:
    /// one robot's window, or a team's (`team.rs`).
    pub(crate) fn window(
        &self,
        state: &SearchState<'_>,
        entropy: f64,
        cost: f64,
        clamp: usize,
    ) -> Result<usize> {
        let eq10 = planning_horizon(self.params.kappa, cost, entropy, clamp);
        Ok(eq10.min(steps_within_budget(state.costs, state.budget_left)?))
    }

    /// The MPC problem (11) of a window of `horizon` steps, with the tables of every term.
    ///
    /// # Errors
    /// An inconsistent state (posterior, visits and model on different grids, robot off the
    /// grid) or a failing reward term.
    pub fn problem(&self, state: &SearchState<'_>, horizon: usize) -> Result<Problem> {
        let entropy = self.entropy(state);
        self.problem_with_entropy(state, horizon, entropy, None)
    }

    /// The problem with `H(pi_k)` and, when given, the expected-rate map already computed.
    pub(crate) fn problem_with_entropy(
        &self,
        state: &SearchState<'_>,
        horizon: usize,
        entropy: f64,
        expected_rate: Option<&GridMap>,
    ) -> Result<Problem> {
        self.problem_with_terminal(state, horizon, entropy, expected_rate, None)
    }

    /// [`BlmpcPolicy::problem_with_entropy`] with `extra(x)` added to every end cell's
    /// terminal reward after the terms' (a team's end-cell information, `team.rs`).
    pub(crate) fn problem_with_terminal(
        &self,
        state: &SearchState<'_>,
        horizon: usize,
        entropy: f64,
        expected_rate: Option<&GridMap>,
        extra: Option<&dyn Fn(Cell) -> f64>,
    ) -> Result<Problem> {
        // The fields of a state are public, so it may not have come through
        // `SearchState::new`: the same check, once per decision.
        state.check()?;
        let grid = state.model.grid();
        let horizon = horizon.max(1);
        let mut tables = RewardTables::new(grid, state.robot, horizon, state.visits);
        let decision = Decision {
            state,
            horizon,
            entropy,
            expected_rate,
        };
        for term in &self.terms {
            term.accumulate(&decision, &mut tables)?;
        }
        if let Some(extra) = extra {
            tables.add_terminal(extra);
        }
        Problem::new(state.motion, tables)
    }

    /// Solves the window's problem and returns the solver's result.
    ///
    /// # Errors
    /// As [`BlmpcPolicy::horizon`] and [`BlmpcPolicy::problem`].
    pub fn solve(&self, state: &SearchState<'_>) -> Result<Solution> {
        let entropy = self.entropy(state);
        let horizon = self.horizon_with_entropy(state, entropy)?;
        let problem = self.problem_with_entropy(state, horizon, entropy, None)?;
        Ok(self.solver.solve(&problem))
    }
}

impl BlmpcPolicy {
    /// The solver of a team's best responses: the policy's, with its node limit cut to
    /// [`TEAM_NODE_LIMIT`](crate::team::TEAM_NODE_LIMIT) when it is the default branch and
    /// bound.
    pub(crate) fn team_solver(&self) -> &dyn Solver {
        self.team_solver.as_ref()
    }

    /// One robot's plan with its diagnostics.
    pub(crate) fn plan_one(&self, state: &SearchState<'_>) -> Result<Plan> {
        let solution = self.solve(state)?;
        let info = PlanInfo {
            horizon: Some(solution.steps.len()),
            objective: Some(solution.value),
            proven_optimal: Some(solution.proven_optimal),
            nodes: Some(solution.nodes),
        };
        Ok(Plan::new(solution.steps).with_info(info))
    }
}

impl Policy for BlmpcPolicy {
    fn plan(&self, state: &SearchState<'_>, _rng: &mut dyn Rng) -> Result<Plan> {
        self.plan_one(state)
    }

    /// The joint problem (11) of the team, by iterated best response ([`crate::team`]).
    fn plan_team(&self, states: &[SearchState<'_>], _rng: &mut dyn Rng) -> Result<Vec<Plan>> {
        self.team_plans(states)
    }
}
