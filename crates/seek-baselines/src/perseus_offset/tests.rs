//! Unit tests of the offset frame's initial plans and of its searches of a set, in blocks
//! and in parallel.

use super::search::ALPHA_BLOCK_BYTES;
use super::*;

/// `alpha` at offset `(dx, dy)` of a grid `w` wide and `h` high.
fn at(alpha: &[f64], w: usize, h: usize, dx: isize, dy: isize) -> f64 {
    let ow = 2 * w as isize - 1;
    alpha[((dy + h as isize - 1) * ow + dx + w as isize - 1) as usize]
}

/// The isotropic-19 plume and sensor (three outcomes) on a 5 x 5 grid.
fn isotropic_5x5() -> ObservationModel {
    ObservationModel::new(
        Grid::new(5, 5).unwrap(),
        std::sync::Arc::new(
            seek_field::PlumeParams::isotropic(1.0, 1.0, 1.0)
                .validate()
                .unwrap(),
        ),
        std::sync::Arc::new(seek_field::TruncatedSensor::new(1.0, 3).unwrap()),
    )
    .unwrap()
}

/// A reproducible stream of test values: each call `draw(k)` gives a whole number below `k`.
fn draws(seed: u64) -> impl FnMut(u64) -> f64 {
    let mut state = seed;
    move |k| {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        ((state >> 33) % k) as f64
    }
}

/// The index (from `first`) and value of the best of the alphas `set` for the weights `w`
/// at robot `x`, by the plain loop: the lowest index among equals.
fn plain_best(sets: &OffsetSets, set: &[f64], first: usize, x: Cell, w: &[f64]) -> (usize, f64) {
    let mut best = (first, f64::INFINITY);
    for (i, alpha) in set.chunks_exact(sets.len).enumerate() {
        let v = sets.dot_at(w, alpha, x);
        if v < best.1 {
            best = (first + i, v);
        }
    }
    best
}

#[test]
fn the_spiral_enters_the_offsets_in_its_order() {
    // Walked by hand: +x 1, +y 1, -x 2, -y 2, +x 3, +y 3, -x 4, -y 4, +x 4 of 5.
    let order = [
        (0, 0),
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
        (-1, 0),
        (-1, -1),
        (0, -1),
        (1, -1),
        (2, -1),
        (2, 0),
        (2, 1),
        (2, 2),
        (1, 2),
        (0, 2),
        (-1, 2),
        (-2, 2),
        (-2, 1),
        (-2, 0),
        (-2, -1),
        (-2, -2),
        (-1, -2),
        (0, -2),
        (1, -2),
        (2, -2),
    ];
    let spiral = spiral_alpha(3, 3);
    assert_eq!(spiral.len(), 25);
    for (t, (dx, dy)) in order.into_iter().enumerate() {
        assert_eq!(at(&spiral, 3, 3, dx, dy), t as f64, "offset ({dx}, {dy})");
    }
}

#[test]
fn the_initial_plans_walk_to_their_offset_then_spiral() {
    let (set, outside) = initial_set(3, 3);
    let len = 25;
    // Offsets of even coordinates in [-2, 2]^2, y-major: (2, -2) is the third.
    assert_eq!(set.len(), 9 * len);
    let plan = &set[2 * len..3 * len];
    // The walk: +x to (2, 0), then -y to (2, -2).
    for ((dx, dy), t) in [((1, 0), 1.0), ((2, 0), 2.0), ((2, -1), 3.0), ((2, -2), 4.0)] {
        assert_eq!(at(plan, 3, 3, dx, dy), t, "walk ({dx}, {dy})");
    }
    // Then the spiral from (2, -2): (1, -1) is its (-1, +1), entered at step 4;
    // (1, -2) its (-1, 0), step 5; (0, -1) its (-2, +1), step 17.
    assert_eq!(at(plan, 3, 3, 1, -1), 8.0);
    assert_eq!(at(plan, 3, 3, 1, -2), 9.0);
    assert_eq!(at(plan, 3, 3, 0, -1), 21.0);
    // The start is never entered again.
    assert_eq!(at(plan, 3, 3, 0, 0), outside);
    assert_eq!(outside, set.iter().copied().fold(0.0, f64::max));
    assert!(outside > 21.0);
}

