//! Tables indexed by the offset `source - at`, and grid-shaped row views of them.

use faer::MatRef;
use seek_core::{Cell, Grid};

/// A function of the offset `(dx, dy) = source - at` tabulated for every offset two cells of
/// a `W x H` grid can have: a `(2W-1) x (2H-1)` `faer` matrix, entry `(dx + W-1, dy + H-1)`.
///
/// For a translation-invariant field this one table holds `R_theta(x)` for every pair of
/// cells; the estimator keeps one for the rates and one per measurement outcome for the
/// likelihoods.
#[derive(Debug, Clone)]
pub struct OffsetTable {
    grid: Grid,
    /// `2W - 1`: the length of one column.
    stride: usize,
    values: Vec<f64>,
    /// The smallest entry (NaN entries ignored), kept so the update can tell in constant
    /// time whether a likelihood table can make the evidence underflow.
    min: f64,
}

impl OffsetTable {
    /// Tabulates `f(dx, dy)` for `|dx| < W`, `|dy| < H`.
    pub fn from_fn(grid: Grid, mut f: impl FnMut(i64, i64) -> f64) -> Self {
        let (w, h) = (grid.width() as i64, grid.height() as i64);
        let mut values = Vec::with_capacity(((2 * w - 1) * (2 * h - 1)) as usize);
        for dy in -(h - 1)..h {
            for dx in -(w - 1)..w {
                values.push(f(dx, dy));
            }
        }
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        Self {
            grid,
            stride: (2 * w - 1) as usize,
            values,
            min,
        }
    }

    /// The grid whose offsets are tabulated.
    #[must_use]
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// The value at offset `(dx, dy)`; `|dx| < W`, `|dy| < H`.
    #[must_use]
    #[inline]
    pub fn get(&self, dx: i64, dy: i64) -> f64 {
        let i = (dx + self.grid.width() as i64 - 1) as usize;
        let j = (dy + self.grid.height() as i64 - 1) as usize;
        self.values[j * self.stride + i]
    }

    /// The values for sources `(0..W, y)` seen from `at`: `f((x - at.x), (y - at.y))` for
    /// `x = 0..W`, a contiguous slice of the table.
    #[must_use]
    #[inline]
    pub fn window_row(&self, at: Cell, y: usize) -> &[f64] {
        let (w, h) = (self.grid.width(), self.grid.height());
        let start = (y + h - 1 - at.y) * self.stride + (w - 1 - at.x);
        &self.values[start..start + w]
    }

    /// The whole table as a matrix (rows: `dx + W - 1`, columns: `dy + H - 1`).
    #[must_use]
    pub fn as_mat(&self) -> MatRef<'_, f64> {
        MatRef::from_column_major_slice(&self.values, self.stride, self.values.len() / self.stride)
    }

    /// The largest entry (`-inf` for an all-NaN table, which validation rules out).
    #[must_use]
    pub fn max(&self) -> f64 {
        self.values
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The smallest entry (`+inf` for an all-NaN table, which validation rules out); kept at
    /// construction, so free to ask.
    #[must_use]
    #[inline]
    pub fn min(&self) -> f64 {
        self.min
    }

    /// The first entry that `ok` rejects, with its offset.
    pub(crate) fn find(&self, ok: impl Fn(f64) -> bool) -> Option<(i64, i64, f64)> {
        let (w, h) = (self.grid.width() as i64, self.grid.height() as i64);
        let k = self.values.iter().position(|&v| !ok(v))?;
        let (i, j) = ((k % self.stride) as i64, (k / self.stride) as i64);
        Some((i - (w - 1), j - (h - 1), self.values[k]))
    }
}

/// A grid-shaped array of values over source cells `theta` (for a fixed measurement cell),
/// read row by row: either a window of an [`OffsetTable`] (no copy) or an owned array.
#[derive(Debug, Clone)]
pub enum GridRows<'a> {
    /// `table(theta - at)`.
    Window {
        /// The offset table.
        table: &'a OffsetTable,
        /// The measurement cell.
        at: Cell,
    },
    /// Values in grid index order (`y * W + x`).
    Dense {
        /// The grid.
        grid: Grid,
        /// `W * H` values.
        values: Vec<f64>,
    },
}

impl GridRows<'_> {
    /// The values for sources `(0..W, y)`.
    #[must_use]
    #[inline]
    pub fn row(&self, y: usize) -> &[f64] {
        match self {
            GridRows::Window { table, at } => table.window_row(*at, y),
            GridRows::Dense { grid, values } => {
                let w = grid.width();
                &values[y * w..(y + 1) * w]
            }
        }
    }

    /// The value for a source in `cell`.
    #[must_use]
    pub fn get(&self, cell: Cell) -> f64 {
        self.row(cell.y)[cell.x]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_read_the_right_offsets() {
        let grid = Grid::new(4, 3).unwrap();
        let t = OffsetTable::from_fn(grid, |dx, dy| (10 * dx + dy) as f64);
        assert_eq!(t.as_mat().nrows(), 7);
        assert_eq!(t.as_mat().ncols(), 5);
        let at = Cell::new(1, 2);
        for y in 0..3 {
            let row = t.window_row(at, y);
            for (x, &v) in row.iter().enumerate() {
                let expected = 10 * (x as i64 - 1) + (y as i64 - 2);
                assert_eq!(v, expected as f64);
            }
        }
        assert_eq!(t.get(-3, 2), -28.0);
        assert_eq!(t.max(), 32.0);
        assert_eq!(t.min(), -32.0);
        let rows = GridRows::Window { table: &t, at };
        assert_eq!(rows.get(Cell::new(3, 0)), 18.0);
    }
}
