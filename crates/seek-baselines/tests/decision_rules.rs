//! Each baseline's decision rule on hand-checkable posteriors: a belief certain of a
//! neighbour is entered by every deterministic policy, symmetric beliefs are broken by the
//! documented tie rule, the chosen move is the argmin of the brute-force objective, and the
//! randomised baselines use only the injected generator.

mod common;

use common::{
    SENSORS, SensorKind, brute_force, eight, exponential, four, isotropic, measured_posterior,
    model, state, windy_plume,
};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::{
    Entrotaxis, EntrotaxisParams, ExpectedRate, ExpectedRateParams, Infotaxis, InfotaxisParams,
    RandomWalk, SpaceAwareInfotaxis, SpaceAwareInfotaxisParams, Thompson,
};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Motion, VisitCounts};
use seek_policy::Policy;

fn deterministic() -> Vec<(&'static str, Box<dyn Policy>)> {
    vec![
        ("expected-rate", Box::new(ExpectedRate::default())),
        ("infotaxis", Box::new(Infotaxis::default())),
        ("entrotaxis", Box::new(Entrotaxis::default())),
        (
            "space-aware-infotaxis",
            Box::new(SpaceAwareInfotaxis::default()),
        ),
    ]
}

fn plan(
    policy: &dyn Policy,
    model: &ObservationModel,
    pi: &Posterior,
    robot: Cell,
    motion: Motion,
    detection: f64,
) -> Cell {
    let visits = VisitCounts::new(model.grid());
    let s = state(model, pi, &visits, robot, motion, detection);
    let mut rng = Pcg64Mcg::seed_from_u64(1);
    let plan = policy.plan(&s, &mut rng).unwrap();
    plan.check(model.grid(), motion, robot).unwrap();
    assert_eq!(plan.steps.len(), 1, "baselines measure after every step");
    plan.steps[0]
}

