//! Property tests of the solvers: on random small instances the fast solver's optimum is
//! the exhaustive tree's, both plans are legal and within the budget, and the reported
//! objective is the plan's.

mod common;

use proptest::prelude::*;
use rand::SeedableRng;
use seek_bayes::Posterior;
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_plan::{BlmpcParams, BranchAndBound, Exhaustive, Solver};
use seek_policy::{Error, Policy};

use common::{World, config, model};

/// A random decision: grid up to 9 x 9, 4- or 8-connectivity, staying allowed or not,
/// a posterior from flat to sharply peaked with zeros, a visit history, a horizon up to 6.
#[derive(Debug, Clone)]
struct Instance {
    world: World,
    horizon: usize,
    alpha: f64,
    lambda: f64,
}

prop_compose! {
    fn instance()(w in 1usize..=9, h in 1usize..=9)
        (w in Just(w), h in Just(h),
         robot in (0..w, 0..h),
         eight in any::<bool>(),
         stay in prop::bool::weighted(0.8),
         sharp_field in any::<bool>(),
         horizon in 1usize..=6,
         alpha in prop_oneof![Just(0.5), Just(1.0), 0.02f64..1.0],
         lambda in prop_oneof![Just(0.8), Just(0.0), 0.0f64..3.0],
         peak in prop_oneof![Just(1i32), Just(4), Just(30)],
         weights in prop::collection::vec(prop_oneof![3 => 0.0f64..1.0, 1 => Just(0.0)], w * h),
         history in prop::collection::vec(prop_oneof![3 => Just(0u32), 1 => 1u32..4], w * h))
        -> Instance
    {
        let grid = Grid::new(w, h).unwrap();
        let robot = Cell::new(robot.0, robot.1);
        let mut weights: Vec<f64> = weights.iter().map(|u| u.powi(peak)).collect();
        if !(weights.iter().sum::<f64>() > 0.0) {
            weights[grid.index(robot)] = 1.0;
        }
        let mut visits = VisitCounts::new(grid);
        for (i, &n) in history.iter().enumerate() {
            for _ in 0..n {
                visits.visit(grid.cell(i));
            }
        }
        visits.visit(robot);
        let connectivity = if eight { Connectivity::Eight } else { Connectivity::Four };
        let world = World {
            model: model(grid, sharp_field),
            // A 1 x 1 grid offers no move but staying.
            motion: Motion::new(connectivity, stay || w * h == 1),
            posterior: Posterior::from_weights(grid, &weights).unwrap(),
            visits,
            robot,
        };
        Instance { world, horizon, alpha, lambda }
    }
}

prop_compose! {
    /// A decision where the best plans tour: the posterior's mass on 3 to 5 cells within a
    /// few steps of each other, a faint background on most other cells (so that every
    /// route collects something, as on a real posterior), and the cells of a visit history
    /// at zero (as after the detection update), so the transposition table, the tour bound
    /// and the pilot beam all have work. Horizons up to 7 (6 with 8-connectivity), grids up
    /// to 9 x 9.
    fn tour_instance()(w in 3usize..=9, h in 3usize..=9)
        (w in Just(w), h in Just(h),
         robot in (0..w, 0..h),
         center in (0..w, 0..h),
         eight in prop::bool::weighted(0.25),
         stay in prop::bool::weighted(0.9),
         sharp_field in any::<bool>(),
         long in any::<bool>(),
         alpha in prop_oneof![3 => Just(0.5), 1 => 0.2f64..0.9],
         lambda in prop_oneof![Just(0.8), Just(0.0), 0.0f64..2.0],
         hot in prop::collection::vec(((-2i64..=2, -2i64..=2), 0.05f64..1.0), 3..=5),
         background in prop_oneof![Just(0.0), Just(0.002), Just(0.02)],
         noise in prop::collection::vec(0.0f64..1.0, w * h),
         history in prop::collection::vec(prop::bool::weighted(0.15), w * h))
        -> Instance
    {
        let grid = Grid::new(w, h).unwrap();
        let robot = Cell::new(robot.0, robot.1);
        let mut weights: Vec<f64> = noise.iter().map(|u| background * u).collect();
        for ((dx, dy), mass) in hot {
            let x = (center.0 as i64 + dx).clamp(0, w as i64 - 1) as usize;
            let y = (center.1 as i64 + dy).clamp(0, h as i64 - 1) as usize;
            weights[grid.index(Cell::new(x, y))] += mass;
        }
        let mut visits = VisitCounts::new(grid);
        for (i, _) in history.iter().enumerate().filter(|(_, v)| **v) {
            visits.visit(grid.cell(i));
            weights[i] = 0.0;
        }
        visits.visit(robot);
        weights[grid.index(robot)] = 0.0;
        if !(weights.iter().sum::<f64>() > 0.0) {
            weights[grid.index(Cell::new(center.0, center.1))] = 1.0;
        }
        let connectivity = if eight { Connectivity::Eight } else { Connectivity::Four };
        let world = World {
            model: model(grid, sharp_field),
            motion: Motion::new(connectivity, stay),
            posterior: Posterior::from_weights(grid, &weights).unwrap(),
            visits,
            robot,
        };
        let horizon = match (eight, long) {
            (true, _) => 6,
            (false, true) => 7,
            (false, false) => 5,
        };
        Instance { world, horizon, alpha, lambda }
    }
}

