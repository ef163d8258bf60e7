//! Branch and bound with every part at work from the first nodes (the pilot beam, the
//! largest tour bound, the transposition table) against the exhaustive tree, on small
//! problems that the schedule of a normal solve would never reach.
//!
//! The reward tables are built directly: the paper's shape (a detection reward that decays
//! with visits on a posterior spread over a few nearby cells and a faint background, a
//! terminal reward), and arbitrary tables (rewards that grow with visits, negative ones),
//! since every bound must hold for any reward term.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};

use crate::problem::Problem;
use crate::reward::RewardTables;
use crate::solver::{BranchAndBound, Exhaustive, Solver};

/// How the step rewards of a case are made.
#[derive(Debug, Clone)]
enum Rewards {
    /// `pi(x) alpha (1 - alpha)^n` on `weights`, as the detection reward.
    Decaying { weights: Vec<f64>, alpha: f64 },
    /// Any value per cell and visit, from `table` (cycled), negative ones included.
    Arbitrary { table: Vec<f64> },
}

#[derive(Debug, Clone)]
struct Case {
    grid: Grid,
    robot: Cell,
    motion: Motion,
    horizon: usize,
    rewards: Rewards,
    terminal: Vec<f64>,
    visited: Vec<bool>,
}

impl Case {
    fn problem(&self) -> Problem {
        let mut visits = VisitCounts::new(self.grid);
        for (i, _) in self.visited.iter().enumerate().filter(|(_, v)| **v) {
            visits.visit(self.grid.cell(i));
        }
        visits.visit(self.robot);
        let mut tables = RewardTables::new(self.grid, self.robot, self.horizon, &visits);
        let grid = self.grid;
        match &self.rewards {
            Rewards::Decaying { weights, alpha } => {
                let total: f64 = weights.iter().sum();
                tables.add_step(|cell, n| {
                    let p = weights[grid.index(cell)] / total;
                    p * alpha * (1.0 - alpha).powi(n as i32)
                });
            }
            Rewards::Arbitrary { table } => {
                tables.add_step(|cell, n| table[(grid.index(cell) * 7 + n as usize) % table.len()])
            }
        }
        tables.add_terminal(|cell| self.terminal[grid.index(cell)]);
        Problem::new(self.motion, tables).unwrap()
    }
}

prop_compose! {
    fn case()(w in 2usize..=8, h in 2usize..=8)
        (w in Just(w), h in Just(h),
         robot in (0..w, 0..h),
         center in (0..w, 0..h),
         eight in prop::bool::weighted(0.25),
         stay in prop::bool::weighted(0.85),
         long in any::<bool>(),
         arbitrary in prop::bool::weighted(0.25),
         alpha in prop_oneof![3 => Just(0.5), 1 => 0.1f64..1.0],
         hot in prop::collection::vec(((-2i64..=2, -2i64..=2), 0.02f64..1.0), 2..=5),
         background in prop_oneof![Just(0.0), Just(0.003), Just(0.03)],
         noise in prop::collection::vec(0.0f64..1.0, w * h),
         table in prop::collection::vec(-0.2f64..0.6, 1..40),
         terminal_scale in prop_oneof![Just(0.0), 0.0f64..2.0],
         terminal_sign in prop::bool::weighted(0.8),
         visited in prop::collection::vec(prop::bool::weighted(0.15), w * h))
        -> Case
    {
        let grid = Grid::new(w, h).unwrap();
        let mut weights: Vec<f64> = noise.iter().map(|u| background * u).collect();
        for ((dx, dy), mass) in hot {
            let x = (center.0 as i64 + dx).clamp(0, w as i64 - 1) as usize;
            let y = (center.1 as i64 + dy).clamp(0, h as i64 - 1) as usize;
            weights[grid.index(Cell::new(x, y))] += mass;
        }
        for (i, _) in visited.iter().enumerate().filter(|(_, v)| **v) {
            weights[i] = 0.0;
        }
        if !(weights.iter().sum::<f64>() > 0.0) {
            weights[grid.index(Cell::new(center.0, center.1))] = 1.0;
        }
        // A smooth bump of terminal reward around the mass, as the expected-rate map.
        let sign = if terminal_sign { 1.0 } else { -1.0 };
        let terminal = (0..w * h)
            .map(|i| {
                let c = grid.cell(i);
                let d = c.x.abs_diff(center.0) + c.y.abs_diff(center.1);
                sign * terminal_scale * (0.6f64).powi(d as i32) + 0.01 * noise[i]
            })
            .collect();
        let connectivity = if eight { Connectivity::Eight } else { Connectivity::Four };
        let horizon = match (eight, long) {
            (true, false) => 4,
            (true, true) => 5,
            (false, false) => 5,
            (false, true) => 7,
        };
        let rewards = if arbitrary {
            Rewards::Arbitrary { table }
        } else {
            Rewards::Decaying { weights, alpha }
        };
        Case {
            grid,
            robot: Cell::new(robot.0, robot.1),
            // A 1-wide grid without staying still has a move: w, h >= 2.
            motion: Motion::new(connectivity, stay),
            horizon,
            rewards,
            terminal,
            visited,
        }
    }
}

proptest! {
    #![proptest_config(Config {
        cases: 300,
        rng_seed: RngSeed::Fixed(0x70c2_2021),
        failure_persistence: None,
        ..Config::default()
    })]

    /// With the pilot beam and the largest tour bound from the first nodes, branch and
    /// bound still returns the exhaustive optimum (to 1e-12), with the objective of its
    /// plan summed bit for bit as `Problem::objective` does; so do bounded searches, when
    /// they say they are optimal.
    #[test]
    fn eager_branch_and_bound_matches_the_exhaustive_tree(c in case(), limit in 1u64..3000) {
        let problem = c.problem();
        let exact = Exhaustive.solve(&problem);
        for solver in [BranchAndBound::exact().eager(), BranchAndBound::bounded(limit).eager()] {
            let s = solver.solve(&problem);
            prop_assert!(s.proven_optimal || solver.node_limit().is_some());
            prop_assert!(s.value <= exact.value + 1e-12);
            if s.proven_optimal {
                prop_assert!(
                    (s.value - exact.value).abs() <= 1e-12,
                    "exhaustive {} vs {:?}: {}", exact.value, solver, s.value
                );
            }
            prop_assert_eq!(s.steps.len(), c.horizon);
            prop_assert_eq!(problem.objective(&s.steps), Some(s.value));
        }
    }
}
