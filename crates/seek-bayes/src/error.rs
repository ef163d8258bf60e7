//! Errors of the estimator.

use seek_core::{Cell, Grid};

/// What the estimator refuses, always leaving the posterior as it was.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A grid problem (a cell outside the grid, ...).
    #[error(transparent)]
    Grid(#[from] seek_core::Error),
    /// The field returned a rate that is negative, NaN or infinite.
    #[error(
        "field rate must be finite and >= 0, got {value} at {at} for a source in {source_cell}"
    )]
    InvalidRate {
        /// Source cell.
        source_cell: Cell,
        /// Measurement cell.
        at: Cell,
        /// The rate returned.
        value: f64,
    },
    /// An unbounded sensor whose mean count at the largest rate is too large to enumerate
    /// its outcomes (predictive distributions and expected entropies sum over them).
    #[error(
        "mean count per measurement at the largest rate must be <= {limit}, got {mean} (release rate or dt too large)"
    )]
    MeanCountTooLarge {
        /// `max_rate * dt`.
        mean: f64,
        /// The largest mean count allowed.
        limit: f64,
    },
    /// A measurement outside the sensor's outcomes.
    #[error("measurement {z} is not an outcome of a sensor with {categories} categories")]
    InvalidOutcome {
        /// The measurement.
        z: u32,
        /// The sensor's number of categories.
        categories: u32,
    },
    /// A measurement that has probability zero under every source the posterior allows.
    #[error("measurement {z} at {at} is impossible under every source of positive probability")]
    ImpossibleMeasurement {
        /// The measurement.
        z: u32,
        /// Where it was taken.
        at: Cell,
    },
    /// A failed search of a cell that the posterior says holds the source with certainty.
    #[error("not finding the source in {cell} contradicts a posterior certain it is there")]
    Contradiction {
        /// The cell searched.
        cell: Cell,
    },
    /// A detection probability outside `[0, 1]`.
    #[error("detection must be in [0, 1], got {0}")]
    Detection(f64),
    /// A likelihood exponent outside `(0, 1]`.
    #[error("temper must be in (0, 1], got {0}")]
    Temper(f64),
    /// A prior that is not a distribution over the grid.
    #[error("prior {0}")]
    Prior(String),
    /// A source-term model that cannot be built (SPEC section 13).
    #[error("source-term model: {0}")]
    SourceTerms(String),
    /// A belief over several sources that cannot be built or updated (SPEC section 15).
    #[error("sources: {0}")]
    SourceSets(String),
    /// An operation that needs a translation-invariant field.
    #[error("the field is not translation invariant")]
    NotTranslationInvariant,
    /// Objects built for different grids.
    #[error("grid mismatch: {left} x {left_h} vs {right} x {right_h}")]
    GridMismatch {
        /// Width of the first.
        left: usize,
        /// Height of the first.
        left_h: usize,
        /// Width of the second.
        right: usize,
        /// Height of the second.
        right_h: usize,
    },
}

/// Result with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// An error unless `a` and `b` are the same grid: the one check, shared by every layer, that
/// objects meant to work together (a model, a posterior, visit counts) were built for one
/// grid.
///
/// # Errors
/// [`Error::GridMismatch`] with `a` first.
pub fn check_same_grid(a: Grid, b: Grid) -> Result<()> {
    if a == b {
        Ok(())
    } else {
        Err(Error::GridMismatch {
            left: a.width(),
            left_h: a.height(),
            right: b.width(),
            right_h: b.height(),
        })
    }
}
