//! Perseus against the exact optimum of a search small enough to solve by brute force, its
//! determinism, and its refusals; and the one-step policies' gap to that optimum.

use std::sync::Arc;

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::{
    FirstMeasurement, PerseusBackup, PerseusDecision, PerseusFrame, PerseusParams,
    SpaceAwareInfotaxisParams, TreeSearchParams,
};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Connectivity, Grid, Motion, VisitCounts};
use seek_field::{Field, PlumeParams, TruncatedSensor};
use seek_policy::{Policy, SearchState};

fn model(w: usize, h: usize, categories: u32) -> ObservationModel {
    let grid = Grid::new(w, h).unwrap();
    ObservationModel::new(
        grid,
        Arc::new(PlumeParams::isotropic(1.0, 1.0, 1.0).validate().unwrap()),
        Arc::new(TruncatedSensor::new(1.0, categories).unwrap()),
    )
    .unwrap()
}

const MOTION: Motion = Motion::new(Connectivity::Four, false);

/// The optimal expected steps from `(at, pi)`, by the Bellman equation over every move and
/// outcome, each posterior built by the estimator's own updates; a branch still open after
/// `depth` more steps costs `+inf` (on a 3 x 2 grid every source is reached within 6 steps
/// of any cell, so a depth of 9 leaves the optimum unchanged).
fn optimum(m: &ObservationModel, pi: &Posterior, at: Cell, depth: u32) -> f64 {
    if depth == 0 {
        return f64::INFINITY;
    }
    let grid = m.grid();
    MOTION
        .successors(grid, at)
        .map(|(_, next)| {
            let p_end = pi.prob(next);
            if p_end >= 1.0 - 1e-15 {
                return 1.0;
            }
            let mut absent = pi.clone();
            absent.observe_absence(next, 1.0).unwrap();
            let predictive = absent.predictive(m, next).unwrap();
            let mut q = 1.0;
            for (z, &pz) in predictive.iter().enumerate() {
                if pz <= 1e-15 {
                    continue;
                }
                let mut child = absent.clone();
                child.update(m, next, z as u32).unwrap();
                q += (1.0 - p_end) * pz * optimum(m, &child, next, depth - 1);
            }
            q
        })
        .fold(f64::INFINITY, f64::min)
}

/// The expected steps of `policy` from `(at, pi)`, following its decisions through every
/// outcome (`+inf` if a branch is still open after `depth` steps).
fn expected_steps(
    policy: &dyn Policy,
    m: &ObservationModel,
    (pi, at, visits): (&Posterior, Cell, &VisitCounts),
    steps: usize,
    depth: u32,
) -> f64 {
    if depth == 0 {
        return f64::INFINITY;
    }
    let state = SearchState::new(m, MOTION, pi, at, visits)
        .unwrap()
        .with_steps_taken(steps)
        .with_measurements_taken(steps + 1);
    let next = policy
        .plan(&state, &mut Pcg64Mcg::seed_from_u64(0))
        .unwrap()
        .steps[0];
    let p_end = pi.prob(next);
    if p_end >= 1.0 - 1e-15 {
        return 1.0;
    }
    let mut absent = pi.clone();
    absent.observe_absence(next, 1.0).unwrap();
    let mut seen = visits.clone();
    seen.visit(next);
    let mut q = 1.0;
    for (z, &pz) in absent.predictive(m, next).unwrap().iter().enumerate() {
        if pz <= 1e-15 {
            continue;
        }
        let mut child = absent.clone();
        child.update(m, next, z as u32).unwrap();
        q += (1.0 - p_end)
            * pz
            * expected_steps(policy, m, (&child, next, &seen), steps + 1, depth - 1);
    }
    q
}

fn params(episodes: usize) -> PerseusParams {
    PerseusParams {
        episodes,
        stages: 200,
        exploration: 0.3,
        first_measurement: FirstMeasurement::Any,
        ..PerseusParams::default()
    }
}

/// The start's belief after the first measurement `z0`, and the state there.
fn start(m: &ObservationModel, z0: u32) -> (Posterior, Cell) {
    let grid = m.grid();
    let at = Cell::new(0, 0);
    let mut pi = Posterior::uniform_except(grid, &[at]).unwrap();
    pi.update(m, at, z0).unwrap();
    (pi, at)
}

