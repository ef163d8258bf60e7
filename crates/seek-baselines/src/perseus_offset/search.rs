//! The offset frame's searches of a set: each query's best alpha, and an alpha's values at
//! belief points, in blocks that stay in cache and in seek-bayes' SIMD engine, with the
//! same bits as the plain loops; and the best plan a decision follows.

use pulp::{Simd, WithSimd};

use seek_bayes::internal::Engine;
use seek_core::{Cell, Motion, Move};

use super::{OffsetSets, row_start};
use crate::perseus::{cores, in_parallel};

/// The bytes of alphas that `OffsetSets::best_of_set` searches for every query before it
/// moves on: a quarter of a megabyte, within this machine's 512 kB of L2 cache per core.
pub(super) const ALPHA_BLOCK_BYTES: usize = 256 * 1024;

/// Belief points whose best alphas one pass over a set finds (`OffsetSets::bests`): 32
/// points of isotropic-53 are 0.7 MB, about this machine's 512 kB of L2 cache per core.
const POINT_BLOCK: usize = 32;

/// The fewest products of weights and alpha entries worth a thread of their own (about
/// 65 thousand, tens of microseconds of work): starting and joining a thread costs about as
/// much, and a restricted backup's searches are often smaller than that (on 9 x 9, the
/// few points still to improve late in a stage). Smaller work runs in fewer chunks, on the
/// caller's thread when it is one; every result is the same whatever the chunks.
const PARALLEL_MIN_PRODUCTS: usize = 1 << 16;

/// The alphas a restricted backup searches side by side, one in each lane of a vector (four
/// doubles are one AVX2 register).
const LANES: usize = 4;

/// A restricted backup's candidates (`backup = "cell"`): for each robot cell, the alphas
/// best at the last stage's points whose robot stands there, and those alphas' values at
/// the offsets of the grid's cells from a robot there (its window), packed [`LANES`]
/// alphas side by side, so that one vector operation takes the same step of the dot
/// products of [`LANES`] alphas.
#[derive(Debug)]
pub(super) struct Candidates {
    /// For each robot cell, the alphas' indices (increasing, each once).
    lists: Vec<Vec<usize>>,
    /// For each robot cell, its list's windows: for each group of [`LANES`] alphas, for
    /// each grid cell in order, the group's values there, a last group short of [`LANES`]
    /// padded with zeros.
    windows: Vec<Vec<f64>>,
}

impl OffsetSets {
    /// `sum_s w(s) alpha(s - x)`.
    #[inline(always)]
    pub(super) fn dot_at(&self, w: &[f64], alpha: &[f64], x: Cell) -> f64 {
        let (gw, gh) = (self.grid.width(), self.grid.height());
        let mut sum = 0.0;
        for y in 0..gh {
            let base = row_start(gw, gh, x, y);
            sum += dot(&w[y * gw..(y + 1) * gw], &alpha[base..base + gw]);
        }
        sum
    }

    /// The first step of the best plan at the belief `b` with the robot at `x`, and its
    /// value `b . alpha`: the best of the set if its first step stays on the grid at `x`,
    /// else the best of the plans whose first step does (a plan learned at another cell
    /// may step off the grid here). A plan's first step is the move whose offset the
    /// alpha values least, 1 exactly (the source found there on the first step, detection
    /// 1; every other move costs at least 2, the first step and one more). The plans
    /// searched are the decisions' ([`OffsetSets::decision_set`]).
    pub(crate) fn plan_step(&self, x: Cell, b: &[f64], motion: Motion) -> (Cell, f64) {
        let set = self.decision_set();
        let (i, value) = self.best_of_set(&[(x, b)], set, 0)[0];
        let alpha = |i: usize| &set[i * self.len..(i + 1) * self.len];
        if let Some(next) = self.first_move(alpha(i), motion).apply(self.grid, x) {
            return (next, value);
        }
        let mut best = (None, f64::INFINITY);
        for i in 0..set.len() / self.len {
            if let Some(next) = self.first_move(alpha(i), motion).apply(self.grid, x) {
                let v = self.dot_at(b, alpha(i), x);
                if v < best.1 {
                    best = (Some(next), v);
                }
            }
        }
        let next = best.0.expect("the initial plans step every way");
        (next, best.1)
    }

    /// The first move of alpha `i`'s plan (see [`OffsetSets::plan_step`]).
    #[cfg(test)]
    pub(super) fn first_step(&self, i: usize, motion: Motion) -> Move {
        self.first_move(&self.alphas[i * self.len..(i + 1) * self.len], motion)
    }

