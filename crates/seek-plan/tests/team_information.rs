//! The team's end-cell information (`team_information`, `docs/teams.md`): the team's
//! objective gains the weight times the information of the round's closing measurements,
//! computed here from its definition over every joint hit outcome, in any robot order; and
//! the best responses with it still end where no robot can improve alone.

mod common;

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

use seek_bayes::Posterior;
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts, math};
use seek_plan::{BlmpcParams, BlmpcPolicy, SolverKind, TEAM_PASSES};
use seek_policy::SearchState;

use common::{World, every_plan, model, random_plan, states};

/// The belief's mass the term leaves out (its least probable cells).
const MASS_CUT: f64 = 1e-3;

fn instance(seed: u64, robots: usize) -> (World, Vec<Cell>) {
    let mut rng = Pcg64::seed_from_u64(seed);
    let grid = Grid::new(9, 9).unwrap();
    let model = model(grid, seed % 2 == 0);
    let source = grid.cell(rng.random_range(0..grid.len()));
    let mut posterior = Posterior::uniform(grid);
    for _ in 0..rng.random_range(1..4) {
        let at = grid.cell(rng.random_range(0..grid.len()));
        let z = model.sensor().sample(model.rate(source, at), &mut rng);
        posterior.update(&model, at, z).unwrap();
    }
    let cells: Vec<Cell> = (0..robots)
        .map(|_| Cell::new(rng.random_range(2..7), rng.random_range(2..7)))
        .collect();
    let world = World {
        model,
        motion: Motion::new(Connectivity::Four, true),
        posterior,
        visits: VisitCounts::new(grid),
        robot: cells[0],
    };
    (world, cells)
}

fn policy(solver: SolverKind, information: f64) -> BlmpcPolicy {
    BlmpcParams {
        solver,
        team_information: information,
        ..BlmpcParams::default()
    }
    .validate()
    .unwrap()
}

fn entropy_bits(p: f64) -> f64 {
    if p > 0.0 { -p * math::log2(p) } else { 0.0 }
}

/// `I(E) = H(Z_E) - sum_x E_theta h(p_theta(x))` in bits, over every joint hit outcome of the
/// ends, the source on the most probable cells holding all but `MASS_CUT` of the mass.
fn information_by_hand(world: &World, ends: &[Cell]) -> f64 {
    let grid = world.model.grid();
    let mut cells: Vec<(Cell, f64)> = grid
        .cells()
        .map(|c| (c, world.posterior.prob(c)))
        .filter(|c| c.1 > 0.0)
        .collect();
    cells.sort_by(|a, b| b.1.partial_cmp(&a.1).unwrap());
    let total: f64 = cells.iter().map(|c| c.1).sum();
    let mut kept = Vec::new();
    let mut mass = 0.0;
    for c in cells {
        if mass >= (1.0 - MASS_CUT) * total {
            break;
        }
        mass += c.1;
        kept.push(c);
    }
    let hit = |theta: Cell, x: Cell| {
        1.0 - world
            .model
            .sensor()
            .likelihood(0, world.model.rate(theta, x))
    };
    let mut joint = 0.0;
    for outcome in 0..1usize << ends.len() {
        let p: f64 = kept
            .iter()
            .map(|&(theta, prob)| {
                let mut q = prob / mass;
                for (i, &e) in ends.iter().enumerate() {
                    let h = hit(theta, e);
                    q *= if outcome >> i & 1 == 1 { h } else { 1.0 - h };
                }
                q
            })
            .sum();
        joint += entropy_bits(p);
    }
    let noise: f64 = ends
        .iter()
        .map(|&e| {
            kept.iter()
                .map(|&(theta, prob)| {
                    let h = hit(theta, e);
                    prob / mass * (entropy_bits(h) + entropy_bits(1.0 - h))
                })
                .sum::<f64>()
        })
        .sum();
    joint - noise
}

fn ends(plans: &[Vec<Cell>]) -> Vec<Cell> {
    plans.iter().map(|p| *p.last().unwrap()).collect()
}