/// On the 3 x 2 search with two hit categories, after the first measurement `z0`: the
/// value of the start solved with `params`, and the brute-force optimum.
fn solved_and_optimal(params: &PerseusParams, z0: u32) -> (f64, f64) {
    let m = model(3, 2, 2);
    let visits = VisitCounts::new(m.grid());
    let (pi, at) = start(&m, z0);
    let state = SearchState::new(&m, MOTION, &pi, at, &visits).unwrap();
    let value = params
        .clone()
        .validate()
        .unwrap()
        .solution(&state)
        .unwrap()
        .value(&state);
    (value, optimum(&m, &pi, at, 9))
}

#[test]
fn the_value_of_the_start_is_the_brute_force_optimum_on_a_small_grid() {
    for z0 in 0..2 {
        let (value, exact) = solved_and_optimal(&params(400), z0);
        assert!(
            exact.is_finite() && exact > 1.0,
            "z0 = {z0}: optimum {exact}"
        );
        // Every alpha is the cost of a plan the robot can follow: never below the optimum.
        assert!(
            value >= exact - 1e-9,
            "z0 = {z0}: {value} below the optimum {exact}"
        );
        // On six cells and 400 searches the point set holds the optimal plan's beliefs.
        assert!(
            value - exact <= 1e-9,
            "z0 = {z0}: {value} above the optimum {exact}"
        );
    }
}

#[test]
fn too_few_belief_points_leave_the_value_above_the_optimum() {
    // The companion: one simulated search cannot show the solver the beliefs the optimal
    // plan reaches, and the value stays above the optimum.
    let one_search = PerseusParams {
        exploration: 0.0,
        ..params(1)
    };
    let (value, exact) = solved_and_optimal(&one_search, 1);
    assert!(value > exact + 1e-3, "{value} vs the optimum {exact}");
}

/// A solve's plan, value of the start, set size and stage values.
type Solved = (Vec<Cell>, f64, usize, Vec<f64>);

/// The solve of `params` on a 5 x 5 search after a first hit, checked to be the same when
/// solved again on another thread.
fn solved_twice_alike(params: &PerseusParams) -> Solved {
    let m = model(5, 5, 3);
    let visits = VisitCounts::new(m.grid());
    let at = m.grid().center();
    let mut pi = Posterior::uniform_except(m.grid(), &[at]).unwrap();
    pi.update(&m, at, 1).unwrap();
    let state = SearchState::new(&m, MOTION, &pi, at, &visits).unwrap();
    let solve = || {
        let policy = params.clone().validate().unwrap();
        let plan = policy
            .plan(&state, &mut Pcg64Mcg::seed_from_u64(1))
            .unwrap();
        let s = policy.solution(&state).unwrap();
        (
            plan.steps,
            s.value(&state),
            s.alpha_count(),
            s.stage_values.clone(),
        )
    };
    let first = solve();
    let again = std::thread::scope(|s| s.spawn(solve).join().unwrap());
    assert_eq!(first, again);
    first
}

#[test]
fn the_solution_and_the_decisions_are_the_same_in_every_solve() {
    solved_twice_alike(&params(50));
    // Within a round the values at the belief points only fall from stage to stage (a new
    // round adds points, whose values start where the sets put them).
    let one_round = PerseusParams {
        rounds: 1,
        ..params(50)
    };
    let values = solved_twice_alike(&one_round).3;
    assert!(values.len() > 2, "{values:?}");
    assert!(values.windows(2).all(|w| w[1] <= w[0]), "{values:?}");
}

#[test]
fn a_search_from_another_start_or_grid_is_refused() {
    let m = model(5, 5, 3);
    let visits = VisitCounts::new(m.grid());
    let policy = params(5).validate().unwrap();
    let at = m.grid().center();
    let pi = Posterior::uniform_except(m.grid(), &[at]).unwrap();
    let state = SearchState::new(&m, MOTION, &pi, at, &visits).unwrap();
    policy.solution(&state).unwrap();
    let other = Cell::new(0, 0);
    let pi2 = Posterior::uniform_except(m.grid(), &[other]).unwrap();
    let state2 = SearchState::new(&m, MOTION, &pi2, other, &visits).unwrap();
    let err = policy.solution(&state2).unwrap_err().to_string();
    assert!(err.contains("one start per policy"), "{err}");
    let big = model(41, 40, 3);
    let visits = VisitCounts::new(big.grid());
    let at = big.grid().center();
    let pi = Posterior::uniform_except(big.grid(), &[at]).unwrap();
    let state = SearchState::new(&big, MOTION, &pi, at, &visits).unwrap();
    let err = params(5)
        .validate()
        .unwrap()
        .solution(&state)
        .unwrap_err()
        .to_string();
    assert!(err.contains("1640 cells, more than the 1600"), "{err}");
}