    /// The first move of the plan of `alpha` (see [`OffsetSets::plan_step`]).
    pub(super) fn first_move(&self, alpha: &[f64], motion: Motion) -> Move {
        let (gw, gh) = (self.grid.width() as isize, self.grid.height() as isize);
        let at = |m: &Move| {
            let (dx, dy) = (isize::from(m.dx), isize::from(m.dy));
            alpha[((dy + gh - 1) * self.ow as isize + dx + gw - 1) as usize]
        };
        let first = *motion
            .moves()
            .iter()
            .min_by(|a, b| at(a).total_cmp(&at(b)))
            .expect("a motion has moves");
        debug_assert_eq!(at(&first), 1.0);
        first
    }

    /// The index and value of the set's best alpha for the weights `w` at robot `x`.
    pub(super) fn argmin(&self, w: &[f64], x: Cell) -> (usize, f64) {
        self.best_in(w, x, 0..self.alpha_count())
    }

    /// The index and value of the best alpha of the set's `range` for the weights `w` at
    /// robot `x` (the lowest index among equals).
    fn best_in(&self, w: &[f64], x: Cell, range: std::ops::Range<usize>) -> (usize, f64) {
        let mut best = (range.start, f64::INFINITY);
        for i in range {
            let v = self.dot_at(w, &self.alphas[i * self.len..(i + 1) * self.len], x);
            if v < best.1 {
                best = (i, v);
            }
        }
        best
    }

    /// The index and value of the best of the alphas `list` (increasing indices), or of
    /// the whole set where `list` is empty, for the weights `w` at robot `x` (the lowest
    /// index among equals).
    pub(super) fn best_among(&self, w: &[f64], x: Cell, list: &[usize]) -> (usize, f64) {
        if list.is_empty() {
            return self.argmin(w, x);
        }
        let mut best = (list[0], f64::INFINITY);
        for &i in list {
            let v = self.dot_at(w, &self.alphas[i * self.len..(i + 1) * self.len], x);
            if v < best.1 {
                best = (i, v);
            }
        }
        best
    }

    /// `lists`' candidates packed for [`OffsetSets::candidate_bests`].
    pub(super) fn pack(&self, lists: Vec<Vec<usize>>) -> Candidates {
        let (gw, gh) = (self.grid.width(), self.grid.height());
        let windows = lists
            .iter()
            .enumerate()
            .map(|(c, list)| {
                let x = self.grid.cell(c);
                let mut window = Vec::with_capacity(list.len().div_ceil(LANES) * LANES * gw * gh);
                for group in list.chunks(LANES) {
                    for y in 0..gh {
                        let base = row_start(gw, gh, x, y);
                        for i in base..base + gw {
                            for lane in 0..LANES {
                                window.push(
                                    group
                                        .get(lane)
                                        .map_or(0.0, |&a| self.alphas[a * self.len + i]),
                                );
                            }
                        }
                    }
                }
                window
            })
            .collect();
        Candidates { lists, windows }
    }

    /// For each `(robot, weights)` query, the index and value of the best of the
    /// candidates at its robot's cell (the lowest index among equals), or of the whole set
    /// where there are none: what [`OffsetSets::best_among`] finds for each, the same
    /// bits. Queries with candidates search them [`LANES`] at a time; the others search
    /// the set together, in parallel ([`OffsetSets::argmins`]).
    pub(super) fn candidate_bests(
        &self,
        queries: &[(Cell, Vec<f64>)],
        candidates: &Candidates,
    ) -> Vec<(usize, f64)> {
        let mut found = vec![(0, f64::INFINITY); queries.len()];
        let mut whole = Vec::new();
        let engine = Engine::new();
        for (q, (x, w)) in queries.iter().enumerate() {
            let cell = self.grid.index(*x);
            if candidates.lists[cell].is_empty() {
                whole.push(q);
            } else {
                found[q] = engine.run(BestOfPacked {
                    sets: self,
                    w,
                    list: &candidates.lists[cell],
                    window: &candidates.windows[cell],
                });
            }
        }
        if !whole.is_empty() {
            let refs: Vec<(Cell, &[f64])> = whole
                .iter()
                .map(|&q| (queries[q].0, &queries[q].1[..]))
                .collect();
            for (&q, best) in whole.iter().zip(self.argmins_of(&refs)) {
                found[q] = best;
            }
        }
        found
    }

