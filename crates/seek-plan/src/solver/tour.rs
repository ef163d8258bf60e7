//! The tour bound: exact decay at a few hot cells, exact travel between them.
//!
//! When the posterior is spread over a few nearby cells, the best plans tour among them,
//! and the other bounds are loose in opposite ways: the DP over (cell, depth) knows the
//! travel but not the decay of revisits, the matroid relaxation knows the decay but not
//! the travel, so both value a detour to a second cell as if it were free. This bound keeps
//! both for the `K` cells of largest reward (the *hot* set `H`) and prices every other step
//! at a flat `lambda`:
//!
//! a completion of `d` steps from `x` is a sequence of visits to hot cells separated by
//! runs of other steps, and a run from `a` to hot cell `b` has at least
//! `max(dist(a, b), 1) - 1` steps. A visit to hot cell `c` after `m` earlier ones is worth
//! at most `env(c, m)` (the running maximum of its rewards over later visits). Every other
//! step is worth at most `lambda` plus the excess `(env(y, j) - lambda)^+` of the visit it
//! makes, and the excesses a completion collects are at most the `d` largest remaining ones
//! within reach (the relaxation's argument). After the last hot visit the terminal reward
//! is at most the largest one within the steps left.
//!
//! A DP over (hot cell, steps left, visit counts of the hot cells), built once per problem,
//! maximises over all such sequences. A run longer than the shortest never helps in it, as
//! one more step is always worth at least `lambda` there, so it only tries the shortest.
//! Counts are capped where `env` falls to `lambda`: later visits are worth no more than any
//! other step. The table has `K (I + 1) prod_c (cap_c + 1)` entries, each the maximum over
//! `K` moves, so `K` is the largest that fits a budget of work, which the search raises as
//! it runs (see [`BranchAndBound`](crate::BranchAndBound)). Like the other bounds it reads
//! the reward tables only, so it holds for any reward term.

use seek_core::Connectivity;

use crate::problem::Problem;

/// The most entries of the table (8 bytes each).
const MAX_ENTRIES: usize = 1 << 21;

/// The most hot cells.
const MAX_HOT: usize = 16;

/// `lambda` is this fraction of the largest first-visit reward outside `H`: the excesses
/// above it are few and counted exactly, and the hot counts stay few.
const LAMBDA_FRACTION: f64 = 0.25;

/// How many of the largest excesses are kept, as `EXTRA_PER_STEP * I + EXTRA_FIXED`; the
/// rest are bounded by the largest of them.
const EXTRA_PER_STEP: usize = 6;
const EXTRA_FIXED: usize = 32;

/// One positive excess of a visit to a cell outside `H`.
#[derive(Debug, Clone, Copy)]
struct Extra {
    excess: f64,
    node: u32,
    /// The plan visit it is the excess of.
    j: u32,
    /// Window coordinates relative to the start.
    x: i32,
    y: i32,
}

/// The hot set, `lambda` and the caps for a given `K`.
#[derive(Debug, Clone, PartialEq)]
struct Choice {
    hot: Vec<usize>,
    lambda: f64,
    cap: Vec<u32>,
    levels: usize,
}

/// The precomputed tour bound of one problem.
#[derive(Debug)]
pub(crate) struct TourBound {
    /// The hot cells (nodes), by decreasing first-visit reward.
    hot: Vec<usize>,
    /// Their window coordinates relative to the start.
    hot_at: Vec<(i32, i32)>,
    /// Position of each node in `hot`, or `u8::MAX`.
    slot: Vec<u8>,
    /// The capped visit counts of each hot cell: `0..=cap`.
    cap: Vec<u32>,
    /// Stride of each hot cell's count in the level index.
    stride: Vec<usize>,
    /// Number of levels, `prod (cap + 1)`.
    levels: usize,
    /// The price of a step outside `H`.
    lambda: f64,
    /// `env(x, j)` at `x * h + j`.
    env: Vec<f64>,
    h: usize,
    n: usize,
    eight: bool,
    /// Fewest steps from hot cell `a` to hot cell `b`, `max(dist, 1)`, at `a * K + b`.
    hops: Vec<usize>,
    /// Largest terminal reward reachable from `x` in at most `t` steps, at `t * n + x`.
    terminal: Vec<f64>,
    /// `V(c, t, level)` at `(t * levels + level) * K + c`: the best of the rest after a
    /// visit to hot cell `c` with `t` steps left and the hot counts of `level`.
    table: Vec<f64>,
    /// Every positive excess of a cell outside `H` (a plan with no visits yet).
    excess: f64,
    /// The largest excesses, largest first (ties: node, then visit).
    extras: Vec<Extra>,
    /// The largest excess not in `extras` (`0` if none).
    tail: f64,
}

