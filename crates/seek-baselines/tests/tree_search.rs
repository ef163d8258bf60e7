//! The tree search against a brute-force expectimax that materialises every posterior, and
//! its depth-1 case against space-aware infotaxis.

mod common;

use common::*;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use seek_baselines::{LeafValue, SpaceAwareInfotaxis, TreeSearchParams};
use seek_bayes::{ObservationModel, Posterior};
use seek_core::{Cell, Motion, VisitCounts};
use seek_policy::Policy;

/// The brute-force leaf: `D + 2^(H - 1) - 1/2` (at least 0) with unit weights.
fn leaf(t: &OutcomeTerms) -> f64 {
    let h_bits = t.entropy / std::f64::consts::LN_2;
    (t.mean_distance + seek_core::math::exp2(h_bits - 1.0) - 0.5).max(0.0)
}

/// `Q_depth(pi, cell)` by the definition, every posterior built by the estimator's own
/// updates ([`brute_force_terms`]); a branch of probability along the path below `prune` is
/// valued by the leaf, as the policy's docs state.
fn brute_q(
    m: &ObservationModel,
    motion: Motion,
    pi: &Posterior,
    cell: Cell,
    depth: u32,
    reach: f64,
    prune: f64,
) -> f64 {
    let mut q = 1.0;
    for t in brute_force_terms(m, pi, cell, 1.0) {
        let v = if depth == 1 || reach * t.weight < prune {
            leaf(&t)
        } else {
            let mut child = pi.clone();
            child.observe_absence(cell, 1.0).unwrap();
            child.update(m, cell, t.z).unwrap();
            motion
                .successors(m.grid(), cell)
                .map(|(_, next)| {
                    brute_q(m, motion, &child, next, depth - 1, reach * t.weight, prune)
                })
                .fold(f64::INFINITY, f64::min)
        };
        q += t.weight * v;
    }
    q
}

/// A few isotropic-19 beliefs along a walk from the centre with simulated hits.
fn walk_beliefs(m: &ObservationModel, seed: u64, steps: usize) -> Vec<(Posterior, Cell)> {
    let grid = m.grid();
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let start = grid.center();
    let source = Cell::new(
        rand::RngExt::random_range(&mut rng, 3..16),
        rand::RngExt::random_range(&mut rng, 3..16),
    );
    let mut pi = Posterior::uniform_except(grid, &[start]).unwrap();
    pi.update(m, start, 1).unwrap();
    let mut robot = start;
    let mut out = vec![(pi.clone(), robot)];
    let motion = four(false);
    for _ in 0..steps {
        let next: Vec<Cell> = motion.successors(grid, robot).map(|(_, c)| c).collect();
        let to = next[rand::RngExt::random_range(&mut rng, 0..next.len())];
        if to == source {
            break;
        }
        robot = to;
        pi.observe_absence(robot, 1.0).unwrap();
        let z = m.sensor().sample(m.rate(source, robot), &mut rng);
        pi.update(m, robot, z).unwrap();
        out.push((pi.clone(), robot));
    }
    out
}

#[test]
fn root_values_equal_the_brute_force_expectimax() {
    let m = isotropic(19, 1.0, 1.0, 3);
    let motion = four(false);
    let visits = VisitCounts::new(m.grid());
    let mut checked = 0;
    for (depth, prune) in [(1, 0.0), (2, 0.0), (2, 0.05)] {
        let policy = TreeSearchParams {
            depth,
            prune,
            value: LeafValue::Steps,
            ..TreeSearchParams::default()
        }
        .validate()
        .unwrap();
        for seed in 0..3 {
            for (pi, robot) in walk_beliefs(&m, seed, 4) {
                let s = state(&m, &pi, &visits, robot, motion, 1.0);
                for (cell, q) in policy.values(&s).unwrap() {
                    let want = brute_q(&m, motion, &pi, cell, depth, 1.0, prune);
                    // The lookahead's sums against direct posteriors: relative rounding,
                    // amplified by 2^(H - 1) at the leaves (H about 8 bits here).
                    assert!(
                        (q - want).abs() <= 1e-9 * want,
                        "depth {depth} prune {prune} seed {seed} {cell:?}: {q} vs {want}"
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked >= 120, "{checked}");
}

#[test]
fn pruning_acts() {
    // The companion of the brute-force check with a cut: on these beliefs the cut changes
    // some root value, so that check compares two different rules and can fail.
    let m = isotropic(19, 1.0, 1.0, 3);
    let motion = four(false);
    let visits = VisitCounts::new(m.grid());
    let values = |prune| {
        let p = TreeSearchParams {
            depth: 2,
            prune,
            value: LeafValue::Steps,
            ..TreeSearchParams::default()
        }
        .validate()
        .unwrap();
        let mut out = Vec::new();
        for (pi, robot) in walk_beliefs(&m, 0, 4) {
            let s = state(&m, &pi, &visits, robot, motion, 1.0);
            out.extend(p.values(&s).unwrap().into_iter().map(|(_, q)| q));
        }
        out
    };
    let (exact, cut) = (values(0.0), values(0.05));
    assert!(
        exact
            .iter()
            .zip(&cut)
            .any(|(a, b)| (a - b).abs() > 1e-6 * a)
    );
}

#[test]
fn depth_one_with_the_log_leaf_is_space_aware_infotaxis() {
    let m = isotropic(19, 1.0, 1.0, 3);
    let motion = four(false);
    let visits = VisitCounts::new(m.grid());
    let log = TreeSearchParams {
        depth: 1,
        value: LeafValue::Log2,
        ..TreeSearchParams::default()
    }
    .validate()
    .unwrap();
    let steps = TreeSearchParams {
        depth: 1,
        value: LeafValue::Steps,
        ..TreeSearchParams::default()
    }
    .validate()
    .unwrap();
    let sai = SpaceAwareInfotaxis::default();
    let mut rng = Pcg64Mcg::seed_from_u64(0);
    let (mut same, mut steps_differ, mut total) = (0, 0, 0);
    for seed in 0..20 {
        for (pi, robot) in walk_beliefs(&m, seed, 8) {
            let s = state(&m, &pi, &visits, robot, motion, 1.0);
            let want = sai.plan(&s, &mut rng).unwrap().steps;
            same += usize::from(log.plan(&s, &mut rng).unwrap().steps == want);
            steps_differ += usize::from(steps.plan(&s, &mut rng).unwrap().steps != want);
            total += 1;
        }
    }
    assert_eq!(same, total);
    // The companion that must differ: the linear leaf is another policy, and these beliefs
    // are enough to tell the two apart.
    assert!(steps_differ > 0, "{steps_differ} of {total}");
}
