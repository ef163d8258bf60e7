//! The BLMPC parameters as a configuration gives them, and their range checks.
//!
//! Plain data: nothing here knows the policy that uses them ([`BlmpcParams::validate`],
//! which builds the policy, sits beside [`BlmpcPolicy`](crate::BlmpcPolicy)).

use serde::{Deserialize, Serialize};

use seek_core::ParamError;

use crate::detection::Geometric;
use crate::horizon::EntropyUnit;

/// The largest `max_horizon` accepted: the reward tables of a window grow as `I^3`.
pub const MAX_HORIZON_LIMIT: usize = 200;

/// The default `safety_node_limit`: the exact solver's search is cut after this many nodes.
/// No decision of the paper's Table I scenarios needs more than a small fraction of it
/// (`docs/performance.md`, Planner), so it only ever stops a pathological decision, after
/// tens of seconds instead of an unbounded time.
pub const DEFAULT_SAFETY_NODE_LIMIT: u64 = 20_000_000;

/// Which solver of the MPC problem (11) the policy uses (config key `solver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    /// `"branch-and-bound"` (the default): exact, and fast. A safety net bounds its work:
    /// after `safety_node_limit` nodes (default [`DEFAULT_SAFETY_NODE_LIMIT`]) it returns
    /// its best plan so far with `proven_optimal = false` (deterministic: nodes are
    /// counted, time is not). For a search without any limit, give the policy
    /// [`BranchAndBound::exact`](crate::BranchAndBound::exact) with [`BlmpcPolicy::with_solver`](crate::BlmpcPolicy::with_solver).
    #[default]
    BranchAndBound,
    /// `"exhaustive"`: the full scenario tree, the reference; `b^I` leaves, so only for
    /// small horizons.
    Exhaustive,
    /// `"bounded"`: branch and bound stopped after `node_limit` nodes; plans carry
    /// `proven_optimal = false` when the limit cut the search.
    Bounded,
}

/// How a team's window is set from eq. (10) (config key `team_horizon`; teams of two or more
/// robots only, `docs/teams.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TeamHorizon {
    /// `"robot"` (the default): eq. (10) as for one robot, `floor(kappa S / H)` on the
    /// shared belief.
    #[default]
    Robot,
    /// `"round"`: eq. (10) with the measurement cost of the team's round, `N` robots
    /// measuring `S` each: `floor(kappa N S / H)`. A round buys `N` measurements for the
    /// price one robot pays for one in time, and the belief it leaves is as good as `N`
    /// rounds of one robot would leave, so its window may be as long as theirs together.
    Round,
    /// `"distance"`: not eq. (10) but the belief's mean Manhattan distance from the
    /// nearest robot, `floor(sum_x pi(x) min_r |x - x_r|_1)`: the team walks, without
    /// measuring, as far as it expects to need to reach the source, and measures there.
    /// Long windows while the source is far (where eq. (10)'s broad belief would measure
    /// often and learn little), short ones once the team is in the source's region.
    Distance,
}

impl TeamHorizon {
    fn is_robot(&self) -> bool {
        *self == Self::Robot
    }
}

