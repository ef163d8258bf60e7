//! Unit tests of the offset frame's initial plans.

use super::*;

/// `alpha` at offset `(dx, dy)` of a grid `w` wide and `h` high.
fn at(alpha: &[f64], w: usize, h: usize, dx: isize, dy: isize) -> f64 {
    let ow = 2 * w as isize - 1;
    alpha[((dy + h as isize - 1) * ow + dx + w as isize - 1) as usize]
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
