//! The one-step lookahead that infotaxis, entrotaxis and space-aware infotaxis share: for a
//! candidate cell `x'` and every measurement outcome `z`, what the belief would become after
//! moving to `x'`, not finding the source there, and measuring `z`.
//!
//! # What is computed
//! Arriving in `x'` finds the source with probability `p_end = detection * pi(x')`. If it does
//! not, the belief is the search-theory update of SPEC section 1, proportional to
//! `w(theta) = pi(theta)` for `theta != x'` and `w(x') = pi(x') (1 - detection)` (OTTO zeroes
//! the cell: `detection = 1`), with total `1 - p_end`. For each outcome `z` the lookahead
//! forms, with `L = p_theta(z | x')` and `d = |theta - x'|_1` (Manhattan),
//!
//! ```text
//! S0 = sum w L          = (1 - p_end) p_hat(z | x')      (p_hat on the conditioned belief)
//! S1 = sum (w ln w) L
//! S2 = sum w (L ln L)
//! S3 = sum w (L d)
//! ```
//!
//! so that the updated belief `w L / S0` has entropy `H_z = ln S0 - (S1 + S2) / S0` (nats)
//! and mean Manhattan distance to `x'` `D_z = S3 / S0`: exactly the quantities of OTTO's
//! `_infotaxis` and `_space_aware_infotaxis` (Loisy & Eloy 2022), in one pass per outcome
//! instead of one normalised posterior per outcome.
//!
//! Infotaxis needs only `sum_z S0_z H_z`, and since `sum_z L = 1` for every source,
//! `sum_z S1_z = sum w ln w`, so
//!
//! ```text
//! sum_z S0_z H_z - H(pi) = sum_z (S0_z ln S0_z - S2_z) + pi(x') ln pi(x') - w(x') ln w(x')
//! ```
//!
//! ([`Lookahead::entropy_change`], OTTO's `delta`): no logarithm of the posterior at all.
//!
//! # How it is fast
//! - `L` and `L ln L` are read from the model's cached per-outcome [`OffsetTable`] windows
//!   for a translation-invariant field (never recomputed per call); other fields go through
//!   [`GridRows`] and are evaluated per call.
//! - Infotaxis needs no logarithm of the posterior (the identity above); space-aware
//!   infotaxis computes `pi ln pi` once per decision with a vectorised logarithm, and reads
//!   `L d` from a third cached table ([`ObservationModel::distance_terms`]): `L` and `d`
//!   depend on `theta - x'` only, so their product is tabulated once per outcome.
//! - For a categorical sensor (truncated, binary) `sum_z L = 1` for every source, so the last
//!   outcome's `S0`, `S1`, `S3` are the totals less the other outcomes' (an absolute error of
//!   about `1e-16`, which that outcome's small weight then multiplies) and only its `S2` takes
//!   a pass; entrotaxis needs no pass for it at all.
//! - The sums are fused into one pass over the grid per outcome and group of four candidates,
//!   candidate by candidate along each row (the row and the overlapping table windows of
//!   neighbouring candidates stay in the L1 cache), with register-resident multiply-add
//!   accumulators.
//! - The kernels run on 4-lane `f64` vectors: AVX2 + FMA where the CPU has them (through
//!   [`pulp`], safe), pulp's portable 4-lane emulation otherwise. Cells map to lanes the same
//!   way in both and every fused multiply-add rounds once, so every result is bit-identical
//!   on every machine, whatever the grouping of candidates (see the tests).
//! - The candidate cell is zeroed in its row and its own term kept apart: no cancellation
//!   even when the belief concentrates on it.
//!
//! # Outcomes
//! Outcomes are enumerated `z = 0, 1, ...` up to [`ObservationModel::outcome_count`]: every
//! category of a categorical sensor, and for Poisson counts all but
//! [`OUTCOME_TAIL`] `= 1e-12` of the probability at the largest rate on the grid. The
//! enumeration also stops as soon as the predictive probability of the outcomes not yet
//! visited is at most `OUTCOME_TAIL` (a Poisson count far from every likely source needs only
//! a few outcomes); that mass is reported as [`Forecast::omitted`].