    /// The index and value of the best of the alphas `list` for the weights `w` (the
    /// lowest index among equals), from their `window` packed by [`OffsetSets::pack`]:
    /// [`dot`]'s operations in [`dot`]'s order in each lane (four partial sums per row, then
    /// the row's tail, then the rows in order), so the values are [`OffsetSets::dot_at`]'s
    /// to the bit.
    #[inline(always)]
    fn best_of_packed(&self, w: &[f64], list: &[usize], window: &[f64]) -> (usize, f64) {
        let (gw, gh) = (self.grid.width(), self.grid.height());
        let full = gw - gw % 4;
        let mut best = (list[0], f64::INFINITY);
        for (g, group) in window.chunks_exact(gw * gh * LANES).enumerate() {
            let mut sum = [0.0; LANES];
            for y in 0..gh {
                let w = &w[y * gw..(y + 1) * gw];
                let alphas = &group[y * gw * LANES..(y + 1) * gw * LANES];
                let mut s = [[0.0; LANES]; 4];
                for j in (0..full).step_by(4) {
                    for (k, s) in s.iter_mut().enumerate() {
                        let (wi, a) = (w[j + k], &alphas[(j + k) * LANES..(j + k + 1) * LANES]);
                        for lane in 0..LANES {
                            s[lane] += wi * a[lane];
                        }
                    }
                }
                let mut tail = [0.0; LANES];
                for i in full..gw {
                    let (wi, a) = (w[i], &alphas[i * LANES..(i + 1) * LANES]);
                    for lane in 0..LANES {
                        tail[lane] += wi * a[lane];
                    }
                }
                for lane in 0..LANES {
                    sum[lane] += (s[0][lane] + s[1][lane]) + (s[2][lane] + s[3][lane]) + tail[lane];
                }
            }
            for (lane, &v) in sum.iter().enumerate().take(list.len() - g * LANES) {
                if v < best.1 {
                    best = (list[g * LANES + lane], v);
                }
            }
        }
        best
    }

    /// For each `(robot, weights)` query, the index (from `first`) and value of the best
    /// of the alphas `set` (concatenated; the lowest index among equals). The set in
    /// blocks of [`ALPHA_BLOCK_BYTES`], each block searched for every query in turn while
    /// it is in cache: the set streams from memory once, not once per query (at
    /// isotropic-19 after 150 stages the set is 69 MB, over this machine's 16 MB of cache,
    /// and query by query a decision read it twelve times), and each query's weights stay
    /// in the first-level cache over its block. The same dot products, compared in the
    /// same order for each query, as query by query over the whole set.
    pub(super) fn best_of_set(
        &self,
        queries: &[(Cell, &[f64])],
        set: &[f64],
        first: usize,
    ) -> Vec<(usize, f64)> {
        Engine::new().run(BestOfSet {
            sets: self,
            queries,
            set,
            first,
        })
    }

    /// [`OffsetSets::best_of_set`]'s search, compiled into the instruction set of its
    /// [`BestOfSet`] operation.
    #[inline(always)]
    fn best_of_set_scalar(
        &self,
        queries: &[(Cell, &[f64])],
        set: &[f64],
        first: usize,
    ) -> Vec<(usize, f64)> {
        let mut best = vec![(first, f64::INFINITY); queries.len()];
        let per_block = (ALPHA_BLOCK_BYTES / (self.len * std::mem::size_of::<f64>())).max(1);
        for (k, block) in set.chunks(per_block * self.len).enumerate() {
            let start = first + k * per_block;
            for ((x, w), b) in queries.iter().zip(&mut best) {
                for (i, alpha) in block.chunks_exact(self.len).enumerate() {
                    let v = self.dot_at(w, alpha, *x);
                    if v < b.1 {
                        *b = (start + i, v);
                    }
                }
            }
        }
        best
    }

    /// For each `(robot, weights)` query, the index and value of the set's best alpha (the
    /// lowest index among equals), the set split in one chunk per core (fewer where the
    /// search is small) and the chunks' bests merged in chunk order.
    pub(super) fn argmins(&self, queries: &[(Cell, Vec<f64>)]) -> Vec<(usize, f64)> {
        let queries: Vec<(Cell, &[f64])> = queries.iter().map(|(x, w)| (*x, &w[..])).collect();
        self.argmins_of(&queries)
    }

    /// [`OffsetSets::argmins`] of queries whose weights are borrowed.
    fn argmins_of(&self, queries: &[(Cell, &[f64])]) -> Vec<(usize, f64)> {
        let count = self.alpha_count();
        let per_alpha = (queries.len() * self.grid.len()).max(1);
        let chunk = count
            .div_ceil(cores())
            .max(PARALLEL_MIN_PRODUCTS / per_alpha)
            .max(1);
        let parts = in_parallel(count.div_ceil(chunk), |c| {
            let range = c * chunk..((c + 1) * chunk).min(count);
            let set = &self.alphas[range.start * self.len..range.end * self.len];
            self.best_of_set(queries, set, range.start)
        });
        (0..queries.len())
            .map(|q| {
                parts
                    .iter()
                    .map(|p| p[q])
                    .fold(
                        (0, f64::INFINITY),
                        |best, c| if c.1 < best.1 { c } else { best },
                    )
            })
            .collect()
    }

