//! BLMPC for a team sharing one belief (SPEC section 14): the joint problem (11) whose
//! detection reward counts every robot's visits, solved by iterated best response over the
//! exact single-robot solver, and exactly by enumeration where the instance is small.
//!
//! The team's objective for plans `p_1, ..., p_N` of `I` steps each is
//!
//! ```text
//! J(p_1, ..., p_N) = sum_r J_r(p_r | visits + p_1 + ... + p_(r-1))
//! ```
//!
//! robot `r`'s objective (11) with the visits of the trajectory and of the robots before it
//! counted in `m(x)`. For the paper's terms this is the same for every order of the robots:
//! a cell visited `M` times by the team in the window adds `pi(x) (S(b + M) - S(b))`,
//! `S(n) = sum_{m <= n} beta(x, m)`, `b` its visits so far, whoever made the visits; the
//! terminal reward adds `lambda T(x_I)` for each robot's last cell. So robot `r`'s best
//! response to the others' plans is its own problem (11) with *all* the other plans' visits
//! counted, which the single-robot solver solves exactly; each response that improves it
//! raises `J` (a potential game), so iterating the responses ends.
//!
//! With `team_information = w` each robot's terminal table also takes `w G(x_I | E)`, the
//! bits its closing measurement adds to those at the other robots' ends `E`
//! (`team_information.rs`, `docs/teams.md`): `J` gains `w` times the information of the
//! round's joint measurement, the same in every order by the chain rule, and the responses
//! stay exact and a potential game.
//!
//! With `team_spacing = s`, while the belief's mean Manhattan distance from the nearest robot
//! is at least the team's largest window `I`, each robot's terminal table also loses
//! [`SPACING_PENALTY`] for every other robot's end fewer than `d = floor(2 s I / N)` cells
//! from its own (`N` robots): a pairwise, symmetric term, so `J` counts each crowded pair
//! once and the game keeps its potential (`docs/teams.md`).
//!
//! `BlmpcPolicy::plan_team` ([`seek_policy::Policy::plan_team`]) starts from the sequential plan (robot 1 alone, robot 2 given
//! robot 1, ...) and then lets each robot in turn respond to all the others, at most
//! [`TEAM_PASSES`] rounds, keeping a response only when it is strictly better. The result is
//! a plan no single robot can improve alone (when the passes converge), not necessarily the
//! joint optimum; [`BlmpcPolicy::solve_team_exact`] enumerates every first robot's plan
//! (recursively) and is the reference its gap is measured against
//! (`cargo run --release -p seek-plan --example team_gap`, `docs/teams.md`).

use seek_bayes::GridMap;
use seek_core::{Cell, Grid, Motion, VisitCounts};
use seek_policy::{Error, Plan, PlanInfo, Result, SearchState};

use crate::horizon::{planning_horizon, steps_within_budget};
use crate::params::TeamHorizon;
use crate::policy::BlmpcPolicy;
use crate::problem::Problem;
use crate::solver::Solution;
use crate::team_information::EndInformation;

/// The most rounds of best responses after the sequential plan. Each round re-solves every
/// robot's problem once; on the Table I scenarios the responses settle within two.
pub const TEAM_PASSES: usize = 3;

/// The most search nodes of one best response with the default solver (branch and bound):
/// a team's decision solves `N (1 + passes)` problems, and a response whose bounds are weak
/// (most of the mass on a few cells the teammates already visit) could otherwise spend the
/// single-robot safety limit on each. A response cut short keeps its best plan, counts as
/// not proven optimal (`unproven_plans`), and is kept only if it improves the team's `J`.
pub const TEAM_NODE_LIMIT: u64 = 200_000;

/// What a robot's window ending within the spacing of a teammate's end (`team_spacing`)
/// costs, per such teammate, while the spacing holds (`docs/teams.md`): far above any
/// window's reward from the built-in terms (probabilities, rates and bits of order one per
/// cell), so that such an end is taken only where every reachable end is one.
pub const SPACING_PENALTY: f64 = 1e6;

/// The plans of a team and what the search found.
#[derive(Debug, Clone, PartialEq)]
pub struct TeamSolution {
    /// One plan of `horizon` steps per robot.
    pub plans: Vec<Vec<Cell>>,
    /// The team's objective `J` of the plans.
    pub value: f64,
    /// Whether every problem the search solved was proven optimal.
    pub proven_optimal: bool,
    /// Rounds of best responses that changed a plan.
    pub passes: usize,
    /// Search-tree nodes entered over every solve.
    pub nodes: u64,
}

