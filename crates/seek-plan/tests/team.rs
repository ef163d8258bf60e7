//! BLMPC for teams (SPEC section 14): the team objective against its definition, the exact
//! joint optimum against brute force, and the iterated best response against both.

mod common;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use seek_bayes::Posterior;
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_plan::{BlmpcParams, BlmpcPolicy, SPACING_PENALTY, SolverKind, TEAM_PASSES};
use seek_policy::{Policy, SearchState};

use common::{World, every_plan, model, random_plan, states};

const ALPHA: f64 = 0.5;
const LAMBDA: f64 = 0.8;

/// A belief after a few measurements, a trajectory, and `robots` robots on an 11 x 11 grid.
fn instance(seed: u64, robots: usize) -> (World, Vec<Cell>) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let grid = Grid::new(11, 11).unwrap();
    let model = model(grid, seed % 2 == 0);
    let source = grid.cell(rng.random_range(0..grid.len()));
    let mut posterior = Posterior::uniform(grid);
    let mut visits = VisitCounts::new(grid);
    for _ in 0..rng.random_range(1..6) {
        let at = grid.cell(rng.random_range(0..grid.len()));
        let z = model.sensor().sample(model.rate(source, at), &mut rng);
        posterior.update(&model, at, z).unwrap();
        visits.visit(at);
    }
    let cells: Vec<Cell> = (0..robots)
        .map(|_| Cell::new(rng.random_range(3..8), rng.random_range(3..8)))
        .collect();
    let world = World {
        model,
        motion: Motion::new(Connectivity::Four, true),
        posterior,
        visits,
        robot: cells[0],
    };
    (world, cells)
}

fn policy(solver: SolverKind) -> BlmpcPolicy {
    BlmpcParams {
        alpha: ALPHA,
        lambda: LAMBDA,
        solver,
        ..BlmpcParams::default()
    }
    .validate()
    .unwrap()
}

