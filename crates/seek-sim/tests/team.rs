//! Teams of robots (SPEC section 14): a team of one is one robot, an independent team is
//! its robots' one-robot searches, a shared round's metrics add up, a round's belief does not
//! depend on the robots' order, and a puff world measures a round like cell by cell.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion};
use seek_field::{PlumeParams, PoissonSensor};
use seek_policy::{Plan, Policy, Result, SearchState};
use seek_sim::{
    EpisodeResult, EpisodeSeeds, Placement, PuffParams, Scenario, SourcePlacement, Team, TeamMode,
    TraceRecorder, World, run_episode, run_episode_observed, stream_seed,
};

/// Steps to the successor of largest posterior (stays on ties, the first successor).
#[derive(Debug)]
struct Greedy;

impl Policy for Greedy {
    fn plan(&self, s: &SearchState<'_>, _: &mut dyn rand::Rng) -> Result<Plan> {
        let mut best = s.robot;
        for c in s.successors() {
            if s.posterior.prob(c) > s.posterior.prob(best) {
                best = c;
            }
        }
        Ok(Plan::new(vec![best]))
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

fn four() -> Motion {
    Motion::new(Connectivity::Four, true)
}

fn without_wall(mut r: EpisodeResult) -> EpisodeResult {
    r.wall_us = 0;
    r
}

fn team(starts: Vec<Placement>, mode: TeamMode) -> Team {
    Team { starts, mode }
}

#[test]
fn a_team_of_one_searches_as_one_robot() {
    for (i, start) in [
        Placement::Cell(Cell::new(3, 17)),
        Placement::Uniform,
        Placement::Center,
    ]
    .into_iter()
    .enumerate()
    {
        let base = Scenario::new(model(21), four())
            .with_source(SourcePlacement::Cell(Cell::new(15, 4)))
            .with_max_time(600.0);
        let one = base.clone().with_start(start).validate().unwrap();
        for mode in [TeamMode::Shared, TeamMode::Independent] {
            let as_team = base
                .clone()
                .with_team(team(vec![start], mode))
                .validate()
                .unwrap();
            for e in 0..8 {
                let seeds = EpisodeSeeds::derive(5, "team", "greedy", e);
                let a = without_wall(run_episode(&one, &Greedy, seeds).unwrap());
                let mut b = without_wall(run_episode(&as_team, &Greedy, seeds).unwrap());
                assert_eq!(b.robots, Some(1));
                assert_eq!(b.rounds, Some(a.measurements), "placement {i}, {mode:?}");
                b.robots = None;
                b.rounds = None;
                assert_eq!(a, b, "placement {i}, {mode:?}, episode {e}");
            }
        }
    }
}

#[test]
fn an_independent_team_ends_when_its_first_robot_finds_the_source() {
    let starts = [Cell::new(2, 2), Cell::new(18, 2), Cell::new(10, 18)];
    let source = Cell::new(12, 9);
    let base = Scenario::new(model(21), four())
        .with_source(SourcePlacement::Cell(source))
        .with_max_time(2000.0);
    let t = team(
        starts.iter().map(|&c| Placement::Cell(c)).collect(),
        TeamMode::Independent,
    );
    let scenario = base.clone().with_team(t).validate().unwrap();
    let mut found = 0;
    for e in 0..10 {
        let seeds = EpisodeSeeds::derive(9, "team", "greedy", e);
        let team_result = run_episode(&scenario, &Greedy, seeds).unwrap();
        // Each robot alone, with the streams the team gives it.
        let alone: Vec<EpisodeResult> = starts
            .iter()
            .enumerate()
            .map(|(r, &s)| {
                let seeds = if r == 0 {
                    seeds
                } else {
                    EpisodeSeeds {
                        world: seeds.world,
                        run: stream_seed(seeds.run, &["robot"], r as u64),
                    }
                };
                let one = base
                    .clone()
                    .with_start(Placement::Cell(s))
                    .validate()
                    .unwrap();
                run_episode(&one, &Greedy, seeds).unwrap()
            })
            .collect();
        let first = alone
            .iter()
            .filter(|r| r.found)
            .map(|r| r.search_time)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(team_result.found, first.is_finite(), "episode {e}");
        if team_result.found {
            found += 1;
            assert_eq!(team_result.search_time, first, "episode {e}");
            let most: usize = alone.iter().map(|r| r.measurements).sum();
            assert!(team_result.measurements <= most);
            assert!(team_result.measurements >= alone.len());
        }
    }
    assert!(found >= 5, "only {found} of 10 teams found the source");
}

#[test]
fn a_shared_round_adds_up() {
    let starts = vec![Placement::Cell(Cell::new(10, 10)); 4];
    let scenario = Scenario::new(model(21), four())
        .with_source(SourcePlacement::Cell(Cell::new(3, 15)))
        .with_team(team(starts, TeamMode::Shared))
        .with_max_time(1000.0)
        .validate()
        .unwrap();
    for e in 0..10 {
        let mut recorder = TraceRecorder::new(0);
        let seeds = EpisodeSeeds::derive(3, "team", "greedy", e);
        let r = run_episode_observed(&scenario, &Greedy, seeds, &mut recorder).unwrap();
        let rounds = r.rounds.unwrap();
        assert_eq!(r.robots, Some(4));
        // Greedy plans one step a round: each round is one clock step and one dt.
        let clock_steps = (r.search_time - 5.0 * rounds as f64).round() as usize;
        assert!(
            clock_steps == rounds || clock_steps + 1 == rounds,
            "episode {e}"
        );
        if r.found {
            assert_eq!(r.measurements, 4 * rounds);
            // The finding step may end the clock step before every robot reported it.
            assert!(
                r.trajectory_length <= 4 * clock_steps
                    && r.trajectory_length + 3 >= 4 * clock_steps
            );
        }
        let paths = recorder.trace.robot_paths();
        assert_eq!(paths.len(), 4);
        let measured = recorder.trace.robot_measurement_cells();
        assert!(measured.iter().all(|m| m.len() == rounds));
        // Robots that share a cell and a belief still spread out.
        let ends: std::collections::BTreeSet<Cell> =
            paths.iter().map(|p| *p.last().unwrap()).collect();
        assert!(
            ends.len() > 1 || rounds < 3,
            "episode {e}: all four in one cell"
        );
    }
}

#[test]
fn a_rounds_belief_is_the_same_in_any_robot_order() {
    let m = model(31);
    let grid = m.grid();
    let source = Cell::new(7, 22);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for trial in 0..50 {
        let cells: Vec<Cell> = (0..4)
            .map(|k| grid.cell((trial * 97 + k * 331) % grid.len()))
            .collect();
        let zs: Vec<u32> = cells
            .iter()
            .map(|&c| m.sensor().sample(m.rate(source, c), &mut rng))
            .collect();
        let mut forward = Posterior::uniform(grid);
        for (&c, &z) in cells.iter().zip(&zs) {
            forward.update(&m, c, z).unwrap();
        }
        let mut backward = Posterior::uniform(grid);
        for (&c, &z) in cells.iter().zip(&zs).rev() {
            backward.update(&m, c, z).unwrap();
        }
        for c in grid.cells() {
            let (a, b) = (forward.prob(c), backward.prob(c));
            assert!(
                (a - b).abs() <= 1e-12 * a.max(b) + 1e-300,
                "trial {trial}: {a} vs {b}"
            );
        }
    }
}

#[test]
fn a_puff_world_measures_a_round_as_cell_by_cell() {
    let world = PuffParams {
        wind: [1.0, 0.3],
        meander: 0.3,
        ..PuffParams::default()
    }
    .validate()
    .unwrap();
    let cells = [
        Cell::new(20, 20),
        Cell::new(21, 20),
        Cell::new(26, 22),
        Cell::new(20, 20),
    ];
    let mut noise = ChaCha8Rng::seed_from_u64(0);
    let mut any = 0;
    for seed in 0..20 {
        let run = world.begin(Cell::new(15, 20), ChaCha8Rng::seed_from_u64(seed));
        let mut together = run.clone_run();
        let mut separate: Vec<_> = cells.iter().map(|_| run.clone_run()).collect();
        for window in 0..6 {
            let from = 7.0 * window as f64;
            let all = together.measure_all(&cells, from, 5.0, &mut noise);
            for (k, (&c, w)) in cells.iter().zip(&mut separate).enumerate() {
                let one = w.measure(c, from, 5.0, &mut noise);
                assert_eq!(all[k], one, "seed {seed}, window {window}, cell {k}");
                any += one;
            }
        }
    }
    assert!(
        any > 0,
        "no puff ever reached the cells: the comparison says nothing"
    );
}

#[test]
fn bad_teams_are_refused_naming_the_key() {
    let base = Scenario::new(model(21), four()).with_source(SourcePlacement::Cell(Cell::new(3, 3)));
    let err = |t: Team| {
        base.clone()
            .with_team(t)
            .validate()
            .unwrap_err()
            .to_string()
    };
    assert!(err(team(vec![], TeamMode::Shared)).contains("robots"));
    let off = err(team(
        vec![
            Placement::Cell(Cell::new(1, 1)),
            Placement::Cell(Cell::new(40, 1)),
        ],
        TeamMode::Shared,
    ));
    assert!(off.contains("start") && off.contains("[40, 1]"), "{off}");
    let on_source = err(team(
        vec![
            Placement::Cell(Cell::new(1, 1)),
            Placement::Cell(Cell::new(3, 3)),
        ],
        TeamMode::Independent,
    ));
    assert!(
        on_source.contains("source") && on_source.contains("robot 1"),
        "{on_source}"
    );
    let posterior = Scenario::new(model(21), four())
        .with_source(SourcePlacement::Posterior)
        .with_team(team(vec![Placement::Center; 2], TeamMode::Shared))
        .validate()
        .unwrap_err()
        .to_string();
    assert!(posterior.contains("posterior"), "{posterior}");
}