#[test]
fn the_search_in_blocks_finds_what_a_search_query_by_query_finds() {
    let model = isotropic_5x5();
    let mut sets = OffsetSets::new(&model, 1.0).unwrap();
    let len = sets.len;
    let per_block = ALPHA_BLOCK_BYTES / (len * 8);
    // Small integers, so that many alphas tie at a query: the lowest index must win.
    let mut draw = draws(7);
    let count = 2 * per_block + 5;
    sets.alphas = (0..count * len).map(|_| draw(3)).collect();
    let queries: Vec<(Cell, Vec<f64>)> = (0..6)
        .map(|q| {
            (
                Cell::new(q % 5, (3 * q) % 5),
                (0..25).map(|_| draw(2)).collect(),
            )
        })
        .collect();
    let refs: Vec<(Cell, &[f64])> = queries.iter().map(|(x, w)| (*x, &w[..])).collect();
    for from in [0, 3, per_block + 1] {
        let set = &sets.alphas[from * len..];
        let naive: Vec<(usize, f64)> = refs
            .iter()
            .map(|(x, w)| plain_best(&sets, set, from, *x, w))
            .collect();
        assert_eq!(sets.best_of_set(&refs, set, from), naive, "from {from}");
    }
    // Fractional values, whose sums round: the vector engine's bits are the scalar code's.
    let naive = |sets: &OffsetSets, refs: &[(Cell, &[f64])]| -> Vec<(usize, f64)> {
        refs.iter()
            .map(|(x, w)| plain_best(sets, &sets.alphas, 0, *x, w))
            .collect()
    };
    sets.alphas = (0..count * len)
        .map(|_| draw(1 << 20) / 3.0 + 0.1)
        .collect();
    let fractional: Vec<(Cell, Vec<f64>)> = queries
        .iter()
        .map(|(x, _)| (*x, (0..25).map(|_| draw(1 << 20) / 7.0 + 0.01).collect()))
        .collect();
    let refs: Vec<(Cell, &[f64])> = fractional.iter().map(|(x, w)| (*x, &w[..])).collect();
    let found = sets.best_of_set(&refs, &sets.alphas, 0);
    assert_eq!(found, naive(&sets, &refs));
    // The companion: a best alpha past the first block is found there, not in the first.
    let mut with_last = sets.alphas.clone();
    with_last.extend_from_slice(&vec![-1.0; len]);
    let found = sets.best_of_set(&refs, &with_last, 0);
    assert!(found.iter().all(|&(i, _)| i == count), "{found:?}");
}

#[test]
fn the_parallel_searches_find_what_the_plain_loops_find_in_one_chunk_or_many() {
    let model = isotropic_5x5();
    let mut sets = OffsetSets::new(&model, 1.0).unwrap();
    let len = sets.len;
    let mut draw = draws(11);
    // Small integers, so that alphas in different chunks tie: the lowest index must win.
    let count = 2_000;
    sets.alphas = (0..count * len).map(|_| draw(4)).collect();
    let cell = |q: usize| Cell::new(q % 5, (3 * q) % 5);
    let queries: Vec<(Cell, Vec<f64>)> = (0..12)
        .map(|q| (cell(q), (0..25).map(|_| draw(2)).collect()))
        .collect();
    let naive_best = |(x, w): &(Cell, Vec<f64>)| plain_best(&sets, &sets.alphas, 0, *x, w);
    // One query searches the set in one chunk (2,000 alphas of 25 products, under the
    // products worth a thread); twelve in one chunk per core.
    for n in [1, 12] {
        let expected: Vec<(usize, f64)> = queries[..n].iter().map(naive_best).collect();
        assert_eq!(sets.argmins(&queries[..n]), expected, "{n} queries");
        assert!(expected.iter().any(|&(i, _)| i > 0), "{expected:?}");
    }
    let points: Vec<(usize, Vec<f64>)> = (0..6_000)
        .map(|k| (k % 25, (0..25).map(|_| draw(1 << 20) / 7.0).collect()))
        .collect();
    // Three points are one chunk; 6,000 are one chunk per core.
    let alpha = &sets.alphas[5 * len..6 * len];
    for which in [vec![3, 1, 4], (0..points.len()).rev().collect::<Vec<_>>()] {
        let expected: Vec<f64> = which
            .iter()
            .map(|&j| sets.dot_at(&points[j].1, alpha, sets.grid.cell(points[j].0)))
            .collect();
        assert_eq!(sets.values_of(&points, &which, alpha), expected);
    }
}

