//! The decision that once ran for over 15 minutes (`common::table1::HARD`): the default
//! solver now proves it, within its safety limit, and a small limit stops it and says so.
//! Also the spread-posterior decision of the benches (`common::table1::SPREAD`).

mod common;

use seek_core::Cell;
use seek_plan::{BlmpcParams, DEFAULT_SAFETY_NODE_LIMIT};
use seek_policy::{Plan, Policy};

use common::table1::{Decision, HARD, HARD_OPTIMUM, SPREAD, SPREAD_OPTIMUM};

/// The posterior is rebuilt in another order of floating-point operations on some machines
/// (the likelihood kernels dispatch on the CPU), so optima are compared to this.
const TOLERANCE: f64 = 1e-10;

fn plan(d: &Decision, params: BlmpcParams) -> Plan {
    let policy = params.validate().unwrap();
    let mut rng = rand_pcg::Pcg64::new(0, 0);
    let plan = policy.plan(&d.state(), &mut rng).unwrap();
    plan.check(d.model.grid(), d.motion(), d.robot).unwrap();
    plan
}

/// The replay reaches the decision described in `HARD`.
#[test]
fn the_replay_reaches_the_hard_decision() {
    let d = Decision::replay(HARD);
    assert_eq!(d.robot, Cell::new(49, 6));
    assert!((d.posterior.entropy_bits() - 1.5668).abs() < 1e-3);
    assert!((d.posterior.prob(Cell::new(50, 10)) - 0.787).abs() < 1e-3);
    let policy = BlmpcParams::default().validate().unwrap();
    assert_eq!(policy.horizon(&d.state()).unwrap(), 31);
}

/// The default solver proves the optimum, well within its safety limit.
#[test]
fn the_default_solver_proves_the_hard_optimum() {
    let plan = plan(&Decision::replay(HARD), BlmpcParams::default());
    assert_eq!(plan.steps.len(), 31);
    assert_eq!(plan.info.proven_optimal, Some(true));
    let value = plan.info.objective.unwrap();
    assert!((value - HARD_OPTIMUM).abs() <= TOLERANCE, "{value}");
    // 0.73 million nodes when written; the bound leaves room for other machines' rounding
    // and fails if the pruning that proves this decision is lost.
    let nodes = plan.info.nodes.unwrap();
    assert!(nodes <= 3_000_000, "{nodes} nodes");
    assert!(nodes < DEFAULT_SAFETY_NODE_LIMIT);
}

/// A small safety limit stops the search within it (plus one dive) and says so; the pilot
/// beam has found the optimal plan by 20 000 nodes, without the proof.
#[test]
fn a_safety_limit_stops_the_search_and_says_so() {
    let d = Decision::replay(HARD);
    for limit in [100, 20_000] {
        let params = BlmpcParams {
            safety_node_limit: limit,
            ..BlmpcParams::default()
        };
        let plan = plan(&d, params);
        assert_eq!(plan.steps.len(), 31);
        assert_eq!(plan.info.proven_optimal, Some(false), "limit {limit}");
        assert!(plan.info.nodes.unwrap() <= limit + 31, "limit {limit}");
        let value = plan.info.objective.unwrap();
        assert!(value <= HARD_OPTIMUM + TOLERANCE);
        if limit == 20_000 {
            assert!((value - HARD_OPTIMUM).abs() <= TOLERANCE, "{value}");
        }
    }
}

/// The spread-posterior decision: proven, in a small fraction of the 431 507 nodes it took
/// before the transposition table.
#[test]
fn the_default_solver_proves_the_spread_optimum() {
    let d = Decision::replay(SPREAD);
    assert_eq!(d.robot, Cell::new(50, 13));
    let plan = plan(&d, BlmpcParams::default());
    assert_eq!(plan.steps.len(), 16);
    assert_eq!(plan.info.proven_optimal, Some(true));
    let value = plan.info.objective.unwrap();
    assert!((value - SPREAD_OPTIMUM).abs() <= TOLERANCE, "{value}");
    let nodes = plan.info.nodes.unwrap();
    assert!(nodes <= 100_000, "{nodes} nodes");
}