use std::cell::OnceCell;

use pulp::{Simd, WithSimd};
use seek_bayes::kernels::{Engine, LANES};
use seek_bayes::{GridRows, OUTCOME_TAIL, ObservationModel, Posterior, Result};
use seek_core::{Cell, math};

use crate::fastmath::x_ln_x_into;

#[cfg(doc)]
use seek_bayes::OffsetTable;

/// The one-step lookahead of one decision: a posterior, its model and the detection
/// probability, with `pi ln pi` cached for every candidate the decision examines.
///
/// # Example
/// ```
/// use std::sync::Arc;
/// use seek_baselines::Lookahead;
/// use seek_bayes::{ObservationModel, Posterior};
/// use seek_core::{Cell, Grid};
/// use seek_field::{PlumeParams, TruncatedSensor};
///
/// let grid = Grid::new(19, 19)?;
/// let model = ObservationModel::new(
///     grid,
///     Arc::new(PlumeParams::isotropic(1.0, 1.0, 1.0).validate()?),
///     Arc::new(TruncatedSensor::new(1.0, 3)?),
/// )?;
/// let mut pi = Posterior::uniform_except(grid, &[grid.center()])?;
/// pi.update(&model, grid.center(), 1)?;
/// let look = Lookahead::new(&model, &pi, 1.0)?;
/// let east = Cell::new(10, 9);
/// let f = look.forecast(east)?;
/// // The outcome weights are the predictive distribution, scaled by 1 - p_end.
/// let total: f64 = f.outcomes.iter().map(|o| o.weight).sum();
/// assert!((total - (1.0 - f.p_end)).abs() < 1e-12);
/// // Infotaxis' objective, with and without the per-outcome entropies.
/// let change = look.entropy_change(east)?;
/// assert!((f.expected_entropy() - pi.entropy() - change).abs() < 1e-12);
/// assert!(change < 0.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Lookahead<'a> {
    model: &'a ObservationModel,
    posterior: &'a Posterior,
    detection: f64,
    p_ln_p: OnceCell<(Vec<f64>, f64)>,
    mass: OnceCell<f64>,
    marginals: OnceCell<(Vec<f64>, Vec<f64>)>,
    engine: Engine,
}

/// What one outcome `z` of the measurement at a candidate cell would lead to.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutcomeForecast {
    /// The measurement outcome.
    pub z: u32,
    /// `S0 = (1 - p_end) p_hat(z | x')`: the probability of not finding the source at the
    /// candidate and then measuring `z`.
    pub weight: f64,
    /// Entropy (nats) of the belief after not finding the source and measuring `z`
    /// (`0` when `weight` is `0`, and for [`Lookahead::predictive`], which does not
    /// compute it).
    pub entropy: f64,
    /// Mean Manhattan distance from the candidate to the source under that belief
    /// ([`Lookahead::forecast`]; `None` for [`Lookahead::predictive`]).
    pub mean_distance: Option<f64>,
}

impl OutcomeForecast {
    /// [`OutcomeForecast::entropy`] in bits.
    #[must_use]
    pub fn entropy_bits(&self) -> f64 {
        self.entropy / std::f64::consts::LN_2
    }
}

/// The lookahead at one candidate cell: the chance of ending the search on arrival and what
/// every measurement outcome would lead to otherwise.
#[derive(Debug, Clone, PartialEq)]
pub struct Forecast {
    /// The candidate cell `x'`.
    pub cell: Cell,
    /// `p_end = detection * pi(x')`, the probability of finding the source on arrival.
    pub p_end: f64,
    /// Outcomes `0, 1, ...` in order, up to where the mass left is negligible.
    pub outcomes: Vec<OutcomeForecast>,
    /// Probability (already scaled by `1 - p_end`) of the outcomes not enumerated: at most
    /// `OUTCOME_TAIL (1 - p_end)` plus what [`ObservationModel::outcome_count`] cut off.
    pub omitted: f64,
}

