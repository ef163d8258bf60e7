//! A decision that once ran for over 15 minutes: the robot of the Table I scenario with
//! wind (episode 12 of BLMPC under master seed 2021) at (49, 6) after 40 measurements, the
//! posterior spread over a few nearby cells (0.787 at (50, 10), 0.064 at (46, 10), 0.037
//! at (51, 7), ...), entropy 1.57 bits and so a horizon of 31 steps, whose best plans tour
//! among those cells revisiting each with decaying rewards.
//!
//! The decision is rebuilt from the episode's measurements and moves (replayed with the
//! simulator's updates: eq. 9 after each measurement, the absence of the source at each
//! visited cell), so it does not depend on the planner that chose the moves.

use std::sync::Arc;

use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{PlumeParams, PoissonSensor};
use seek_plan::{BlmpcParams, DEFAULT_SAFETY_NODE_LIMIT};
use seek_policy::{Costs, Plan, Policy, SearchState};

/// The start of the episode.
const START: (usize, usize) = (85, 95);

/// The episode up to the decision: a number is a measurement (counts in 5 s) at the robot's
/// cell, letters are moves (`L`, `R`: x - 1, x + 1; `U`, `D`: y - 1, y + 1; `.`: stay).
const WALK: &str = "0 LLL 1 LLLL 0 LLLL 0 LLLL 0 LLLL 0 LLLL 0 LLLL 2 LLLL 1 LLUU 0 UUUU 1 \
    UUUU 1 UUUU 2 UUUU 0 UUUL 1 UUUU 1 LUUU 4 UUUUU 3 LUUUU 2 UUUUU 3 UUUUU 4 UUUUU 0 LLDDD 0 \
    RRRRR 2 DLDUD 1 RRUUU 1 LLLUU 3 UUUUU 3 UUUUU 3 UUUUU 2 LLUUU 6 LULUUR 2 DRRUUU 5 RUUU.L 3 \
    LLU.UR 5 ULUUURD 8 RUUULLDR. 8 UUR.ULUDLDR 2 RR.UUDDD.. 3 LLLLUUUDD 1 RUUURRRLD 0";

/// The optimal objective of the decision (proven by the exact solver).
const OPTIMUM: f64 = 2.458_193_616_317_027;

/// The posterior is rebuilt in another order of floating-point operations on some machines
/// (the likelihood kernels dispatch on the CPU), so the optimum is compared to this.
const TOLERANCE: f64 = 1e-10;

struct Decision {
    model: ObservationModel,
    posterior: Posterior,
    visits: VisitCounts,
    robot: Cell,
}

impl Decision {
    fn replay() -> Self {
        let grid = Grid::new(101, 101).unwrap();
        let plume = PlumeParams::default()
            .with_wind([0.0, 1.0])
            .validate()
            .unwrap();
        let model = ObservationModel::new(
            grid,
            Arc::new(plume),
            Arc::new(PoissonSensor::new(5.0).unwrap()),
        )
        .unwrap();
        let mut robot = Cell::new(START.0, START.1);
        let mut posterior = Posterior::uniform_except(grid, &[robot]).unwrap();
        let mut visits = VisitCounts::new(grid);
        visits.visit(robot);
        for token in WALK.split_whitespace() {
            if let Ok(z) = token.parse::<u32>() {
                posterior.update(&model, robot, z).unwrap();
                continue;
            }
            for step in token.chars() {
                robot = match step {
                    'L' => Cell::new(robot.x - 1, robot.y),
                    'R' => Cell::new(robot.x + 1, robot.y),
                    'U' => Cell::new(robot.x, robot.y - 1),
                    'D' => Cell::new(robot.x, robot.y + 1),
                    '.' => robot,
                    other => panic!("not a move: {other}"),
                };
                visits.visit(robot);
                posterior.observe_absence(robot, 1.0).unwrap();
            }
        }
        Self {
            model,
            posterior,
            visits,
            robot,
        }
    }

    fn state(&self) -> SearchState<'_> {
        SearchState {
            model: &self.model,
            motion: Motion::new(Connectivity::Four, true),
            posterior: &self.posterior,
            robot: self.robot,
            visits: &self.visits,
            detection: 1.0,
            costs: Costs::default(),
            budget_left: None,
            steps_taken: 0,
            measurements_taken: 0,
        }
    }

    fn plan(&self, params: BlmpcParams) -> Plan {
        let policy = params.validate().unwrap();
        let mut rng = rand_pcg::Pcg64::new(0, 0);
        let plan = policy.plan(&self.state(), &mut rng).unwrap();
        plan.check(Motion::new(Connectivity::Four, true), self.robot)
            .unwrap();
        plan
    }
}

/// The replay reaches the decision described above.
#[test]
fn the_replay_reaches_the_hard_decision() {
    let d = Decision::replay();
    assert_eq!(d.robot, Cell::new(49, 6));
    assert!((d.posterior.entropy_bits() - 1.5668).abs() < 1e-3);
    assert!((d.posterior.prob(Cell::new(50, 10)) - 0.787).abs() < 1e-3);
    let policy = BlmpcParams::default().validate().unwrap();
    assert_eq!(policy.horizon(&d.state()).unwrap(), 31);
}

/// The default solver proves the optimum, well within its safety limit.
#[test]
fn the_default_solver_proves_the_optimum() {
    let plan = Decision::replay().plan(BlmpcParams::default());
    assert_eq!(plan.steps.len(), 31);
    assert_eq!(plan.info.proven_optimal, Some(true));
    let value = plan.info.objective.unwrap();
    assert!((value - OPTIMUM).abs() <= TOLERANCE, "{value} vs {OPTIMUM}");
    // 0.73 million nodes when written; the bound leaves room for other machines' rounding
    // and fails if the pruning that proves this decision is lost.
    let nodes = plan.info.nodes.unwrap();
    assert!(nodes <= 3_000_000, "{nodes} nodes");
    assert!(nodes < DEFAULT_SAFETY_NODE_LIMIT);
}

/// A small safety limit stops the search within it (plus one dive) and says so; the pilot
/// beam has found the optimal plan by then, without the proof.
#[test]
fn a_safety_limit_stops_the_search_and_says_so() {
    let d = Decision::replay();
    for limit in [100, 20_000] {
        let plan = d.plan(BlmpcParams {
            safety_node_limit: limit,
            ..BlmpcParams::default()
        });
        assert_eq!(plan.steps.len(), 31);
        assert_eq!(plan.info.proven_optimal, Some(false), "limit {limit}");
        assert!(plan.info.nodes.unwrap() <= limit + 31, "limit {limit}");
        let value = plan.info.objective.unwrap();
        assert!(value <= OPTIMUM + TOLERANCE);
        if limit == 20_000 {
            assert!((value - OPTIMUM).abs() <= TOLERANCE, "{value} vs {OPTIMUM}");
        }
    }
}