#[test]
fn the_packed_candidates_give_what_the_plain_loop_gives_over_each_list() {
    let model = isotropic_5x5();
    let mut sets = OffsetSets::new(&model, 1.0).unwrap();
    let len = sets.len;
    let grid = sets.grid;
    let mut draw = draws(13);
    let count = 40;
    // Lists of every length from none to nine (a last group of one to four lanes), in
    // increasing order with gaps.
    let lists: Vec<Vec<usize>> = (0..grid.len())
        .map(|c| (0..c % 10).map(|k| 4 * k + c % 3).collect())
        .collect();
    let plain = |sets: &OffsetSets, x: Cell, w: &[f64]| -> (usize, f64) {
        let list = &lists[grid.index(x)];
        if list.is_empty() {
            return plain_best(sets, &sets.alphas, 0, x, w);
        }
        let mut best = (list[0], f64::INFINITY);
        for &i in list {
            let v = sets.dot_at(w, &sets.alphas[i * len..(i + 1) * len], x);
            if v < best.1 {
                best = (i, v);
            }
        }
        best
    };
    // Small whole numbers, from 1, so that alphas tie (the lowest index must win) and a
    // padded lane, of value 0, would win if it were compared; then fractions, whose sums
    // round.
    fn small(draw: &mut dyn FnMut(u64) -> f64) -> f64 {
        draw(3) + 1.0
    }
    fn fraction(draw: &mut dyn FnMut(u64) -> f64) -> f64 {
        draw(1 << 20) / 3.0 + 0.1
    }
    let mut ties = 0;
    for value in [small, fraction] {
        sets.alphas = (0..count * len).map(|_| value(&mut draw)).collect();
        let candidates = sets.pack(lists.clone());
        let queries: Vec<(Cell, Vec<f64>)> = grid
            .cells()
            .map(|x| (x, (0..grid.len()).map(|_| value(&mut draw)).collect()))
            .collect();
        let expected: Vec<(usize, f64)> =
            queries.iter().map(|(x, w)| plain(&sets, *x, w)).collect();
        assert_eq!(sets.candidate_bests(&queries, &candidates), expected);
        // Lists whose best value another of their alphas shares, after it.
        ties += queries
            .iter()
            .zip(&expected)
            .filter(|((x, w), (i, v))| {
                lists[grid.index(*x)].iter().any(|&j| {
                    j > *i && sets.dot_at(w, &sets.alphas[j * len..(j + 1) * len], *x) == *v
                })
            })
            .count();
        // Where a list has a later best, the packed search finds it there.
        assert!(
            expected
                .iter()
                .zip(&lists)
                .any(|(&(i, _), list)| list.len() > 4 && i != list[0]),
            "{expected:?}"
        );
    }
    assert!(ties > 0, "no list's best is tied");
}

