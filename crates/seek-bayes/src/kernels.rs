//! Small numeric loops written so the compiler vectorises them, and the [`Engine`] that runs
//! the hottest of them with 4- or 8-lane vectors, bit-identically on every machine.

use pulp::{Simd, WithSimd};

use crate::table::GridRows;

/// Lanes of every vector [`Engine::new`]'s engines run: AVX2's `f64x4`, or pulp's portable
/// 4-lane emulation, so that the summation order (cell to lane) is the same on every machine.
pub const LANES: usize = 4;

/// An instruction set with 4-lane `f64` vectors: AVX2 + FMA where the CPU has it (chosen at
/// run time), pulp's portable 4-lane emulation otherwise. Every operation rounds exactly
/// once in both and the lane layout is the same, so a kernel gives bit-identical results on
/// every machine. [`Engine::widest`] may also choose AVX-512's 8 lanes (with the `avx512`
/// feature), for the kernels written for both widths (the estimator's update, whose 8 accumulators per row are two
/// 4-lane vectors or one 8-lane vector, the same lanes).
#[derive(Debug, Clone, Copy)]
pub enum Engine {
    /// AVX-512 (8 lanes); only from [`Engine::widest`], with the `avx512` feature.
    #[cfg(all(target_arch = "x86_64", feature = "avx512"))]
    V4(pulp::x86::V4),
    /// AVX2 + FMA.
    #[cfg(target_arch = "x86_64")]
    V3(pulp::x86::V3),
    /// Portable code.
    Portable,
}

impl Default for Engine {
    fn default() -> Self {
        Self::new()
    }
}

impl Engine {
    /// The best engine of this CPU.
    #[must_use]
    pub fn new() -> Self {
        #[cfg(target_arch = "x86_64")]
        if let Some(v3) = pulp::x86::V3::try_new() {
            return Self::V3(v3);
        }
        Self::Portable
    }

    /// The widest engine of this CPU: [`Engine::new`]'s, or AVX-512 where the CPU has it
    /// and the `avx512` feature is on, for kernels written for 8 lanes as well as 4.
    #[must_use]
    pub fn widest() -> Self {
        #[cfg(all(target_arch = "x86_64", feature = "avx512"))]
        if let Some(v4) = pulp::x86::V4::try_new() {
            return Self::V4(v4);
        }
        Self::new()
    }

    /// The portable engine, for comparisons with [`Engine::new`].
    #[must_use]
    pub fn portable() -> Self {
        Self::Portable
    }

    /// Runs `op` compiled for the engine's instruction set.
    #[inline(always)]
    pub fn run<Op: WithSimd>(self, op: Op) -> Op::Output {
        match self {
            #[cfg(all(target_arch = "x86_64", feature = "avx512"))]
            Self::V4(v4) => Simd::vectorize(v4, op),
            #[cfg(target_arch = "x86_64")]
            Self::V3(v3) => Simd::vectorize(v3, op),
            Self::Portable => Simd::vectorize(pulp::Scalar256b, op),
        }
    }
}

/// `pi <- pi l` row by row over a `width`-wide posterior in place, returning the sum of the
/// products: the products, and their sum in the same order, of [`mul_into_sum`] applied to
/// each row and the row sums added in order (so bit-identical to it), as a
/// [`pulp::WithSimd`] operation.
pub(crate) struct MulAssignRows<'k> {
    pub probs: &'k mut [f64],
    pub width: usize,
    pub likelihood: &'k GridRows<'k>,
}

/// The sum of one row's products from its accumulators (lanes 0-3 in `a` and 4-7 in `b` of
/// 4-lane vectors, or 0-7 in `a` of an 8-lane one), then the tail, in the order of
/// [`mul_into_sum`].
#[inline(always)]
fn row_sum<S: Simd>(a: S::f64s, b: S::f64s, tail: f64) -> f64 {
    let mut lanes = [0.0_f64; 16];
    {
        let (v, _) = S::as_mut_simd_f64s(&mut lanes);
        v[0] = a;
        if S::F64_LANES == 4 {
            v[1] = b;
        }
    }
    let pairs = [0, 2, 4, 6].map(|i| lanes[i] + lanes[i + 1]);
    ((pairs[0] + pairs[1]) + (pairs[2] + pairs[3])) + tail
}

