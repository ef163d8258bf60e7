//! Trajectories drawn as lines that stay visible where the robot walks back over its steps.
//!
//! plotters draws a line wider than one pixel by turning the whole path into one polygon
//! (its outline out along one side, back along the other) and filling it (plotters-backend
//! 0.3.7, `rasterizer::polygonize` then `fill_polygon`). Where the path runs over cells it
//! has already passed, the outline overlaps itself and the fill's parity cancels there: a
//! robot that walks twenty cells out and the same twenty back leaves no line in the PNG at
//! all, and a path that crosses itself leaves a hole at the crossing (the SVG, stroked by
//! its viewer, shows both). A path is therefore drawn as pieces that each visit a cell at
//! most once, every piece starting where the one before it ended, so that no polygon
//! overlaps itself and the line is continuous.

use std::collections::HashSet;

use plotters::element::PathElement;
use plotters::style::ShapeStyle;
use seek_core::Cell;

/// `path` cut into pieces that each visit a cell at most once: a piece ends before the cell
/// it has already visited, and the next piece starts at its last cell. Steps that stay in a
/// cell are dropped (they draw nothing). A path of one cell is one piece of one cell; an
/// empty path, no pieces.
pub(crate) fn self_avoiding_pieces(path: impl IntoIterator<Item = Cell>) -> Vec<Vec<Cell>> {
    let mut pieces = Vec::new();
    let mut piece: Vec<Cell> = Vec::new();
    let mut visited = HashSet::new();
    for cell in path {
        match piece.last() {
            Some(&last) if last == cell => continue,
            Some(&last) if visited.contains(&cell) => {
                pieces.push(std::mem::replace(&mut piece, vec![last]));
                visited.clear();
                visited.insert(last);
            }
            _ => {}
        }
        visited.insert(cell);
        piece.push(cell);
    }
    if !piece.is_empty() {
        pieces.push(piece);
    }
    pieces
}

/// The line of `path` in `style`: one [`PathElement`] per self-avoiding piece, each cell
/// placed at `at(cell)`.
pub(crate) fn path_elements(
    path: impl IntoIterator<Item = Cell>,
    at: impl Fn(Cell) -> (f64, f64),
    style: ShapeStyle,
) -> Vec<PathElement<(f64, f64)>> {
    self_avoiding_pieces(path)
        .into_iter()
        .map(|piece| PathElement::new(piece.into_iter().map(&at).collect::<Vec<_>>(), style))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::prelude::*;

    fn cells(xy: &[(usize, usize)]) -> Vec<Cell> {
        xy.iter().map(|&(x, y)| Cell::new(x, y)).collect()
    }

    #[test]
    fn a_path_is_cut_where_it_returns_to_a_cell_and_each_piece_starts_where_the_last_ended() {
        // Out and back along a row: two pieces meeting at the turn.
        let out_and_back = cells(&[(0, 0), (1, 0), (2, 0), (1, 0), (0, 0)]);
        assert_eq!(
            self_avoiding_pieces(out_and_back),
            vec![
                cells(&[(0, 0), (1, 0), (2, 0)]),
                cells(&[(2, 0), (1, 0), (0, 0)])
            ]
        );
        // A loop through its first cell and on: cut at the return, the second piece on.
        let looped = cells(&[(0, 0), (1, 0), (1, 1), (0, 1), (0, 0), (0, 2)]);
        assert_eq!(
            self_avoiding_pieces(looped),
            vec![
                cells(&[(0, 0), (1, 0), (1, 1), (0, 1)]),
                cells(&[(0, 1), (0, 0), (0, 2)])
            ]
        );
        // A path that never returns is one piece; stays are dropped.
        let straight = cells(&[(3, 3), (3, 3), (4, 3), (4, 4), (4, 4)]);
        assert_eq!(
            self_avoiding_pieces(straight),
            vec![cells(&[(3, 3), (4, 3), (4, 4)])]
        );
        assert_eq!(
            self_avoiding_pieces(cells(&[(5, 5)])),
            vec![cells(&[(5, 5)])]
        );
        assert!(self_avoiding_pieces(Vec::new()).is_empty());
    }

    /// The colour of pixel `(px, py)` after drawing `elements` on a white 60 x 20 bitmap
    /// charting cells `[0, 6) x [0, 2)`, 10 pixels a cell, `y` up.
    fn pixel(elements: Vec<PathElement<(f64, f64)>>, (px, py): (usize, usize)) -> [u8; 3] {
        let (w, h) = (60u32, 20u32);
        let mut buf = vec![0u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.fill(&WHITE).unwrap();
            let mut chart = ChartBuilder::on(&root)
                .build_cartesian_2d(0.0..6.0, 0.0..2.0)
                .unwrap();
            chart.draw_series(elements).unwrap();
            root.present().unwrap();
        }
        let i = (py * w as usize + px) * 3;
        [buf[i], buf[i + 1], buf[i + 2]]
    }

    #[test]
    fn a_wide_line_that_walks_back_over_its_cells_stays_visible() {
        // Five cells out along the middle row and the same five back.
        let path = cells(&[
            (0, 1),
            (1, 1),
            (2, 1),
            (3, 1),
            (4, 1),
            (5, 1),
            (4, 1),
            (3, 1),
            (2, 1),
            (1, 1),
        ]);
        let at = |c: Cell| (c.x as f64 + 0.5, c.y as f64 + 0.5);
        let style = RED.stroke_width(3);
        // A pixel on the row (y = 1.5 is pixel row 5), between cells 2 and 3 (x = 3, pixel
        // column 30), which the path passes twice.
        let on_the_row = (30, 5);
        assert_eq!(
            pixel(path_elements(path.clone(), at, style), on_the_row),
            [255, 0, 0]
        );
        // The companion: the same path as one element, as plotters draws it, leaves no line
        // there (the reason for the pieces; if plotters stops cancelling, this fails).
        let whole = PathElement::new(path.into_iter().map(at).collect::<Vec<_>>(), style);
        assert_eq!(pixel(vec![whole], on_the_row), [255, 255, 255]);
    }
}
