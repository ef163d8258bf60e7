//! One Perseus decision in the offset frame on OTTO's isotropic-19 case, five steps into an
//! episode, with the whole solved set searched (`decision = "full"`) and with each
//! successor's plans searched among the alphas best at its cell's points (`decision =
//! "cell"`), and the first step of the best plan (`decision = "plan"`); the first and the
//! last again over the set closed under its plans' continuations (`continuations = true`).
//! The solve (one round of 200 simulated searches, 40 restricted stages: a smaller set than
//! the results' 150 stages of 1,000) runs before the timing. Results are in
//! `docs/performance.md`.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::{
    FirstMeasurement, PerseusBackup, PerseusDecision, PerseusFrame, PerseusParams,
};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{PlumeParams, TruncatedSensor};
use seek_policy::{Policy, SearchState};

fn perseus_decision(c: &mut Criterion) {
    let grid = Grid::new(19, 19).unwrap();
    let model = ObservationModel::new(
        grid,
        Arc::new(PlumeParams::isotropic(1.0, 1.0, 1.0).validate().unwrap()),
        Arc::new(TruncatedSensor::new(1.0, 3).unwrap()),
    )
    .unwrap();
    let motion = Motion::new(Connectivity::Four, false);
    let start = grid.center();
    let visits = VisitCounts::new(grid);
    let mut pi = Posterior::uniform_except(grid, &[start]).unwrap();
    pi.update(&model, start, 1).unwrap();
    let first = pi.clone();
    let at_start = SearchState::new(&model, motion, &first, start, &visits).unwrap();
    // OTTO's protocol's first steps, as the decision bench takes them.
    let mut robot = start;
    for (dx, dy, z) in [(1, 0, 0), (2, 0, 1), (2, 1, 0), (2, 2, 0), (3, 2, 1)] {
        robot = Cell::new(start.x + dx, start.y + dy);
        pi.observe_absence(robot, 1.0).unwrap();
        pi.update(&model, robot, z).unwrap();
    }
    let mut group = c.benchmark_group("perseus-decision/isotropic-19");
    for (name, decision, continuations) in [
        ("full", PerseusDecision::Full, false),
        ("cell", PerseusDecision::Cell, false),
        ("plan", PerseusDecision::Plan, false),
        ("full-continuations", PerseusDecision::Full, true),
        ("plan-continuations", PerseusDecision::Plan, true),
    ] {
        let policy = PerseusParams {
            episodes: 200,
            rounds: 1,
            stages: 40,
            first_measurement: FirstMeasurement::Positive,
            frame: PerseusFrame::Offset,
            backup: PerseusBackup::Cell,
            decision,
            continuations,
            ..PerseusParams::default()
        }
        .validate()
        .unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        // The solve, on the start's state (the one it is solved for).
        policy.plan(&at_start, &mut rng).unwrap();
        let state = SearchState::new(&model, motion, &pi, robot, &visits)
            .unwrap()
            .with_steps_taken(5)
            .with_measurements_taken(6);
        group.bench_with_input(BenchmarkId::from_parameter(name), &state, |b, state| {
            b.iter(|| black_box(policy.plan(black_box(state), &mut rng).unwrap()));
        });
    }
    group.finish();
}

criterion_group!(benches, perseus_decision);
criterion_main!(benches);
