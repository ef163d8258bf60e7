//! Section V.B of the paper: Lemma 2 (theta* enters a plan after finitely many windows),
//! Lemma 3 (with the posterior concentrated on theta*, the plan takes a shortest path to
//! theta* and stays there) and Theorem 2 (the robot driven by BLMPC reaches theta* in finite
//! time), each with a case that must fail.

mod common;

use std::sync::Arc;

use proptest::prelude::*;
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_plan::{BlmpcParams, BlmpcPolicy};
use seek_policy::{Plan, Policy, Result, SearchState};
use seek_sim::{
    EpisodeSeeds, Observer, Placement, Scenario, SourcePlacement, run_episode, run_episode_observed,
};

use common::{World, config, model};

/// How concentrated the posterior must be for Lemma 3 ("for a large enough stage K") at the
/// generator's sizes. Staying on theta* for its `m`-th visit earns `(1 - eps) alpha (1 -
/// alpha)^(m - 1)`; with at most two earlier visits, the robot's own and a window of 20
/// steps, `m <= 23`, so at least `0.5^23 = 1.2e-7` with the paper's `alpha = 0.5`. A step off
/// theta* earns at most `alpha eps`. Below `1e-9` staying wins by a factor of over 200; at
/// `1e-6` it need not ([`lemma3_fails_for_a_posterior_not_concentrated_enough`]).
const EPS_MAX: f64 = 1e-9;

prop_compose! {
    /// A posterior that puts all but `eps <= EPS_MAX` of its mass on theta*, the rest spread
    /// at random, on a grid up to 15 x 15, with a random visit history.
    fn concentrated()(w in 1usize..=15, h in 1usize..=15)
        (w in Just(w), h in Just(h), theta in (0..w, 0..h), robot in (0..w, 0..h),
         eight in any::<bool>(), sharp in any::<bool>(),
         eps in prop_oneof![Just(0.0), Just(EPS_MAX), 1e-15f64..EPS_MAX],
         spread in prop::collection::vec(0.0f64..1.0, w * h),
         history in prop::collection::vec(prop_oneof![3 => Just(0u32), 1 => 1u32..3], w * h),
         max_horizon in 1usize..=20)
        -> (World, Cell, usize)
    {
        let grid = Grid::new(w, h).unwrap();
        let theta = Cell::new(theta.0, theta.1);
        let robot = Cell::new(robot.0, robot.1);
        let total: f64 = spread.iter().sum::<f64>().max(1e-300);
        let weights: Vec<f64> = grid
            .cells()
            .map(|c| if c == theta { 1.0 - eps } else { eps * spread[grid.index(c)] / total })
            .collect();
        let mut visits = VisitCounts::new(grid);
        for (i, &n) in history.iter().enumerate() {
            for _ in 0..n {
                visits.visit(grid.cell(i));
            }
        }
        visits.visit(robot);
        let connectivity = if eight { Connectivity::Eight } else { Connectivity::Four };
        let world = World {
            model: model(grid, sharp),
            motion: Motion::new(connectivity, true),
            posterior: Posterior::from_weights(grid, &weights).unwrap(),
            visits,
            robot,
        };
        (world, theta, max_horizon)
    }
}

/// Whether `plan` is Lemma 3's: every step one closer to `theta` until it is reached, and
/// then staying there.
fn shortest_path_then_stay(motion: Motion, from: Cell, theta: Cell, plan: &Plan) -> bool {
    let mut at = from;
    plan.steps.iter().all(|&next| {
        let d = motion.steps_between(at, theta);
        let ok = if d == 0 {
            next == theta
        } else {
            motion.steps_between(next, theta) == d - 1
        };
        at = next;
        ok
    })
}