/// BLMPC's parameters (SPEC section 9, `[policies.NAME] kind = "blmpc"`); the defaults are
/// the paper's (section VI). Deserialise, then [`BlmpcParams::validate`] into the policy.
///
/// # Example
/// ```
/// use seek_plan::{BlmpcParams, SolverKind};
///
/// let params: BlmpcParams = toml::from_str(r#"
///     alpha = 0.5
///     lambda = 0.8
///     max_horizon = 30
///     solver = "bounded"
///     node_limit = 100000
/// "#)?;
/// assert_eq!(params.kappa, 10.0); // unset keys keep the paper's values
/// assert_eq!(params.solver, SolverKind::Bounded);
/// let policy = params.validate()?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BlmpcParams {
    /// Detection probability per visit, `beta(x, m) = alpha (1 - alpha)^(m - 1)`; in
    /// `(0, 1]`. Paper: 0.5.
    pub alpha: f64,
    /// Weight `lambda` of the terminal reward in problem (11); `>= 0`. Paper: 0.8.
    pub lambda: f64,
    /// `kappa` of the horizon rule, eq. (10); `> 0`. Paper: 10.
    pub kappa: f64,
    /// The measurement cost `S` of eq. (10); `>= 0`. Paper: 5.
    pub measurement_cost: f64,
    /// Largest planning horizon (the clamp of eq. 10); in `[1, 200]`. Default 40.
    pub max_horizon: usize,
    /// Unit of `H(pi_k)` in eq. (10). Default bits.
    pub horizon_entropy: EntropyUnit,
    /// The solver. Default branch and bound.
    pub solver: SolverKind,
    /// Node limit of the `"bounded"` solver; `>= 1`. Default 1 000 000.
    pub node_limit: u64,
    /// Safety net of the `"branch-and-bound"` solver: the nodes after which it stops and
    /// returns its best plan with `proven_optimal = false`; `>= 1`. Default
    /// [`DEFAULT_SAFETY_NODE_LIMIT`] (20 000 000), far above what the paper's scenarios
    /// need.
    pub safety_node_limit: u64,
    /// How a team's window follows eq. (10). Default `"robot"`; one robot is not affected.
    #[serde(skip_serializing_if = "TeamHorizon::is_robot")]
    pub team_horizon: TeamHorizon,
    /// Largest window of a team of two or more robots (the clamp of eq. 10 for a team); in
    /// `[1, 200]`. Default: `max_horizon`. One robot is not affected.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub team_max_horizon: Option<usize>,
    /// Smallest window of a team of two or more robots (the floor of its window rule); in
    /// `[1, 200]` and at most the team's largest window. Default 1. One robot is not
    /// affected.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub team_min_horizon: Option<usize>,
    /// Weight of a team's end-cell information (bits; `docs/teams.md`): each robot's
    /// terminal reward gains this times the information its window's closing measurement
    /// adds to its teammates' (hit or no hit). Finite and `>= 0`; default 0. One robot is not
    /// affected.
    #[serde(skip_serializing_if = "is_zero")]
    pub team_information: f64,
    /// Spacing `s` of a team's end cells while the source is far (`docs/teams.md`): while
    /// the belief's mean Manhattan distance from the nearest robot is at least the team's
    /// largest window `I`, a robot's window ending fewer than `floor(2 s I / N)` cells
    /// (Manhattan) from a teammate's end, `N` the team's robots, costs
    /// [`SPACING_PENALTY`](crate::SPACING_PENALTY) per such teammate: `s = 1` spreads the
    /// ends evenly along the `2 I` cells of the window's front. Finite and `>= 0`; default 0
    /// (off). One robot is not affected.
    #[serde(skip_serializing_if = "is_zero")]
    pub team_spacing: f64,
}

/// Whether a weight is at its default, 0 (not serialised then).
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl Default for BlmpcParams {
    fn default() -> Self {
        Self {
            alpha: 0.5,
            lambda: 0.8,
            kappa: 10.0,
            measurement_cost: 5.0,
            max_horizon: 40,
            horizon_entropy: EntropyUnit::Bits,
            solver: SolverKind::BranchAndBound,
            node_limit: 1_000_000,
            safety_node_limit: DEFAULT_SAFETY_NODE_LIMIT,
            team_horizon: TeamHorizon::Robot,
            team_max_horizon: None,
            team_min_horizon: None,
            team_information: 0.0,
            team_spacing: 0.0,
        }
    }
}

