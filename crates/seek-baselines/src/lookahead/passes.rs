//! The SIMD passes of the lookahead: the four sums of the module docs over the grid, per
//! outcome and group of candidates, and the per-decision totals of the complement rule
//! (`sum pi`, `sum pi ln pi`, the marginals), each a [`pulp::WithSimd`] operation.

use pulp::{Simd, WithSimd};
use seek_bayes::internal::LANES;
use seek_bayes::{GridRows, Posterior};
use seek_core::Cell;

use crate::fastmath::x_ln_x_into;

/// The four sums of the module docs over a set of cells.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct Sums {
    pub(super) s0: f64,
    pub(super) s1: f64,
    pub(super) s2: f64,
    pub(super) s3: f64,
}

/// Rows per band of a pass (see [`Pass`]'s loop): 4 measured fastest on isotropic-53, against
/// 2, 8, 16 and whole grids.
const BAND: usize = 4;

/// Accumulators of the four sums of one candidate: `VECS` vectors per sum over blocks of
/// `4 VECS` cells (cell `j` of a block to lane `j`), and for the last `n % 4` cells of a row
/// (position `j`) the scalars `tail[sum][j]`.
struct Acc<S: Simd, const VECS: usize> {
    s0: [S::f64s; VECS],
    s1: [S::f64s; VECS],
    s2: [S::f64s; VECS],
    s3: [S::f64s; VECS],
    tail: [[f64; LANES]; 4],
}

impl<S: Simd, const VECS: usize> Clone for Acc<S, VECS> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<S: Simd, const VECS: usize> Copy for Acc<S, VECS> {}

/// One row of one candidate: the posterior `w` (with the candidate's own cell zeroed) and,
/// where used, `w ln w` (likewise), the likelihood `l`, `l ln l` (`t`) and
/// `l |theta - x'|_1` (`ld`), all of the grid's width (unused ones: any such slice).
struct Row<'s> {
    w: &'s [f64],
    wlnw: &'s [f64],
    l: &'s [f64],
    t: &'s [f64],
    ld: &'s [f64],
}

/// Adds one row to a candidate's accumulators: with `L` `s0 += w l`, with `S2` `s2 += w t`,
/// with `FULL` (and `L`) `s1 += wlnw l` and `s3 += w ld`. The accumulators are a local copy,
/// so they stay in registers, and every one is indexed statically.
#[inline(always)]
fn accumulate<S: Simd, const VECS: usize, const L: bool, const S2: bool, const FULL: bool>(
    simd: S,
    acc: &mut Acc<S, VECS>,
    g: &Row<'_>,
) {
    debug_assert_eq!(S::F64_LANES, LANES);
    let mut a = *acc;
    let n = g.w.len();
    let main = n - n % LANES;
    let (wh, _) = S::as_simd_f64s(&g.w[..main]);
    let (lh, _) = S::as_simd_f64s(&g.l[..main]);
    let (th, _) = S::as_simd_f64s(&g.t[..main]);
    let (ah, _) = S::as_simd_f64s(&g.wlnw[..main]);
    let (dh, _) = S::as_simd_f64s(&g.ld[..main]);
    let full = wh.len() / VECS * VECS;
    let blocks = wh[..full]
        .chunks_exact(VECS)
        .zip(lh[..full].chunks_exact(VECS))
        .zip(th[..full].chunks_exact(VECS))
        .zip(ah[..full].chunks_exact(VECS))
        .zip(dh[..full].chunks_exact(VECS));
    for ((((w, l), t), wl), d) in blocks {
        for k in 0..VECS {
            if L {
                a.s0[k] = simd.mul_add_f64s(w[k], l[k], a.s0[k]);
            }
            if S2 {
                a.s2[k] = simd.mul_add_f64s(w[k], t[k], a.s2[k]);
            }
            if L && FULL {
                a.s1[k] = simd.mul_add_f64s(wl[k], l[k], a.s1[k]);
                a.s3[k] = simd.mul_add_f64s(w[k], d[k], a.s3[k]);
            }
        }
    }
    let rem = wh.len() - full;
    for k in 0..VECS {
        if k < rem {
            let (w, l) = (wh[full + k], lh[full + k]);
            if L {
                a.s0[k] = simd.mul_add_f64s(w, l, a.s0[k]);
            }
            if S2 {
                a.s2[k] = simd.mul_add_f64s(w, th[full + k], a.s2[k]);
            }
            if L && FULL {
                a.s1[k] = simd.mul_add_f64s(ah[full + k], l, a.s1[k]);
                a.s3[k] = simd.mul_add_f64s(w, dh[full + k], a.s3[k]);
            }
        }
    }
    for j in 0..LANES {
        let i = main + j;
        if i < n {
            let (w, l) = (g.w[i], g.l[i]);
            if L {
                a.tail[0][j] = w.mul_add(l, a.tail[0][j]);
            }
            if S2 {
                a.tail[2][j] = w.mul_add(g.t[i], a.tail[2][j]);
            }
            if L && FULL {
                a.tail[1][j] = g.wlnw[i].mul_add(l, a.tail[1][j]);
                a.tail[3][j] = w.mul_add(g.ld[i], a.tail[3][j]);
            }
        }
    }
    *acc = a;
}