/// `row <- row l` over the last `n % 8` cells of a row, returning their sum in order.
#[inline(always)]
fn mul_assign_tail(row: &mut [f64], l: &[f64]) -> f64 {
    let mut tail = 0.0;
    for (x, y) in row.iter_mut().zip(l) {
        *x *= y;
        tail += *x;
    }
    tail
}

impl WithSimd for MulAssignRows<'_> {
    type Output = f64;

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) -> f64 {
        // Vectors per block of eight cells: two of 4 lanes or one of 8.
        let per = 8 / S::F64_LANES;
        debug_assert!(per * S::F64_LANES == 8);
        let n = self.width;
        let main = n - n % 8;
        let zero = simd.splat_f64s(0.0);
        let mut evidence = 0.0;
        // Two rows at once: their accumulators are independent, so the additions of one do
        // not wait on the other's (a row of the paper's grid is only 12 blocks of eight).
        let mut pairs = self.probs.chunks_exact_mut(2 * n);
        let mut y = 0;
        for pair in &mut pairs {
            let (r0, r1) = pair.split_at_mut(n);
            let (l0, l1) = (
                &self.likelihood.row(y)[..n],
                &self.likelihood.row(y + 1)[..n],
            );
            let (mut a0, mut b0, mut a1, mut b1) = (zero, zero, zero, zero);
            {
                let (v0, _) = S::as_mut_simd_f64s(&mut r0[..main]);
                let (w0, _) = S::as_simd_f64s(&l0[..main]);
                let (v1, _) = S::as_mut_simd_f64s(&mut r1[..main]);
                let (w1, _) = S::as_simd_f64s(&l1[..main]);
                for (((x0, y0), x1), y1) in v0
                    .chunks_exact_mut(per)
                    .zip(w0.chunks_exact(per))
                    .zip(v1.chunks_exact_mut(per))
                    .zip(w1.chunks_exact(per))
                {
                    let (p0, p1) = (simd.mul_f64s(x0[0], y0[0]), simd.mul_f64s(x1[0], y1[0]));
                    x0[0] = p0;
                    x1[0] = p1;
                    a0 = simd.add_f64s(a0, p0);
                    a1 = simd.add_f64s(a1, p1);
                    if per == 2 {
                        let (q0, q1) = (simd.mul_f64s(x0[1], y0[1]), simd.mul_f64s(x1[1], y1[1]));
                        x0[1] = q0;
                        x1[1] = q1;
                        b0 = simd.add_f64s(b0, q0);
                        b1 = simd.add_f64s(b1, q1);
                    }
                }
            }
            let t0 = mul_assign_tail(&mut r0[main..], &l0[main..]);
            let t1 = mul_assign_tail(&mut r1[main..], &l1[main..]);
            evidence += row_sum::<S>(a0, b0, t0);
            evidence += row_sum::<S>(a1, b1, t1);
            y += 2;
        }
        for row in pairs.into_remainder().chunks_exact_mut(n) {
            let l = &self.likelihood.row(y)[..n];
            let (mut a, mut b) = (zero, zero);
            {
                let (v, _) = S::as_mut_simd_f64s(&mut row[..main]);
                let (w, _) = S::as_simd_f64s(&l[..main]);
                for (x, y) in v.chunks_exact_mut(per).zip(w.chunks_exact(per)) {
                    let p = simd.mul_f64s(x[0], y[0]);
                    x[0] = p;
                    a = simd.add_f64s(a, p);
                    if per == 2 {
                        let q = simd.mul_f64s(x[1], y[1]);
                        x[1] = q;
                        b = simd.add_f64s(b, q);
                    }
                }
            }
            let t = mul_assign_tail(&mut row[main..], &l[main..]);
            evidence += row_sum::<S>(a, b, t);
            y += 1;
        }
        evidence
    }
}

/// [`scale_in_place`] as a [`pulp::WithSimd`] operation (bit-identical to it).
pub(crate) struct ScaleInPlace<'k> {
    pub v: &'k mut [f64],
    pub s: f64,
}

