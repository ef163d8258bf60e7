//! The belief over several sources (SPEC section 15): the joint posterior over sets of `K`
//! source cells, whose rates superpose (`R(x) = sum_k R_theta_k(x)`), held exactly where the
//! sets are few and by a resample-move particle filter otherwise.
//!
//! A set is unordered and its cells distinct: the prior is uniform over the sets of `K`
//! cells the search has not excluded. Three things change the belief:
//!
//! - a measurement `z` at `x`: every set `S` is weighted by `p(z | rho(x) + sum_{c in S}
//!   R_c(x))`, where `rho(x)` is the rate of the sources already found (eq. 9 with the rates
//!   superposed);
//! - a visit of `x` that did not find a source there, with detection probability `p`: every
//!   set holding `x` is weighted by `1 - p` (section II's search-theory update);
//! - a source found at `x`: the sets that hold `x` are kept, with `x` taken out of them, and
//!   `x` joins the found sources whose rate every measurement, earlier ones included, now
//!   knows. The search goes on for `K - 1`.
//!
//! Policies plan on the occupancy marginal: the probability that an unfound source is in each
//! cell, `m(c) = sum_{S owns c} P(S)`, which sums to the number of unfound sources;
//! [`SourceSetBelief::marginal`] is `m / K` as a [`Posterior`].
//!
//! The exact belief enumerates the `C(n, K)` sets (up to [`EXACT_SET_LIMIT`]); 7,260 pairs
//! on 11 x 11, but 5.1e7 on 101 x 101. There the particle filter holds `N` sets with weights
//! (Gilks & Berzuini's resample-move: when the effective sample size falls under `N / 2`,
//! systematic resampling, then one Metropolis-Hastings move of one source per particle,
//! judged on every measurement and visit so far). `docs/design.md` ("Several sources")
//! argues the choice and says what it gives up.

mod belief;
mod particles;
#[cfg(test)]
mod tests;

pub use belief::{
    EXACT_SET_LIMIT, MAX_PARTICLES, MAX_SOURCES, MIN_PARTICLES, MOVE_EVERY, PARTICLE_FLOOR,
    SetEstimator, SourceSetBelief,
};
