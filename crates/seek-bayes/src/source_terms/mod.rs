//! Unknown source parameters (SPEC section 13): the release rate and the wind direction
//! estimated with the source's cell.
//!
//! The state is the grid times the parameter levels, `(theta, q, w)`, and eq. (9) holds on
//! that product:
//! `pi_k(theta, l) = pi_{k-1}(theta, l) p_{theta,l}(z | x) / sum_{theta',l'} pi_{k-1}(theta', l') p_{theta',l'}(z | x)`.
//! It is stored as a weight per level and the conditional posterior of the cell given the
//! level, `pi(theta, l) = w_l pi(theta | l)`, so that each conditional takes eq. (9) with its
//! level's model (the same update, with the same underflow and log-space guarantees, as a
//! [`Posterior`]) and the weights take the evidence: `w_l <- w_l p_hat_l(z | x) / sum`.
//!
//! The release-rate axis scales one kernel: for a field linear in its release rate,
//! `R_q = (q / q_0) R_{q_0}`, so each wind level's kernel is evaluated once and the others
//! are that one scaled, and the expected-rate map needs one convolution per wind level:
//! `T(x) = sum_w (K_w * sum_q w_{q,w} (q / q_0) pi(. | q, w))(x)`.

mod belief;
mod levels;
#[cfg(test)]
mod tests;

pub use belief::JointPosterior;
pub use levels::{Axis, MAX_LEVELS, SourceTermModel, TABLE_BUDGET};