impl Forecast {
    /// The infotaxis objective `(1 - p_end) sum_z p_hat(z | x') H_z` (nats): the expected
    /// entropy after the move and its measurement, the source-found branch counting as zero
    /// entropy.
    #[must_use]
    pub fn expected_entropy(&self) -> f64 {
        self.outcomes.iter().map(|o| o.weight * o.entropy).sum()
    }

    /// The predictive distribution `p_hat(z | x')` of the measurement given that the source
    /// was not found at `x'`, over [`Forecast::outcomes`] (empty when `p_end = 1`).
    #[must_use]
    pub fn predictive(&self) -> Vec<f64> {
        let mass: f64 = self.outcomes.iter().map(|o| o.weight).sum::<f64>() + self.omitted;
        if mass > 0.0 {
            self.outcomes.iter().map(|o| o.weight / mass).collect()
        } else {
            Vec::new()
        }
    }
}

/// The four sums of the module docs over a set of cells.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Sums {
    s0: f64,
    s1: f64,
    s2: f64,
    s3: f64,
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
struct Pass<'k, const NC: usize, const VECS: usize, const L: bool, const S2: bool, const FULL: bool>
{
    posterior: &'k Posterior,
    cands: [Cell; NC],
    l: &'k [GridRows<'k>; NC],
    t: &'k [GridRows<'k>; NC],
    wlnw: &'k [f64],
    ld: &'k [GridRows<'k>; NC],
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
struct XLnX<'k> {
    posterior: &'k Posterior,
    out: &'k mut Vec<f64>,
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
struct Mass<'k> {
    posterior: &'k Posterior,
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
struct Marginals<'k> {
    posterior: &'k Posterior,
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

/// The sums of one outcome: over every cell but the candidate (`rest`), and the candidate's
/// own term `own = w(x') L(x')` with `own_s1 = own ln w(x')` and `own_s2 = w(x') L ln L`.
#[derive(Debug, Clone, Copy)]
struct Outcome {
    z: u32,
    rest: Sums,
    own: f64,
    own_s1: f64,
    own_s2: f64,
}

impl Outcome {
    /// `S0`.
    fn weight(&self) -> f64 {
        self.rest.s0 + self.own
    }

    /// `H_z` in nats. With `a = rest / S0` and `b = own / S0 = 1 - a`,
    /// `H = a ln S0 - (S1 + S2)_rest / S0 - b ln b`: when the belief concentrates on the
    /// candidate (only possible for `detection < 1`) every term is small, so the entropy
    /// keeps its relative accuracy instead of being the difference of two numbers near
    /// `ln S0`, which matters to space-aware infotaxis's `log2` near zero.
    fn entropy(&self) -> f64 {
        let s0 = self.weight();
        if !(s0 > 0.0) {
            return 0.0;
        }
        let a = self.rest.s0 / s0;
        let mut h = a * math::ln(s0) - (self.rest.s1 + self.rest.s2) / s0;
        if self.own > 0.0 {
            let b = self.own / s0;
            let ln_b = if b < 0.5 {
                (self.own_s1 + self.own_s2) / self.own - math::ln(s0)
            } else {
                math::ln_1p(-a)
            };
            h -= b * ln_b;
        }
        h.max(0.0)
    }

    /// `D_z = S3 / S0` (the candidate's own term is at distance zero).
    fn mean_distance(&self) -> f64 {
        let s0 = self.weight();
        if s0 > 0.0 {
            (self.rest.s3 / s0).max(0.0)
        } else {
            0.0
        }
    }
}

/// One candidate's outcomes as the passes produce them.
#[derive(Debug)]
struct Run {
    p_end: f64,
    /// `w(x') = pi(x') (1 - detection)`.
    keep: f64,
    /// `1 - p_end`.
    mass: f64,
    /// Mass of the outcomes not yet enumerated.
    left: f64,
    outcomes: Vec<Outcome>,
}

