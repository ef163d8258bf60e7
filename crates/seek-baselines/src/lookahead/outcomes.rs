//! The per-outcome bookkeeping of the lookahead: for each candidate, outcome by outcome,
//! the sums of the passes, the candidate's own term and the mass left, until that mass is
//! negligible.

use seek_bayes::{GridRows, OUTCOME_TAIL, Result};
use seek_core::{Cell, math};

use super::api::Lookahead;
use super::passes::{Pass, Sums};

/// The sums of one outcome: over every cell but the candidate (`rest`), and the candidate's
/// own term `own = w(x') L(x')` with `own_s1 = own ln w(x')` and `own_s2 = w(x') L ln L`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Outcome {
    pub(super) z: u32,
    pub(super) rest: Sums,
    pub(super) own: f64,
    pub(super) own_s1: f64,
    pub(super) own_s2: f64,
}

impl Outcome {
    /// `S0`.
    pub(super) fn weight(&self) -> f64 {
        self.rest.s0 + self.own
    }

    /// `H_z` in nats. With `a = rest / S0` and `b = own / S0 = 1 - a`,
    /// `H = a ln S0 - (S1 + S2)_rest / S0 - b ln b`: when the belief concentrates on the
    /// candidate (only possible for `detection < 1`) every term is small, so the entropy
    /// keeps its relative accuracy instead of being the difference of two numbers near
    /// `ln S0`, which matters to space-aware infotaxis's `log2` near zero.
    pub(super) fn entropy(&self) -> f64 {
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
    pub(super) fn mean_distance(&self) -> f64 {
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
pub(super) struct Run {
    pub(super) p_end: f64,
    /// `w(x') = pi(x') (1 - detection)`.
    pub(super) keep: f64,
    /// `1 - p_end`.
    pub(super) mass: f64,
    /// `sum pi` over every cell but the candidate, summed where the candidate holds more
    /// than half of the belief (`None` elsewhere: `sum pi - pi(x')` keeps its digits there).
    pub(super) rest: Option<f64>,
    /// Mass of the outcomes not yet enumerated.
    pub(super) left: f64,
    pub(super) outcomes: Vec<Outcome>,
}

/// `x ln x`, `0` at `0`.
pub(super) fn xlnx(x: f64) -> f64 {
    if x > 0.0 { x * math::ln(x) } else { 0.0 }
}

impl Lookahead<'_> {
    /// Runs the passes over outcomes for `cells`, `NC` candidates at a time, each candidate
    /// until its mass left is negligible; returns per cell `p_end`, the outcomes and the mass
    /// left. A group shorter than `NC` repeats its last cell (and drops the repeats).
    ///
    /// For a categorical sensor the likelihoods of the outcomes sum to one for every source,
    /// so the last outcome's `S0`, `S1` and `S3` are the totals less the other outcomes'
    /// (cancellation there costs about `1e-16` of the rest of the belief, whose total is
    /// summed where the candidate holds most of it), and only its `S2` takes a pass.
    pub(super) fn run<const NC: usize, const VECS: usize, const S2: bool, const FULL: bool>(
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
                let (mass, rest) = if p_cell > 0.5 {
                    let rest = self.mass_except(cands[i]);
                    (rest + p_cell * (1.0 - self.detection), Some(rest))
                } else {
                    ((1.0 - p_end).max(0.0), None)
                };
                Run {
                    p_end,
                    keep: p_cell * (1.0 - self.detection),
                    mass,
                    rest,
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
                        // The rest of the belief, less the other outcomes' weights. Where
                        // the candidate holds most of the belief, `sum pi - pi(x')` is a
                        // difference of two numbers near one (about 1e-16 absolute), which
                        // entrotaxis' predictive, normalised by that small rest, would
                        // magnify (3.9e-10 in its objective once): the summed rest instead.
                        let rest = state[i]
                            .rest
                            .unwrap_or_else(|| mass - self.posterior.prob(c));
                        Sums {
                            s0: (rest - others(|s| s.s0)).max(0.0),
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
}
