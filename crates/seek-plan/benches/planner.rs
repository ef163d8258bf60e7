//! Benchmarks of the planner on a realistic 101 x 101 posterior (a uniform prior updated
//! with five measurements of the paper's plume, `PlumeParams::default()`,
//! `PoissonSensor::new(5.0)`): the exhaustive scenario tree beside branch and bound for
//! horizons 2..12, and a full BLMPC decision (update, entropy, horizon, expected-rate map,
//! reward tables, solve) at horizon 20; and two hard decisions of the Table I scenario with
//! wind (`solve/hard`), replayed from their episodes: the one that once ran for over 15
//! minutes (horizon 31, mass spread over a few nearby cells) and a wider-spread one
//! (horizon 16). Written up in `docs/performance.md`.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{PlumeParams, PoissonSensor};
use seek_plan::{BlmpcParams, BranchAndBound, Exhaustive, Solver};
use seek_policy::{Policy, SearchState};

#[path = "../tests/common/table1.rs"]
mod table1;

const HORIZONS: std::ops::RangeInclusive<usize> = 2..=12;

/// The robot's walk so far (cell, hits); it stands at the last cell.
const WALK: [(usize, usize, u32); 5] = [
    (50, 50, 0),
    (55, 50, 1),
    (60, 50, 0),
    (60, 45, 2),
    (60, 40, 1),
];

struct World {
    model: ObservationModel,
    posterior: Posterior,
    visits: VisitCounts,
    robot: Cell,
}

impl World {
    fn new() -> Self {
        let grid = Grid::new(101, 101).unwrap();
        let model = ObservationModel::new(
            grid,
            Arc::new(PlumeParams::default().validate().unwrap()),
            Arc::new(PoissonSensor::new(5.0).unwrap()),
        )
        .unwrap();
        let mut posterior = Posterior::uniform(grid);
        let mut visits = VisitCounts::new(grid);
        for (x, y, z) in WALK {
            posterior.update(&model, Cell::new(x, y), z).unwrap();
            visits.visit(Cell::new(x, y));
        }
        let robot = Cell::new(WALK[4].0, WALK[4].1);
        Self {
            model,
            posterior,
            visits,
            robot,
        }
    }

    fn state<'a>(&'a self, posterior: &'a Posterior) -> SearchState<'a> {
        let motion = Motion::new(Connectivity::Four, true);
        SearchState::new(&self.model, motion, posterior, self.robot, &self.visits)
            .expect("the bench's pieces share one grid")
    }
}

fn solvers(c: &mut Criterion) {
    let world = World::new();
    let policy = BlmpcParams::default().validate().unwrap();
    let state = world.state(&world.posterior);
    let problems: Vec<_> = HORIZONS
        .map(|h| policy.problem(&state, h).unwrap())
        .collect();
    let mut group = c.benchmark_group("solve/exhaustive");
    group.sample_size(10);
    for p in &problems {
        group.bench_with_input(BenchmarkId::from_parameter(p.horizon()), p, |b, p| {
            b.iter(|| black_box(Exhaustive.solve(black_box(p))));
        });
    }
    group.finish();
    let mut group = c.benchmark_group("solve/branch-and-bound");
    for p in &problems {
        group.bench_with_input(BenchmarkId::from_parameter(p.horizon()), p, |b, p| {
            b.iter(|| black_box(BranchAndBound::exact().solve(black_box(p))));
        });
    }
    group.finish();
}

fn hard(c: &mut Criterion) {
    let policy = BlmpcParams::default().validate().unwrap();
    let cases = [
        ("table1-hard-31", table1::HARD),
        ("table1-spread-16", table1::SPREAD),
    ];
    let mut group = c.benchmark_group("solve/hard");
    group.sample_size(10);
    for (name, walk) in cases {
        let d = table1::Decision::replay(walk);
        let state = d.state();
        let problem = policy
            .problem(&state, policy.horizon(&state).unwrap())
            .unwrap();
        group.bench_with_input(BenchmarkId::from_parameter(name), &problem, |b, p| {
            b.iter(|| black_box(BranchAndBound::exact().solve(black_box(p))));
        });
    }
    group.finish();
}

fn decision(c: &mut Criterion) {
    let world = World::new();
    // kappa large enough that eq. (10) gives the clamp, 20 steps, at this entropy.
    let policy = BlmpcParams {
        kappa: 1e3,
        max_horizon: 20,
        ..BlmpcParams::default()
    }
    .validate()
    .unwrap();
    let _ = world.posterior.expected_rate_map(&world.model); // plan the FFT once
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let mut group = c.benchmark_group("decision");
    group.bench_function(BenchmarkId::from_parameter(20), |b| {
        b.iter(|| {
            let mut posterior = world.posterior.clone();
            posterior.update(&world.model, world.robot, 1).unwrap();
            let plan = policy.plan(&world.state(&posterior), &mut rng).unwrap();
            assert_eq!(plan.steps.len(), 20);
            black_box(plan)
        });
    });
    group.finish();
}

/// A team's decision (SPEC section 14): 4 robots on the belief of `decision`, around the
/// robot's cell, at horizon 20 (update, entropy, horizon, then the sequential and iterated
/// best responses, each a full single-robot problem with its tables).
fn team_decision(c: &mut Criterion) {
    let world = World::new();
    let policy = BlmpcParams {
        kappa: 1e3,
        max_horizon: 20,
        ..BlmpcParams::default()
    }
    .validate()
    .unwrap();
    let _ = world.posterior.expected_rate_map(&world.model);
    let robots = [
        world.robot,
        Cell::new(world.robot.x - 3, world.robot.y),
        Cell::new(world.robot.x, world.robot.y + 3),
        Cell::new(world.robot.x + 2, world.robot.y - 2),
    ];
    // The same with the end-cell information (`team_information`, docs/teams.md).
    let informed = BlmpcParams {
        team_information: 3.0,
        ..policy.params().clone()
    }
    .validate()
    .unwrap();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
    let mut group = c.benchmark_group("team-decision");
    for (name, policy) in [("robots-4", &policy), ("robots-4-information", &informed)] {
        group.bench_function(BenchmarkId::new(name, 20), |b| {
            b.iter(|| {
                let mut posterior = world.posterior.clone();
                for &r in &robots {
                    posterior.update(&world.model, r, 1).unwrap();
                }
                let lead = world.state(&posterior);
                let states: Vec<SearchState<'_>> = robots
                    .iter()
                    .map(|&robot| SearchState { robot, ..lead })
                    .collect();
                let plans = policy.plan_team(&states, &mut rng).unwrap();
                assert!(plans.iter().all(|p| p.steps.len() == 20));
                black_box(plans)
            });
        });
    }
    group.finish();
}

criterion_group!(benches, solvers, hard, decision, team_decision);
criterion_main!(benches);
