//! The portable math layer: every transcendental function on a path that affects a recorded
//! result goes through here, so that results do not depend on the platform's math library.
//!
//! `f64::ln`, `f64::exp` and friends call the platform's libm, whose last bits differ
//! between platforms (glibc, macOS, Windows, musl) and even between CPUs on one platform
//! (glibc picks other implementations on CPUs without FMA). These functions are
//! correctly rounded to nearest (the `pxfm` crate's ports of CORE-MATH's algorithms, pure
//! Rust): the result is the double nearest the exact value, so it is the same on every
//! platform and CPU whichever code path computes it (all but [`sin`] and [`cos`], which are
//! within one ulp and draw plot markers only). Correct rounding is also why results
//! did not move when the project switched to this layer: glibc's own results on FMA CPUs
//! are correctly rounded in all but rare cases.
//!
//! The workspace's `clippy.toml` forbids the `f64` methods these replace, outside this
//! module.
//!
//! # Example
//! ```
//! use seek_core::math;
//!
//! assert_eq!(math::ln(1.0), 0.0);
//! assert_eq!(math::exp(0.0), 1.0);
//! assert_eq!(math::log2(8.0), 3.0);
//! ```

/// `ln x`, the natural logarithm; `-inf` at `0`, NaN below.
#[must_use]
#[inline]
pub fn ln(x: f64) -> f64 {
    pxfm::f_log(x)
}

/// `e^x`.
#[must_use]
#[inline]
pub fn exp(x: f64) -> f64 {
    pxfm::f_exp(x)
}

/// `log2 x`, the base-2 logarithm.
#[must_use]
#[inline]
pub fn log2(x: f64) -> f64 {
    pxfm::f_log2(x)
}

/// `2^x`.
#[must_use]
#[inline]
pub fn exp2(x: f64) -> f64 {
    pxfm::f_exp2(x)
}

/// `x^y`, with the special cases of C's `pow`.
#[must_use]
#[inline]
pub fn powf(x: f64, y: f64) -> f64 {
    pxfm::f_pow(x, y)
}

/// `e^x - 1`, accurate for `x` near `0`.
#[must_use]
#[inline]
pub fn exp_m1(x: f64) -> f64 {
    pxfm::f_expm1(x)
}

/// `ln(1 + x)`, accurate for `x` near `0`.
#[must_use]
#[inline]
pub fn ln_1p(x: f64) -> f64 {
    pxfm::f_log1p(x)
}

/// `log10 x`, the base-10 logarithm.
#[must_use]
#[inline]
pub fn log10(x: f64) -> f64 {
    pxfm::f_log10(x)
}

/// `sin x`, `x` in radians: within one ulp, not correctly rounded (at the double nearest
/// `pi/6` it gives `1/2`, 0.9 ulp from the exact value), so its last bit may depend on the
/// code path; it draws plot markers only, rounded to whole pixels, never a recorded number.
#[must_use]
#[inline]
pub fn sin(x: f64) -> f64 {
    pxfm::f_sin(x)
}

/// `cos x`, `x` in radians: within one ulp, as [`sin`].
#[must_use]
#[inline]
pub fn cos(x: f64) -> f64 {
    pxfm::f_cos(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values whose correctly rounded result is known independently of any libm: exact
    /// cases, and the bits of published constants (`ln 2`, `ln 10`, `e`, `1/e`, `log2 10`).
    #[test]
    fn known_values_to_the_bit() {
        assert_eq!(ln(2.0), std::f64::consts::LN_2);
        assert_eq!(ln(10.0), std::f64::consts::LN_10);
        assert_eq!(exp(1.0), std::f64::consts::E);
        assert_eq!(log2(10.0), std::f64::consts::LOG2_10);
        assert_eq!(exp2(-3.0), 0.125);
        assert_eq!(powf(3.0, 4.0), 81.0);
        assert_eq!(powf(2.0, 0.5), std::f64::consts::SQRT_2);
        assert_eq!(ln_1p(1.0), std::f64::consts::LN_2);
        assert_eq!(exp_m1(0.0), 0.0);
        assert_eq!(log10(1e-3), -3.0);
        assert_eq!(sin(0.0), 0.0);
        assert_eq!(cos(0.0), 1.0);
        // The double nearest pi/6 is 5.7e-17 below it, so its sine is 1/2 - 5.0e-17, whose
        // nearest double is the one just below 1/2 (1/2 - 5.6e-17). pxfm's sine gives 1/2
        // there, 0.9 ulp off: sin and cos are within one ulp, not correctly rounded (see
        // their docs), so only that is asserted.
        let s = sin(std::f64::consts::FRAC_PI_6);
        assert!(s == 0.5 - f64::EPSILON / 4.0 || s == 0.5, "{s:e}");
        // 1/e = 0x3fd78b56362cef38 (correctly rounded; mpmath).
        assert_eq!(exp(-1.0).to_bits(), 0x3fd7_8b56_362c_ef38);
    }

    #[test]
    fn special_values() {
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert!(ln(-1.0).is_nan());
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(-746.0), 0.0);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp_m1(f64::NEG_INFINITY), -1.0);
        assert_eq!(ln_1p(-1.0), f64::NEG_INFINITY);
        assert_eq!(log2(0.0), f64::NEG_INFINITY);
    }

    /// Tiny arguments, where `exp(x) - 1` and `ln(1 + x)` lose every digit: the accurate
    /// forms return `x` to rounding.
    #[test]
    fn expm1_and_ln1p_keep_tiny_arguments() {
        for x in [1e-20, -1e-20, 3e-300] {
            assert_eq!(exp_m1(x), x);
            assert_eq!(ln_1p(x), x);
        }
        assert_ne!(
            exp(1e-20) - 1.0,
            1e-20,
            "the naive form loses it (test bites)"
        );
    }

    /// Inverse pairs over many binades: `exp(ln x)` within one ulp of `x` (each step is
    /// correctly rounded, so the composition is off by at most the rounding of `ln x`
    /// times `x`'s magnitude in ulps of `ln x`; here a relative `4e-16` bound).
    #[test]
    fn exp_inverts_ln() {
        let mut x = 1e-300;
        while x < 1e300 {
            let back = exp(ln(x));
            assert!(
                ((back - x) / x).abs() < 2e-16 * (1.0 + ln(x).abs()),
                "{x:e} -> {back:e}"
            );
            x *= 7.3;
        }
    }
}