/// The lanes of one sum's accumulators, summed pairwise in a fixed order, then its tail
/// accumulators.
#[inline(always)]
fn fold<S: Simd, const VECS: usize>(a: &[S::f64s; VECS], tail: &[f64; LANES]) -> f64 {
    const { assert!(VECS.is_power_of_two() && VECS <= 4) };
    let mut lanes = [0.0_f64; 16];
    let n = VECS * LANES;
    {
        let (head, _) = S::as_mut_simd_f64s(&mut lanes[..n]);
        for (h, v) in head.iter_mut().zip(a) {
            *h = *v;
        }
    }
    let mut m = n;
    while m > 1 {
        m /= 2;
        for i in 0..m {
            lanes[i] += lanes[i + m];
        }
    }
    lanes[0] + ((tail[0] + tail[2]) + (tail[1] + tail[3]))
}

/// One outcome's pass for `NC` candidates at once, over every cell but each candidate's own,
/// as a [`pulp::WithSimd`] operation: everything it calls is inlined into the instruction
/// set `pulp` dispatches to.
pub(super) struct Pass<
    'k,
    const NC: usize,
    const VECS: usize,
    const L: bool,
    const S2: bool,
    const FULL: bool,
> {
    pub(super) posterior: &'k Posterior,
    pub(super) cands: [Cell; NC],
    pub(super) l: &'k [GridRows<'k>; NC],
    pub(super) t: &'k [GridRows<'k>; NC],
    pub(super) wlnw: &'k [f64],
    pub(super) ld: &'k [GridRows<'k>; NC],
}

impl<const NC: usize, const VECS: usize, const L: bool, const S2: bool, const FULL: bool> WithSimd
    for Pass<'_, NC, VECS, L, S2, FULL>
{
    type Output = [Sums; NC];

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> [Sums; NC] {
        let grid = self.posterior.grid();
        let width = grid.width();
        let zero = simd.splat_f64s(0.0);
        let mut acc = [Acc::<S, VECS> {
            s0: [zero; VECS],
            s1: [zero; VECS],
            s2: [zero; VECS],
            s3: [zero; VECS],
            tail: [[0.0; LANES]; 4],
        }; NC];
        // The row holding a candidate's own cell uses a copy with that cell zeroed.
        let mut own_w = vec![0.0; NC * width];
        let mut own_wlnw = vec![0.0; if FULL { NC * width } else { 0 }];
        for (i, c) in self.cands.iter().enumerate() {
            let o = &mut own_w[i * width..(i + 1) * width];
            o.copy_from_slice(self.posterior.row(c.y));
            o[c.x] = 0.0;
            if FULL {
                let o = &mut own_wlnw[i * width..(i + 1) * width];
                o.copy_from_slice(&self.wlnw[c.y * width..(c.y + 1) * width]);
                o[c.x] = 0.0;
            }
        }
        // Band by band of rows, candidate by candidate: the band and the overlapping table
        // windows of neighbouring candidates stay in the L1 cache between candidates, and a
        // candidate's accumulators are a local copy through the band, which the compiler
        // keeps in registers (row by row, they went back to memory after every row). Each
        // accumulator receives the same multiply-adds in the same order as row by row.
        let height = grid.height();
        for band in (0..height).step_by(BAND) {
            for i in 0..NC {
                let mut a = acc[i];
                for y in band..(band + BAND).min(height) {
                    let w = self.posterior.row(y);
                    let wlnw = if FULL {
                        &self.wlnw[y * width..(y + 1) * width]
                    } else {
                        w
                    };
                    let own = self.cands[i].y == y;
                    let row = Row {
                        w: if own {
                            &own_w[i * width..(i + 1) * width]
                        } else {
                            w
                        },
                        wlnw: if FULL && own {
                            &own_wlnw[i * width..(i + 1) * width]
                        } else {
                            wlnw
                        },
                        l: if L { self.l[i].row(y) } else { w },
                        t: if S2 { self.t[i].row(y) } else { w },
                        ld: if FULL { self.ld[i].row(y) } else { w },
                    };
                    accumulate::<S, VECS, L, S2, FULL>(simd, &mut a, &row);
                }
                acc[i] = a;
            }
        }
        std::array::from_fn(|i| Sums {
            s0: fold::<S, VECS>(&acc[i].s0, &acc[i].tail[0]),
            s1: fold::<S, VECS>(&acc[i].s1, &acc[i].tail[1]),
            s2: fold::<S, VECS>(&acc[i].s2, &acc[i].tail[2]),
            s3: fold::<S, VECS>(&acc[i].s3, &acc[i].tail[3]),
        })
    }
}

