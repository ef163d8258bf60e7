//! A pilot beam search: a good incumbent for branch and bound, early.
//!
//! Depth-first search finds its first plans by diving along the children of best bound,
//! and when the bounds are loose (posterior mass spread over a few cells, long horizons)
//! those dives are poor, so little is pruned for a long time. This beam keeps, level by
//! level, the `width` partial plans whose *pilot* is best: the value of the partial plan
//! plus a greedy completion of it (one dive along the best reward plus DP bound), a value
//! some plan actually reaches. Candidates whose bound does not beat the incumbent are
//! dropped, and two partial plans in one state (see the transposition table) are kept
//! once. The best complete plan of the last level is the result.

use std::collections::HashSet;

use crate::problem::Problem;
use crate::solver::bounds::Bounds;
use crate::solver::transposition::Key;

/// A partial plan of the beam.
#[derive(Debug, Clone)]
struct Partial {
    path: Vec<u32>,
    value: f64,
    counts: Key,
}

/// A candidate of the next level: its pilot value, parent, cell, step reward and hash.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    pilot: f64,
    parent: usize,
    node: u32,
    reward: f64,
    counts: Key,
}

/// The best plan of the beam: its value (summed in plan order, as
/// [`Problem::objective`] does) and its nodes, `x_1..x_I`.
#[derive(Debug, Clone)]
pub(crate) struct Found {
    pub(crate) value: f64,
    pub(crate) path: Vec<u32>,
}

/// What the beam reads from the search.
pub(crate) struct Beam<'a> {
    pub(crate) problem: &'a Problem,
    pub(crate) bounds: &'a mut Bounds,
    pub(crate) coords: &'a [(i32, i32)],
    /// The visits after which a cell's rewards are all zero (the table's caps).
    pub(crate) caps: &'a [u32],
}

impl Beam<'_> {
    /// The best complete plan of a beam of `width` partial plans per level that beats
    /// `floor` (candidates whose bound does not are dropped), if any, and the number of
    /// candidates evaluated.
    pub(crate) fn search(&mut self, width: usize, floor: f64) -> (Option<Found>, u64) {
        let p = self.problem;
        let h = p.horizon();
        let start = p.start_node();
        let mut counts = vec![0u32; p.node_count()];
        let mut level = vec![Partial {
            path: Vec::new(),
            value: 0.0,
            counts: Key::EMPTY,
        }];
        let mut candidates = Vec::new();
        let mut seen = HashSet::new();
        let mut evaluated = 0u64;
        for depth in 0..h {
            let left = h - depth - 1;
            candidates.clear();
            for (parent, partial) in level.iter().enumerate() {
                for &c in &partial.path {
                    counts[c as usize] += 1;
                }
                let node = partial.path.last().map_or(start, |&n| n as usize);
                for &next in p.successors(node) {
                    evaluated += 1;
                    let n = next as usize;
                    let earlier = counts[n];
                    let reward = p.step_reward(n, earlier as usize);
                    let value = partial.value + reward;
                    counts[n] += 1;
                    let (bound, pilot) = if left == 0 {
                        let end = value + p.terminal_reward(n);
                        (end, end)
                    } else {
                        let hot = counts[self.bounds.hot()];
                        let mut bound = value + self.bounds.dp(n, left, hot);
                        if bound > floor {
                            bound = bound.min(
                                value + self.bounds.relaxation(p, n, self.coords[n], left, &counts),
                            );
                        }
                        (bound, value + self.pilot(n, left, &mut counts))
                    };
                    counts[n] -= 1;
                    if bound > floor {
                        let counts = if earlier < self.caps[n] {
                            partial.counts.with_visit(n, earlier)
                        } else {
                            partial.counts
                        };
                        candidates.push(Candidate {
                            pilot,
                            parent,
                            node: next,
                            reward,
                            counts,
                        });
                    }
                }
                for &c in &partial.path {
                    counts[c as usize] -= 1;
                }
            }
            // Best pilot first; the sort is stable, so ties keep the order of parents and
            // moves, and the beam is deterministic.
            candidates.sort_by(|a, b| b.pilot.total_cmp(&a.pilot));
            seen.clear();
            let mut next_level = Vec::with_capacity(width);
            for c in &candidates {
                if next_level.len() == width {
                    break;
                }
                if !seen.insert(c.counts.at(c.node as usize, left)) {
                    continue; // the same state, of no greater value (same bound)
                }
                let parent = &level[c.parent];
                let mut path = Vec::with_capacity(depth + 1);
                path.extend_from_slice(&parent.path);
                path.push(c.node);
                next_level.push(Partial {
                    path,
                    value: parent.value + c.reward,
                    counts: c.counts,
                });
            }
            if next_level.is_empty() {
                return (None, evaluated);
            }
            level = next_level;
        }
        let best = level
            .into_iter()
            .map(|partial| {
                let end = partial.path.last().map_or(start, |&n| n as usize);
                Found {
                    value: partial.value + p.terminal_reward(end),
                    path: partial.path,
                }
            })
            .fold(None::<Found>, |best, f| match best {
                Some(b) if b.value >= f.value => Some(b),
                _ => Some(f),
            });
        (best, evaluated)
    }

    /// The pilot of a partial plan at `node` with `left` steps to go: the value of the
    /// completion that steps, each time, to the successor of the largest step reward plus
    /// DP bound (the first of equals). Leaves `counts` as it found them.
    fn pilot(&self, node: usize, left: usize, counts: &mut [u32]) -> f64 {
        let p = self.problem;
        let hot = self.bounds.hot();
        let mut at = node;
        let mut value = 0.0;
        let mut trail = Vec::with_capacity(left);
        for d in (0..left).rev() {
            let mut best = (f64::NEG_INFINITY, at, 0.0);
            for &s in p.successors(at) {
                let s = s as usize;
                let r = p.step_reward(s, counts[s] as usize);
                let b = r + self.bounds.dp(s, d, counts[hot] + u32::from(s == hot));
                if b > best.0 {
                    best = (b, s, r);
                }
            }
            at = best.1;
            value += best.2;
            counts[at] += 1;
            trail.push(at);
        }
        for &c in &trail {
            counts[c] -= 1;
        }
        value + p.terminal_reward(at)
    }
}