#[test]
fn a_plans_first_step_is_the_step_its_backup_took_and_a_decision_keeps_to_the_grid() {
    let model = isotropic_5x5();
    let grid = model.grid();
    let motion = Motion::new(seek_core::Connectivity::Four, false);
    let mut sets = OffsetSets::new(&model, 1.0).unwrap();
    let len = sets.len;
    // The initial plans' first steps, by their construction: towards their offset along
    // x, then y; the spiral's first step (+x) for the offset 0.
    let (w, h) = (5_isize, 5_isize);
    let mut steps: Vec<(isize, isize)> = Vec::new();
    for cy in (-(h - 1)..h).filter(|c| c % 2 == 0) {
        for cx in (-(w - 1)..w).filter(|c| c % 2 == 0) {
            steps.push(match (cx.signum(), cy.signum()) {
                (0, 0) => (1, 0),
                (0, sy) => (0, sy),
                (sx, _) => (sx, 0),
            });
        }
    }
    assert_eq!(steps.len(), sets.alpha_count());
    let mut state: u64 = 11;
    let mut belief = |robot: Cell| -> Vec<f64> {
        let mut b: Vec<f64> = (0..grid.len())
            .map(|_| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1);
                ((state >> 33) % 1000) as f64 + 1.0
            })
            .collect();
        b[grid.index(robot)] = 0.0;
        let sum: f64 = b.iter().sum();
        b.iter().map(|v| v / sum).collect()
    };
    // Backups at beliefs all over the grid; each one's step, found apart from the backup
    // as the successor of least one-step value, is the first step read from its alpha.
    for k in 0..60 {
        let x = Cell::new(k % 5, (k / 5 + 2 * k) % 5);
        let b = belief(x);
        let (_, _, alpha) = sets.backup(x, &b, motion, None);
        let nexts: Vec<Cell> = motion.successors(grid, x).map(|(_, c)| c).collect();
        let q = sets.step_values(&nexts, &b, Backup::Full);
        let best = (0..nexts.len()).fold(0, |i, j| if q[j] < q[i] { j } else { i });
        sets.alphas.extend_from_slice(&alpha);
        steps.push((
            nexts[best].x as isize - x.x as isize,
            nexts[best].y as isize - x.y as isize,
        ));
    }
    for (i, &(dx, dy)) in steps.iter().enumerate() {
        let m = sets.first_step(i, motion);
        assert_eq!(
            (isize::from(m.dx), isize::from(m.dy)),
            (dx, dy),
            "alpha {i}"
        );
    }
    // A plan better than all of them wherever it can be followed: a step west, then 2
    // steps to any source (its value 1 at the offset west, 2 at every other).
    let mut west = vec![2.0; len];
    west[((h - 1) * sets.ow as isize + w - 2) as usize] = 1.0;
    sets.alphas.extend_from_slice(&west);
    steps.push((-1, 0));
    assert_eq!(
        sets.first_step(steps.len() - 1, motion),
        seek_core::Move::WEST
    );
    // A decision at every cell takes the best plan whose first step stays on the grid
    // there: the plan west at every cell but the west column's, where it is passed over.
    let mut passed_over = 0;
    for x in grid.cells() {
        for _ in 0..8 {
            let b = belief(x);
            let on_grid = |i: usize| {
                let (dx, dy) = steps[i];
                let (nx, ny) = (x.x as isize + dx, x.y as isize + dy);
                ((0..w).contains(&nx) && (0..h).contains(&ny))
                    .then(|| Cell::new(nx as usize, ny as usize))
            };
            let mut best: Option<(usize, f64)> = None;
            let mut best_of_all = (0, f64::INFINITY);
            for i in 0..steps.len() {
                let v = sets.dot_at(&b, &sets.alphas[i * len..(i + 1) * len], x);
                if v < best_of_all.1 {
                    best_of_all = (i, v);
                }
                if on_grid(i).is_some() && best.is_none_or(|(_, bv)| v < bv) {
                    best = Some((i, v));
                }
            }
            let (i, v) = best.unwrap();
            assert_eq!(sets.plan_step(x, &b, motion), (on_grid(i).unwrap(), v));
            if on_grid(best_of_all.0).is_none() {
                passed_over += 1;
            }
            assert_eq!(best_of_all.0, steps.len() - 1, "at {x:?}");
        }
    }
    assert_eq!(passed_over, 5 * 8, "the west column's decisions");
}