proptest! {
    #![proptest_config(config(128))]

    /// Lemma 3: with `pi_k` (all but at most `EPS_MAX` of it) on theta*, the optimal plan moves
    /// one step closer to theta* at every step until it arrives, then stays, whatever the
    /// horizon (shorter or longer than the distance) and the visit history.
    #[test]
    fn lemma3_concentrated_posterior_goes_straight_and_stays((world, theta, max_horizon) in concentrated()) {
        let policy = BlmpcParams { max_horizon, ..BlmpcParams::default() }.validate().unwrap();
        let plan = policy.plan(&world.state(None), &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
        prop_assert_eq!(plan.steps.len(), max_horizon, "H ~ 0 gives max_horizon");
        prop_assert!(
            shortest_path_then_stay(world.motion, world.robot, theta, &plan),
            "plan {:?} from {} to {}", plan.steps, world.robot, theta
        );
    }
}

/// Lemma 3 needs the stage to be late enough: on two cells, with the robot on theta* and a
/// window of 20 steps, a posterior with `1e-6` off theta* makes a step off it worth more than
/// a 20th visit of theta*, and the plan leaves (at its 19th step) and comes back. At
/// `EPS_MAX` the same world's plan stays.
#[test]
fn lemma3_fails_for_a_posterior_not_concentrated_enough() {
    let grid = Grid::new(2, 1).unwrap();
    let theta = Cell::new(0, 0);
    let world = |eps: f64| World {
        model: model(grid, false),
        motion: Motion::new(Connectivity::Four, true),
        posterior: Posterior::from_weights(grid, &[1.0 - eps, eps]).unwrap(),
        visits: {
            let mut visits = VisitCounts::new(grid);
            visits.visit(theta);
            visits
        },
        robot: theta,
    };
    let policy = BlmpcParams {
        max_horizon: 20,
        ..BlmpcParams::default()
    }
    .validate()
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let loose = world(1e-6);
    let plan = policy.plan(&loose.state(None), &mut rng).unwrap();
    assert!(!shortest_path_then_stay(loose.motion, theta, theta, &plan));
    assert_eq!(plan.steps[18], Cell::new(1, 0), "{:?}", plan.steps);
    let tight = world(EPS_MAX);
    let plan = policy.plan(&tight.state(None), &mut rng).unwrap();
    assert!(shortest_path_then_stay(tight.motion, theta, theta, &plan));
}

/// The check bites: a posterior concentrated on a cell next to theta* (a wrong estimate)
/// does not lead to theta*. With the mass moved back onto theta*, the same plan check holds.
#[test]
fn lemma3_check_fails_for_a_posterior_off_theta() {
    let grid = Grid::new(9, 9).unwrap();
    let theta = Cell::new(6, 6);
    let wrong = Cell::new(6, 5);
    let robot = Cell::new(1, 2);
    let mut visits = VisitCounts::new(grid);
    visits.visit(robot);
    let world = |cell| World {
        model: model(grid, false),
        motion: Motion::new(Connectivity::Four, true),
        posterior: Posterior::point_mass(grid, cell).unwrap(),
        visits: visits.clone(),
        robot,
    };
    let policy = BlmpcParams {
        max_horizon: 12,
        ..BlmpcParams::default()
    }
    .validate()
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let misled = world(wrong);
    let plan = policy.plan(&misled.state(None), &mut rng).unwrap();
    assert!(!shortest_path_then_stay(misled.motion, robot, theta, &plan));
    let right = world(theta);
    let plan = policy.plan(&right.state(None), &mut rng).unwrap();
    assert!(shortest_path_then_stay(right.motion, robot, theta, &plan));
}

/// Step cap of Theorem 2's check: every replicate must find the source within this many
/// steps (grids up to 8 x 8).
const STEP_CAP: usize = 300;

/// Replicates of Theorem 2's experiment.
const REPLICATES: u64 = 200;

/// Assumption 5 holds: a search time no replicate comes near.
const SUFFICIENT: fn(Motion, Cell, Cell) -> f64 = |_, _, _| 1e9;

/// Assumption 5 broken: just enough search time for the first measurement, a straight walk
/// from the start to theta* and one more measurement (`2 dt + steps * move_time`, with the
/// paper's `dt = 5` and `move_time = 1`).
const SCANT: fn(Motion, Cell, Cell) -> f64 =
    |motion, start, source| 2.0 * 5.0 + motion.steps_between(start, source) as f64;

/// Replicate `i`'s world: a random grid from 4 x 4 to 8 x 8, 4- or 8-connectivity, the
/// paper's plume or a sharp exponential field, and the source and start drawn apart, with
/// the search time `max_time(motion, start, source)` ([`SUFFICIENT`] for Assumption 5).
fn replicate_with_budget(i: u64, max_time: impl Fn(Motion, Cell, Cell) -> f64) -> (Scenario, Cell) {
    let mut rng = ChaCha8Rng::seed_from_u64(0x7e02 ^ i);
    let (w, h) = (rng.random_range(4..=8usize), rng.random_range(4..=8usize));
    let grid = Grid::new(w, h).unwrap();
    let connectivity = if rng.random::<bool>() {
        Connectivity::Eight
    } else {
        Connectivity::Four
    };
    let model: Arc<ObservationModel> = model(grid, rng.random::<bool>());
    let source = Cell::new(rng.random_range(0..w), rng.random_range(0..h));
    let start = loop {
        let c = Cell::new(rng.random_range(0..w), rng.random_range(0..h));
        if c != source {
            break c;
        }
    };
    let motion = Motion::new(connectivity, true);
    let scenario = Scenario::new(model, motion)
        .with_source(SourcePlacement::Cell(source))
        .with_start(Placement::Cell(start))
        .with_max_time(max_time(motion, start, source))
        .with_max_steps(STEP_CAP)
        .validate()
        .unwrap();
    (scenario, source)
}

/// The replicates (index, steps) of [`replicate_with_budget`] with `max_time` that did not
/// find the source within the step cap (or the search time).
fn failures(
    max_time: impl Fn(Motion, Cell, Cell) -> f64 + Copy,
    make: impl Fn(Cell) -> Box<dyn Policy>,
) -> Vec<(u64, usize)> {
    (0..REPLICATES)
        .filter_map(|i| {
            let (scenario, source) = replicate_with_budget(i, max_time);
            let policy = make(source);
            let seeds = EpisodeSeeds::derive(2021, "theorem2", "blmpc", i);
            let result = run_episode(&scenario, policy.as_ref(), seeds).unwrap();
            (!(result.found && result.trajectory_length <= STEP_CAP))
                .then_some((i, result.trajectory_length))
        })
        .collect()
}

/// The window (counted from 1) of the first plan that passes through theta*, if any.
#[derive(Debug)]
struct FirstPlanThrough {
    source: Cell,
    windows: usize,
    first: Option<usize>,
}

impl Observer for FirstPlanThrough {
    fn on_plan(&mut self, plan: &Plan) {
        self.windows += 1;
        if self.first.is_none() && plan.steps.contains(&self.source) {
            self.first = Some(self.windows);
        }
    }
}

/// Per replicate of [`replicate_with_budget`] with `max_time`, BLMPC with the paper's
/// parameters: the window of the first plan through theta* (`None` if no plan passed it)
/// and the number of windows.
fn first_plans_through_source(
    max_time: impl Fn(Motion, Cell, Cell) -> f64 + Copy,
) -> Vec<(Option<usize>, usize)> {
    let policy = BlmpcParams::default().validate().unwrap();
    (0..REPLICATES)
        .map(|i| {
            let (scenario, source) = replicate_with_budget(i, max_time);
            let seeds = EpisodeSeeds::derive(2021, "lemma2", "blmpc", i);
            let mut watch = FirstPlanThrough {
                source,
                windows: 0,
                first: None,
            };
            run_episode_observed(&scenario, &policy, seeds, &mut watch).unwrap();
            (watch.first, watch.windows)
        })
        .collect()
}

/// Lemma 2: with sufficient resources (Assumption 5) there is a finite stage K whose plan
/// passes through theta* (the paper's proof reads "theta* in the reachable region S_K" as
/// `x_{i|K} = theta*` for some step `i` of the plan). In every one of the 200 replicates of
/// Theorem 2, with the paper's parameters, some plan passes through theta* (by the eighth
/// window at the latest, when written).
#[test]
fn lemma2_the_source_enters_a_plan_after_finitely_many_windows() {
    let runs = first_plans_through_source(SUFFICIENT);
    let missed: Vec<usize> = (0..runs.len()).filter(|&i| runs[i].0.is_none()).collect();
    assert!(
        missed.is_empty(),
        "no plan through theta* in replicates {missed:?}"
    );
    let latest = runs.iter().filter_map(|r| r.0).max().unwrap();
    eprintln!("theta* entered a plan by window {latest} at the latest");
}

/// The check bites when Assumption 5 is broken: the same replicates with just enough search
/// time for the first measurement, a straight walk to theta* and one more measurement
/// (`2 dt + steps * move_time`): the robot cannot both learn where theta* is and go there,
/// and in most replicates no plan ever passes through it (176 of 200 when written).
#[test]
fn lemma2_check_fails_without_sufficient_resources() {
    let runs = first_plans_through_source(SCANT);
    let missed = runs.iter().filter(|r| r.0.is_none()).count();
    assert!(
        2 * missed > runs.len(),
        "only {missed} of {} replicates missed theta*",
        runs.len()
    );
    eprintln!("{missed} of {REPLICATES} replicates without sufficient resources missed theta*");
}

/// Theorem 2: with the paper's parameters (`BlmpcParams::default()`, `max_horizon = 40`) and
/// sufficient budget, the robot reaches theta* in every one of 200 seeded replicates, within
/// 300 steps, measurements drawn from the true source by the simulator (`seek-sim`).
#[test]
fn theorem2_blmpc_reaches_the_source_in_every_replicate() {
    let failed = failures(SUFFICIENT, |_| {
        Box::new(BlmpcParams::default().validate().unwrap())
    });
    assert!(
        failed.is_empty(),
        "not found within {STEP_CAP} steps: {failed:?}"
    );
}

/// The check bites: the same experiment at the same settings (the paper's parameters,
/// `max_horizon = 40`, the same 200 replicates, step cap and seeds) with Assumption 5 broken
/// as in Lemma 2's companion: the search time covers the first measurement, a straight walk
/// to theta* and one more measurement. Lemma 2 fails (no plan reaches theta* in most
/// replicates), so Theorem 2 does: most replicates end without the source (181 of 200 when
/// written).
#[test]
fn theorem2_check_fails_without_sufficient_resources() {
    let failed = failures(SCANT, |_| {
        Box::new(BlmpcParams::default().validate().unwrap())
    });
    assert!(
        2 * failed.len() as u64 > REPLICATES,
        "only {} of {REPLICATES} replicates without sufficient resources failed",
        failed.len()
    );
    eprintln!(
        "{} of {REPLICATES} replicates without sufficient resources failed",
        failed.len()
    );
}

/// A BLMPC whose belief is wrongly zeroed at theta* before every decision (Assumption 3
/// broken: the prior gives theta* no mass), so eq. (9) can never learn it.
#[derive(Debug)]
struct Misled {
    inner: BlmpcPolicy,
    hidden: Cell,
}

impl Policy for Misled {
    fn plan(&self, state: &SearchState<'_>, rng: &mut dyn Rng) -> Result<Plan> {
        let mut belief = state.posterior.clone();
        if belief.observe_absence(self.hidden, 1.0).is_err() {
            belief = Posterior::uniform_except(belief.grid(), &[self.hidden])?;
        }
        self.inner.plan(
            &SearchState {
                posterior: &belief,
                ..*state
            },
            rng,
        )
    }
}

/// The check bites with Assumption 3 broken too: the same experiment at the same settings,
/// with sufficient resources, but the belief zeroed at theta* before every decision, fails
/// it in most replicates. Ignored in the everyday run for its cost, not its outcome: a misled
/// robot plans at `max_horizon = 40` with a spread belief until the step cap (about 7.5
/// minutes for the 200 replicates in a release build). Run it with
/// `cargo test --release --workspace --test convergence -- --ignored`.
#[test]
#[ignore = "about 7.5 minutes in a release build; run with --ignored"]
fn theorem2_check_fails_when_the_prior_excludes_the_source() {
    let failed = failures(SUFFICIENT, |hidden| {
        Box::new(Misled {
            inner: BlmpcParams::default().validate().unwrap(),
            hidden,
        })
    });
    assert!(
        2 * failed.len() as u64 > REPLICATES,
        "only {} of {REPLICATES} misled replicates failed",
        failed.len()
    );
    eprintln!("{} of {REPLICATES} misled replicates failed", failed.len());
}
