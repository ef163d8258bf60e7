//! Worlds shared by the planner's tests.

#![allow(dead_code, unreachable_pub)]

use std::sync::Arc;

use proptest::test_runner::{Config, RngSeed};
use rand::{Rng, RngExt};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Grid, Motion, VisitCounts};
use seek_field::{ExponentialParams, Field, PlumeParams, PoissonSensor};
use seek_policy::SearchState;

pub mod table1;

/// A fixed-seed configuration: the same cases every run; failures persist in
/// `tests/*.proptest-regressions` and replay first.
pub fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x5eed_2021),
        ..Config::default()
    }
}

/// The paper's plume (no wind) or a sharp exponential field, with a Poisson sensor of 5 s.
pub fn model(grid: Grid, sharp: bool) -> Arc<ObservationModel> {
    let field: Arc<dyn Field> = if sharp {
        Arc::new(
            ExponentialParams {
                release_rate: 1.0,
                length: 1.5,
            }
            .validate()
            .unwrap(),
        )
    } else {
        Arc::new(PlumeParams::default().validate().unwrap())
    };
    Arc::new(
        ObservationModel::new(grid, field, Arc::new(PoissonSensor::new(5.0).unwrap())).unwrap(),
    )
}

/// What a robot knows at a decision.
#[derive(Debug, Clone)]
pub struct World {
    pub model: Arc<ObservationModel>,
    pub motion: Motion,
    pub posterior: Posterior,
    pub visits: VisitCounts,
    pub robot: Cell,
}

impl World {
    pub fn state(&self, budget_left: Option<f64>) -> SearchState<'_> {
        SearchState::new(
            &self.model,
            self.motion,
            &self.posterior,
            self.robot,
            &self.visits,
        )
        .expect("a world of one grid")
        .with_budget_left(budget_left)
    }

    /// `J` of problem (11) computed from its definition, independently of the planner's
    /// tables: `sum_i pi(x_i) alpha (1 - alpha)^(m(x_i) - 1) + lambda T(x_I)`.
    pub fn paper_objective(&self, alpha: f64, lambda: f64, steps: &[Cell]) -> f64 {
        let t = self.posterior.expected_rate_map(&self.model).unwrap();
        let mut visits = self.visits.clone();
        let mut value = 0.0;
        for &c in steps {
            let earlier = visits.get(c);
            value += self.posterior.prob(c) * alpha * (1.0 - alpha).powi(earlier as i32);
            visits.visit(c);
        }
        value + lambda * t.get(*steps.last().unwrap())
    }
}

/// One state per robot cell `cells` on `world`'s belief.
pub fn states<'a>(world: &'a World, cells: &[Cell]) -> Vec<SearchState<'a>> {
    cells
        .iter()
        .map(|&c| SearchState {
            robot: c,
            ..world.state(None)
        })
        .collect()
}

/// A random plan of `horizon` steps from `from`.
pub fn random_plan(world: &World, from: Cell, horizon: usize, rng: &mut impl Rng) -> Vec<Cell> {
    let grid = world.model.grid();
    let mut at = from;
    (0..horizon)
        .map(|_| {
            let next: Vec<Cell> = world.motion.successors(grid, at).map(|(_, c)| c).collect();
            at = next[rng.random_range(0..next.len())];
            at
        })
        .collect()
}

/// Every plan of `horizon` steps from `from`, in the order of the motion's moves.
pub fn every_plan(world: &World, from: Cell, horizon: usize) -> Vec<Vec<Cell>> {
    let grid = world.model.grid();
    let mut plans = vec![Vec::new()];
    for _ in 0..horizon {
        plans = plans
            .into_iter()
            .flat_map(|p: Vec<Cell>| {
                let at = *p.last().unwrap_or(&from);
                world
                    .motion
                    .successors(grid, at)
                    .map(move |(_, c)| {
                        let mut q = p.clone();
                        q.push(c);
                        q
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
    }
    plans
}