#[test]
fn bad_parameters_name_the_key_and_the_value() {
    for (table, key) in [
        ("episodes = 0", "episodes"),
        ("rounds = 0", "rounds"),
        ("rounds = 21", "rounds"),
        ("stages = 0", "stages"),
        ("max_steps = 0", "max_steps"),
        ("exploration = 1.5", "exploration"),
        ("tie_tolerance = 0.1", "tie_tolerance"),
    ] {
        let p: PerseusParams = toml::from_str(table).unwrap();
        let err = p.validate().unwrap_err().to_string();
        assert!(err.contains(key), "{table}: {err}");
    }
    assert!(toml::from_str::<PerseusParams>("first_measurement = \"some\"").is_err());
    let err = toml::from_str::<PerseusParams>("frame = \"world\"")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("world") && err.contains("cell") && err.contains("offset"),
        "{err}"
    );
    // The restricted backup and decisions are the offset frame's: the cell frame refuses
    // them by name, and an unknown value is refused with the choices.
    for key in ["backup", "decision"] {
        let err = toml::from_str::<PerseusParams>(&format!("{key} = \"some\""))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("some") && err.contains("full") && err.contains("cell"),
            "{key}: {err}"
        );
        let p: PerseusParams = toml::from_str(&format!("{key} = \"cell\"")).unwrap();
        let err = p.validate().unwrap_err().to_string();
        assert!(
            err.contains(key) && err.contains("cell") && err.contains("frame = \"offset\""),
            "{key}: {err}"
        );
        let p: PerseusParams =
            toml::from_str(&format!("{key} = \"cell\"\nframe = \"offset\"")).unwrap();
        assert_eq!(p.clone().validate().map(|_| ()), Ok(()), "{key}");
    }
    // Following the best plan is a decision, in either frame, not a backup.
    let err = toml::from_str::<PerseusParams>("backup = \"plan\"")
        .unwrap_err()
        .to_string();
    assert!(err.contains("plan") && err.contains("full"), "{err}");
    for frame in ["cell", "offset"] {
        let p: PerseusParams =
            toml::from_str(&format!("decision = \"plan\"\nframe = \"{frame}\"")).unwrap();
        assert_eq!(p.decision, PerseusDecision::Plan);
        assert_eq!(p.validate().map(|_| ()), Ok(()), "{frame}");
    }
}

/// After either first measurement, the start's value solved with `params` is the
/// brute-force optimum of the 3 x 2 search, to `1e-9`.
fn assert_optimal(params: &PerseusParams) {
    for z0 in 0..2 {
        let (value, exact) = solved_and_optimal(params, z0);
        assert!(
            (value - exact).abs() <= 1e-9,
            "z0 = {z0}: {value} against the optimum {exact}"
        );
    }
}

/// After a first hit, the start's value solved with `params` is above the optimum.
fn assert_above_the_optimum(params: &PerseusParams) {
    let (value, exact) = solved_and_optimal(params, 1);
    assert!(value > exact + 1e-3, "{value} vs the optimum {exact}");
}

/// The stage values of `params` with one round of 20 stages, solved twice alike, which
/// only fall.
fn one_round_falling(params: &PerseusParams) -> Vec<f64> {
    let one_round = PerseusParams {
        rounds: 1,
        stages: 20,
        ..params.clone()
    };
    let values = solved_twice_alike(&one_round).3;
    assert!(values.len() > 2, "{values:?}");
    assert!(values.windows(2).all(|w| w[1] <= w[0]), "{values:?}");
    values
}

fn offset(episodes: usize) -> PerseusParams {
    PerseusParams {
        frame: PerseusFrame::Offset,
        ..params(episodes)
    }
}

