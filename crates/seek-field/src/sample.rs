//! Drawing Poisson counts with the portable math layer, so that a simulated measurement is
//! the same on every platform.
//!
//! `rand_distr`'s `Poisson` calls the platform's `exp`, `ln` and `powf` (through
//! `num-traits`), so its draws could differ between machines. This sampler draws the same
//! numbers as `rand_distr` 0.6 below a mean of 12 (Knuth's multiplication method, the same
//! uniform draws and the same comparisons, with `exp` from [`seek_core::math`]); from 12 on
//! it uses Hörmann's transformed rejection with squeeze (PTRS, 1993), which needs only `ln`
//! and `ln k!`, instead of `rand_distr`'s ziggurat-based method.

use rand::{Rng, RngExt};
use seek_core::math;

use crate::poisson::ln_factorial;

/// Means from here on are drawn by PTRS (Knuth's method needs about `mean` uniforms).
const KNUTH_MAX: f64 = 12.0;

/// One draw of `Z ~ Poisson(mean)`; `0` for a mean that is not positive (or NaN), and
/// `u32::MAX` for a mean so large that counts do not fit (`mean > 4e9`) or infinite.
pub fn poisson_sample(mean: f64, rng: &mut dyn Rng) -> u32 {
    if !(mean > 0.0) {
        return 0;
    }
    if mean < KNUTH_MAX {
        knuth(mean, rng)
    } else if mean <= 4e9 {
        ptrs(mean, rng)
    } else {
        u32::MAX
    }
}

/// Knuth's method: multiply uniforms until the product falls to `e^-mean`.
fn knuth(mean: f64, rng: &mut dyn Rng) -> u32 {
    let limit = math::exp(-mean);
    let mut count = 0;
    let mut p: f64 = rng.random();
    while p > limit {
        p *= rng.random::<f64>();
        count += 1;
    }
    count
}

/// Transformed rejection with squeeze (W. Hörmann, "The transformed rejection method for
/// generating Poisson random variables", Insurance: Mathematics and Economics 12, 1993),
/// for `mean >= 10`.
fn ptrs(mean: f64, rng: &mut dyn Rng) -> u32 {
    let sqrt_mean = mean.sqrt();
    let ln_mean = math::ln(mean);
    let b = 0.931 + 2.53 * sqrt_mean;
    let a = -0.059 + 0.02483 * b;
    let ln_inv_alpha = math::ln(1.1239 + 1.1328 / (b - 3.4));
    let v_r = 0.9277 - 3.6224 / (b - 2.0);
    loop {
        let u = rng.random::<f64>() - 0.5;
        let v: f64 = rng.random();
        let us = 0.5 - u.abs();
        let k = ((2.0 * a / us + b) * u + mean + 0.43).floor();
        if us >= 0.07 && v <= v_r {
            return k as u32;
        }
        if k < 0.0 || (us < 0.013 && v > us) {
            continue;
        }
        // k >= 0 and below about mean + 40 sqrt(mean) + 1e3: fits a u32 for mean <= 4e9.
        let kk = k as u32;
        let lhs = math::ln(v) + ln_inv_alpha - math::ln(a / (us * us) + b);
        if lhs <= -mean + k * ln_mean - ln_factorial(kk) {
            return kk;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poisson::poisson_log_pmf;
    use rand::SeedableRng;
    use rand_distr::Distribution;
    use rand_pcg::Pcg64;

    /// Below a mean of 12, the same draws as `rand_distr` from the same stream (which, on a
    /// platform whose `exp` is correctly rounded at these means, is the same arithmetic).
    #[test]
    fn below_twelve_the_draws_of_rand_distr() {
        for mean in [1e-3, 0.3, 1.0, 2.5, 5.0, 11.13, 11.999] {
            let mut ours = Pcg64::seed_from_u64(7);
            let mut theirs = Pcg64::seed_from_u64(7);
            let d = rand_distr::Poisson::new(mean).unwrap();
            for i in 0..20_000 {
                let expected: f64 = d.sample(&mut theirs);
                assert_eq!(
                    f64::from(poisson_sample(mean, &mut ours)),
                    expected,
                    "mean {mean}, draw {i}"
                );
            }
        }
    }

    /// Pearson's chi-square of `n` draws from `Poisson(draw_mean)` against the pmf of
    /// `Poisson(mean)`, with its degrees of freedom, over bins of consecutive counts.
    fn chi_square(mean: f64, draw_mean: f64, n: u32, seed: u64) -> (f64, usize) {
        let mut rng = Pcg64::seed_from_u64(seed);
        let hi = (mean + 12.0 * mean.sqrt() + 20.0) as usize;
        let mut counts = vec![0_u32; hi + 1];
        for _ in 0..n {
            let z = (poisson_sample(draw_mean, &mut rng) as usize).min(hi);
            counts[z] += 1;
        }
        let expected: Vec<f64> = (0..=hi)
            .map(|z| f64::from(n) * math::exp(poisson_log_pmf(z as u32, mean)))
            .collect();
        // Bins: pool consecutive counts until each holds at least 20 expected draws; the
        // last bin also takes the expected mass beyond `hi`.
        let beyond = (f64::from(n) - expected.iter().sum::<f64>()).max(0.0);
        let (mut stat, mut bins) = (0.0, 0);
        let (mut obs, mut exp) = (0.0, 0.0);
        for (z, (&c, &e)) in counts.iter().zip(&expected).enumerate() {
            obs += f64::from(c);
            exp += e;
            if z == hi {
                exp += beyond;
            }
            if exp >= 20.0 || z == hi {
                stat += (obs - exp) * (obs - exp) / exp;
                bins += 1;
                (obs, exp) = (0.0, 0.0);
            }
        }
        (stat, bins - 1)
    }

    /// The chi-square statistic with `df` degrees of freedom exceeds `df + 6 sqrt(2 df)`
    /// (about 6 standard deviations) with probability below 1e-6 for the df used here.
    fn too_large(stat: f64, df: usize) -> bool {
        let df = df as f64;
        stat > df + 6.0 * (2.0 * df).sqrt()
    }

    /// Both methods draw from the Poisson law: 20 seeded replicates of 50 000 draws per
    /// mean pass a chi-square test at about six standard deviations; draws from a mean
    /// off by 5% (the companion case) fail it.
    #[test]
    fn draws_follow_the_poisson_law() {
        for mean in [0.7, 5.0, 11.5, 12.0, 30.0, 250.0, 1e4] {
            for seed in 0..20 {
                let (stat, df) = chi_square(mean, mean, 50_000, seed);
                assert!(
                    !too_large(stat, df),
                    "mean {mean} seed {seed}: {stat} on {df}"
                );
            }
            let (stat, df) = chi_square(mean, mean * 1.05, 50_000, 99);
            assert!(
                too_large(stat, df),
                "mean {mean} off by 5% passed: {stat} on {df}"
            );
        }
    }

    #[test]
    fn degenerate_means() {
        let mut rng = Pcg64::seed_from_u64(1);
        assert_eq!(poisson_sample(0.0, &mut rng), 0);
        assert_eq!(poisson_sample(-1.0, &mut rng), 0);
        assert_eq!(poisson_sample(f64::NAN, &mut rng), 0);
        assert_eq!(poisson_sample(f64::INFINITY, &mut rng), u32::MAX);
        assert_eq!(poisson_sample(1e12, &mut rng), u32::MAX);
    }
}
