//! One decision of the tree search at each depth, beside space-aware infotaxis, on OTTO's
//! isotropic-19 and isotropic-53 beliefs a few steps into an episode (the beliefs of the
//! `decision` bench): the decision cost the issue bounds (at most 20 ms at isotropic-53).
//! Results are in `docs/performance.md`.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::{SpaceAwareInfotaxis, TreeSearchParams};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{PlumeParams, TruncatedSensor};
use seek_policy::{Costs, Policy, SearchState};

/// OTTO's protocol: uniform but the centre, a first hit there, then a few steps east and
/// north with their measurements (each visited cell searched first).
fn isotropic(n: usize, lambda: f64, r_dt: f64, k: u32) -> (ObservationModel, Posterior, Cell) {
    let grid = Grid::new(n, n).unwrap();
    let field = PlumeParams::isotropic(lambda, r_dt, 1.0)
        .validate()
        .unwrap();
    let sensor = TruncatedSensor::new(1.0, k).unwrap();
    let model = ObservationModel::new(grid, Arc::new(field), Arc::new(sensor)).unwrap();
    let c = grid.center();
    let mut pi = Posterior::uniform_except(grid, &[c]).unwrap();
    pi.update(&model, c, 1).unwrap();
    let mut robot = c;
    for (dx, dy, z) in [(1, 0, 0), (2, 0, 1), (2, 1, 0), (2, 2, 0), (3, 2, 1)] {
        robot = Cell::new(c.x + dx, c.y + dy);
        pi.observe_absence(robot, 1.0).unwrap();
        pi.update(&model, robot, z).unwrap();
    }
    (model, pi, robot)
}

fn policies() -> Vec<(String, Box<dyn Policy>)> {
    let mut out: Vec<(String, Box<dyn Policy>)> = vec![(
        "space-aware-infotaxis".into(),
        Box::new(SpaceAwareInfotaxis::default()),
    )];
    for depth in 1..=3 {
        let p = TreeSearchParams {
            depth,
            ..TreeSearchParams::default()
        };
        out.push((
            format!("tree-search-{depth}"),
            Box::new(p.validate().unwrap()),
        ));
    }
    out
}

fn decision(c: &mut Criterion) {
    let cases = [
        ("isotropic-19", isotropic(19, 1.0, 1.0, 3)),
        ("isotropic-53", isotropic(53, 3.0, 2.0, 4)),
    ];
    for (name, policy) in policies() {
        let mut group = c.benchmark_group(format!("tree-search/{name}"));
        for (case, (model, posterior, robot)) in &cases {
            let visits = VisitCounts::new(model.grid());
            let state = SearchState {
                model,
                motion: Motion::new(Connectivity::Four, false),
                posterior,
                robot: *robot,
                visits: &visits,
                detection: 1.0,
                costs: Costs {
                    move_time: 1.0,
                    measurement_time: 1.0,
                },
                budget_left: None,
                steps_taken: 5,
                measurements_taken: 6,
                source_terms: None,
            };
            let mut rng = Pcg64Mcg::seed_from_u64(1);
            policy.plan(&state, &mut rng).unwrap();
            group.bench_with_input(BenchmarkId::from_parameter(case), case, |b, _| {
                b.iter(|| black_box(policy.plan(black_box(&state), &mut rng).unwrap()));
            });
        }
        group.finish();
    }
}

criterion_group!(benches, decision);
criterion_main!(benches);