#[test]
fn the_offset_frame_reaches_the_brute_force_optimum_on_a_small_grid() {
    // The shared set values plans as if the grid had no walls, which on 3 x 2 no plan
    // gains from (a step off the grid finds nothing and sees less): with the points of 400
    // searches its value of the start is the bounded search's optimum.
    assert_optimal(&offset(400));
    // The companion: one search's points leave it above.
    assert_above_the_optimum(&PerseusParams {
        exploration: 0.0,
        ..offset(1)
    });
}

#[test]
fn the_offset_frame_is_the_same_in_every_solve_and_only_falls() {
    let values = one_round_falling(&offset(50));
    // A different seed draws other points and other stages: the equality above is not
    // one of a solve that ignores its draws.
    let other = PerseusParams {
        seed: 1,
        ..offset(50)
    };
    assert_ne!(one_round_falling(&other), values);
}

/// A field whose rate grows with the robot's column: not a function of the offset.
#[derive(Debug)]
struct Slope;

impl Field for Slope {
    fn rate(&self, source: Cell, at: Cell) -> f64 {
        let d = source.x.abs_diff(at.x) + source.y.abs_diff(at.y);
        (1.0 + 0.1 * at.x as f64) / (1.0 + d as f64)
    }

    fn rate_at_offset(&self, _dx: i64, _dy: i64) -> Option<f64> {
        None
    }
}

#[test]
fn the_offset_frame_refuses_a_field_that_is_not_a_function_of_the_offset() {
    let grid = Grid::new(4, 3).unwrap();
    let m = ObservationModel::new(
        grid,
        Arc::new(Slope),
        Arc::new(TruncatedSensor::new(1.0, 3).unwrap()),
    )
    .unwrap();
    let visits = VisitCounts::new(grid);
    let at = Cell::new(0, 0);
    let pi = Posterior::uniform_except(grid, &[at]).unwrap();
    let state = SearchState::new(&m, MOTION, &pi, at, &visits).unwrap();
    let err = offset(5)
        .validate()
        .unwrap()
        .solution(&state)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("frame = \"offset\"") && err.contains("offset from the robot"),
        "{err}"
    );
    // The cell frame takes it.
    params(5).validate().unwrap().solution(&state).unwrap();
}

#[test]
fn space_aware_infotaxis_is_above_the_optimum_that_the_tree_search_reaches() {
    // The benchmark's physics on 3 x 2 (three hit categories), the robot at the centre of
    // the top row after each first hit: space-aware infotaxis's one step ahead costs it
    // expected steps there, which two steps ahead recover (`examples/optimal_gap.rs`
    // measures the same on 3 x 3 and 4 x 3).
    // Every branch of both policies ends within 7 steps here (the values are the same at 9).
    const DEPTH: u32 = 7;
    let m = model(3, 2, 3);
    let grid = m.grid();
    let at = grid.center();
    let visits = VisitCounts::new(grid);
    let sai = SpaceAwareInfotaxisParams::default().validate().unwrap();
    let tree = TreeSearchParams::default().validate().unwrap();
    let mut sai_gap: f64 = 0.0;
    for z0 in 1..3 {
        let mut pi = Posterior::uniform_except(grid, &[at]).unwrap();
        pi.update(&m, at, z0).unwrap();
        let exact = optimum(&m, &pi, at, DEPTH);
        let by_sai = expected_steps(&sai, &m, (&pi, at, &visits), 0, DEPTH);
        let by_tree = expected_steps(&tree, &m, (&pi, at, &visits), 0, DEPTH);
        assert!(
            exact.is_finite() && exact > 1.0,
            "z0 = {z0}: optimum {exact}"
        );
        // No policy does better than the optimum.
        assert!(by_sai >= exact - 1e-9, "z0 = {z0}: {by_sai} below {exact}");
        assert!(
            by_tree >= exact - 1e-9,
            "z0 = {z0}: {by_tree} below {exact}"
        );
        // The tree search is optimal here.
        assert!(
            by_tree - exact <= 1e-9,
            "z0 = {z0}: tree search {by_tree}, optimum {exact}"
        );
        sai_gap = sai_gap.max((by_sai - exact) / exact);
    }
    // Space-aware infotaxis is not: at least 5% above the optimum after one of the hits.
    assert!(
        sai_gap > 0.05,
        "space-aware infotaxis within {sai_gap} of the optimum"
    );
}