impl BlmpcParams {
    /// Checks every parameter's range and returns the detection function of `alpha`;
    /// [`BlmpcParams::validate`] builds the policy from the checked parameters.
    ///
    /// # Errors
    /// A [`ParamError`] naming the first key out of range and its value
    /// (`"alpha must be in (0, 1], got 2"`).
    pub fn check(&self) -> Result<Geometric, ParamError> {
        let detection = Geometric::new(self.alpha)?;
        if !(self.lambda.is_finite() && self.lambda >= 0.0) {
            return Err(ParamError::new(
                "lambda",
                self.lambda,
                "must be finite and >= 0",
            ));
        }
        if !(self.kappa.is_finite() && self.kappa > 0.0) {
            return Err(ParamError::new(
                "kappa",
                self.kappa,
                "must be finite and > 0",
            ));
        }
        if !(self.measurement_cost.is_finite() && self.measurement_cost >= 0.0) {
            return Err(ParamError::new(
                "measurement_cost",
                self.measurement_cost,
                "must be finite and >= 0",
            ));
        }
        if !(1..=MAX_HORIZON_LIMIT).contains(&self.max_horizon) {
            return Err(ParamError::new(
                "max_horizon",
                self.max_horizon,
                "must be in [1, 200]",
            ));
        }
        if let Some(team_max) = self.team_max_horizon
            && !(1..=MAX_HORIZON_LIMIT).contains(&team_max)
        {
            return Err(ParamError::new(
                "team_max_horizon",
                team_max,
                "must be in [1, 200]",
            ));
        }
        if let Some(team_min) = self.team_min_horizon {
            if !(1..=MAX_HORIZON_LIMIT).contains(&team_min) {
                return Err(ParamError::new(
                    "team_min_horizon",
                    team_min,
                    "must be in [1, 200]",
                ));
            }
            let team_max = self.team_max_horizon.unwrap_or(self.max_horizon);
            if team_min > team_max {
                return Err(ParamError::new(
                    "team_min_horizon",
                    team_min,
                    format!("must be <= the team's largest window ({team_max})"),
                ));
            }
        }
        if !(self.team_information.is_finite() && self.team_information >= 0.0) {
            return Err(ParamError::new(
                "team_information",
                self.team_information,
                "must be finite and >= 0",
            ));
        }
        if !(self.team_spacing.is_finite() && self.team_spacing >= 0.0) {
            return Err(ParamError::new(
                "team_spacing",
                self.team_spacing,
                "must be finite and >= 0",
            ));
        }
        if self.node_limit == 0 {
            return Err(ParamError::new(
                "node_limit",
                self.node_limit,
                "must be >= 1",
            ));
        }
        if self.safety_node_limit == 0 {
            return Err(ParamError::new(
                "safety_node_limit",
                self.safety_node_limit,
                "must be >= 1",
            ));
        }
        Ok(detection)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message(p: BlmpcParams) -> String {
        p.validate().unwrap_err().to_string()
    }

    #[test]
    fn defaults_are_the_papers() {
        let p = BlmpcParams::default();
        assert_eq!(
            (p.alpha, p.lambda, p.kappa, p.measurement_cost),
            (0.5, 0.8, 10.0, 5.0)
        );
        assert_eq!(p.max_horizon, 40);
        assert_eq!(p.horizon_entropy, EntropyUnit::Bits);
        assert_eq!(p.solver, SolverKind::BranchAndBound);
        assert_eq!(p.safety_node_limit, DEFAULT_SAFETY_NODE_LIMIT);
        assert!(p.validate().is_ok());
    }

    #[test]
    fn validation_names_key_and_value() {
        let d = BlmpcParams::default;
        assert_eq!(
            message(BlmpcParams { alpha: 2.0, ..d() }),
            "alpha must be in (0, 1], got 2"
        );
        assert_eq!(
            message(BlmpcParams { alpha: 0.0, ..d() }),
            "alpha must be in (0, 1], got 0"
        );
        assert_eq!(
            message(BlmpcParams {
                lambda: -0.5,
                ..d()
            }),
            "lambda must be finite and >= 0, got -0.5"
        );
        assert_eq!(
            message(BlmpcParams {
                kappa: f64::NAN,
                ..d()
            }),
            "kappa must be finite and > 0, got NaN"
        );
        assert_eq!(
            message(BlmpcParams {
                measurement_cost: -1.0,
                ..d()
            }),
            "measurement_cost must be finite and >= 0, got -1"
        );
        assert_eq!(
            message(BlmpcParams {
                max_horizon: 0,
                ..d()
            }),
            "max_horizon must be in [1, 200], got 0"
        );
        assert_eq!(
            message(BlmpcParams {
                max_horizon: 201,
                ..d()
            }),
            "max_horizon must be in [1, 200], got 201"
        );
        assert_eq!(
            message(BlmpcParams {
                node_limit: 0,
                ..d()
            }),
            "node_limit must be >= 1, got 0"
        );
        assert_eq!(
            message(BlmpcParams {
                safety_node_limit: 0,
                ..d()
            }),
            "safety_node_limit must be >= 1, got 0"
        );
        assert_eq!(
            message(BlmpcParams {
                team_max_horizon: Some(0),
                ..d()
            }),
            "team_max_horizon must be in [1, 200], got 0"
        );
        assert_eq!(
            message(BlmpcParams {
                team_max_horizon: Some(201),
                ..d()
            }),
            "team_max_horizon must be in [1, 200], got 201"
        );
        assert_eq!(
            message(BlmpcParams {
                team_information: -0.5,
                ..d()
            }),
            "team_information must be finite and >= 0, got -0.5"
        );
        assert_eq!(
            message(BlmpcParams {
                team_information: f64::NAN,
                ..d()
            }),
            "team_information must be finite and >= 0, got NaN"
        );
        assert_eq!(
            message(BlmpcParams {
                team_min_horizon: Some(0),
                ..d()
            }),
            "team_min_horizon must be in [1, 200], got 0"
        );
        assert_eq!(
            message(BlmpcParams {
                team_min_horizon: Some(16),
                team_max_horizon: Some(15),
                ..d()
            }),
            "team_min_horizon must be <= the team's largest window (15), got 16"
        );
        assert_eq!(
            message(BlmpcParams {
                team_min_horizon: Some(41),
                ..d()
            }),
            "team_min_horizon must be <= the team's largest window (40), got 41"
        );
        assert_eq!(
            message(BlmpcParams {
                team_spacing: -1.0,
                ..d()
            }),
            "team_spacing must be finite and >= 0, got -1"
        );
        assert_eq!(
            message(BlmpcParams {
                team_spacing: f64::INFINITY,
                ..d()
            }),
            "team_spacing must be finite and >= 0, got inf"
        );
        // Boundaries that are allowed.
        assert!(
            BlmpcParams {
                alpha: 1.0,
                lambda: 0.0,
                measurement_cost: 0.0,
                max_horizon: 1,
                team_max_horizon: Some(200),
                team_min_horizon: Some(200),
                team_spacing: 0.0,
                ..d()
            }
            .validate()
            .is_ok()
        );
    }

    #[test]
    fn config_keys_deserialise() {
        let p: BlmpcParams = toml::from_str(
            "alpha = 0.25\nlambda = 1.5\nkappa = 8.0\nmeasurement_cost = 4.0\nmax_horizon = 12\n\
             horizon_entropy = \"nats\"\nsolver = \"exhaustive\"\nnode_limit = 5\n\
             safety_node_limit = 7\nteam_horizon = \"round\"\nteam_max_horizon = 9\n\
             team_information = 0.25\nteam_min_horizon = 3\nteam_spacing = 1.5\n",
        )
        .unwrap();
        assert_eq!(
            p,
            BlmpcParams {
                alpha: 0.25,
                lambda: 1.5,
                kappa: 8.0,
                measurement_cost: 4.0,
                max_horizon: 12,
                horizon_entropy: EntropyUnit::Nats,
                solver: SolverKind::Exhaustive,
                node_limit: 5,
                safety_node_limit: 7,
                team_horizon: TeamHorizon::Round,
                team_max_horizon: Some(9),
                team_min_horizon: Some(3),
                team_information: 0.25,
                team_spacing: 1.5,
            }
        );
        let empty: BlmpcParams = toml::from_str("").unwrap();
        assert_eq!(empty, BlmpcParams::default());
        let bounded: BlmpcParams = toml::from_str("solver = \"bounded\"").unwrap();
        assert_eq!(bounded.solver, SolverKind::Bounded);
        let bnb: BlmpcParams = toml::from_str("solver = \"branch-and-bound\"").unwrap();
        assert_eq!(bnb.solver, SolverKind::BranchAndBound);
        let unknown = toml::from_str::<BlmpcParams>("alpah = 0.5").unwrap_err();
        assert!(unknown.to_string().contains("alpah"), "{unknown}");
        let bad_unit = toml::from_str::<BlmpcParams>("horizon_entropy = \"bans\"").unwrap_err();
        assert!(bad_unit.to_string().contains("bans"), "{bad_unit}");
        let bad_team = toml::from_str::<BlmpcParams>("team_horizon = \"rounds\"").unwrap_err();
        assert!(bad_team.to_string().contains("rounds"), "{bad_team}");
        assert!(bad_team.to_string().contains("team_horizon"), "{bad_team}");
        let distance: BlmpcParams = toml::from_str("team_horizon = \"distance\"").unwrap();
        assert_eq!(distance.team_horizon, TeamHorizon::Distance);
    }
}