/// `count` beliefs at cells all over `grid`: every cell but the robot's of positive mass,
/// drawn from `seed`.
fn beliefs(grid: Grid, count: usize, seed: u64) -> Vec<(usize, Vec<f64>)> {
    let mut draw = draws(seed);
    (0..count)
        .map(|_| {
            let x = draw(grid.len() as u64) as usize;
            // Mass on a few cells or on all, so that some beliefs are sharp.
            let spread = 1 + draw(grid.len() as u64) as usize;
            let mut b = vec![0.0; grid.len()];
            for _ in 0..spread {
                b[draw(grid.len() as u64) as usize] += draw(1000) + 1.0;
            }
            b[x] = 0.0;
            if b.iter().all(|&v| v == 0.0) {
                b[(x + 1) % grid.len()] = 1.0;
            }
            let sum: f64 = b.iter().sum();
            (x, b.iter().map(|v| v / sum).collect())
        })
        .collect()
}

/// The offset frame's sets on the isotropic 5 x 5 grid after `stages` stages on `points`,
/// with the plans kept or not.
fn solved(points: &[(usize, Vec<f64>)], stages: usize, plans: bool, backup: Backup) -> OffsetSets {
    let model = isotropic_5x5();
    let mut sets = OffsetSets::new(&model, 1.0).unwrap();
    if plans {
        sets.keep_plans();
    }
    let params = PerseusParams {
        stages,
        frame: crate::PerseusFrame::Offset,
        backup,
        seed: 5,
        ..PerseusParams::default()
    };
    let motion = Motion::new(seek_core::Connectivity::Four, false);
    let firsts: Vec<usize> = (0..points.len()).collect();
    sets.solve_round(
        &params,
        Stages { round: 0, from: 0 },
        motion,
        points,
        &firsts,
        |_, _, _| false,
    );
    sets
}

#[test]
fn keeping_the_plans_changes_no_bit_of_the_solve_and_they_give_every_alpha_back() {
    let grid = isotropic_5x5().grid();
    let points = beliefs(grid, 120, 3);
    for backup in [Backup::Full, Backup::Cell] {
        let plain = solved(&points, 25, false, backup);
        let kept = solved(&points, 25, true, backup);
        let bits = |v: &[f64]| v.iter().map(|a| a.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&plain.alphas), bits(&kept.alphas), "{backup:?}");
        assert_eq!(plain.progress, kept.progress, "{backup:?}");
        assert_eq!(plain.by_cell, kept.by_cell, "{backup:?}");
        let plans = kept.plans().unwrap();
        let closed = kept.decision_set();
        let len = kept.len;
        assert_eq!(closed.len(), plans.node_count() * len);
        assert!(
            plans.node_count() > kept.alpha_count(),
            "{backup:?}: {} nodes for {} alphas: no continuation outside the set",
            plans.node_count(),
            kept.alpha_count()
        );
        // Every alpha of the set is its plan's vector, recomputed from the plan's step
        // and continuations, to the bit.
        for (i, &n) in plans.of_set().iter().enumerate() {
            let n = n as usize;
            assert_eq!(
                bits(&closed[n * len..(n + 1) * len]),
                bits(&kept.alphas[i * len..(i + 1) * len]),
                "{backup:?}: alpha {i}"
            );
        }
        // Closed: every continuation is an earlier node of the closed set; and nothing
        // kept is unreached from the set.
        let outcomes = kept.outcomes;
        let mut reached = vec![false; plans.node_count()];
        reached[..kept.initial].fill(true);
        for &n in plans.of_set() {
            reached[n as usize] = true;
        }
        for n in (kept.initial..plans.node_count()).rev() {
            let k = n - kept.initial;
            for &c in &plans.next()[k * outcomes..(k + 1) * outcomes] {
                assert!((c as usize) < n, "{backup:?}: node {n} continues with {c}");
                if reached[n] {
                    reached[c as usize] = true;
                }
            }
        }
        assert!(
            reached.iter().all(|&r| r),
            "{backup:?}: a node no alpha reaches"
        );
    }
}

