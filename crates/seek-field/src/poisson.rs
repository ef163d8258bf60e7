//! Exact Poisson probabilities in log space (eq. 6).

use std::sync::OnceLock;

use seek_core::math;

/// Largest `n` whose `ln(n!)` comes from the exact product table.
const TABLE_MAX: usize = 170;

fn table() -> &'static [f64; TABLE_MAX + 1] {
    static TABLE: OnceLock<[f64; TABLE_MAX + 1]> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [0.0; TABLE_MAX + 1];
        let mut factorial = 1.0_f64;
        for (n, slot) in t.iter_mut().enumerate().skip(1) {
            factorial *= n as f64;
            *slot = math::ln(factorial);
        }
        t
    })
}

/// `ln(n!)`: from the product `n!` (exactly rounded for `n <= 22`) up to 170, from Stirling's
/// series beyond (truncation error below `1 / (1680 n^7)`, under `1e-19` there).
#[must_use]
pub fn ln_factorial(n: u32) -> f64 {
    let k = n as usize;
    if k <= TABLE_MAX {
        return table()[k];
    }
    let n = f64::from(n);
    let inv = 1.0 / n;
    let inv2 = inv * inv;
    let series = inv * (1.0 / 12.0 - inv2 * (1.0 / 360.0 - inv2 / 1260.0));
    n * math::ln(n) - n + 0.5 * math::ln(2.0 * std::f64::consts::PI * n) + series
}

/// `ln P(Z = z)` for `Z ~ Poisson(mean)`: `z ln(mean) - mean - ln(z!)`, exact in log space
/// (no underflow for extreme counts). `mean = 0` gives `0` for `z = 0` and `-inf` otherwise.
#[must_use]
pub fn poisson_log_pmf(z: u32, mean: f64) -> f64 {
    if mean <= 0.0 {
        return if z == 0 { 0.0 } else { f64::NEG_INFINITY };
    }
    f64::from(z) * math::ln(mean) - mean - ln_factorial(z)
}

/// `ln P(Z >= k)` for `Z ~ Poisson(mean)`, accurate in both tails.
///
/// Below the mode it sums the upper series from `P(Z = k)`; above, it takes the complement
/// of the lower sum, which is then at most about one half.
#[must_use]
pub fn poisson_tail_log(k: u32, mean: f64) -> f64 {
    if k == 0 {
        return 0.0;
    }
    if mean <= 0.0 {
        return f64::NEG_INFINITY;
    }
    if mean < f64::from(k) + 1.0 {
        // P(Z >= k) = P(Z = k) * sum_j prod_{i=1..j} mean / (k + i); ratios < 1.
        let mut term = 1.0_f64;
        let mut sum = 1.0_f64;
        let mut i = 1.0_f64;
        while term > 1e-17 * sum {
            term *= mean / (f64::from(k) + i);
            sum += term;
            i += 1.0;
        }
        poisson_log_pmf(k, mean) + math::ln(sum)
    } else {
        let lower: f64 = (0..k).map(|j| math::exp(poisson_log_pmf(j, mean))).sum();
        math::ln_1p(-lower)
    }
}

#[cfg(test)]
#[allow(
    clippy::disallowed_methods,
    reason = "the platform's libm as an independent reference"
)]
mod tests {
    use super::*;

    #[test]
    fn ln_factorial_matches_known_values() {
        assert_eq!(ln_factorial(0), 0.0);
        assert_eq!(ln_factorial(1), 0.0);
        assert!((ln_factorial(10) - 3_628_800.0_f64.ln()).abs() < 1e-15);
        // mpmath, 30 digits: loggamma(171), loggamma(201), loggamma(1001).
        for (n, expected) in [
            (170, 706.573_062_245_787_3),
            (200, 863.231_987_192_405_5),
            (1000, 5_912.128_178_488_163),
        ] {
            let rel = (ln_factorial(n) - expected).abs() / expected;
            assert!(rel < 1e-15, "ln({n}!) = {} vs {expected}", ln_factorial(n));
        }
    }

    #[test]
    fn pmf_sums_to_one_and_matches_direct_formula() {
        for mean in [0.01, 0.7, 3.0, 11.0, 42.0] {
            let total: f64 = (0..400).map(|z| poisson_log_pmf(z, mean).exp()).sum();
            assert!((total - 1.0).abs() < 1e-13, "mean {mean}: {total}");
        }
        let direct = (-3.0_f64).exp() * 3.0_f64.powi(4) / 24.0;
        assert!((poisson_log_pmf(4, 3.0).exp() - direct).abs() < 1e-16);
    }

    #[test]
    fn extreme_counts_stay_finite() {
        let ll = poisson_log_pmf(1_000_000, 0.1);
        assert!(ll.is_finite() && ll < -1e6);
        assert_eq!(poisson_log_pmf(3, 0.0), f64::NEG_INFINITY);
        assert_eq!(poisson_log_pmf(0, 0.0), 0.0);
    }

    #[test]
    fn tail_agrees_with_complement_of_sums() {
        for mean in [1e-6, 0.3, 2.0, 5.0, 9.5, 30.0] {
            for k in 1..12 {
                let lower: f64 = (0..k).map(|j| poisson_log_pmf(j, mean).exp()).sum();
                let upper: f64 = (k..600).map(|j| poisson_log_pmf(j, mean).exp()).sum();
                let tail = poisson_tail_log(k, mean).exp();
                assert!((tail - upper).abs() <= 1e-13 * upper.max(1e-300) + 1e-300);
                assert!((tail + lower - 1.0).abs() < 1e-13);
            }
        }
        // Deep tail: no cancellation.
        let t = poisson_tail_log(5, 1e-6);
        assert!((t - poisson_log_pmf(5, 1e-6)).abs() < 1e-6);
    }
}
