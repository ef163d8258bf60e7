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
    /// 1; every other move costs at least 2, the first step and one more).
    pub(crate) fn plan_step(&self, x: Cell, b: &[f64], motion: Motion) -> (Cell, f64) {
        let (i, value) = self.best_of_set(&[(x, b)], &self.alphas, 0)[0];
        if let Some(next) = self.first_step(i, motion).apply(self.grid, x) {
            return (next, value);
        }
        let legal: Vec<usize> = (0..self.alpha_count())
            .filter(|&i| self.first_step(i, motion).apply(self.grid, x).is_some())
            .collect();
        let (i, value) = self.best_among(b, x, &legal);
        let next = self
            .first_step(i, motion)
            .apply(self.grid, x)
            .expect("the initial plans step every way");
        (next, value)
    }

    /// The first move of alpha `i`'s plan (see [`OffsetSets::plan_step`]).
    pub(super) fn first_step(&self, i: usize, motion: Motion) -> Move {
        let (gw, gh) = (self.grid.width() as isize, self.grid.height() as isize);
        let alpha = &self.alphas[i * self.len..(i + 1) * self.len];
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

    /// For each `(robot, weights)` query, the index and value of the best alpha of the
    /// set's `range` (the lowest index among equals).
    pub(super) fn best_of(
        &self,
        queries: &[(Cell, Vec<f64>)],
        range: std::ops::Range<usize>,
    ) -> Vec<(usize, f64)> {
        let queries: Vec<(Cell, &[f64])> = queries.iter().map(|(x, w)| (*x, &w[..])).collect();
        let set = &self.alphas[range.start * self.len..range.end * self.len];
        self.best_of_set(&queries, set, range.start)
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
        let count = self.alpha_count();
        let per_alpha = (queries.len() * self.grid.len()).max(1);
        let chunk = count
            .div_ceil(cores())
            .max(PARALLEL_MIN_PRODUCTS / per_alpha)
            .max(1);
        let parts = in_parallel(count.div_ceil(chunk), |c| {
            self.best_of(queries, c * chunk..((c + 1) * chunk).min(count))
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
        self.which
            .iter()
            .map(|&j| {
                let (x, b) = &self.points[j];
                self.sets.dot_at(b, self.alpha, self.sets.grid.cell(*x))
            })
            .collect()
    }
}