/// The beliefs among `tests` where the decision on `sets` breaks the promise of its plan:
/// the best plan is a backup's (not an initial plan) whose first step stays on the grid,
/// and the value expected after that step, `Q(x') = 1 + sum_z min_i w_z . alpha_i`, is
/// above the plan's `b . alpha` (to a relative `1e-12`), which is `1 + sum_z w_z .
/// alpha_z` over the plan's own continuations. Returns the beliefs checked and those
/// broken.
fn broken_promises(sets: &OffsetSets, tests: &[(usize, Vec<f64>)]) -> (usize, usize) {
    let motion = Motion::new(seek_core::Connectivity::Four, false);
    let set = sets.decision_set();
    let (mut checked, mut broken) = (0, 0);
    for (x, b) in tests {
        let x = sets.grid.cell(*x);
        let (i, value) = sets.best_of_set(&[(x, b)], set, 0)[0];
        if i < sets.initial {
            // An initial plan, whose continuations (walk to an odd offset, or go on with
            // the spiral from its middle) no set holds.
            continue;
        }
        let Some(next) = sets
            .first_move(&set[i * sets.len..(i + 1) * sets.len], motion)
            .apply(sets.grid, x)
        else {
            continue;
        };
        assert_eq!(sets.plan_step(x, b, motion), (next, value));
        checked += 1;
        let after = sets.step_values(&[next], b, Backup::Full)[0];
        if after > value * (1.0 + 1e-12) {
            broken += 1;
        }
    }
    (checked, broken)
}

#[test]
fn on_the_closed_set_a_decision_keeps_its_plans_promise_and_on_the_set_alone_it_does_not() {
    let grid = isotropic_5x5().grid();
    let points = beliefs(grid, 120, 3);
    let tests = beliefs(grid, 3000, 17);
    let kept = solved(&points, 25, true, Backup::Cell);
    let (checked, broken) = broken_promises(&kept, &tests);
    assert!(
        checked > 2000,
        "{checked} beliefs whose best plan stays on the grid"
    );
    assert_eq!(
        broken, 0,
        "{broken} of {checked} promises broken on the closed set"
    );
    // The same solve without its continuations: the decisions of the set alone break
    // their plans' promises at some beliefs (what the closure mends).
    let plain = solved(&points, 25, false, Backup::Cell);
    let (checked, broken) = broken_promises(&plain, &tests);
    assert!(
        broken * 20 > checked,
        "only {broken} of {checked} promises broken on the set alone"
    );
}

#[test]
fn plans_out_of_shape_are_refused_with_what_is_wrong() {
    // Two initial plans, two outcomes; plan 2 continues with 0 and 1, plan 3 with 2 and 0.
    let good = || (vec![(1, 0), (0, -1)], vec![0, 1, 2, 0], vec![0, 1, 3]);
    let (steps, next, of_set) = good();
    let plans = Plans::from_parts(2, 2, steps, next, of_set, 3).unwrap();
    assert_eq!(plans.node_count(), 4);
    let refused = |(steps, next, of_set): (Vec<(i8, i8)>, Vec<u32>, Vec<u32>), alphas| {
        Plans::from_parts(2, 2, steps, next, of_set, alphas).unwrap_err()
    };
    let (steps, _, of_set) = good();
    let err = refused((steps, vec![0, 1, 2], of_set), 3);
    assert!(err.contains("3 continuations for 2 made plans"), "{err}");
    let (steps, _, of_set) = good();
    let err = refused((steps, vec![0, 1, 3, 0], of_set), 3);
    assert!(
        err.contains("plan 3 continues with a plan not made before it"),
        "{err}"
    );
    let (_, next, of_set) = good();
    let err = refused((vec![(1, 0), (2, 0)], next, of_set), 3);
    assert!(err.contains("the step (2, 0)"), "{err}");
    let (steps, next, _) = good();
    let err = refused((steps, next, vec![0, 1, 4]), 3);
    assert!(err.contains("among 4"), "{err}");
    let (steps, next, of_set) = good();
    let err = refused((steps, next, of_set), 4);
    assert!(err.contains("the set has 4 alphas"), "{err}");
}
