//! A team's trace drawn robot by robot (SPEC section 14).

use plotters::prelude::*;

use super::{PALETTE, PlotSeries};

/// A neutral colour for reference lines.
pub const GREY: RGBColor = RGBColor(140, 140, 140);

/// The colours of a team's robots when one trace is drawn: the palette, then two more, so
/// that eight robots are told apart.
const ROBOT_COLOURS: [RGBColor; 8] = [
    PALETTE[0],
    PALETTE[1],
    PALETTE[2],
    PALETTE[3],
    PALETTE[4],
    PALETTE[5],
    RGBColor(120, 70, 20),
    RGBColor(110, 110, 255),
];

/// The series with every team's trace split into one series per robot (SPEC section 14):
/// its path, its measurements, a colour of its own (one trace: [`ROBOT_COLOURS`]; several:
/// the palette from the series' colour on) and `robot N` in the legend.
/// With each series its offset in cells: a team's robots are drawn a little apart, so that
/// robots walking the same cells stay visible.
pub(super) fn robot_series(series: &[PlotSeries]) -> (Vec<PlotSeries>, Vec<(f64, f64)>) {
    let mut out = Vec::new();
    let mut offsets = Vec::new();
    for s in series {
        if s.trace.robot_paths.is_empty() {
            out.push(s.clone());
            offsets.push((0.0, 0.0));
            continue;
        }
        let robots = s.trace.robot_paths.len();
        for (r, path) in s.trace.robot_paths.iter().enumerate() {
            // Spread over most of a cell, the first robot at one corner, the last at the other.
            let shift = if robots > 1 {
                0.9 * (r as f64 / (robots as f64 - 1.0) - 0.5)
            } else {
                0.0
            };
            offsets.push((shift, -shift));
            let mut trace = s.trace.clone();
            trace.path.clone_from(path);
            trace.measurements.retain(|m| m.robot == Some(r));
            trace.robot_paths.clear();
            let colour = if series.len() == 1 {
                ROBOT_COLOURS[r % ROBOT_COLOURS.len()]
            } else if r == 0 {
                s.colour
            } else {
                PALETTE
                    [(r + PALETTE.iter().position(|&c| c == s.colour).unwrap_or(0)) % PALETTE.len()]
            };
            let label = if series.len() == 1 {
                format!("robot {r}")
            } else {
                format!("{} robot {r}", s.label)
            };
            out.push(PlotSeries {
                trace,
                label,
                colour,
            });
        }
    }
    (out, offsets)
}