/// `J` of the team from its definition (`docs/teams.md`), independently of the planner's
/// tables: every robot's visits counted in `m(x)` in the order given, `lambda T` at each end.
fn team_objective_by_hand(world: &World, plans: &[Vec<Cell>]) -> f64 {
    let t = world.posterior.expected_rate_map(&world.model).unwrap();
    let mut visits = world.visits.clone();
    let mut value = 0.0;
    for plan in plans {
        for &c in plan {
            let earlier = visits.get(c);
            value += world.posterior.prob(c) * ALPHA * (1.0 - ALPHA).powi(earlier as i32);
            visits.visit(c);
        }
        value += LAMBDA * t.get(*plan.last().unwrap());
    }
    value
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

#[test]
fn team_objective_is_its_definition_in_any_order() {
    let blmpc = policy(SolverKind::BranchAndBound);
    let mut rng = Pcg64::seed_from_u64(14);
    for seed in 0..40 {
        let robots = 2 + (seed as usize % 3);
        let (world, cells) = instance(seed, robots);
        let horizon = rng.random_range(1..7);
        let plans: Vec<Vec<Cell>> = cells
            .iter()
            .map(|&c| random_plan(&world, c, horizon, &mut rng))
            .collect();
        let s = states(&world, &cells);
        let ours = blmpc.team_objective(&s, &plans).unwrap();
        let by_hand = team_objective_by_hand(&world, &plans);
        assert!(close(ours, by_hand), "seed {seed}: {ours} vs {by_hand}");
        // The paper's terms make the order of the robots irrelevant.
        let reversed: Vec<Vec<Cell>> = plans.iter().rev().cloned().collect();
        let rev_states: Vec<SearchState<'_>> = s.iter().rev().copied().collect();
        let other = blmpc.team_objective(&rev_states, &reversed).unwrap();
        assert!(
            (ours - other).abs() <= 1e-12,
            "seed {seed}: {ours} vs {other}"
        );
    }
}

#[test]
fn exact_joint_optimum_is_the_brute_force_one() {
    let blmpc = policy(SolverKind::Exhaustive);
    for seed in 0..12 {
        let (world, cells) = instance(100 + seed, 2);
        let horizon = 2 + seed as usize % 2;
        let s = states(&world, &cells);
        let exact = blmpc.solve_team_exact(&s, horizon).unwrap();
        let mut best = f64::NEG_INFINITY;
        for a in every_plan(&world, cells[0], horizon) {
            for b in every_plan(&world, cells[1], horizon) {
                best = best.max(team_objective_by_hand(&world, &[a.clone(), b]));
            }
        }
        assert!(
            close(exact.value, best),
            "seed {seed}: {} vs {best}",
            exact.value
        );
        assert!(close(
            exact.value,
            team_objective_by_hand(&world, &exact.plans)
        ));
    }
}

#[test]
fn best_response_is_below_the_optimum_and_no_robot_can_improve_it_alone() {
    let blmpc = policy(SolverKind::BranchAndBound);
    let exhaustive = policy(SolverKind::Exhaustive);
    let mut converged = 0;
    for seed in 0..30 {
        let robots = 2 + seed as usize % 2;
        let (world, cells) = instance(200 + seed, robots);
        let horizon = if robots == 2 { 3 } else { 2 };
        let s = states(&world, &cells);
        let team = blmpc.solve_team_with_horizon(&s, horizon).unwrap();
        let exact = exhaustive.solve_team_exact(&s, horizon).unwrap();
        assert!(team.value <= exact.value + 1e-12, "seed {seed}");
        assert!(close(
            team.value,
            team_objective_by_hand(&world, &team.plans)
        ));
        if team.passes < TEAM_PASSES {
            converged += 1;
            // Robot r's exhaustive response to the others' plans is no better.
            for (r, &cell) in cells.iter().enumerate() {
                let mut order: Vec<usize> = (0..robots).filter(|&q| q != r).collect();
                order.push(r);
                let others: Vec<SearchState<'_>> = order.iter().map(|&q| s[q]).collect();
                let base: Vec<Vec<Cell>> = order.iter().map(|&q| team.plans[q].clone()).collect();
                let current = exhaustive.team_objective(&others, &base).unwrap();
                for alt in every_plan(&world, cell, horizon) {
                    let mut plans = base.clone();
                    *plans.last_mut().unwrap() = alt;
                    let v = team_objective_by_hand(&world, &plans);
                    assert!(
                        v <= current + 1e-12,
                        "seed {seed} robot {r}: {v} > {current}"
                    );
                }
            }
        }
    }
    assert!(converged >= 25, "only {converged} of 30 converged");
}

#[test]
fn a_team_of_one_plans_as_one_robot() {
    let blmpc = policy(SolverKind::BranchAndBound);
    let mut rng = Pcg64::seed_from_u64(1);
    for seed in 0..10 {
        let (world, cells) = instance(300 + seed, 1);
        let s = states(&world, &cells);
        let one = blmpc.plan(&s[0], &mut rng).unwrap();
        let team = blmpc.plan_team(&s, &mut rng).unwrap();
        assert_eq!(team, vec![one]);
    }
}

#[test]
fn teammates_spread_out() {
    // Two robots in one cell with a sharp belief: the sequential and best-response plans
    // send them different ways, and the team's objective is above two copies of one plan.
    let blmpc = policy(SolverKind::BranchAndBound);
    let mut apart = 0;
    for seed in 0..20 {
        let (world, cells) = instance(400 + seed, 1);
        let both = [cells[0], cells[0]];
        let s = states(&world, &both);
        let team = blmpc.solve_team_with_horizon(&s, 4).unwrap();
        let single = blmpc.solve_team_with_horizon(&s[..1], 4).unwrap();
        let copies =
            team_objective_by_hand(&world, &[single.plans[0].clone(), single.plans[0].clone()]);
        assert!(team.value >= copies - 1e-12, "seed {seed}");
        if team.plans[0] != team.plans[1] {
            apart += 1;
        }
    }
    assert!(apart >= 15, "only {apart} of 20 teams spread out");
}

#[test]
fn the_round_horizon_counts_every_robots_measurement() {
    // A uniform belief on 11 x 11: H = log2(121) = 6.918863 bits, so eq. (10) with the
    // paper's kappa 10 and S 5 gives floor(50 / 6.918863) = 7 for one robot, and the round
    // rule floor(10 * N * 5 / 6.918863): 14 for 2 robots (14.45), 21 for 3 (21.68), 28 for
    // 4 (28.91), 57 for 8 (57.81), clamped to 40 and then to `team_max_horizon`.
    let grid = Grid::new(11, 11).unwrap();
    let world = World {
        model: model(grid, true),
        motion: Motion::new(Connectivity::Four, true),
        posterior: Posterior::uniform(grid),
        visits: VisitCounts::new(grid),
        robot: Cell::new(5, 5),
    };
    let team = |robots: usize| states(&world, &vec![Cell::new(5, 5); robots]);
    let with = |team_horizon: &str, team_max: Option<usize>| {
        let mut text = format!("team_horizon = \"{team_horizon}\"\n");
        if let Some(m) = team_max {
            text.push_str(&format!("team_max_horizon = {m}\n"));
        }
        toml::from_str::<BlmpcParams>(&text)
            .unwrap()
            .validate()
            .unwrap()
    };
    let robot = with("robot", None);
    let round = with("round", None);
    let round_10 = with("round", Some(10));
    let horizons = |p: &BlmpcPolicy| -> Vec<usize> {
        [1, 2, 3, 4, 8]
            .iter()
            .map(|&n| p.team_horizon(&team(n)).unwrap())
            .collect()
    };
    assert_eq!(horizons(&robot), vec![7, 7, 7, 7, 7]);
    assert_eq!(horizons(&round), vec![7, 14, 21, 28, 40]);
    // The team clamp applies to teams only: one robot keeps its own eq. (10).
    assert_eq!(horizons(&round_10), vec![7, 10, 10, 10, 10]);
    assert_eq!(horizons(&with("robot", Some(3))), vec![7, 3, 3, 3, 3]);
    // The plans a team gets are of that length.
    let mut rng = Pcg64::seed_from_u64(3);
    let plans = round.plan_team(&team(2), &mut rng).unwrap();
    assert!(plans.iter().all(|p| p.steps.len() == 14), "{plans:?}");
    let plans = robot.plan_team(&team(2), &mut rng).unwrap();
    assert!(plans.iter().all(|p| p.steps.len() == 7), "{plans:?}");
}

#[test]
fn the_distance_horizon_is_the_beliefs_mean_distance_from_the_nearest_robot() {
    // Mass 1/2 at (3, 0), 1/4 at (20, 20), 1/4 at (10, 7) on 21 x 21; robots at (0, 0) and
    // (10, 0). Nearest-robot distances 3, 30 and 7: the mean is 1.5 + 7.5 + 1.75 = 10.75
    // steps, so the window is 10. A third robot at (20, 19) brings (20, 20) to 1 step:
    // 1.5 + 0.25 + 1.75 = 3.5, a window of 3.
    let grid = Grid::new(21, 21).unwrap();
    let mut weights = vec![0.0; grid.len()];
    weights[grid.index(Cell::new(3, 0))] = 0.5;
    weights[grid.index(Cell::new(20, 20))] = 0.25;
    weights[grid.index(Cell::new(10, 7))] = 0.25;
    let world = World {
        model: model(grid, true),
        motion: Motion::new(Connectivity::Four, true),
        posterior: Posterior::from_weights(grid, &weights).unwrap(),
        visits: VisitCounts::new(grid),
        robot: Cell::new(0, 0),
    };
    let two = [Cell::new(0, 0), Cell::new(10, 0)];
    let three = [Cell::new(0, 0), Cell::new(10, 0), Cell::new(20, 19)];
    let with = |extra: &str| {
        toml::from_str::<BlmpcParams>(&format!("team_horizon = \"distance\"\n{extra}"))
            .unwrap()
            .validate()
            .unwrap()
    };
    let window = |p: &BlmpcPolicy, cells: &[Cell]| p.team_horizon(&states(&world, cells));
    let distance = with("");
    assert_eq!(window(&distance, &two).unwrap(), 10);
    assert_eq!(window(&distance, &three).unwrap(), 3);
    // Within the team's floor and clamp.
    assert_eq!(window(&with("team_min_horizon = 12"), &two).unwrap(), 12);
    assert_eq!(window(&with("team_min_horizon = 4"), &three).unwrap(), 4);
    assert_eq!(window(&with("team_max_horizon = 8"), &two).unwrap(), 8);
    // One robot keeps eq. (10): H = 1.5 bits, floor(10 * 5 / 1.5) = 33.
    assert_eq!(window(&distance, &two[..1]).unwrap(), 33);
    // The plans a team gets are of that length.
    let mut rng = Pcg64::seed_from_u64(5);
    let plans = distance.plan_team(&states(&world, &two), &mut rng).unwrap();
    assert!(plans.iter().all(|p| p.steps.len() == 10), "{plans:?}");
}

#[test]
fn the_ends_keep_their_spacing_while_the_source_is_far_and_meet_when_it_is_near() {
    // Two robots at (2, 10) of 21 x 21 and a belief certain of one cell; windows of 4 steps
    // reach nothing of its mass, so each end is scored by its expected rate alone, highest
    // at (6, 10), the reachable cell nearest the source: without spacing both robots end
    // there.
    let grid = Grid::new(21, 21).unwrap();
    let world_with = |source: Cell| {
        let mut weights = vec![0.0; grid.len()];
        weights[grid.index(source)] = 1.0;
        World {
            model: model(grid, true),
            motion: Motion::new(Connectivity::Four, true),
            posterior: Posterior::from_weights(grid, &weights).unwrap(),
            visits: VisitCounts::new(grid),
            robot: Cell::new(2, 10),
        }
    };
    let with = |spacing: f64| {
        toml::from_str::<BlmpcParams>(&format!(
            "team_max_horizon = 10\nteam_spacing = {spacing:?}"
        ))
        .unwrap()
        .validate()
        .unwrap()
    };
    let both = [Cell::new(2, 10), Cell::new(2, 10)];
    let ends = |p: &BlmpcPolicy, world: &World| {
        let team = p.solve_team_with_horizon(&states(world, &both), 4).unwrap();
        assert!(team.plans.iter().all(|plan| plan.len() == 4), "{team:?}");
        (team.plans[0][3], team.plans[1][3], team)
    };
    // Far: the mean distance, 13 steps, is at least the team's largest window (10).
    let far = world_with(Cell::new(15, 10));
    let (a, b, plain) = ends(&with(0.0), &far);
    assert_eq!((a, b), (Cell::new(6, 10), Cell::new(6, 10)));
    // s = 0.35: floor(2 * 0.35 * 10 / 2) = 3 cells.
    let (a, b, _) = ends(&with(0.35), &far);
    assert!(
        a.manhattan(b) >= 3,
        "ends {a:?} and {b:?} closer than 3 cells"
    );
    // Three robots share the front: floor(2 * 0.35 * 10 / 3) = 2 cells, so the nearest two of
    // their ends, at (6, 10), (5, 11) and (5, 9) by the expected rate, are 2 apart, not 3.
    let three = [both[0]; 3];
    let team = with(0.35)
        .solve_team_with_horizon(&states(&far, &three), 4)
        .unwrap();
    let e: Vec<Cell> = team.plans.iter().map(|p| p[3]).collect();
    let nearest = [(0, 1), (0, 2), (1, 2)]
        .iter()
        .map(|&(i, j)| e[i].manhattan(e[j]))
        .min();
    assert_eq!(nearest, Some(2), "ends {e:?}");
    // The team's objective counts the crowded pair once: the plain plans lose the penalty.
    let crowded = with(0.35)
        .team_objective(&states(&far, &both), &plain.plans)
        .unwrap();
    assert!(
        (plain.value - SPACING_PENALTY - crowded).abs() < 1e-6,
        "{} against {crowded}",
        plain.value
    );
    // Near: the mean distance, 8 steps, is under the largest window; the spacing is off and
    // the robots end together again.
    let near = world_with(Cell::new(10, 10));
    let (a, b, _) = ends(&with(0.35), &near);
    assert_eq!((a, b), (Cell::new(6, 10), Cell::new(6, 10)));
}