    /// Every point's best of the alphas `set` (concatenated): its index in `set` (the
    /// lowest among equals) and value, the points split in one chunk per core and gathered
    /// in point order.
    pub(super) fn bests(&self, points: &[(usize, Vec<f64>)], set: &[f64]) -> Vec<(usize, f64)> {
        let chunk = points.len().div_ceil(cores()).max(1);
        let parts = in_parallel(points.len().div_ceil(chunk), |c| {
            // Blocks of points, each a pass over the set (`best_of_set`).
            points[c * chunk..((c + 1) * chunk).min(points.len())]
                .chunks(POINT_BLOCK)
                .flat_map(|block| {
                    let queries: Vec<(Cell, &[f64])> = block
                        .iter()
                        .map(|(x, b)| (self.grid.cell(*x), &b[..]))
                        .collect();
                    self.best_of_set(&queries, set, 0)
                })
                .collect::<Vec<(usize, f64)>>()
        });
        parts.concat()
    }

    /// The value of `alpha` at each of the points `which`, in their order, split in one
    /// chunk per core (fewer where they are few).
    pub(super) fn values_of(
        &self,
        points: &[(usize, Vec<f64>)],
        which: &[usize],
        alpha: &[f64],
    ) -> Vec<f64> {
        let chunk = which
            .len()
            .div_ceil(cores())
            .max(PARALLEL_MIN_PRODUCTS / self.grid.len())
            .max(1);
        let engine = Engine::new();
        let parts = in_parallel(which.len().div_ceil(chunk), |c| {
            engine.run(ValuesOf {
                sets: self,
                points,
                which: &which[c * chunk..((c + 1) * chunk).min(which.len())],
                alpha,
            })
        });
        parts.concat()
    }
}

/// `a . b` with four partial sums in a fixed order (the same on every machine).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut s = [0.0; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in ca.by_ref().zip(cb.by_ref()) {
        for k in 0..4 {
            s[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        tail += x * y;
    }
    (s[0] + s[1]) + (s[2] + s[3]) + tail
}

/// [`OffsetSets::best_of_set`] as a [`pulp::WithSimd`] operation: the search and every dot
/// product it takes inlined into the instruction set the engine runs (AVX2 where the CPU
/// has it), where the four partial sums of [`dot`] are one vector. Each lane still adds
/// its products in order, and Rust never fuses a product and a sum, so the results are the
/// same bits as the portable code's.
struct BestOfSet<'a> {
    sets: &'a OffsetSets,
    queries: &'a [(Cell, &'a [f64])],
    set: &'a [f64],
    first: usize,
}

impl WithSimd for BestOfSet<'_> {
    type Output = Vec<(usize, f64)>;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> Self::Output {
        self.sets
            .best_of_set_scalar(self.queries, self.set, self.first)
    }
}

/// [`OffsetSets::best_of_packed`] as a [`pulp::WithSimd`] operation, as [`BestOfSet`]
/// and with the same bits: each lane of a vector is one alpha's sum.
struct BestOfPacked<'a> {
    sets: &'a OffsetSets,
    w: &'a [f64],
    list: &'a [usize],
    window: &'a [f64],
}

impl WithSimd for BestOfPacked<'_> {
    type Output = (usize, f64);

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> Self::Output {
        self.sets.best_of_packed(self.w, self.list, self.window)
    }
}

/// The values of one alpha at belief points (`OffsetSets::values_of`'s work for one core)
/// as a [`pulp::WithSimd`] operation, as [`BestOfSet`] and with the same bits.
struct ValuesOf<'a> {
    sets: &'a OffsetSets,
    points: &'a [(usize, Vec<f64>)],
    which: &'a [usize],
    alpha: &'a [f64],
}

impl WithSimd for ValuesOf<'_> {
    type Output = Vec<f64>;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> Self::Output {
        // A plain loop, not an iterator's closure: a closure runs in the iterator's `fold`,
        // which is not inlined here and so is compiled without the instruction set.
        let mut values = Vec::with_capacity(self.which.len());
        for &j in self.which {
            let (x, b) = &self.points[j];
            values.push(self.sets.dot_at(b, self.alpha, self.sets.grid.cell(*x)));
        }
        values
    }
}