impl WithSimd for ScaleInPlace<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: Simd>(self, simd: S) {
        let (s, floor, zero) = (
            simd.splat_f64s(self.s),
            simd.splat_f64s(f64::MIN_POSITIVE),
            simd.splat_f64s(0.0),
        );
        // The cells before the first 64-byte boundary one by one, so that every vector is
        // aligned (an unaligned one can straddle two cache lines); then the vectors, last
        // first: right after a forward pass over the same array, its end is still in the L1
        // cache. Every cell is scaled alone, so neither changes a result.
        let skew = (self.v.as_ptr() as usize % 64) / std::mem::size_of::<f64>();
        let (start, rest) = self.v.split_at_mut(((8 - skew) % 8).min(self.v.len()));
        let (head, tail) = S::as_mut_simd_f64s(rest);
        scale_in_place(tail, self.s);
        for x in head.iter_mut().rev() {
            let p = simd.mul_f64s(*x, s);
            *x = simd.select_f64s(simd.less_than_f64s(p, floor), zero, p);
        }
        scale_in_place(start, self.s);
    }
}

/// `sum a_i b_i` with eight independent accumulators (vectorisable, and deterministic:
/// the summation order depends only on the length).
#[must_use]
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0_f64; 8];
    let mut ca = a.chunks_exact(8);
    let mut cb = b.chunks_exact(8);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for i in 0..8 {
            acc[i] += x[i] * y[i];
        }
    }
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let left = (acc[0] + acc[4]) + (acc[1] + acc[5]);
    let right = (acc[2] + acc[6]) + (acc[3] + acc[7]);
    left + right + tail
}

/// `out_i = a_i b_i`, returning `sum out_i` (eight accumulators, as [`dot`]).
#[inline]
pub(crate) fn mul_into_sum(a: &[f64], b: &[f64], out: &mut [f64]) -> f64 {
    let n = a.len().min(b.len()).min(out.len());
    let (a, b, out) = (&a[..n], &b[..n], &mut out[..n]);
    // Four pairs of lanes, each pair one SSE2 register: the products are stored and summed
    // without shuffles.
    let mut acc = [[0.0_f64; 2]; 4];
    let mut ca = a.chunks_exact(8);
    let mut cb = b.chunks_exact(8);
    let mut co = out.chunks_exact_mut(8);
    for ((x, y), o) in (&mut ca).zip(&mut cb).zip(&mut co) {
        for (j, pair) in acc.iter_mut().enumerate() {
            for (k, lane) in pair.iter_mut().enumerate() {
                let i = 2 * j + k;
                let p = x[i] * y[i];
                o[i] = p;
                *lane += p;
            }
        }
    }
    let mut tail = 0.0;
    for ((x, y), o) in ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .zip(co.into_remainder())
    {
        *o = x * y;
        tail += *o;
    }
    let [p0, p1, p2, p3] = acc.map(|[a, b]| a + b);
    ((p0 + p1) + (p2 + p3)) + tail
}

/// `dst_i = src_i * s`, with results below the smallest normal double (`2.2e-308`) flushed
/// to zero: subnormal numbers are exact to few digits and make every later multiplication
/// on them a hundred times slower on common CPUs.
#[inline]
pub(crate) fn scale_into(src: &[f64], s: f64, dst: &mut [f64]) {
    for (d, &v) in dst.iter_mut().zip(src) {
        let x = v * s;
        *d = if x < f64::MIN_POSITIVE { 0.0 } else { x };
    }
}

/// `v_i *= s` in place, flushing results below the smallest normal double to zero as
/// [`scale_into`] does.
#[inline]
pub(crate) fn scale_in_place(v: &mut [f64], s: f64) {
    for d in v.iter_mut() {
        let x = *d * s;
        *d = if x < f64::MIN_POSITIVE { 0.0 } else { x };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dot_matches_naive_sum() {
        for n in [0, 1, 7, 8, 9, 31, 101] {
            let a: Vec<f64> = (0..n).map(|i| f64::from(i) * 0.5 + 1.0).collect();
            let b: Vec<f64> = (0..n).map(|i| 1.0 / (f64::from(i) + 1.0)).collect();
            let naive: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!((dot(&a, &b) - naive).abs() <= 1e-12 * naive.abs().max(1.0));
            let mut out = vec![0.0; a.len()];
            let sum = mul_into_sum(&a, &b, &mut out);
            assert!((sum - naive).abs() <= 1e-12 * naive.abs().max(1.0));
            assert!(
                out.iter()
                    .zip(a.iter().zip(&b))
                    .all(|(o, (x, y))| *o == x * y)
            );
        }
    }
}
