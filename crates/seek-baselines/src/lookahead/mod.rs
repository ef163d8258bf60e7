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
//!   outcome's `S0`, `S1`, `S3` are the totals less the other outcomes' (an error of about
//!   `1e-16` of the rest of the belief, whose total is summed rather than taken as
//!   `sum pi - pi(x')` where the candidate holds most of the belief) and only its `S2` takes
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
//!
//! # Layout
//! - `api`: [`Lookahead`], [`Forecast`] and [`OutcomeForecast`], the objectives' entry points.
//! - `outcomes`: the per-outcome bookkeeping, candidate by candidate: the mass left, the
//!   complement rule for a categorical sensor's last outcome, and the candidate's own term.
//! - `passes`: the SIMD passes over the grid and the sums they accumulate.

mod api;
mod outcomes;
mod passes;

pub use api::{Forecast, Lookahead, OutcomeForecast};

#[cfg(doc)]
use seek_bayes::{GridRows, OUTCOME_TAIL, ObservationModel, OffsetTable};