/// `pi ln pi` of a whole posterior and its sum, as a [`pulp::WithSimd`] operation.
pub(super) struct XLnX<'k> {
    pub(super) posterior: &'k Posterior,
    pub(super) out: &'k mut Vec<f64>,
}

impl WithSimd for XLnX<'_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> f64 {
        let grid = self.posterior.grid();
        let w = grid.width();
        self.out.clear();
        self.out.resize(grid.len(), 0.0);
        let mut lanes = Lanes::default();
        for y in 0..grid.height() {
            let out = &mut self.out[y * w..(y + 1) * w];
            x_ln_x_into(self.posterior.row(y), out);
            lanes.add(out);
        }
        lanes.sum()
    }
}

/// Eight lanes and a scalar for a sum in a fixed order that vectorises (the totals of the
/// complement rule): whole chunks of eight of each slice go to the lanes, the rest of the
/// slice to the scalar.
#[derive(Clone, Copy, Default)]
struct Lanes {
    lanes: [f64; 8],
    rest: f64,
}

impl Lanes {
    /// Adds `x` (a local copy keeps the lanes in registers).
    #[inline(always)]
    fn add(&mut self, x: &[f64]) {
        let mut a = *self;
        let mut chunks = x.chunks_exact(8);
        for c in &mut chunks {
            for (l, v) in a.lanes.iter_mut().zip(c) {
                *l += v;
            }
        }
        for v in chunks.remainder() {
            a.rest += v;
        }
        *self = a;
    }

    /// The lanes summed pairwise, then the scalar.
    #[inline(always)]
    fn sum(&self) -> f64 {
        let l = &self.lanes;
        (((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7]))) + self.rest
    }
}

/// `sum pi`, as a [`pulp::WithSimd`] operation.
pub(super) struct Mass<'k> {
    pub(super) posterior: &'k Posterior,
}

impl WithSimd for Mass<'_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> f64 {
        let mut lanes = Lanes::default();
        for y in 0..self.posterior.grid().height() {
            lanes.add(self.posterior.row(y));
        }
        lanes.sum()
    }
}

/// The posterior's row sums and column sums (its marginals along `y` and `x`), for the
/// totals `sum pi |theta - x'|_1` of the complement rule, as a [`pulp::WithSimd`] operation.
pub(super) struct Marginals<'k> {
    pub(super) posterior: &'k Posterior,
}

impl WithSimd for Marginals<'_> {
    type Output = (Vec<f64>, Vec<f64>);

    #[inline(always)]
    fn with_simd<S: Simd>(self, _simd: S) -> (Vec<f64>, Vec<f64>) {
        let grid = self.posterior.grid();
        let mut rows = vec![0.0; grid.height()];
        let mut cols = vec![0.0; grid.width()];
        for (y, row_sum) in rows.iter_mut().enumerate() {
            let r = self.posterior.row(y);
            let mut lanes = Lanes::default();
            lanes.add(r);
            *row_sum = lanes.sum();
            for (c, &p) in cols.iter_mut().zip(r) {
                *c += p;
            }
        }
        (rows, cols)
    }
}
