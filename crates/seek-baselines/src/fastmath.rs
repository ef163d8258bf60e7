//! `x ln x` for a whole posterior in one vectorisable pass (space-aware infotaxis needs it
//! once per decision; `f64::ln` is a libm call per cell and does not vectorise).

const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
const LG1: f64 = f64::from_bits(0x3fe5_5555_5555_5593);
const LG2: f64 = f64::from_bits(0x3fd9_9999_9997_fa04);
const LG3: f64 = f64::from_bits(0x3fd2_4924_9422_9359);
const LG4: f64 = f64::from_bits(0x3fcc_71c5_1d8e_78af);
const LG5: f64 = f64::from_bits(0x3fc7_4664_96cb_03de);
const LG6: f64 = f64::from_bits(0x3fc3_9a09_d078_c69f);
const LG7: f64 = f64::from_bits(0x3fc2_f112_df3e_5244);

/// `ln x` for a finite normal `x > 0`, within one ulp of the correctly rounded value (see
/// the tests), without branches, so that a loop over it vectorises.
///
/// The classic reduction of FreeBSD's `e_log.c` (also musl's): `x = 2^k m` with
/// `m` in `[sqrt(2)/2, sqrt(2))`, `f = m - 1`, `s = f / (2 + f)`, and
/// `ln(1 + f) = f - f^2/2 + s (f^2/2 + R(s^2))` with its degree-14 minimax `R`; the exponent
/// is converted to `f64` by the `2^52` trick instead of an integer conversion, which AVX2
/// lacks for 64-bit lanes. Zero, subnormal, infinite and NaN inputs give meaningless
/// finite values: callers select them away.
#[inline(always)]
fn ln_normal(x: f64) -> f64 {
    // Move the mantissa range [sqrt(2)/2, sqrt(2)) to the bottom of one binade.
    let u = x
        .to_bits()
        .wrapping_add((0x3ff0_0000_u64 - 0x3fe6_a09e) << 32);
    let exponent = u >> 52;
    let k = f64::from_bits(0x4330_0000_0000_0000 | exponent) - (4_503_599_627_370_496.0 + 1023.0);
    let m = f64::from_bits((u & 0x000f_ffff_ffff_ffff) + (0x3fe6_a09e_u64 << 32));
    let f = m - 1.0;
    let hfsq = 0.5 * f * f;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    // Horner with fused multiply-adds (one rounding each, on every instruction set).
    let t1 = w * w.mul_add(w.mul_add(LG6, LG4), LG2);
    let t2 = z * w.mul_add(w.mul_add(w.mul_add(LG7, LG5), LG3), LG1);
    s.mul_add(hfsq + (t2 + t1), k * LN2_LO) - hfsq + f + k * LN2_HI
}

/// `x ln x`, `0` for `x` below the smallest normal number (including `0`).
#[inline(always)]
pub(crate) fn x_ln_x(x: f64) -> f64 {
    let v = x * ln_normal(x);
    if x >= f64::MIN_POSITIVE && x.is_finite() {
        v
    } else {
        0.0
    }
}

/// `x ln x` of every entry (probabilities: finite and `>= 0`), into `out` of the same
/// length (a plain loop over slices: `Vec::extend` would not be inlined into a SIMD
/// context, and would not vectorise).
#[inline(always)]
pub(crate) fn x_ln_x_into(x: &[f64], out: &mut [f64]) {
    for (o, &v) in out.iter_mut().zip(x) {
        *o = x_ln_x(v);
    }
}

#[cfg(test)]
#[allow(
    clippy::disallowed_methods,
    reason = "the platform's libm as an independent reference"
)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn ln_is_within_one_ulp_of_std() {
        // A deterministic sweep: every binade of normal numbers, and dense samples of [0, 4).
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut worst = 0;
        for i in 0..400_000_u64 {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let x = if i % 2 == 0 {
                f64::from_bits((state >> 2) % 0x7fe0_0000_0000_0000 + 0x0010_0000_0000_0000)
            } else {
                (state >> 11) as f64 / (1_u64 << 53) as f64 * 4.0
            };
            if !(x >= f64::MIN_POSITIVE) {
                continue;
            }
            let (fast, exact) = (ln_normal(x), x.ln());
            let err = if exact == 0.0 {
                u64::from(fast != 0.0) * 1000
            } else {
                ulps(fast, exact)
            };
            worst = worst.max(err);
            assert!(err <= 1, "ln({x:e}) = {fast:e}, std {exact:e}");
        }
        assert!(worst <= 1);
        for x in [
            1.0,
            2.0,
            0.5,
            f64::MIN_POSITIVE,
            f64::MAX,
            1.0 - f64::EPSILON,
            1.0 + f64::EPSILON,
            std::f64::consts::SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2,
        ] {
            assert!(ulps(ln_normal(x), x.ln()) <= 1, "{x:e}");
        }
    }

    #[test]
    fn x_ln_x_is_zero_at_zero_and_below_normals() {
        assert_eq!(x_ln_x(0.0), 0.0);
        assert_eq!(x_ln_x(1e-310), 0.0);
        assert_eq!(x_ln_x(1.0), 0.0);
        assert!((x_ln_x(0.25) - 0.25 * 0.25_f64.ln()).abs() < 1e-16);
    }
}