fn params(inst: &Instance) -> BlmpcParams {
    BlmpcParams {
        alpha: inst.alpha,
        lambda: inst.lambda,
        ..BlmpcParams::default()
    }
}

/// Branch and bound (exact and bounded) against the exhaustive tree on `inst`: the optimum
/// to 1e-12, legal plans of the horizon's length, and objectives that are the plans'.
fn check_against_exhaustive(inst: &Instance, limit: u64) -> Result<(), TestCaseError> {
    let policy = params(inst).validate().unwrap();
    let state = inst.world.state(None);
    let problem = policy.problem(&state, inst.horizon).unwrap();
    let exact = Exhaustive.solve(&problem);
    let fast = BranchAndBound::exact().solve(&problem);
    let bounded = BranchAndBound::bounded(limit).solve(&problem);
    prop_assert!(
        (exact.value - fast.value).abs() <= 1e-12,
        "exhaustive {} vs branch and bound {}",
        exact.value,
        fast.value
    );
    prop_assert!(exact.proven_optimal && fast.proven_optimal);
    prop_assert!(fast.nodes <= exact.nodes);
    prop_assert!(bounded.value <= exact.value + 1e-12);
    if bounded.proven_optimal {
        prop_assert!((bounded.value - exact.value).abs() <= 1e-12);
    }
    for s in [&exact, &fast, &bounded] {
        prop_assert_eq!(s.steps.len(), inst.horizon);
        seek_policy::Plan::new(s.steps.clone())
            .check(inst.world.model.grid(), inst.world.motion, inst.world.robot)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(
            s.steps
                .iter()
                .all(|&c| inst.world.model.grid().check(c).is_ok())
        );
        prop_assert_eq!(problem.objective(&s.steps), Some(s.value));
        let paper = inst
            .world
            .paper_objective(inst.alpha, inst.lambda, &s.steps);
        prop_assert!(
            (paper - s.value).abs() <= 1e-12,
            "paper {} vs {}",
            paper,
            s.value
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(400))]

    /// Branch and bound returns the exhaustive optimum to 1e-12; both plans are legal, of
    /// the horizon's length, and their reported objective is the plan's (from the tables,
    /// bit for bit, and from the definition of problem 11, to 1e-12). A bounded search
    /// never beats the optimum, and is optimal whenever it says so.
    #[test]
    fn fast_solver_matches_the_exhaustive_tree(inst in instance(), limit in 1u64..200) {
        check_against_exhaustive(&inst, limit)?;
    }

    /// Through the policy, with a random budget: every plan (either solver) pays for its
    /// steps and, unless it is the episode's last window, the closing measurement; only a
    /// budget below one step is refused.
    #[test]
    fn plans_fit_the_budget(inst in instance(), budget in 0.25f64..16.0, exhaustive in any::<bool>()) {
        let mut p = params(&inst);
        p.max_horizon = inst.horizon;
        p.kappa = 1e6; // eq. (10) gives max_horizon: only the budget can cut
        let mut policy = p.validate().unwrap();
        if exhaustive {
            policy = policy.with_solver(Exhaustive);
        }
        let state = inst.world.state(Some(budget));
        let costs = state.costs;
        match policy.plan(&state, &mut rand_pcg::Pcg64::seed_from_u64(0)) {
            Ok(plan) => {
                plan.check(inst.world.model.grid(), inst.world.motion, inst.world.robot)
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                let walk = plan.steps.len() as f64 * costs.move_time;
                prop_assert!(plan.steps.len() <= inst.horizon);
                if walk + costs.measurement_time <= budget + 1e-9 {
                    // A window that could have been longer must be the horizon's.
                    let longer = walk + costs.move_time + costs.measurement_time <= budget;
                    prop_assert!(!longer || plan.steps.len() == inst.horizon);
                } else {
                    // The last window: no measurement fits after even one step.
                    prop_assert!(costs.move_time + costs.measurement_time > budget);
                    prop_assert!(walk <= budget + 1e-9);
                }
                prop_assert_eq!(plan.info.horizon, Some(plan.steps.len()));
                prop_assert_eq!(plan.info.proven_optimal, Some(true));
            }
            Err(Error::Infeasible { .. }) => prop_assert!(budget < costs.move_time),
            Err(e) => return Err(TestCaseError::fail(e.to_string())),
        }
    }
}

proptest! {
    #![proptest_config(config(300))]

    /// The same on decisions where the best plans tour among a few cells with decaying
    /// rewards (the transposition table, the pilot beam and the tour bound at work).
    #[test]
    fn fast_solver_matches_the_exhaustive_tree_on_tours(inst in tour_instance(), limit in 1u64..2000) {
        check_against_exhaustive(&inst, limit)?;
    }
}