fn offset_cell(episodes: usize) -> PerseusParams {
    PerseusParams {
        backup: PerseusBackup::Cell,
        ..offset(episodes)
    }
}

#[test]
fn the_restricted_backup_reaches_the_brute_force_optimum_on_a_small_grid() {
    // Each backup searches only the alphas best at the points of the successor's cell,
    // plans of the set all the same: on 3 x 2 with the points of 400 searches the start's
    // value is still the optimum, and never below it.
    assert_optimal(&offset_cell(400));
    // The companion: one stage of backups leaves it above (one search's points, the
    // other solves' companion, happen to reach the optimum here).
    assert_above_the_optimum(&PerseusParams {
        stages: 1,
        ..offset_cell(400)
    });
}

#[test]
fn the_restricted_backup_is_the_same_in_every_solve_and_only_falls() {
    let values = one_round_falling(&offset_cell(50));
    // Not the whole set's backup under another name: its stages differ.
    assert_ne!(one_round_falling(&offset(50)), values);
}

#[test]
fn restricted_decisions_follow_the_optimal_policy_on_a_small_grid() {
    // A decision that searches each successor's plans among the alphas best at the last
    // stage's points of its cell: on 3 x 2 with the points of 400 searches, following the
    // decisions through every outcome costs the optimum's expected steps.
    assert_decisions_follow_the_optimum(&PerseusParams {
        decision: PerseusDecision::Cell,
        ..offset_cell(400)
    });
}

/// On 3 x 2 after either first measurement, following the decisions of `params` (200
/// stages) through every outcome costs the optimum's expected steps, to `1e-9`; and the
/// companion: after one stage of backups they cost more, and never less.
fn assert_decisions_follow_the_optimum(params: &PerseusParams) {
    let m = model(3, 2, 2);
    let visits = VisitCounts::new(m.grid());
    let with_stages = |stages| {
        PerseusParams {
            stages,
            ..params.clone()
        }
        .validate()
        .unwrap()
    };
    let (solved, one_stage) = (with_stages(200), with_stages(1));
    let mut companion_gap: f64 = 0.0;
    for z0 in 0..2 {
        let (pi, at) = start(&m, z0);
        let exact = optimum(&m, &pi, at, 9);
        let by_solved = expected_steps(&solved, &m, (&pi, at, &visits), 0, 9);
        assert!(
            (by_solved - exact).abs() <= 1e-9,
            "{params:?}, z0 = {z0}: {by_solved} against the optimum {exact}"
        );
        let by_one = expected_steps(&one_stage, &m, (&pi, at, &visits), 0, 9);
        assert!(by_one >= exact - 1e-9, "z0 = {z0}: {by_one} below {exact}");
        companion_gap = companion_gap.max(by_one - exact);
    }
    assert!(
        companion_gap > 1e-3,
        "{params:?}: one stage within {companion_gap}"
    );
}

#[test]
fn following_the_best_plan_is_the_optimal_policy_on_a_small_grid() {
    // `decision = "plan"` takes the first step of the best alpha at the belief: on 3 x 2
    // with the points of 400 searches, in either frame and with either backup.
    for base in [params(400), offset(400), offset_cell(400)] {
        assert_decisions_follow_the_optimum(&PerseusParams {
            decision: PerseusDecision::Plan,
            ..base
        });
    }
}

#[test]
fn following_the_best_plan_needs_a_certain_detection_and_says_so_before_the_solve() {
    let m = model(3, 2, 2);
    let visits = VisitCounts::new(m.grid());
    let (pi, at) = start(&m, 1);
    let state = SearchState::new(&m, MOTION, &pi, at, &visits)
        .unwrap()
        .with_detection(0.5);
    let policy = PerseusParams {
        decision: PerseusDecision::Plan,
        ..params(400)
    }
    .validate()
    .unwrap();
    let err = policy
        .plan(&state, &mut Pcg64Mcg::seed_from_u64(0))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("decision = \"plan\"")
            && err.contains("needs scenario.detection = 1; this one's 0.5"),
        "{err}"
    );
    // The one-step decisions take it.
    let one_step = params(1).validate().unwrap();
    assert!(
        one_step
            .plan(&state, &mut Pcg64Mcg::seed_from_u64(0))
            .is_ok()
    );
}