/// `x ln x`, `0` at `0`.
fn xlnx(x: f64) -> f64 {
    if x > 0.0 { x * math::ln(x) } else { 0.0 }
}

impl<'a> Lookahead<'a> {
    /// The lookahead of one decision.
    ///
    /// # Errors
    /// A posterior of another grid than the model's, or a detection probability outside
    /// `[0, 1]`.
    pub fn new(
        model: &'a ObservationModel,
        posterior: &'a Posterior,
        detection: f64,
    ) -> Result<Self> {
        if !(0.0..=1.0).contains(&detection) {
            return Err(seek_bayes::Error::Detection(detection));
        }
        let (a, b) = (model.grid(), posterior.grid());
        if a != b {
            return Err(seek_bayes::Error::GridMismatch {
                left: a.width(),
                left_h: a.height(),
                right: b.width(),
                right_h: b.height(),
            });
        }
        Ok(Self {
            model,
            posterior,
            detection,
            p_ln_p: OnceCell::new(),
            mass: OnceCell::new(),
            marginals: OnceCell::new(),
            engine: Engine::new(),
        })
    }

    /// `pi ln pi` in grid index order (`0` where `pi = 0`) and its sum, built on first use.
    fn p_ln_p(&self) -> (&[f64], f64) {
        let (v, t) = self.p_ln_p.get_or_init(|| {
            let grid = self.posterior.grid();
            let mut out = Vec::with_capacity(grid.len());
            let t = self.engine.run(XLnX {
                posterior: self.posterior,
                out: &mut out,
            });
            (out, t)
        });
        (v, *t)
    }

    /// The posterior's row and column sums, built on first use.
    fn marginals(&self) -> (&[f64], &[f64]) {
        let (r, c) = self.marginals.get_or_init(|| {
            self.engine.run(Marginals {
                posterior: self.posterior,
            })
        });
        (r, c)
    }

    /// `sum pi` over every cell but `cell`, in grid order.
    fn mass_except(&self, cell: Cell) -> f64 {
        let grid = self.posterior.grid();
        (0..grid.height())
            .map(|y| {
                let row = self.posterior.row(y);
                if y == cell.y {
                    row[..cell.x].iter().sum::<f64>() + row[cell.x + 1..].iter().sum::<f64>()
                } else {
                    row.iter().sum::<f64>()
                }
            })
            .sum()
    }

    /// `sum pi`, built on first use.
    fn mass(&self) -> f64 {
        *self.mass.get_or_init(|| {
            self.engine.run(Mass {
                posterior: self.posterior,
            })
        })
    }