#[test]
fn a_belief_one_cell_away_is_entered_by_every_policy() {
    for kind in SENSORS {
        let m = model(7, 6, windy_plume(), kind);
        let robot = Cell::new(3, 2);
        for motion in [four(false), four(true), eight(false), eight(true)] {
            for (_, target) in motion.successors(m.grid(), robot) {
                if target == robot {
                    continue;
                }
                let pi = Posterior::point_mass(m.grid(), target).unwrap();
                let mut policies = deterministic();
                policies.push(("thompson", Box::new(Thompson)));
                for (name, policy) in &policies {
                    // Entrotaxis scores only the measurement: it enters a neighbour certain to
                    // hold the source because the tie rule takes a certain find outright,
                    // which needs detection 1.
                    let detections: &[f64] = if *name == "entrotaxis" {
                        &[1.0]
                    } else {
                        &[1.0, 0.6]
                    };
                    for &detection in detections {
                        let got = plan(policy.as_ref(), &m, &pi, robot, motion, detection);
                        assert_eq!(
                            got, target,
                            "{name}, {kind:?}, {motion:?}, detection {detection}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn a_likely_neighbour_is_entered_by_every_policy() {
    // 90 % on one neighbour, the rest spread evenly: not a tie anywhere, and every rule
    // that values finding the source steps onto the neighbour (the information-based ones
    // because finding it there is the likeliest way to end the uncertainty). Entrotaxis
    // values only the measurement's uncertainty, which is not largest there, so it is not
    // in this test.
    for kind in SENSORS {
        let m = model(9, 9, exponential(), kind);
        let grid = m.grid();
        let robot = Cell::new(4, 4);
        for (_, target) in four(false).successors(grid, robot) {
            let mut weights = vec![0.1 / (grid.len() - 2) as f64; grid.len()];
            weights[grid.index(robot)] = 0.0;
            weights[grid.index(target)] = 0.9;
            let pi = Posterior::from_weights(grid, &weights).unwrap();
            for (name, policy) in deterministic() {
                if name == "entrotaxis" {
                    continue;
                }
                let got = plan(policy.as_ref(), &m, &pi, robot, four(false), 1.0);
                assert_eq!(got, target, "{name}, {kind:?}");
            }
        }
    }
}

/// The belief of the isotropic protocol after a first hit at the centre: symmetric under
/// the eight symmetries of the square about the robot.
fn symmetric_belief(m: &ObservationModel, z: u32) -> Posterior {
    let grid = m.grid();
    let mut pi = Posterior::uniform_except(grid, &[grid.center()]).unwrap();
    pi.update(m, grid.center(), z).unwrap();
    pi
}

#[test]
fn symmetric_beliefs_go_to_the_first_move() {
    for (n, lambda, r_dt, k) in [(19, 1.0, 1.0, 3), (53, 3.0, 2.0, 4)] {
        let m = isotropic(n, lambda, r_dt, k);
        let robot = m.grid().center();
        for z in 1..k {
            let pi = symmetric_belief(&m, z);
            for (name, policy) in deterministic() {
                // No staying: east is the first move.
                let got = plan(policy.as_ref(), &m, &pi, robot, four(false), 1.0);
                assert_eq!(
                    got,
                    Cell::new(robot.x + 1, robot.y),
                    "{name}, N = {n}, z = {z}"
                );
            }
        }
    }
}

#[test]
fn mirror_ties_follow_the_move_order() {
    // A belief symmetric under x -> -x about the robot only, with more mass north: the
    // tie between east and west goes to east, and north beats both where it is better.
    let m = model(9, 9, exponential(), SensorKind::Truncated);
    let grid = m.grid();
    let robot = Cell::new(4, 4);
    let weights: Vec<f64> = grid
        .cells()
        .map(|c| {
            if c == robot {
                0.0
            } else {
                1.0 + c.y as f64 + 0.3 * (c.x as f64 - 4.0).abs()
            }
        })
        .collect();
    let pi = Posterior::from_weights(grid, &weights).unwrap();
    let visits = VisitCounts::new(grid);
    let s = state(&m, &pi, &visits, robot, four(false), 1.0);
    let look = seek_baselines::Lookahead::new(&m, &pi, 1.0).unwrap();
    let east = Cell::new(5, 4);
    let west = Cell::new(3, 4);
    for (name, policy) in deterministic() {
        let score = |c: Cell| match name {
            "expected-rate" => -pi.expected_rate(&m, c).unwrap(),
            "infotaxis" => Infotaxis::score(&look, c).unwrap(),
            "entrotaxis" => Entrotaxis::score(&look, c).unwrap(),
            _ => SpaceAwareInfotaxis::score(&look, c).unwrap(),
        };
        let (e, w) = (score(east), score(west));
        assert!((e - w).abs() <= 1e-13 * e.abs(), "{name}: {e} vs {w}");
        let mut rng = Pcg64Mcg::seed_from_u64(0);
        let got = policy.plan(&s, &mut rng).unwrap().steps[0];
        let best = s
            .successors()
            .min_by(|a, b| score(*a).total_cmp(&score(*b)))
            .unwrap();
        if got != best {
            // Only a tie with the mirror pair may override the exact minimum, and east wins it.
            assert!(best == west && got == east, "{name}: {got} vs {best}");
        }
    }
}

#[test]
fn the_border_removes_moves_but_keeps_the_order() {
    // At the west border of a symmetric belief, west is not offered: of the three moves
    // left, north and south mirror each other, and a tie between them goes to north.
    let m = isotropic(19, 1.0, 1.0, 3);
    let grid = m.grid();
    let robot = Cell::new(0, 9);
    let mut pi = Posterior::uniform_except(grid, &[robot]).unwrap();
    pi.update(&m, robot, 1).unwrap();
    for (name, policy) in deterministic() {
        let got = plan(policy.as_ref(), &m, &pi, robot, four(false), 1.0);
        assert!(
            got == Cell::new(1, 9) || got == Cell::new(0, 10),
            "{name}: {got}"
        );
    }
}

#[test]
fn the_chosen_move_minimises_the_brute_force_objective() {
    for kind in SENSORS {
        for seed in 0..4 {
            let m = model(8, 7, windy_plume(), kind);
            let pi = measured_posterior(&m, seed, 6);
            let robot = Cell::new(3, 3);
            let mut pi = pi;
            // The robot's own cell has been searched.
            pi.observe_absence(robot, 1.0).unwrap();
            for motion in [four(true), eight(false)] {
                let brute: Vec<(Cell, [f64; 3])> = motion
                    .successors(m.grid(), robot)
                    .map(|(_, c)| {
                        let (i, e, s) = brute_force(&m, &pi, c, 1.0);
                        (c, [i, e, s])
                    })
                    .collect();
                for (k, policy) in [
                    Box::new(Infotaxis::default()) as Box<dyn Policy>,
                    Box::new(Entrotaxis::default()),
                    Box::new(SpaceAwareInfotaxis::default()),
                ]
                .iter()
                .enumerate()
                {
                    let got = plan(policy.as_ref(), &m, &pi, robot, motion, 1.0);
                    let best = brute
                        .iter()
                        .map(|(_, v)| v[k])
                        .fold(f64::INFINITY, f64::min);
                    let chosen = brute.iter().find(|(c, _)| *c == got).unwrap().1[k];
                    assert!(
                        chosen - best <= 1e-10,
                        "{kind:?} seed {seed} policy {k}: chose {got} ({chosen}), best {best}"
                    );
                }
                // Expected rate: the argmax of T, computed cell by cell.
                let got = plan(&ExpectedRate::default(), &m, &pi, robot, motion, 1.0);
                let t =
                    |c: Cell| -> f64 { m.grid().cells().map(|s| pi.prob(s) * m.rate(s, c)).sum() };
                let best = motion
                    .successors(m.grid(), robot)
                    .map(|(_, c)| t(c))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(best - t(got) <= 1e-12 * best, "{kind:?} seed {seed}");
            }
        }
    }
}

#[test]
fn expected_rate_may_stay() {
    // A belief certain of the robot's own cell (detection < 1, so it may still be there):
    // the expected rate is largest where the robot stands.
    let m = model(5, 5, exponential(), SensorKind::Poisson);
    let robot = Cell::new(2, 2);
    let pi = Posterior::point_mass(m.grid(), robot).unwrap();
    assert_eq!(
        plan(&ExpectedRate::default(), &m, &pi, robot, four(true), 0.5),
        robot
    );
    assert_ne!(
        plan(&ExpectedRate::default(), &m, &pi, robot, four(false), 0.5),
        robot
    );
}

#[test]
fn thompson_walks_a_shortest_path_in_move_order() {
    let m = model(9, 9, exponential(), SensorKind::Binary);
    let grid = m.grid();
    let robot = Cell::new(4, 4);
    for (target, motion, expected) in [
        (Cell::new(7, 6), four(false), Cell::new(5, 4)), // east before north
        (Cell::new(1, 6), four(false), Cell::new(3, 4)), // west before north
        (Cell::new(4, 0), four(true), Cell::new(4, 3)),  // straight south
        (Cell::new(7, 5), eight(false), Cell::new(5, 4)), // east ties north-east: east first
        (Cell::new(6, 7), eight(false), Cell::new(4, 5)), // north ties north-east: north first
        (Cell::new(7, 7), eight(false), Cell::new(5, 5)), // only north-east is shortest
        (robot, four(true), robot),                      // there: stay
        (robot, four(false), Cell::new(5, 4)),           // there, no staying: first move
    ] {
        let pi = Posterior::point_mass(grid, target).unwrap();
        assert_eq!(
            plan(&Thompson, &m, &pi, robot, motion, 1.0),
            expected,
            "{target}"
        );
    }
}

#[test]
fn thompson_samples_with_the_injected_generator() {
    // Half the mass far east, half far west: the first step follows the sampled side, and
    // the same seed gives the same steps.
    let m = model(11, 3, exponential(), SensorKind::Binary);
    let grid = m.grid();
    let mut weights = vec![0.0; grid.len()];
    weights[grid.index(Cell::new(0, 1))] = 1.0;
    weights[grid.index(Cell::new(10, 1))] = 1.0;
    let pi = Posterior::from_weights(grid, &weights).unwrap();
    let visits = VisitCounts::new(grid);
    let s = state(&m, &pi, &visits, Cell::new(5, 1), four(false), 1.0);
    let run = |seed| {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        (0..400)
            .map(|_| Thompson.plan(&s, &mut rng).unwrap().steps[0])
            .collect::<Vec<_>>()
    };
    let a = run(9);
    assert_eq!(a, run(9));
    let east = a.iter().filter(|c| **c == Cell::new(6, 1)).count();
    assert_eq!(
        a.iter().filter(|c| **c == Cell::new(4, 1)).count(),
        400 - east
    );
    // Binomial(400, 1/2): sd 10; 5 sd tolerance.
    assert!((150..=250).contains(&east), "{east}");
}

#[test]
fn random_walk_is_uniform_over_legal_moves() {
    let m = model(5, 5, exponential(), SensorKind::Poisson);
    let pi = Posterior::uniform(m.grid());
    let visits = VisitCounts::new(m.grid());
    for (robot, motion, moves) in [
        (Cell::new(2, 2), four(true), 5),
        (Cell::new(0, 0), four(false), 2),
        (Cell::new(0, 2), eight(true), 6),
    ] {
        let s = state(&m, &pi, &visits, robot, motion, 1.0);
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let mut counts = std::collections::BTreeMap::new();
        let n = 6000;
        for _ in 0..n {
            let plan = RandomWalk.plan(&s, &mut rng).unwrap();
            plan.check(m.grid(), motion, robot).unwrap();
            *counts.entry(plan.steps[0]).or_insert(0usize) += 1;
        }
        assert_eq!(counts.len(), moves);
        let expected = n as f64 / moves as f64;
        for (cell, &c) in &counts {
            // Each count is Binomial(n, 1/moves): 5 sd tolerance.
            let sd = (expected * (1.0 - 1.0 / moves as f64)).sqrt();
            assert!((c as f64 - expected).abs() < 5.0 * sd, "{cell}: {c} of {n}");
        }
    }
}

#[test]
fn every_policy_runs_with_every_sensor_and_general_fields() {
    for kind in SENSORS {
        for field in [windy_plume(), exponential()] {
            let fast = model(10, 7, field.clone(), kind);
            let slow = ObservationModel::new(
                fast.grid(),
                common::opaque(field),
                common::sensor(kind, 2.0),
            )
            .unwrap();
            let pi = measured_posterior(&fast, 21, 7);
            let robot = Cell::new(0, 6);
            for (name, policy) in deterministic() {
                let a = plan(policy.as_ref(), &fast, &pi, robot, four(true), 1.0);
                let b = plan(policy.as_ref(), &slow, &pi, robot, four(true), 1.0);
                assert_eq!(
                    a, b,
                    "{name} {kind:?}: tabulated and general fields disagree"
                );
            }
        }
    }
}

#[test]
fn parameters_validate() {
    assert!(
        InfotaxisParams {
            tie_tolerance: -1.0
        }
        .validate()
        .is_err()
    );
    assert!(
        EntrotaxisParams {
            tie_tolerance: 1e-6
        }
        .validate()
        .is_ok()
    );
    assert!(
        SpaceAwareInfotaxisParams {
            tie_tolerance: f64::NAN
        }
        .validate()
        .is_err()
    );
    assert!(ExpectedRateParams::default().validate().is_ok());
}