impl TourBound {
    /// The bound of `p` with the largest `K >= 2` whose table costs at most `work`
    /// (entries times `K`), or `None` if not even two hot cells fit, or if the choice is
    /// `same`'s (nothing to rebuild).
    pub(crate) fn new(p: &Problem, work: usize, same: Option<&Self>) -> Option<Self> {
        let n = p.node_count();
        let h = p.horizon();
        let start = p.start_node();
        let dist: Vec<usize> = (0..n).map(|x| p.steps_between(start, x)).collect();
        let mut env = vec![f64::NEG_INFINITY; n * h];
        for x in 0..n {
            let mut m = f64::NEG_INFINITY;
            let rewards = p.step_rewards(x);
            for j in (0..h).rev() {
                m = m.max(rewards[j]);
                env[x * h + j] = m;
            }
        }
        // A cell `dist` moves away receives at most `I + 1 - max(dist, 1)` plan visits.
        let visits = |x: usize| h + 1 - dist[x].max(1);
        let mut order: Vec<usize> = (0..n).filter(|&x| dist[x] <= h).collect();
        order.sort_by(|&a, &b| env[b * h].total_cmp(&env[a * h]).then(a.cmp(&b)));
        let choose = |k: usize| -> Option<Choice> {
            let lambda = order
                .get(k)
                .map_or(0.0, |&y| (LAMBDA_FRACTION * env[y * h]).max(0.0));
            let hot = order.get(..k)?.to_vec();
            if !hot.iter().all(|&c| env[c * h] > lambda) {
                return None; // a hot cell no better than any other step
            }
            let cap: Vec<u32> = hot
                .iter()
                .map(|&c| {
                    (0..visits(c))
                        .take_while(|&j| env[c * h + j] > lambda)
                        .count() as u32
                })
                .collect();
            let levels = cap
                .iter()
                .try_fold(1usize, |acc, &c| acc.checked_mul(c as usize + 1))?;
            let entries = levels.checked_mul(k * (h + 1))?;
            (entries <= MAX_ENTRIES && entries.saturating_mul(k) <= work).then_some(Choice {
                hot,
                lambda,
                cap,
                levels,
            })
        };
        // Tables grow with K: the largest that fits is the last before the first that
        // does not.
        let choice = (2..=MAX_HOT).map_while(choose).last()?;
        if same.is_some_and(|s| s.hot == choice.hot && s.lambda == choice.lambda) {
            return None;
        }
        let Choice {
            hot,
            lambda,
            cap,
            levels,
        } = choice;
        let k = hot.len();
        let mut stride = vec![0; k];
        let mut acc = 1;
        for i in 0..k {
            stride[i] = acc;
            acc *= cap[i] as usize + 1;
        }
        let mut slot = vec![u8::MAX; n];
        for (i, &c) in hot.iter().enumerate() {
            slot[c] = i as u8;
        }
        let mut hops = vec![0; k * k];
        for a in 0..k {
            for b in 0..k {
                hops[a * k + b] = p.steps_between(hot[a], hot[b]).max(1);
            }
        }
        let terminal = terminal_within(p);
        let origin = p.cell(start);
        let hot_at = hot
            .iter()
            .map(|&c| {
                let cell = p.cell(c);
                (
                    cell.x as i32 - origin.x as i32,
                    cell.y as i32 - origin.y as i32,
                )
            })
            .collect();
        // The excesses of the cells outside `H` that a plan can reach.
        let mut extras = Vec::new();
        let mut excess = 0.0;
        for x in (0..n).filter(|&x| slot[x] == u8::MAX && dist[x] <= h) {
            let c = p.cell(x);
            for j in 0..visits(x) {
                let e = env[x * h + j] - lambda;
                if e > 0.0 {
                    excess += e;
                    extras.push(Extra {
                        excess: e,
                        node: x as u32,
                        j: j as u32,
                        x: c.x as i32 - origin.x as i32,
                        y: c.y as i32 - origin.y as i32,
                    });
                }
            }
        }
        extras.sort_by(|a, b| {
            b.excess
                .total_cmp(&a.excess)
                .then(a.node.cmp(&b.node))
                .then(a.j.cmp(&b.j))
        });
        let keep = EXTRA_PER_STEP * h + EXTRA_FIXED;
        let tail = extras.get(keep).map_or(0.0, |e| e.excess);
        extras.truncate(keep);
        // V over increasing t: a state only reads states with fewer steps left.
        let mut table = vec![f64::NEG_INFINITY; (h + 1) * levels * k];
        let mut counts = vec![0u32; k];
        for t in 0..=h {
            for level in 0..levels {
                let mut rest = level;
                for i in 0..k {
                    counts[i] = (rest % (cap[i] as usize + 1)) as u32;
                    rest /= cap[i] as usize + 1;
                }
                for a in 0..k {
                    let mut best = lambda * t as f64 + terminal[t * n + hot[a]];
                    for b in 0..k {
                        let s = hops[a * k + b];
                        if s > t {
                            continue;
                        }
                        let m = counts[b];
                        let next = if m < cap[b] { level + stride[b] } else { level };
                        let v = lambda * (s - 1) as f64
                            + env[hot[b] * h + (m as usize).min(h - 1)]
                            + table[((t - s) * levels + next) * k + b];
                        best = best.max(v);
                    }
                    table[(t * levels + level) * k + a] = best;
                }
            }
        }
        Some(Self {
            hot,
            hot_at,
            slot,
            cap,
            stride,
            levels,
            lambda,
            env,
            h,
            n,
            eight: p.motion().connectivity == Connectivity::Eight,
            hops,
            terminal,
            table,
            excess,
            extras,
            tail,
        })
    }

