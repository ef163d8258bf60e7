//! The modified Bessel function `K0` of eq. (16).

use seek_core::math;

/// The modified Bessel function of the second kind of order zero, `K0(x)`, for `x > 0`.
///
/// The rational approximations of Numerical Recipes (3rd ed., `Bessik`), term for term as
/// the maintained `puruspe` crate (0.4.4, MIT OR Apache-2.0) evaluates them, with its
/// coefficients, but with `ln` and `exp` from the portable [`seek_core::math`] instead of
/// the platform's libm that `puruspe` calls (so the same bits everywhere). Relative error
/// below `1e-14` on the range the plume uses (see the tests). `K0` diverges at `0`: callers
/// keep `x > 0`.
#[must_use]
#[inline]
pub fn bessel_k0(x: f64) -> f64 {
    if x <= 1.0 {
        let z = x * x;
        let term = poly(z, &K0PI) * math::ln(x) / poly(1.0 - z, &K0QI);
        poly(z, &K0P) / poly(1.0 - z, &K0Q) - term
    } else {
        let z = 1.0 / x;
        math::exp(-x) * poly(z, &K0PP) / (x.sqrt() * poly(z, &K0QQ))
    }
}

/// `sum c[i] x^i` by Horner's rule, highest coefficient first, one rounding per step.
fn poly(x: f64, c: &[f64]) -> f64 {
    c.iter()
        .rev()
        .skip(1)
        .fold(c[c.len() - 1], |acc, &ci| acc * x + ci)
}

const K0PI: [f64; 5] = [
    1.0,
    2.346487949187396e-1,
    1.187082088663404e-2,
    2.150707366040937e-4,
    1.425433617130587e-6,
];
const K0QI: [f64; 3] = [
    9.847324170755358e-1,
    1.518_396_076_767_77e-2,
    8.362215678646257e-5,
];
const K0P: [f64; 5] = [
    1.159315156584126e-1,
    2.770731240515333e-1,
    2.066458134619875e-2,
    4.574734709978264e-4,
    3.454715527986737e-6,
];
const K0Q: [f64; 3] = [
    9.836249671709183e-1,
    1.627693622304549e-2,
    9.809660603621949e-5,
];
const K0PP: [f64; 8] = [
    1.253314137315499,
    1.475_731_032_429_9e1,
    6.123767403223466e1,
    1.121012633939949e2,
    9.285288485892228e1,
    3.198_289_277_679_66e1,
    3.595376024148513,
    6.160228690102976e-2,
];
const K0QQ: [f64; 8] = [
    1.0,
    1.189963006673403e1,
    5.027773590829784e1,
    9.496513373427093e1,
    8.318077493230258e1,
    3.181399777449301e1,
    4.443672926432041,
    1.408_295_601_966_6e-1,
];

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values from the issue (Abramowitz & Stegun / mpmath).
    #[test]
    #[allow(clippy::excessive_precision)] // the reference digits as published
    fn k0_matches_reference_values() {
        for (x, expected) in [
            (0.1, 2.427_069_024_702_016_6),
            (1.0, 0.421_024_438_240_708_34),
            (10.0, 1.778_006_231_616_765_2e-5),
        ] {
            let rel = (bessel_k0(x) - expected).abs() / expected;
            assert!(
                rel < 1e-12,
                "K0({x}) = {} vs {expected}, rel {rel}",
                bessel_k0(x)
            );
        }
    }

    /// The port evaluates `puruspe`'s expression term for term: wherever the platform's
    /// `ln` and `exp` agree with the correctly rounded ones (on this project's machines,
    /// at these points), the bits agree too. A changed coefficient or order of operations
    /// shows here.
    #[test]
    fn k0_is_puruspe_term_for_term() {
        let mut differ = 0;
        for i in 1..4000 {
            let x = f64::from(i) * 0.0125;
            let (ours, theirs) = (bessel_k0(x), puruspe::Kn(0, x));
            let rel = ((ours - theirs) / theirs).abs();
            assert!(rel <= 4.0 * f64::EPSILON, "K0({x}): {ours} vs {theirs}");
            differ += usize::from(ours != theirs);
        }
        assert!(differ <= 40, "{differ} of 3999 points differ from puruspe");
    }

    #[test]
    fn k0_is_decreasing_and_positive() {
        let mut prev = f64::INFINITY;
        for i in 1..2000 {
            let v = bessel_k0(f64::from(i) * 0.05);
            assert!(v > 0.0 && v < prev);
            prev = v;
        }
    }
}