#[test]
fn the_team_gains_the_joint_information_of_its_ends_in_any_order() {
    let paper = policy(SolverKind::BranchAndBound, 0.0);
    let informed = policy(SolverKind::BranchAndBound, 2.5);
    let mut rng = Pcg64::seed_from_u64(18);
    let mut positive = 0;
    for seed in 0..30 {
        let robots = 2 + seed as usize % 4;
        let (world, cells) = instance(seed, robots);
        let horizon = rng.random_range(1..5);
        let plans: Vec<Vec<Cell>> = cells
            .iter()
            .map(|&c| random_plan(&world, c, horizon, &mut rng))
            .collect();
        let s = states(&world, &cells);
        let gained = informed.team_objective(&s, &plans).unwrap()
            - paper.team_objective(&s, &plans).unwrap();
        let by_hand = 2.5 * information_by_hand(&world, &ends(&plans));
        assert!(
            (gained - by_hand).abs() <= 1e-9 * by_hand.abs().max(1e-12),
            "seed {seed}, {robots} robots: {gained} vs {by_hand}"
        );
        let reversed: Vec<Vec<Cell>> = plans.iter().rev().cloned().collect();
        let rev_states: Vec<SearchState<'_>> = s.iter().rev().copied().collect();
        let other = informed.team_objective(&rev_states, &reversed).unwrap()
            - paper.team_objective(&rev_states, &reversed).unwrap();
        assert!(
            (gained - other).abs() <= 1e-9 * by_hand.abs().max(1e-12),
            "seed {seed}: {gained} vs {other} reversed"
        );
        if by_hand > 1e-3 {
            positive += 1;
        }
    }
    // The beliefs are not so sharp that the ends tell nothing.
    assert!(positive >= 20, "only {positive} of 30 ends informative");
}

#[test]
fn a_second_measurement_at_a_teammates_end_is_worth_less_than_the_first() {
    for seed in 0..20 {
        let (world, cells) = instance(100 + seed, 2);
        let one = information_by_hand(&world, &cells[..1]);
        let twice = information_by_hand(&world, &[cells[0], cells[0]]);
        let s = states(&world, &[cells[0], cells[0]]);
        let informed = policy(SolverKind::BranchAndBound, 1.0);
        let paper = policy(SolverKind::BranchAndBound, 0.0);
        let stay = vec![vec![cells[0]], vec![cells[0]]];
        let second = informed.team_objective(&s, &stay).unwrap()
            - paper.team_objective(&s, &stay).unwrap()
            - one;
        assert!(
            (second - (twice - one)).abs() <= 1e-9 * one.max(1e-12),
            "seed {seed}: {second} vs {}",
            twice - one
        );
        assert!(second <= one + 1e-12, "seed {seed}: {second} > {one}");
    }
}

#[test]
fn informed_best_responses_end_where_no_robot_can_improve_alone() {
    let weight = 3.0;
    let blmpc = policy(SolverKind::BranchAndBound, weight);
    let paper = policy(SolverKind::Exhaustive, 0.0);
    let mut converged = 0;
    let mut moved = 0;
    for seed in 0..20 {
        let (world, cells) = instance(200 + seed, 2);
        let horizon = 3;
        let s = states(&world, &cells);
        let team = blmpc.solve_team_with_horizon(&s, horizon).unwrap();
        if team.plans != paper.solve_team_with_horizon(&s, horizon).unwrap().plans {
            moved += 1;
        }
        if team.passes == TEAM_PASSES {
            continue;
        }
        converged += 1;
        let value = |plans: &[Vec<Cell>]| {
            paper.team_objective(&s, plans).unwrap()
                + weight * information_by_hand(&world, &ends(plans))
        };
        let current = value(&team.plans);
        for r in 0..2 {
            for alt in every_plan(&world, cells[r], horizon) {
                let mut plans = team.plans.clone();
                plans[r] = alt;
                let v = value(&plans);
                assert!(
                    v <= current + 1e-9 * current.abs(),
                    "seed {seed} robot {r}: {v} > {current}"
                );
            }
        }
    }
    assert!(converged >= 15, "only {converged} of 20 converged");
    // The term changes what the team plans (else the check above is the paper's again).
    assert!(moved >= 5, "only {moved} of 20 plans changed by the term");
}
