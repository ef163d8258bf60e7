//! Several sources (SPEC section 15): an episode ends when every source is found, each found
//! source is known to the belief from then on, the measurements see every source's rate, the
//! draws are seeded, and uniform placements keep the sources apart from the start.

use std::sync::Arc;

use seek_bayes::{ObservationModel, Posterior, SetEstimator};
use seek_core::{Cell, Connectivity, Grid, Motion};
use seek_field::{PlumeParams, PoissonSensor};
use seek_policy::{Plan, Policy, Result, SearchState};
use seek_sim::{
    EpisodeSeeds, Observer, Placement, Scenario, SourcePlacement, Sources, TraceRecorder,
    run_episode, run_episode_observed,
};

/// Steps to the successor of largest probability (the first on ties).
#[derive(Debug)]
struct Greedy;

impl Policy for Greedy {
    fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> Result<Plan> {
        let mut best = s.successors().next().unwrap_or(s.robot);
        for c in s.successors() {
            if s.posterior.prob(c) > s.posterior.prob(best) {
                best = c;
            }
        }
        Ok(Plan::new(vec![best]))
    }
}

/// Walks a fixed list of cells, one a window.
#[derive(Debug)]
struct Route(Vec<Cell>);

impl Policy for Route {
    fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> Result<Plan> {
        let i = self
            .0
            .iter()
            .position(|&c| c == s.robot)
            .map_or(0, |i| i + 1);
        Ok(Plan::new(vec![self.0[i.min(self.0.len() - 1)]]))
    }
}

fn model(n: usize) -> Arc<ObservationModel> {
    Arc::new(
        ObservationModel::new(
            Grid::new(n, n).unwrap(),
            Arc::new(PlumeParams::default().validate().unwrap()),
            Arc::new(PoissonSensor::new(5.0).unwrap()),
        )
        .unwrap(),
    )
}

fn scenario(n: usize, cells: Option<Vec<Cell>>, count: usize, estimator: SetEstimator) -> Scenario {
    Scenario::new(model(n), Motion::new(Connectivity::Four, true))
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_source(SourcePlacement::Uniform)
        .with_max_time(5_000.0)
        .with_sources(Sources {
            count,
            cells,
            estimator,
        })
        .validate()
        .unwrap()
}

/// What the belief said at each step: the marginal at the cells the route visits.
#[derive(Default)]
struct Marginals(Vec<(Cell, bool, f64)>, Vec<Posterior>);

impl Observer for Marginals {
    fn on_step(&mut self, _: f64, cell: Cell, found: bool) {
        self.0.push((cell, found, f64::NAN));
    }
    fn on_measurement(&mut self, _: f64, _: Cell, _: u32, posterior: &Posterior) {
        self.1.push(posterior.clone());
    }
}

#[test]
fn a_walk_over_both_sources_finds_both_and_the_belief_knows_the_first() {
    let sources = vec![Cell::new(2, 0), Cell::new(4, 0)];
    let s = scenario(7, Some(sources.clone()), 2, SetEstimator::Exact);
    let route = Route((1..7).map(|x| Cell::new(x, 0)).collect());
    let mut seen = Marginals::default();
    let r = run_episode_observed(
        &s,
        &route,
        EpisodeSeeds::derive(1, "s", "route", 0),
        &mut seen,
    )
    .unwrap();
    // Four steps and a measurement after each but the last, which finds the second source.
    assert!(r.found);
    assert_eq!((r.trajectory_length, r.measurements), (4, 4));
    assert_eq!(r.search_time, 4.0 + 4.0 * 5.0);
    assert_eq!(
        (r.sources_found, r.sources.as_deref()),
        (Some(2), Some(&sources[..]))
    );
    assert_eq!(r.final_entropy, 0.0);
    let found: Vec<Cell> = seen.0.iter().filter(|e| e.1).map(|e| e.0).collect();
    assert_eq!(found, sources);
    // After the first find the marginal is the other source's alone: zero at the found cell
    // and at every cell searched.
    let after = &seen.1[2];
    for x in 0..=2 {
        assert_eq!(after.prob(Cell::new(x, 0)), 0.0, "x = {x}");
    }
    assert!(after.prob(Cell::new(4, 0)) > 0.0);
}

#[test]
fn one_source_left_unfound_is_not_found() {
    let sources = vec![Cell::new(2, 0), Cell::new(6, 6)];
    let s = Scenario::new(model(7), Motion::new(Connectivity::Four, true))
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_source(SourcePlacement::Uniform)
        .with_max_time(60.0)
        .with_sources(Sources {
            count: 2,
            cells: Some(sources),
            estimator: SetEstimator::Exact,
        })
        .validate()
        .unwrap();
    let route = Route(vec![Cell::new(1, 0), Cell::new(2, 0), Cell::new(2, 0)]);
    let r = run_episode(&s, &route, EpisodeSeeds::derive(1, "s", "route", 0)).unwrap();
    assert!(!r.found);
    assert_eq!(r.sources_found, Some(1));
    assert!(r.search_time >= 60.0);
}

#[test]
fn seeded_and_placed_apart() {
    for (estimator, n) in [(SetEstimator::Exact, 8), (SetEstimator::Particles(200), 11)] {
        let s = Scenario::new(model(n), Motion::new(Connectivity::Four, true))
            .with_start(Placement::Uniform)
            .with_source(SourcePlacement::Uniform)
            .with_min_start_distance(3.0)
            .with_max_time(1_500.0)
            .with_sources(Sources {
                count: 3,
                cells: None,
                estimator,
            })
            .validate()
            .unwrap();
        for episode in 0..4 {
            let seeds = EpisodeSeeds::derive(7, "three", "greedy", episode);
            let mut trace = TraceRecorder::new(0);
            let a = run_episode_observed(&s, &Greedy, seeds, &mut trace).unwrap();
            let b = run_episode(&s, &Greedy, seeds).unwrap();
            assert_eq!(
                (a.search_time, a.sources_found),
                (b.search_time, b.sources_found)
            );
            let cells = a.sources.unwrap();
            assert_eq!(trace.trace.sources, cells);
            assert_eq!(cells.len(), 3);
            for (i, &c) in cells.iter().enumerate() {
                assert!(c.euclidean(a.start) >= 3.0 && !cells[..i].contains(&c));
            }
        }
    }
}

#[test]
fn several_sources_refuse_a_team() {
    let e = Scenario::new(model(7), Motion::new(Connectivity::Four, true))
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_sources(Sources {
            count: 2,
            cells: None,
            estimator: SetEstimator::Exact,
        })
        .with_team(seek_sim::Team {
            starts: vec![Placement::Cell(Cell::new(0, 0)); 2],
            mode: seek_sim::TeamMode::Shared,
        })
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("robots"), "{e}");
}
