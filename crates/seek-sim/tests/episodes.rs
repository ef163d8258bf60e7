//! Episodes with scripted policies whose metrics can be worked out by hand.

use std::sync::Arc;

use seek_bayes::ObservationModel;
use seek_core::{Cell, Connectivity, Grid, Motion};
use seek_field::{PlumeParams, PoissonSensor, TruncatedSensor};
use seek_policy::{Plan, PlanInfo, Policy, Result, SearchState};
use seek_sim::{
    EpisodeSeeds, InitialMeasurement, Placement, Scenario, SourcePlacement, TraceRecorder,
    positive_first_hit_distribution, run_episode, run_episode_observed,
};

/// Goes east along y = 0, `per_plan` steps per measurement.
#[derive(Debug)]
struct East {
    per_plan: usize,
}

impl Policy for East {
    fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> Result<Plan> {
        let mut at = s.robot;
        let steps = (0..self.per_plan)
            .map(|_| {
                at = Cell::new((at.x + 1).min(s.model.grid().width() - 1), at.y);
                at
            })
            .collect();
        Ok(Plan::new(steps))
    }
}

/// Never moves.
#[derive(Debug)]
struct Stay;

impl Policy for Stay {
    fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> Result<Plan> {
        Ok(Plan::new(vec![s.robot]))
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

/// Goes east one step per measurement, claiming proof of optimality on every other plan.
#[derive(Debug)]
struct HalfProven;

impl Policy for HalfProven {
    fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> Result<Plan> {
        let next = Cell::new(s.robot.x + 1, s.robot.y);
        Ok(Plan::new(vec![next]).with_info(PlanInfo {
            proven_optimal: Some(s.measurements_taken % 2 == 0),
            ..PlanInfo::default()
        }))
    }
}

fn four() -> Motion {
    Motion::new(Connectivity::Four, true)
}

#[test]
fn metrics_of_a_hand_made_episode() {
    // Source 7 cells east of the start; 3 steps per measurement: measurements at x = 0, 3, 6,
    // and the 7th step finds the source.
    let scenario = Scenario::new(model(10), four())
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_source(SourcePlacement::Cell(Cell::new(7, 0)))
        .validate()
        .unwrap();
    let seeds = EpisodeSeeds::derive(1, "s", "east", 0);
    let r = run_episode(&scenario, &East { per_plan: 3 }, seeds).unwrap();
    assert!(r.found);
    assert_eq!(r.trajectory_length, 7);
    assert_eq!(r.moves, 7);
    assert_eq!(r.measurements, 3);
    assert_eq!(r.search_time, 7.0 * 1.0 + 3.0 * 5.0);
    assert_eq!((r.start, r.source), (Cell::new(0, 0), Cell::new(7, 0)));
    let again = run_episode(&scenario, &East { per_plan: 3 }, seeds).unwrap();
    assert_eq!(
        (again.final_entropy, again.measurements),
        (r.final_entropy, r.measurements)
    );
}

#[test]
fn plans_without_proof_of_optimality_are_counted() {
    // Source 5 cells east: plans after measurements 1..=5, of which 1, 3, 5 are unproven.
    let scenario = Scenario::new(model(10), four())
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_source(SourcePlacement::Cell(Cell::new(5, 0)))
        .validate()
        .unwrap();
    let r = run_episode(&scenario, &HalfProven, EpisodeSeeds::derive(1, "s", "h", 0)).unwrap();
    assert!(r.found);
    assert_eq!(r.measurements, 5);
    assert_eq!(r.unproven_plans, 3);
    let plain = run_episode(
        &scenario,
        &East { per_plan: 1 },
        EpisodeSeeds::derive(1, "s", "e", 0),
    )
    .unwrap();
    assert_eq!(
        plain.unproven_plans, 0,
        "plans without a claim are not counted"
    );
}

#[test]
fn stays_count_as_steps_and_time_runs_out() {
    let scenario = Scenario::new(model(6), four())
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_source(SourcePlacement::Cell(Cell::new(5, 5)))
        .with_max_time(61.0)
        .validate()
        .unwrap();
    let r = run_episode(&scenario, &Stay, EpisodeSeeds::derive(1, "s", "stay", 0)).unwrap();
    // Each round: measure (5 s) then stay (1 s). After 10 rounds 60 s; the 11th measurement
    // reaches 65 s >= 61 s.
    assert!(!r.found);
    assert_eq!(r.measurements, 11);
    assert_eq!(r.trajectory_length, 10);
    assert_eq!(r.moves, 0);
    assert_eq!(r.search_time, 65.0);
}

#[test]
fn the_step_cap_ends_an_episode() {
    let scenario = Scenario::new(model(6), four())
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_source(SourcePlacement::Cell(Cell::new(5, 5)))
        .with_max_steps(4)
        .validate()
        .unwrap();
    let r = run_episode(
        &scenario,
        &East { per_plan: 3 },
        EpisodeSeeds::derive(1, "s", "e", 0),
    )
    .unwrap();
    assert!(!r.found);
    assert_eq!(r.trajectory_length, 4);
}

#[test]
fn partial_detection_can_miss_the_source() {
    let scenario = Scenario::new(model(4), four())
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_source(SourcePlacement::Cell(Cell::new(1, 0)))
        .with_detection(0.5)
        .validate()
        .unwrap();
    // East then stuck on the border at x = 3: found only on the first arrival at x = 1.
    let n = 2000;
    let found = (0..n)
        .filter(|&i| {
            run_episode(
                &scenario,
                &East { per_plan: 1 },
                EpisodeSeeds::derive(9, "s", "e", i),
            )
            .unwrap()
            .found
        })
        .count();
    // Binomial(2000, 0.5): sd 22; 5 sd tolerance.
    assert!((found as f64 - 1000.0).abs() < 112.0, "{found}");
}

#[test]
fn uniform_draws_respect_the_minimum_distance_and_share_the_world() {
    let scenario = Scenario::new(model(12), four())
        .with_min_start_distance(8.0)
        .validate()
        .unwrap();
    for i in 0..50 {
        let a = run_episode(&scenario, &Stay, EpisodeSeeds::derive(3, "s", "a", i));
        let b = run_episode(
            &scenario,
            &East { per_plan: 2 },
            EpisodeSeeds::derive(3, "s", "b", i),
        );
        let (a, b) = (a.unwrap(), b.unwrap());
        assert!(a.start.euclidean(a.source) >= 8.0);
        assert_eq!((a.start, a.source), (b.start, b.source));
    }
}

#[test]
fn invalid_scenarios_name_the_key() {
    let err = |b: seek_sim::ScenarioBuilder| b.validate().unwrap_err().to_string();
    let base = || Scenario::new(model(5), four());
    assert_eq!(
        err(base().with_start(Placement::Cell(Cell::new(5, 0)))),
        "scenario.start must be a cell of the 5 x 5 grid, got [5, 0]"
    );
    assert_eq!(
        err(base().with_detection(2.0)),
        "scenario.detection must be in (0, 1], got 2"
    );
    assert_eq!(
        err(base().with_max_time(-1.0)),
        "scenario.max_time must be > 0, got -1"
    );
    assert!(err(base().with_min_start_distance(100.0)).starts_with("scenario.min_start_distance"));
    let same = base()
        .with_start(Placement::Cell(Cell::new(1, 1)))
        .with_source(SourcePlacement::Cell(Cell::new(1, 1)));
    assert_eq!(
        err(same),
        "scenario.source must differ from scenario.start, got [1, 1]"
    );
}

fn isotropic(n: usize, lambda: f64, r_dt: f64, k: u32) -> Arc<ObservationModel> {
    Arc::new(
        ObservationModel::new(
            Grid::new(n, n).unwrap(),
            Arc::new(
                PlumeParams::isotropic(lambda, r_dt, 1.0)
                    .validate()
                    .unwrap(),
            ),
            Arc::new(TruncatedSensor::new(1.0, k).unwrap()),
        )
        .unwrap(),
    )
}

/// OTTO's own initial-hit probabilities for its isotropic cases, as computed by its
/// `_initial_hit` (an independent implementation; six digits as OTTO prints them).
#[test]
fn positive_first_hit_matches_otto() {
    let p19 = positive_first_hit_distribution(&isotropic(19, 1.0, 1.0, 3)).unwrap();
    for (got, otto) in p19.iter().zip([0.0, 0.849_187, 0.150_813]) {
        assert!((got - otto).abs() < 2e-6, "{p19:?}");
    }
    let p53 = positive_first_hit_distribution(&isotropic(53, 3.0, 2.0, 4)).unwrap();
    for (got, otto) in p53.iter().zip([0.0, 0.830_998, 0.128_918, 0.040_084]) {
        assert!((got - otto).abs() < 2e-6, "{p53:?}");
    }
}

#[test]
fn isotropic_protocol_draws_the_source_from_the_belief() {
    let scenario = Scenario::new(
        isotropic(19, 1.0, 1.0, 3),
        Motion::new(Connectivity::Four, false),
    )
    .with_start(Placement::Center)
    .with_source(SourcePlacement::Posterior)
    .with_initial_measurement(InitialMeasurement::Positive)
    .with_max_steps(5)
    .validate()
    .unwrap();
    let mut near = 0;
    for i in 0..400 {
        let mut rec = TraceRecorder::new(0);
        let r = run_episode_observed(
            &scenario,
            &East { per_plan: 1 },
            EpisodeSeeds::derive(5, "iso", "e", i),
            &mut rec,
        )
        .unwrap();
        assert_eq!(r.start, Cell::new(9, 9));
        assert_ne!(r.source, r.start);
        // The first measurement is a hit.
        let first = rec.trace.events.iter().find_map(|e| match e {
            seek_sim::TraceEvent::Measurement { z, .. } => Some(*z),
            _ => None,
        });
        assert!(first.unwrap() >= 1);
        near += usize::from(r.source.euclidean(r.start) <= 3.0);
    }
    // A hit makes nearby sources far more likely than under the uniform prior (29 of 360
    // cells within distance 3, 8%).
    assert!(near > 120, "{near} of 400 within distance 3");
}

/// Refuses to plan once less than `min_budget` seconds are left.
#[derive(Debug)]
struct Frugal {
    min_budget: f64,
}

impl Policy for Frugal {
    fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> Result<Plan> {
        let budget = s.budget_left.unwrap_or(f64::INFINITY);
        if budget < self.min_budget {
            return Err(seek_policy::Error::Infeasible {
                needed: self.min_budget,
                budget,
            });
        }
        Ok(Plan::new(vec![s.robot]))
    }
}

#[test]
fn an_infeasible_plan_ends_the_episode_as_out_of_time() {
    let scenario = Scenario::new(model(6), four())
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_source(SourcePlacement::Cell(Cell::new(5, 5)))
        .with_max_time(100.0)
        .validate()
        .unwrap();
    let r = run_episode(
        &scenario,
        &Frugal { min_budget: 50.0 },
        EpisodeSeeds::derive(1, "s", "f", 0),
    )
    .unwrap();
    // Rounds of 6 s; after the 9th measurement 53 s have passed, 47 s are left: refused.
    assert!(!r.found);
    assert_eq!((r.measurements, r.trajectory_length), (9, 8));
}

/// Steps toward the posterior's most probable cell, drawing a coin from the policy stream to
/// break its own ties, so that a stepped episode must pass the same stream to match.
#[derive(Debug)]
struct ToMapWithCoin;

impl Policy for ToMapWithCoin {
    fn plan(&self, s: &SearchState<'_>, rng: &mut dyn rand::Rng) -> Result<Plan> {
        let goal = s.posterior.map_cell();
        let coin = rand::RngExt::random::<bool>(rng);
        let mut best: Vec<Cell> = s.successors().collect();
        best.sort_by_key(|c| c.manhattan(goal));
        let d = best[0].manhattan(goal);
        best.retain(|c| c.manhattan(goal) == d);
        let pick = if coin { best[best.len() - 1] } else { best[0] };
        Ok(Plan::new(vec![pick, pick]))
    }
}

#[test]
fn stepping_an_episode_by_hand_gives_run_episodes_result() {
    let scenario = Scenario::new(model(21), four())
        .with_start(Placement::Uniform)
        .with_source(SourcePlacement::Uniform)
        .with_min_start_distance(6.0)
        .with_max_time(400.0)
        .validate()
        .unwrap();
    let mut found = 0;
    for i in 0..20 {
        let seeds = EpisodeSeeds::derive(11, "stepped", "to-map", i);
        let whole = run_episode(&scenario, &ToMapWithCoin, seeds).unwrap();
        let mut episode = seek_sim::Episode::start(&scenario, seeds).unwrap();
        let mut decisions = 0;
        while !episode.is_done() {
            assert_eq!(episode.state().robot, episode.robot());
            episode.step(&ToMapWithCoin, &mut ()).unwrap();
            decisions += 1;
        }
        let stepped = episode.result();
        let same = |r: &seek_sim::EpisodeResult| {
            (
                r.trajectory_length,
                r.moves,
                r.measurements,
                r.search_time.to_bits(),
                r.found,
                r.final_entropy.to_bits(),
                r.start,
                r.source,
            )
        };
        assert_eq!(same(&stepped), same(&whole), "episode {i}");
        assert_eq!(stepped.measurements, decisions + usize::from(!stepped.found));
        found += usize::from(stepped.found);
        // Stepping a finished episode changes nothing; executing a plan there is refused.
        episode.step(&ToMapWithCoin, &mut ()).unwrap();
        assert_eq!(same(&episode.result()), same(&whole));
        let e = episode
            .execute(&Plan::new(vec![episode.robot()]), &mut ())
            .unwrap_err();
        assert!(e.to_string().contains("episode is over"), "{e}");
    }
    // Both endings are exercised: found, and out of time.
    assert!((1..20).contains(&found), "found {found} of 20");
}

#[test]
fn a_plan_off_the_grid_is_refused_before_any_step() {
    let scenario = Scenario::new(model(6), four())
        .with_start(Placement::Cell(Cell::new(0, 0)))
        .with_source(SourcePlacement::Cell(Cell::new(5, 5)))
        .validate()
        .unwrap();
    let mut episode =
        seek_sim::Episode::start(&scenario, EpisodeSeeds::derive(1, "s", "p", 0)).unwrap();
    let before = episode.visits().clone();
    // (1, 0) is a move, (1, 6) is off the 6 x 6 grid even though (1, 5) -> (1, 6) is one step.
    let steps: Vec<Cell> = (0..=6).map(|y| Cell::new(1, y)).collect();
    let e = episode
        .execute(&Plan::new([vec![Cell::new(1, 0)], steps[1..].to_vec()].concat()), &mut ())
        .unwrap_err();
    assert!(e.to_string().contains("(1, 6) is outside the 6 x 6 grid"), "{e}");
    assert_eq!(episode.visits(), &before, "no visit was counted");
    assert_eq!((episode.robot(), episode.result().trajectory_length), (Cell::new(0, 0), 0));
    // A jump is refused too, naming the step.
    let e = episode
        .execute(&Plan::new(vec![Cell::new(2, 0)]), &mut ())
        .unwrap_err();
    assert!(e.to_string().contains("step 0: (0, 0) -> (2, 0) is not a move"), "{e}");
}

#[test]
fn a_positive_first_measurement_that_cannot_happen_is_an_error() {
    // An exponential field of length 0.01: at distance 20 the rate underflows to exactly 0,
    // so no hit is possible at the start and "positive" cannot be honoured.
    let model = Arc::new(
        ObservationModel::new(
            Grid::new(25, 3).unwrap(),
            Arc::new(
                seek_field::ExponentialParams {
                    release_rate: 1.0,
                    length: 0.01,
                }
                .validate()
                .unwrap(),
            ),
            Arc::new(PoissonSensor::new(5.0).unwrap()),
        )
        .unwrap(),
    );
    assert_eq!(model.rate(Cell::new(21, 1), Cell::new(1, 1)), 0.0);
    let scenario = Scenario::new(model, four())
        .with_start(Placement::Cell(Cell::new(1, 1)))
        .with_source(SourcePlacement::Cell(Cell::new(21, 1)))
        .with_initial_measurement(InitialMeasurement::Positive)
        .validate()
        .unwrap();
    let e = run_episode(&scenario, &Stay, EpisodeSeeds::derive(1, "s", "p", 0)).unwrap_err();
    assert!(
        e.to_string()
            .contains("initial_measurement = \"positive\": no hit is possible at the start"),
        "{e}"
    );
    // One cell away a hit is possible, and the same scenario runs.
    let near = Scenario::new(scenario.model().clone(), four())
        .with_start(Placement::Cell(Cell::new(20, 1)))
        .with_source(SourcePlacement::Cell(Cell::new(21, 1)))
        .with_initial_measurement(InitialMeasurement::Positive)
        .validate()
        .unwrap();
    assert!(run_episode(&near, &Stay, EpisodeSeeds::derive(1, "s", "p", 0)).is_ok());
}
