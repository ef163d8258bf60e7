//! The field trait: mean hit rate `R_theta(x)`.

use std::fmt::Debug;

use seek_core::Cell;

/// A signal field: the mean rate of hits `R_theta(x)` (hits per second) measured at `x`
/// when the source is in cell `theta` (SPEC section 2).
///
/// Implement it to plug a field of your own into the estimator and the planners.
pub trait Field: Send + Sync + Debug {
    /// Mean hit rate at `at` for a source in `source`; finite and `>= 0`.
    fn rate(&self, source: Cell, at: Cell) -> f64;

    /// For a translation-invariant field, whose rate depends on `source - at` only, the rate
    /// at the offset `(dx, dy) = source - at`; `None` for a field that is not.
    ///
    /// The estimator builds one kernel table of size `(2W-1) x (2H-1)` from it and computes
    /// the expected-rate map by FFT convolution.
    fn rate_at_offset(&self, dx: i64, dy: i64) -> Option<f64>;

    /// Whether [`Field::rate_at_offset`] describes this field.
    fn is_translation_invariant(&self) -> bool {
        self.rate_at_offset(0, 0).is_some()
    }

    /// Whether the rate is proportional to a `release_rate` key of the field's table
    /// (`R_q = q R_1`): an unknown release rate then scales one kernel rather than
    /// tabulating the field once per level (SPEC section 13). `false` unless a field says so.
    fn is_linear_in_release_rate(&self) -> bool {
        false
    }
}
