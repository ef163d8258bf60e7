//! Branch and bound against an independent exact reference at the horizons Table I plans run
//! to (20 to 40 steps), where the exhaustive tree (up to 5^40 plans) is out of reach.
//!
//! The reference is a dynamic programme written from the definition of problem (11), with
//! nothing of the planner but its `Problem` input: the detection reward of a step depends on
//! the earlier visits of its cell only, and only cells of positive belief pay, so the state
//! `(cell, the plan's visits to each cell of positive belief)` after `i` steps holds all the
//! future needs. Forward, level by level, each state keeps the best sum so far; the optimum
//! is the best final state plus `lambda T(x_I)`. It is exact (no pruning, no bound), and
//! feasible where few cells carry belief (the instances below: 2 or 3 cells on grids up to
//! 8 x 8, every cell on grids of 3 or 4 cells, 6 cells at horizon 20).
//!
//! `HARD_OPTIMUM` and `SPREAD_OPTIMUM` (`tests/hard_decision.rs`) stay what they are, the
//! solver's own values pinned against regressions; this file is the evidence that its values
//! are optima at long horizons.

mod common;

use std::collections::HashMap;

use proptest::prelude::*;
use seek_bayes::Posterior;
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_plan::{BlmpcParams, BranchAndBound, Solver};

use common::{World, config, model};

/// One decision with its horizon and the objective's parameters.
#[derive(Debug, Clone)]
struct Instance {
    world: World,
    horizon: usize,
    alpha: f64,
    lambda: f64,
}

/// Bits per visit count in a state's key: counts up to 63, above every horizon here.
const COUNT_BITS: u32 = 6;