impl BlmpcPolicy {
    /// The team's window: the horizon of eq. (10) on the shared belief, cut by the budget.
    /// For two or more robots `team_horizon = "round"` counts the round's `N` measurements
    /// in the cost `S`, `"distance"` takes the belief's mean Manhattan distance from the
    /// nearest robot instead of eq. (10), and the window lies within `team_min_horizon`
    /// (default 1) and `team_max_horizon` (default `max_horizon`); one robot's window is
    /// eq. (10) as the parameters give it.
    pub fn team_horizon(&self, states: &[SearchState<'_>]) -> Result<usize> {
        let lead = states
            .first()
            .ok_or_else(|| Error::InvalidPlan("a team needs at least one robot".into()))?;
        for s in states {
            s.check()?;
        }
        if states.len() == 1 {
            return self.horizon(lead);
        }
        let p = self.params();
        let clamp = p.team_max_horizon.unwrap_or(p.max_horizon);
        // Eq. (10) with the cost of `measurements` measurements of `S` each.
        let eq10 = |measurements: f64| {
            let cost = measurements * p.measurement_cost;
            planning_horizon(p.kappa, cost, self.entropy(lead), clamp)
        };
        let rule = match p.team_horizon {
            TeamHorizon::Robot => eq10(1.0),
            TeamHorizon::Round => eq10(states.len() as f64),
            TeamHorizon::Distance => {
                let robots: Vec<Cell> = states.iter().map(|s| s.robot).collect();
                // At most the grid's diameter: the cast neither overflows nor wraps.
                lead.posterior.mean_distance_to_nearest(&robots).floor() as usize
            }
        };
        let window = rule.max(p.team_min_horizon.unwrap_or(1)).min(clamp);
        Ok(window.min(steps_within_budget(lead.costs, lead.budget_left)?))
    }

    /// What every robot's problem of one team decision of `states` shares: the window, the
    /// belief's entropy and its expected-rate map (computed once, not once per robot and
    /// response), the end-cell information and the spacing of the ends.
    fn shared<'a>(&self, states: &[SearchState<'a>], horizon: usize) -> Shared<'a> {
        let lead = &states[0];
        let p = self.params();
        let weight = p.team_information;
        Shared {
            horizon,
            entropy: self.entropy(lead),
            // A map that cannot be computed is left to the terms, which report why.
            expected_rate: lead.expected_rate_map().ok(),
            information: (weight > 0.0).then(|| EndInformation::new(lead, weight)),
            spacing: if p.team_spacing > 0.0 && states.len() > 1 {
                let robots: Vec<Cell> = states.iter().map(|s| s.robot).collect();
                let largest = p.team_max_horizon.unwrap_or(p.max_horizon) as f64;
                if lead.posterior.mean_distance_to_nearest(&robots) >= largest {
                    // floor(2 s I / N): the window's front shared among the robots.
                    (2.0 * p.team_spacing * largest / states.len() as f64).floor() as usize
                } else {
                    0
                }
            } else {
                0
            },
        }
    }

    /// The problem (11) of a robot when the visits `visits` (the trajectory and the other
    /// robots' plans) are counted, and the other robots' plans end at `ends` (for the
    /// end-cell information, when `team_information` is on).
    fn robot_problem(
        &self,
        state: &SearchState<'_>,
        visits: &VisitCounts,
        ends: &[Cell],
        shared: &Shared<'_>,
    ) -> Result<Problem> {
        let own = SearchState { visits, ..*state };
        let given = shared
            .information
            .as_ref()
            .map(|i| i.given(state.robot, ends));
        let spacing = shared.spacing;
        let crowded = |x: Cell| ends.iter().filter(|e| e.manhattan(x) < spacing).count();
        let terminal = |x: Cell| {
            let gain = given.as_ref().map_or(0.0, |g| g.gain(x));
            gain - SPACING_PENALTY * crowded(x) as f64
        };
        let extra = (given.is_some() || spacing > 0).then_some(&terminal);
        self.problem_with_terminal(
            &own,
            shared.horizon,
            shared.entropy,
            shared.expected_rate.as_ref(),
            extra.map(|t| t as &dyn Fn(Cell) -> f64),
        )
    }

    /// A robot's best plan when the visits `visits` are counted.
    fn respond(
        &self,
        state: &SearchState<'_>,
        visits: &VisitCounts,
        ends: &[Cell],
        shared: &Shared<'_>,
    ) -> Result<Solution> {
        let problem = self.robot_problem(state, visits, ends, shared)?;
        Ok(self.team_solver().solve(&problem))
    }

    /// The value of a robot's plan `steps` when the visits `visits` are counted.
    fn value_of(
        &self,
        state: &SearchState<'_>,
        visits: &VisitCounts,
        ends: &[Cell],
        shared: &Shared<'_>,
        steps: &[Cell],
    ) -> Result<f64> {
        self.robot_problem(state, visits, ends, shared)?
            .objective(steps)
            .ok_or_else(|| Error::InvalidPlan("a team plan left the motion model".into()))
    }

    /// The team's objective `J` of `plans` (module docs), with the horizon of their length.
    ///
    /// # Errors
    /// Plans of different lengths or not of the states' motion model, or a failing term.
    pub fn team_objective(&self, states: &[SearchState<'_>], plans: &[Vec<Cell>]) -> Result<f64> {
        let horizon = plans.first().map_or(0, Vec::len);
        if plans.len() != states.len() || plans.iter().any(|p| p.len() != horizon) {
            return Err(Error::InvalidPlan(
                "one plan of the same length per robot".into(),
            ));
        }
        let shared = self.shared(states, horizon);
        self.chain_value(states, plans, &shared)
    }

    /// `J` of plans checked to be one per robot, of the window's length.
    fn chain_value(
        &self,
        states: &[SearchState<'_>],
        plans: &[Vec<Cell>],
        shared: &Shared<'_>,
    ) -> Result<f64> {
        let mut visits = states[0].visits.clone();
        let mut total = 0.0;
        for (r, (state, plan)) in states.iter().zip(plans).enumerate() {
            total += self.value_of(state, &visits, &ends_of(&plans[..r]), shared, plan)?;
            for &c in plan {
                visits.visit(c);
            }
        }
        Ok(total)
    }

    /// The team's plans by sequential and then iterated best response (module docs).
    ///
    /// # Errors
    /// As [`BlmpcPolicy::solve`] for any robot.
    pub fn solve_team(&self, states: &[SearchState<'_>]) -> Result<TeamSolution> {
        let horizon = self.team_horizon(states)?;
        self.solve_team_with_horizon(states, horizon)
    }

    /// [`BlmpcPolicy::solve_team`] for a given window of `horizon` steps.
    ///
    /// # Errors
    /// As [`BlmpcPolicy::solve_team`].
    pub fn solve_team_with_horizon(
        &self,
        states: &[SearchState<'_>],
        horizon: usize,
    ) -> Result<TeamSolution> {
        let Some(lead) = states.first() else {
            return Err(Error::InvalidPlan("a team needs at least one robot".into()));
        };
        let shared = self.shared(states, horizon);
        let mut proven = true;
        let mut nodes = 0;
        // Sequential: each robot responds to the robots before it.
        let mut visits = lead.visits.clone();
        let mut plans = Vec::with_capacity(states.len());
        let mut values = Vec::with_capacity(states.len());
        for state in states {
            let s = self.respond(state, &visits, &ends_of(&plans), &shared)?;
            proven &= s.proven_optimal;
            nodes += s.nodes;
            for &c in &s.steps {
                visits.visit(c);
            }
            values.push(s.value);
            plans.push(s.steps);
        }
        // Iterated: each robot responds to all the others, kept when strictly better.
        let mut passes = 0;
        if states.len() > 1 {
            for _ in 0..TEAM_PASSES {
                let mut changed = false;
                for r in 0..states.len() {
                    for &c in &plans[r] {
                        visits.unvisit(c);
                    }
                    let others: Vec<Cell> = plans
                        .iter()
                        .enumerate()
                        .filter(|&(q, _)| q != r)
                        .filter_map(|(_, p)| p.last().copied())
                        .collect();
                    let current =
                        self.value_of(&states[r], &visits, &others, &shared, &plans[r])?;
                    let s = self.respond(&states[r], &visits, &others, &shared)?;
                    proven &= s.proven_optimal;
                    nodes += s.nodes;
                    // A relative margin, so rounding never makes two equal plans trade
                    // places forever.
                    if s.value > current + 1e-12 * current.abs().max(1e-300) && s.steps != plans[r]
                    {
                        plans[r] = s.steps;
                        values[r] = s.value;
                        changed = true;
                    } else {
                        values[r] = current;
                    }
                    for &c in &plans[r] {
                        visits.visit(c);
                    }
                }
                if !changed {
                    break;
                }
                passes += 1;
            }
        }
        let value = if let [one] = values[..] {
            one
        } else {
            self.chain_value(states, &plans, &shared)?
        };
        Ok(TeamSolution {
            plans,
            value,
            proven_optimal: proven,
            passes,
            nodes,
        })
    }

    /// The joint optimum of the team's problem by enumeration: every plan of every robot but
    /// the last, the last one's best response solved exactly. `b^(I (N - 1))` solves for `b`
    /// moves per step: the reference on small instances only (the gap of
    /// [`BlmpcPolicy::solve_team`] is measured against it).
    ///
    /// # Errors
    /// As [`BlmpcPolicy::solve_team`].
    pub fn solve_team_exact(
        &self,
        states: &[SearchState<'_>],
        horizon: usize,
    ) -> Result<TeamSolution> {
        let Some(lead) = states.first() else {
            return Err(Error::InvalidPlan("a team needs at least one robot".into()));
        };
        let shared = self.shared(states, horizon);
        let mut visits = lead.visits.clone();
        let mut best = (f64::NEG_INFINITY, Vec::new());
        let mut plans = Vec::with_capacity(states.len());
        let mut nodes = 0;
        let mut search = Enumeration {
            states,
            shared: &shared,
            best: &mut best,
            nodes: &mut nodes,
        };
        self.enumerate(&mut search, &mut visits, &mut plans, 0.0)?;
        Ok(TeamSolution {
            plans: best.1,
            value: best.0,
            proven_optimal: true,
            passes: 0,
            nodes,
        })
    }

    fn enumerate(
        &self,
        search: &mut Enumeration<'_, '_>,
        visits: &mut VisitCounts,
        plans: &mut Vec<Vec<Cell>>,
        value: f64,
    ) -> Result<()> {
        let r = plans.len();
        let state = &search.states[r];
        let ends = ends_of(plans);
        if r + 1 == search.states.len() {
            let s = self.respond(state, visits, &ends, search.shared)?;
            *search.nodes += s.nodes;
            if value + s.value > search.best.0 {
                let mut all = plans.clone();
                all.push(s.steps);
                *search.best = (value + s.value, all);
            }
            return Ok(());
        }
        let problem = self.robot_problem(state, visits, &ends, search.shared)?;
        for steps in every_plan(
            problem.motion(),
            problem.grid(),
            state.robot,
            problem.horizon(),
        ) {
            let v = problem
                .objective(&steps)
                .expect("an enumerated plan is a plan");
            *search.nodes += 1;
            for &c in &steps {
                visits.visit(c);
            }
            plans.push(steps);
            self.enumerate(search, visits, plans, value + v)?;
            let steps = plans.pop().expect("pushed above");
            for &c in &steps {
                visits.unvisit(c);
            }
        }
        Ok(())
    }
}

/// What every robot's problem of one team decision shares.
struct Shared<'a> {
    horizon: usize,
    entropy: f64,
    expected_rate: Option<GridMap>,
    /// The end-cell information, when `team_information` is on.
    information: Option<EndInformation<'a>>,
    /// The ends' spacing of this decision in cells: `floor(2 s I / N)` while the source is
    /// far, else 0.
    spacing: usize,
}

/// The last cell of each plan (a robot's end cell; none for an empty plan).
fn ends_of(plans: &[Vec<Cell>]) -> Vec<Cell> {
    plans.iter().filter_map(|p| p.last().copied()).collect()
}

/// The state of [`BlmpcPolicy::solve_team_exact`]'s recursion.
struct Enumeration<'s, 'a> {
    states: &'s [SearchState<'a>],
    shared: &'s Shared<'a>,
    best: &'s mut (f64, Vec<Vec<Cell>>),
    nodes: &'s mut u64,
}

/// Every plan of `horizon` steps from `from`, in the order of [`Motion::moves`].
fn every_plan(motion: Motion, grid: Grid, from: Cell, horizon: usize) -> Vec<Vec<Cell>> {
    let mut out = Vec::new();
    let mut path = Vec::with_capacity(horizon);
    fn walk(
        motion: Motion,
        grid: Grid,
        at: Cell,
        left: usize,
        path: &mut Vec<Cell>,
        out: &mut Vec<Vec<Cell>>,
    ) {
        if left == 0 {
            out.push(path.clone());
            return;
        }
        for (_, next) in motion.successors(grid, at) {
            path.push(next);
            walk(motion, grid, next, left - 1, path, out);
            path.pop();
        }
    }
    walk(motion, grid, from, horizon, &mut path, &mut out);
    out
}

impl BlmpcPolicy {
    /// [`seek_policy::Policy::plan_team`] for BLMPC: [`BlmpcPolicy::solve_team`].
    pub(crate) fn team_plans(&self, states: &[SearchState<'_>]) -> Result<Vec<Plan>> {
        if let [one] = states {
            return Ok(vec![self.plan_one(one)?]);
        }
        let solution = self.solve_team(states)?;
        Ok(solution
            .plans
            .into_iter()
            .map(|steps| {
                let info = PlanInfo {
                    horizon: Some(steps.len()),
                    objective: Some(solution.value),
                    proven_optimal: Some(solution.proven_optimal),
                    nodes: Some(solution.nodes),
                };
                Plan::new(steps).with_info(info)
            })
            .collect())
    }
}
