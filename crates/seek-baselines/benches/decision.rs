//! One decision of each baseline on the posteriors of three cases: OTTO's isotropic-19
//! (19 x 19, K = 3) and isotropic-53 (53 x 53, K = 4) a few steps into an episode, and the
//! Table I scenario (101 x 101, Poisson counts over dt = 5 s, staying allowed) after a few
//! measurements. Results and the ratio to OTTO are in `docs/performance.md`.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::{
    Entrotaxis, ExpectedRate, Infotaxis, RandomWalk, SpaceAwareInfotaxis, Thompson,
};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{PlumeParams, PoissonSensor, TruncatedSensor};
use seek_policy::{Costs, Policy, SearchState};

/// A benchmark case: model, belief, robot cell and motion.
struct Case {
    name: &'static str,
    model: ObservationModel,
    posterior: Posterior,
    robot: Cell,
    motion: Motion,
}

/// OTTO's protocol: uniform but the centre, a first hit there, then a few steps east and
/// north with their measurements (each visited cell searched first).
fn isotropic(name: &'static str, n: usize, lambda: f64, r_dt: f64, k: u32) -> Case {
    let grid = Grid::new(n, n).unwrap();
    let model = ObservationModel::new(
        grid,
        Arc::new(
            PlumeParams::isotropic(lambda, r_dt, 1.0)
                .validate()
                .unwrap(),
        ),
        Arc::new(TruncatedSensor::new(1.0, k).unwrap()),
    )
    .unwrap();
    let c = grid.center();
    let mut pi = Posterior::uniform_except(grid, &[c]).unwrap();
    pi.update(&model, c, 1).unwrap();
    let path = [(1, 0, 0), (2, 0, 1), (2, 1, 0), (2, 2, 0), (3, 2, 1)];
    let mut robot = c;
    for (dx, dy, z) in path {
        robot = Cell::new(c.x + dx, c.y + dy);
        pi.observe_absence(robot, 1.0).unwrap();
        pi.update(&model, robot, z).unwrap();
    }
    Case {
        name,
        model,
        posterior: pi,
        robot,
        motion: Motion::new(Connectivity::Four, false),
    }
}

/// SPEC section 8's no-wind scenario: the paper's plume, Poisson counts over 5 s, a few
/// measurements along the first steps from the start (85, 15).
fn table1() -> Case {
    let grid = Grid::new(101, 101).unwrap();
    let model = ObservationModel::new(
        grid,
        Arc::new(PlumeParams::default().validate().unwrap()),
        Arc::new(PoissonSensor::new(5.0).unwrap()),
    )
    .unwrap();
    let mut pi = Posterior::uniform(grid);
    let mut robot = Cell::new(85, 15);
    for (k, z) in [0, 1, 0, 2, 0].into_iter().enumerate() {
        robot = Cell::new(85 - k, 15 + k / 2);
        pi.observe_absence(robot, 1.0).unwrap();
        pi.update(&model, robot, z).unwrap();
    }
    Case {
        name: "table1-101",
        model,
        posterior: pi,
        robot,
        motion: Motion::new(Connectivity::Four, true),
    }
}

fn policies() -> Vec<(&'static str, Box<dyn Policy>)> {
    vec![
        ("expected-rate", Box::new(ExpectedRate::default())),
        ("infotaxis", Box::new(Infotaxis::default())),
        ("entrotaxis", Box::new(Entrotaxis::default())),
        (
            "space-aware-infotaxis",
            Box::new(SpaceAwareInfotaxis::default()),
        ),
        ("thompson", Box::new(Thompson)),
        ("random-walk", Box::new(RandomWalk)),
    ]
}

fn decision(c: &mut Criterion) {
    let cases = [
        isotropic("isotropic-19", 19, 1.0, 1.0, 3),
        isotropic("isotropic-53", 53, 3.0, 2.0, 4),
        table1(),
    ];
    for (name, policy) in policies() {
        let mut group = c.benchmark_group(format!("decision/{name}"));
        for case in &cases {
            let visits = VisitCounts::new(case.model.grid());
            let state = SearchState::new(
                &case.model,
                case.motion,
                &case.posterior,
                case.robot,
                &visits,
            )
            .expect("the case's pieces share one grid")
            .with_costs(Costs {
                move_time: 1.0,
                measurement_time: case.model.sensor().dt(),
            })
            .with_steps_taken(5)
            .with_measurements_taken(6);
            // Build the likelihood tables the decision reads (cached by the model, as in an
            // episode after its first step).
            let mut rng = Pcg64Mcg::seed_from_u64(1);
            policy.plan(&state, &mut rng).unwrap();
            let _ = case.posterior.expected_rate_map(&case.model);
            group.bench_with_input(BenchmarkId::from_parameter(case.name), case, |b, _| {
                b.iter(|| black_box(policy.plan(black_box(&state), &mut rng).unwrap()));
            });
        }
        group.finish();
    }
}

criterion_group!(benches, decision);
criterion_main!(benches);