/// The exact optimum of problem (11) for `inst`, by the dynamic programme of the module docs,
/// each reward `pi(x) alpha (1 - alpha)^(m(x) - 1)` computed from its definition.
fn dp_optimum(inst: &Instance, alpha: f64) -> f64 {
    let world = &inst.world;
    let grid = world.posterior.grid();
    let support: Vec<Cell> = grid
        .cells()
        .filter(|&c| world.posterior.prob(c) > 0.0)
        .collect();
    assert!(
        support.len() * COUNT_BITS as usize <= 48 && inst.horizon < 1 << COUNT_BITS,
        "state key too small"
    );
    assert!(grid.len() <= 1 << 16);
    let slot: HashMap<Cell, usize> = support.iter().enumerate().map(|(i, &c)| (c, i)).collect();
    let key = |cell: Cell, counts: u64| (counts << 16) | grid.index(cell) as u64;
    let mut level: HashMap<u64, f64> = HashMap::from([(key(world.robot, 0), 0.0)]);
    for _ in 0..inst.horizon {
        let mut next: HashMap<u64, f64> = HashMap::with_capacity(2 * level.len());
        for (&k, &value) in &level {
            let at = grid.cell((k & 0xffff) as usize);
            let counts = k >> 16;
            for (_, c) in world.motion.successors(grid, at) {
                let (reward, counts) = match slot.get(&c) {
                    Some(&s) => {
                        let shift = COUNT_BITS * s as u32;
                        let in_plan = (counts >> shift) & ((1 << COUNT_BITS) - 1);
                        let earlier = world.visits.get(c) as i32 + in_plan as i32;
                        let reward = world.posterior.prob(c) * alpha * (1.0 - alpha).powi(earlier);
                        (reward, counts + (1 << shift))
                    }
                    None => (0.0, counts),
                };
                let best = next.entry(key(c, counts)).or_insert(f64::NEG_INFINITY);
                *best = best.max(value + reward);
            }
        }
        level = next;
    }
    let t = world.posterior.expected_rate_map(&world.model).unwrap();
    level
        .iter()
        .map(|(&k, &v)| v + inst.lambda * t.get(grid.cell((k & 0xffff) as usize)))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The exact solver's solution of `inst` with detection parameter `alpha`.
fn branch_and_bound(inst: &Instance, alpha: f64) -> seek_plan::Solution {
    let policy = BlmpcParams {
        alpha,
        lambda: inst.lambda,
        ..BlmpcParams::default()
    }
    .validate()
    .unwrap();
    let problem = policy
        .problem(&inst.world.state(None), inst.horizon)
        .unwrap();
    BranchAndBound::exact().solve(&problem)
}

/// A world on a `w x h` grid with belief `weights` (normalised), the visit history
/// `history` (visits per cell) and the robot at `robot`.
fn world(
    grid: Grid,
    robot: Cell,
    weights: &[f64],
    history: &[u32],
    motion: Motion,
    sharp: bool,
) -> World {
    let mut visits = VisitCounts::new(grid);
    for (i, &n) in history.iter().enumerate() {
        for _ in 0..n {
            visits.visit(grid.cell(i));
        }
    }
    visits.visit(robot);
    World {
        model: model(grid, sharp),
        motion,
        posterior: Posterior::from_weights(grid, weights).unwrap(),
        visits,
        robot,
    }
}

prop_compose! {
    /// The belief on 2 or 3 cells (one often dominant, as in `HARD`: 0.79, 0.06, 0.04 on
    /// cells a few steps apart), zero elsewhere, on grids from 3 x 3 to 8 x 8, a random visit
    /// history, 4- or 8-connectivity, staying mostly allowed; horizons 20 to 40 with 2 cells,
    /// 20 to 30 with 3 (the programme's states grow as the horizon to the number of cells).
    fn sparse_instance()(w in 3usize..=8, h in 3usize..=8)
        (w in Just(w), h in Just(h),
         robot in (0..w, 0..h),
         hot in prop::collection::vec(((0..w, 0..h), 0.0f64..1.0), 2..=3),
         peak in prop_oneof![Just(1i32), Just(6)],
         eight in prop::bool::weighted(0.3),
         stay in prop::bool::weighted(0.85),
         sharp in any::<bool>(),
         alpha in prop_oneof![3 => Just(0.5), 1 => 0.1f64..0.95],
         lambda in prop_oneof![Just(0.8), Just(0.0), 0.0f64..2.0],
         length in 0.0f64..=1.0,
         history in prop::collection::vec(prop_oneof![4 => Just(0u32), 1 => 1u32..3], w * h))
        -> Instance
    {
        let grid = Grid::new(w, h).unwrap();
        let robot = Cell::new(robot.0, robot.1);
        let mut weights = vec![0.0; grid.len()];
        for ((x, y), u) in &hot {
            weights[grid.index(Cell::new(*x, *y))] += 0.01 + u.powi(peak);
        }
        let cells = weights.iter().filter(|&&p| p > 0.0).count();
        let longest = if cells <= 2 { 40.0 } else { 30.0 };
        let horizon = (20.0 + length * (longest - 20.0)).round() as usize;
        let connectivity = if eight { Connectivity::Eight } else { Connectivity::Four };
        let motion = Motion::new(connectivity, stay);
        Instance {
            world: world(grid, robot, &weights, &history, motion, sharp),
            horizon,
            alpha,
            lambda,
        }
    }
}

prop_compose! {
    /// Every cell carries belief, on a grid of 3 or 4 cells at horizons 20 to 40, or of 6
    /// cells (2 x 3) at horizon 20.
    fn dense_instance()(shape in prop_oneof![Just((2usize, 2usize)), Just((3, 1)), Just((1, 4)), Just((2, 3))])
        (shape in Just(shape),
         robot in 0..shape.0 * shape.1,
         weights in prop::collection::vec(0.01f64..1.0, shape.0 * shape.1),
         eight in any::<bool>(),
         sharp in any::<bool>(),
         alpha in prop_oneof![3 => Just(0.5), 1 => 0.1f64..0.95],
         lambda in prop_oneof![Just(0.8), 0.0f64..2.0],
         length in 0.0f64..=1.0,
         history in prop::collection::vec(prop_oneof![3 => Just(0u32), 1 => 1u32..3], shape.0 * shape.1))
        -> Instance
    {
        let grid = Grid::new(shape.0, shape.1).unwrap();
        let robot = grid.cell(robot);
        let longest = if grid.len() <= 4 { 40.0 } else { 20.0 };
        let horizon = (20.0 + length * (longest - 20.0)).round() as usize;
        let connectivity = if eight { Connectivity::Eight } else { Connectivity::Four };
        // Staying allowed: a 1-wide grid of two neighbours per cell still has a move.
        let motion = Motion::new(connectivity, true);
        Instance {
            world: world(grid, robot, &weights, &history, motion, sharp),
            horizon,
            alpha,
            lambda,
        }
    }
}

/// The exact solver's optimum equals the programme's to 1e-12 (the two sum the same terms in
/// other orders), it says it is proven, and its plan is legal, of the horizon's length, and
/// worth its value by the definition of problem (11).
fn check(inst: &Instance) -> Result<(), TestCaseError> {
    let reference = dp_optimum(inst, inst.alpha);
    let s = branch_and_bound(inst, inst.alpha);
    prop_assert!(s.proven_optimal);
    prop_assert!(
        (s.value - reference).abs() <= 1e-12,
        "horizon {}: branch and bound {} vs dynamic programme {}",
        inst.horizon,
        s.value,
        reference
    );
    prop_assert_eq!(s.steps.len(), inst.horizon);
    seek_policy::Plan::new(s.steps.clone())
        .check(inst.world.model.grid(), inst.world.motion, inst.world.robot)
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let paper = inst
        .world
        .paper_objective(inst.alpha, inst.lambda, &s.steps);
    prop_assert!(
        (paper - s.value).abs() <= 1e-12,
        "paper {} vs {}",
        paper,
        s.value
    );
    Ok(())
}

/// Cases per long-horizon property test: few, as each solves a plan of 20 to 40 steps twice.
const CASES: u32 = 12;

/// The case count that `PROPTEST_CASES` stands for elsewhere: the usual default of the
/// workspace's property tests (300 or so), of which `CASES` here is a twenty-fifth.
const USUAL_CASES: u32 = 300;

/// Runs `check` on instances from `strategy`, as `proptest!` would (proptest's seed and
/// failure file), but reads `PROPTEST_CASES` as a depth relative to [`USUAL_CASES`] rather
/// than as a count: 3000 (the deeper probe, `cargo xtask soak`, ten times the usual) runs
/// 120 cases here, ten times `CASES`; 3000 instances would take most of an hour.
fn run_at_depth(name: &'static str, strategy: impl Strategy<Value = Instance>) {
    let mut config = proptest::test_runner::contextualize_config(config(CASES));
    if let Some(asked) = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse::<u32>().ok())
    {
        config.cases = (asked.saturating_mul(CASES)).div_ceil(USUAL_CASES).max(1);
    }
    config.source_file = Some(file!());
    config.test_name = Some(name);
    let mut runner = proptest::test_runner::TestRunner::new(config);
    if let Err(e) = runner.run(&strategy, |inst| check(&inst)) {
        panic!("{e}\n{runner}");
    }
}