    /// Runs the passes over outcomes for `cells`, `NC` candidates at a time, each candidate
    /// until its mass left is negligible; returns per cell `p_end`, the outcomes and the mass
    /// left. A group shorter than `NC` repeats its last cell (and drops the repeats).
    ///
    /// For a categorical sensor the likelihoods of the outcomes sum to one for every source,
    /// so the last outcome's `S0`, `S1` and `S3` are the totals less the other outcomes'
    /// (cancellation there costs absolute accuracy only, about `1e-16`, which its weight then
    /// multiplies), and only its `S2` takes a pass.
    fn run<const NC: usize, const VECS: usize, const S2: bool, const FULL: bool>(
        &self,
        cells: &[Cell],
    ) -> Result<Vec<Run>> {
        let grid = self.model.grid();
        for &c in cells {
            grid.check(c)?;
        }
        let (wlnw, wlnw_total): (&[f64], f64) = if FULL { self.p_ln_p() } else { (&[], 0.0) };
        let sensor = self.model.sensor();
        let outcomes = self.model.outcome_count();
        let complement = sensor.categories().is_some() && outcomes >= 2;
        let mut runs = Vec::with_capacity(cells.len());
        for group in cells.chunks(NC) {
            let real = group.len();
            let cands: [Cell; NC] = std::array::from_fn(|i| group[i.min(real - 1)]);
            let mut state: [Run; NC] = std::array::from_fn(|i| {
                let p_cell = self.posterior.prob(cands[i]);
                let p_end = self.detection * p_cell;
                // The posterior sums to one to 1e-12 (seek-bayes' guarantee), so the mass
                // left after not finding the source is `1 - p_end`, with no pass to re-sum
                // it; but where the candidate holds most of the belief, that difference
                // would keep few correct digits of the rest, so the rest is summed.
                let mass = if p_cell > 0.5 {
                    self.mass_except(cands[i]) + p_cell * (1.0 - self.detection)
                } else {
                    (1.0 - p_end).max(0.0)
                };
                Run {
                    p_end,
                    keep: p_cell * (1.0 - self.detection),
                    mass,
                    left: mass,
                    outcomes: Vec::new(),
                }
            });
            // The totals sum pi |theta - x'|_1, from the marginals.
            let wd_totals: Vec<f64> = if FULL && complement {
                let (rows, cols) = self.marginals();
                cands[..real]
                    .iter()
                    .map(|c| {
                        let along_x: f64 = cols
                            .iter()
                            .enumerate()
                            .map(|(x, &p)| p * x.abs_diff(c.x) as f64)
                            .sum();
                        let along_y: f64 = rows
                            .iter()
                            .enumerate()
                            .map(|(y, &p)| p * y.abs_diff(c.y) as f64)
                            .sum();
                        along_x + along_y
                    })
                    .collect()
            } else {
                Vec::new()
            };
            let own_rates: [f64; NC] = std::array::from_fn(|i| self.model.rate(cands[i], cands[i]));
            for z in 0..outcomes {
                let active = |r: &Run| r.left > OUTCOME_TAIL * r.mass;
                if !state[..real].iter().any(active) {
                    break;
                }
                let t: [GridRows<'_>; NC] = std::array::from_fn(|i| {
                    if S2 {
                        self.model.entropy_terms(z, cands[i])
                    } else {
                        GridRows::Dense {
                            grid,
                            values: Vec::new(),
                        }
                    }
                });
                let ld: [GridRows<'_>; NC] = std::array::from_fn(|i| {
                    if FULL {
                        self.model.distance_terms(z, cands[i])
                    } else {
                        GridRows::Dense {
                            grid,
                            values: Vec::new(),
                        }
                    }
                });
                let rest: [Sums; NC] = if complement && z + 1 == outcomes {
                    // One sum: four vectors of accumulators, so its FMAs do not wait on
                    // each other.
                    let s2 = if S2 {
                        self.engine.run(Pass::<NC, 4, false, true, false> {
                            posterior: self.posterior,
                            cands,
                            l: &t,
                            t: &t,
                            wlnw,
                            ld: &ld,
                        })
                    } else {
                        [Sums::default(); NC]
                    };
                    let mass = self.mass();
                    std::array::from_fn(|i| {
                        let c = cands[i];
                        let before = &state[i].outcomes;
                        let others = |f: fn(&Sums) -> f64| -> f64 {
                            before.iter().map(|o| f(&o.rest)).sum()
                        };
                        let (s1, s3) = if FULL {
                            (
                                (wlnw_total - wlnw[grid.index(c)]) - others(|s| s.s1),
                                wd_totals[i.min(real - 1)] - others(|s| s.s3),
                            )
                        } else {
                            (0.0, 0.0)
                        };
                        Sums {
                            s0: ((mass - self.posterior.prob(c)) - others(|s| s.s0)).max(0.0),
                            s1,
                            s2: s2[i].s2,
                            s3: s3.max(0.0),
                        }
                    })
                } else {
                    let l: [GridRows<'_>; NC] =
                        std::array::from_fn(|i| self.model.likelihoods(z, cands[i]));
                    self.engine.run(Pass::<NC, VECS, true, S2, FULL> {
                        posterior: self.posterior,
                        cands,
                        l: &l,
                        t: &t,
                        wlnw,
                        ld: &ld,
                    })
                };
                for (i, run) in state[..real].iter_mut().enumerate() {
                    if !active(run) {
                        continue;
                    }
                    let (own, own_s1, own_s2) = if run.keep > 0.0 {
                        let ln_l = sensor.log_likelihood(z, own_rates[i]);
                        let own = run.keep * math::exp(ln_l);
                        if own > 0.0 && S2 {
                            (own, own * math::ln(run.keep), own * ln_l)
                        } else {
                            (own, 0.0, 0.0)
                        }
                    } else {
                        (0.0, 0.0, 0.0)
                    };
                    run.left -= rest[i].s0 + own;
                    run.outcomes.push(Outcome {
                        z,
                        rest: rest[i],
                        own,
                        own_s1,
                        own_s2,
                    });
                }
            }
            runs.extend(state.into_iter().take(real));
        }
        Ok(runs)
    }

    /// Weights, updated entropies and mean Manhattan distances of every outcome at each of
    /// `cells` (space-aware infotaxis), four candidates per pass.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn forecasts(&self, cells: &[Cell]) -> Result<Vec<Forecast>> {
        let runs = self.run::<4, 1, true, true>(cells)?;
        Ok(cells
            .iter()
            .zip(runs)
            .map(|(&cell, run)| Forecast {
                cell,
                p_end: run.p_end,
                outcomes: run
                    .outcomes
                    .iter()
                    .map(|o| OutcomeForecast {
                        z: o.z,
                        weight: o.weight(),
                        entropy: o.entropy(),
                        mean_distance: Some(o.mean_distance()),
                    })
                    .collect(),
                omitted: run.left.max(0.0),
            })
            .collect())
    }

    /// [`Lookahead::forecasts`] of one cell.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn forecast(&self, cell: Cell) -> Result<Forecast> {
        Ok(self.forecasts(&[cell])?.remove(0))
    }

    /// Only the weights `(1 - p_end) p_hat(z | x')` of every outcome at each of `cells`
    /// (entrotaxis): one multiply-add per cell, outcome and candidate, four candidates per
    /// pass. The entropies of the returned outcomes are `0`.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn predictives(&self, cells: &[Cell]) -> Result<Vec<Forecast>> {
        let runs = self.run::<4, 4, false, false>(cells)?;
        Ok(cells
            .iter()
            .zip(runs)
            .map(|(&cell, run)| Forecast {
                cell,
                p_end: run.p_end,
                outcomes: run
                    .outcomes
                    .iter()
                    .map(|o| OutcomeForecast {
                        z: o.z,
                        weight: o.weight(),
                        entropy: 0.0,
                        mean_distance: None,
                    })
                    .collect(),
                omitted: run.left.max(0.0),
            })
            .collect())
    }

    /// [`Lookahead::predictives`] of one cell.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn predictive(&self, cell: Cell) -> Result<Forecast> {
        Ok(self.predictives(&[cell])?.remove(0))
    }

    /// The infotaxis objective less the current entropy (nats),
    /// `(1 - p_end) sum_z p_hat(z | x') H_z - H(pi)`, at each of `cells`: OTTO's `delta`, the
    /// expected change of entropy, by the identity of the module docs (two multiply-adds per
    /// cell, outcome and candidate, four candidates per pass, no logarithm of the
    /// posterior). It differs from the per-outcome sum by at most the omitted outcomes'
    /// share, below `1e-10`.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn entropy_changes(&self, cells: &[Cell]) -> Result<Vec<f64>> {
        let runs = self.run::<4, 2, true, false>(cells)?;
        Ok(cells
            .iter()
            .zip(runs)
            .map(|(&cell, run)| {
                let sum: f64 = run
                    .outcomes
                    .iter()
                    .map(|o| xlnx(o.weight()) - (o.rest.s2 + o.own_s2))
                    .sum();
                sum + xlnx(self.posterior.prob(cell)) - xlnx(run.keep)
            })
            .collect())
    }

    /// [`Lookahead::entropy_changes`] of one cell.
    ///
    /// # Errors
    /// A cell outside the grid.
    pub fn entropy_change(&self, cell: Cell) -> Result<f64> {
        Ok(self.entropy_changes(&[cell])?[0])
    }
}