    /// The level index and the excess of a plan with no visits yet.
    pub(crate) fn empty(&self) -> (usize, f64) {
        (0, self.excess)
    }

    /// How a visit to `node` after `earlier` plan visits changes the level index and the
    /// total excess: `(level step, excess spent)`.
    #[inline]
    pub(crate) fn visit(&self, node: usize, earlier: u32) -> (usize, f64) {
        match self.slot[node] {
            u8::MAX => {
                let j = earlier as usize;
                let e = if j < self.h {
                    self.env[node * self.h + j] - self.lambda
                } else {
                    0.0
                };
                (0, e.max(0.0))
            }
            i => {
                let i = usize::from(i);
                (usize::from(earlier < self.cap[i]) * self.stride[i], 0.0)
            }
        }
    }

    /// The bound on `d` more steps from `x` (at `(ax, ay)` in window coordinates) of a plan
    /// with the hot counts of `level`, visit counts `earlier` and total excess `excess`.
    #[inline]
    pub(crate) fn bound(
        &self,
        x: usize,
        (ax, ay): (i32, i32),
        d: usize,
        level: usize,
        earlier: &[u32],
        excess: f64,
    ) -> f64 {
        let k = self.hot.len();
        let mut best = self.lambda * d as f64 + self.terminal[d * self.n + x];
        let here = self.slot[x];
        for (b, &c) in self.hot.iter().enumerate() {
            let s = if here == u8::MAX {
                self.steps((ax, ay), self.hot_at[b]).max(1)
            } else {
                self.hops[usize::from(here) * k + b]
            };
            if s > d {
                continue;
            }
            let m = earlier[c];
            let next = if m < self.cap[b] {
                level + self.stride[b]
            } else {
                level
            };
            let v = self.lambda * (s - 1) as f64
                + self.env[c * self.h + (m as usize).min(self.h - 1)]
                + self.table[((d - s) * self.levels + next) * k + b];
            best = best.max(v);
        }
        best + self.local_excess((ax, ay), d, earlier).min(excess)
    }

    /// Fewest steps between two cells given in window coordinates.
    #[inline]
    fn steps(&self, (ax, ay): (i32, i32), (bx, by): (i32, i32)) -> usize {
        let (dx, dy) = ((ax - bx).unsigned_abs(), (ay - by).unsigned_abs());
        (if self.eight { dx.max(dy) } else { dx + dy }) as usize
    }

    /// The `d` largest remaining excesses within `d` steps of `(ax, ay)`.
    fn local_excess(&self, (ax, ay): (i32, i32), d: usize, earlier: &[u32]) -> f64 {
        let mut sum = 0.0;
        let mut k = 0;
        for e in &self.extras {
            if k == d {
                return sum;
            }
            if e.j < earlier[e.node as usize] {
                continue; // spent already
            }
            if self.steps((ax, ay), (e.x, e.y)) <= d {
                sum += e.excess;
                k += 1;
            }
        }
        sum + (d - k) as f64 * self.tail
    }
}

/// The largest terminal reward reachable from each node in at most `t` steps, at
/// `t * n + x`: non-decreasing in `t`, as the tour DP needs.
fn terminal_within(p: &Problem) -> Vec<f64> {
    let n = p.node_count();
    let h = p.horizon();
    let mut exact: Vec<f64> = (0..n).map(|x| p.terminal_reward(x)).collect();
    let mut next = vec![0.0; n];
    let mut within = vec![f64::NEG_INFINITY; (h + 1) * n];
    within[..n].copy_from_slice(&exact);
    for t in 1..=h {
        for (x, slot) in next.iter_mut().enumerate() {
            *slot = p
                .successors(x)
                .iter()
                .map(|&s| exact[s as usize])
                .fold(f64::NEG_INFINITY, f64::max);
        }
        std::mem::swap(&mut exact, &mut next);
        for x in 0..n {
            within[t * n + x] = within[(t - 1) * n + x].max(exact[x]);
        }
    }
    within
}