/// Belief on a few cells of a grid up to 8 x 8, horizons 20 to 40.
#[test]
fn branch_and_bound_is_exact_at_long_horizons() {
    run_at_depth(
        "branch_and_bound_is_exact_at_long_horizons",
        sparse_instance(),
    );
}

/// Belief on every cell of a tiny grid, horizons 20 to 40: every step pays, so every route
/// is a candidate and revisits decay on all cells at once.
#[test]
fn branch_and_bound_is_exact_at_long_horizons_on_tiny_grids() {
    run_at_depth(
        "branch_and_bound_is_exact_at_long_horizons_on_tiny_grids",
        dense_instance(),
    );
}

/// The comparison bites: a solver that gets the decay of revisits wrong (plans made with
/// `alpha = 1`, where a cell pays on its first visit only, then scored with the true `alpha`)
/// falls short of the programme's optimum on most of these long-horizon instances, by far
/// more than the 1e-12 the check allows.
/// A horizon and three cells `(x, y, belief)`.
type Case = (usize, [(usize, usize, f64); 3]);

#[test]
fn a_solver_that_mistakes_revisits_is_caught() {
    let grid = Grid::new(6, 5).unwrap();
    let motion = Motion::new(Connectivity::Four, true);
    let mut caught = 0;
    let cases: [Case; 6] = [
        (20, [(4, 3, 0.79), (1, 3, 0.06), (5, 1, 0.04)]),
        (25, [(2, 2, 0.5), (3, 2, 0.3), (2, 4, 0.2)]),
        (30, [(0, 0, 0.9), (5, 4, 0.05), (3, 1, 0.05)]),
        (22, [(1, 1, 0.4), (4, 1, 0.4), (2, 3, 0.2)]),
        (28, [(5, 0, 0.7), (5, 2, 0.2), (0, 4, 0.1)]),
        (24, [(3, 3, 0.6), (3, 4, 0.3), (1, 0, 0.1)]),
    ];
    for (i, (horizon, hot)) in cases.iter().enumerate() {
        let mut weights = vec![0.0; grid.len()];
        for &(x, y, p) in hot {
            weights[grid.index(Cell::new(x, y))] = p;
        }
        let inst = Instance {
            world: world(grid, Cell::new(i % 6, 2), &weights, &[], motion, false),
            horizon: *horizon,
            alpha: 0.5,
            lambda: 0.8,
        };
        let reference = dp_optimum(&inst, inst.alpha);
        let right = branch_and_bound(&inst, inst.alpha);
        assert!((right.value - reference).abs() <= 1e-12, "case {i}");
        let wrong = branch_and_bound(&inst, 1.0);
        let value = inst
            .world
            .paper_objective(inst.alpha, inst.lambda, &wrong.steps);
        assert!(
            value <= reference + 1e-12,
            "case {i}: {value} beats the optimum {reference}"
        );
        if value < reference - 1e-6 {
            caught += 1;
        }
    }
    assert!(
        caught > cases.len() / 2,
        "caught {caught} of {}",
        cases.len()
    );
}
