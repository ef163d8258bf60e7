//! One picture of the animation: a panel per trace (posterior, source, path, measurements,
//! plan, robot, entropy over time) and a legend, drawn with plotters into an RGB buffer.

use plotters::coord::Shift;
use plotters::element::BitMapElement;
use plotters::prelude::*;

use seek_core::Cell;

use crate::Result;
use crate::plot::lines::path_elements;
use crate::plot::{blues, plot_error, star};
use crate::timeline::Timeline;

/// Levels of the posterior's colour ramp.
pub(crate) const RAMP_LEVELS: usize = 128;
/// The posterior's colour scale: `log10 pi` from this to 0.
pub(crate) const LOG_FLOOR: f64 = -8.0;

/// Panel geometry, pixels.
pub(crate) const MAP: u32 = 360;
const TITLE_H: u32 = 52;
const MAP_LEFT: u32 = 44;
const MAP_BOTTOM: u32 = 34;
const ENTROPY_H: u32 = 124;
pub(crate) const PANEL_W: u32 = MAP + MAP_LEFT + 20;
pub(crate) const PANEL_H: u32 = TITLE_H + MAP + MAP_BOTTOM + 8 + ENTROPY_H;
pub(crate) const LEGEND_W: u32 = 190;

pub(crate) const ROBOT: RGBColor = RGBColor(255, 255, 255);
pub(crate) const PLAN: RGBColor = RGBColor(255, 140, 0);
pub(crate) const GOLD: RGBColor = RGBColor(255, 200, 0);
pub(crate) const GREY: RGBColor = RGBColor(190, 190, 190);

/// The measurement colours: no hit white, then ColorBrewer's "YlOrRd" by hit bins.
pub(crate) const HITS: [RGBColor; 7] = [
    RGBColor(255, 255, 255),
    RGBColor(254, 217, 118),
    RGBColor(254, 178, 76),
    RGBColor(253, 141, 60),
    RGBColor(240, 59, 32),
    RGBColor(189, 0, 38),
    RGBColor(90, 0, 20),
];
/// The lower bound of each hit bin of [`HITS`].
const HIT_BINS: [u32; 7] = [0, 1, 2, 3, 5, 9, 17];

fn hit_colour(z: u32) -> RGBColor {
    HITS[HIT_BINS.partition_point(|&b| b <= z) - 1]
}

/// The colour of ramp level `k` of [`RAMP_LEVELS`].
pub(crate) fn ramp(k: usize) -> RGBColor {
    blues(k as f64 / (RAMP_LEVELS - 1) as f64)
}

/// The ramp level of probability `p`.
fn level(p: f64) -> usize {
    if !(p > 0.0) {
        return 0;
    }
    let t = (seek_core::math::log10(p) - LOG_FLOOR) / -LOG_FLOOR;
    (t.clamp(0.0, 1.0) * (RAMP_LEVELS - 1) as f64).round() as usize
}

fn centre(c: Cell) -> (f64, f64) {
    (c.x as f64 + 0.5, c.y as f64 + 0.5)
}

/// What every panel shares: the time axis and the entropy scale.
pub(crate) struct Scales {
    pub(crate) end_time: f64,
    pub(crate) max_entropy: f64,
}

/// Draws the picture at simulated time `t` on `root` (size: panels side by side, then
/// the legend).
pub(crate) fn draw_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    timelines: &[(Timeline, String, RGBColor)],
    scales: &Scales,
    t: f64,
) -> Result<()> {
    root.fill(&WHITE).map_err(plot_error)?;
    let mut rest = root.clone();
    for (timeline, label, colour) in timelines {
        let (panel, right) = rest.split_horizontally(PANEL_W);
        draw_panel(&panel, timeline, label, *colour, scales, t)?;
        rest = right;
    }
    draw_legend(&rest)?;
    root.present().map_err(plot_error)?;
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    tl: &Timeline,
    label: &str,
    colour: RGBColor,
    scales: &Scales,
    t: f64,
) -> Result<()> {
    let [gw, gh] = tl.grid;
    let decision = tl.decision_at(t);
    let current = decision.map(|i| &tl.decisions[i]);
    let path_len = tl.path_len_at(t);
    let robot = tl.path[path_len - 1].1;
    let found = tl.found.filter(|&f| f <= t);

    // Title: the policy, then where the search is.
    let (title, below) = area.split_vertically(TITLE_H);
    title
        .draw(&Text::new(
            label.to_owned(),
            (MAP_LEFT as i32, 4),
            ("sans-serif", 20).into_font().color(&colour),
        ))
        .map_err(plot_error)?;
    let status = match (found, current) {
        (Some(f), _) => format!("found at {f:.0} s, {} measurements", tl.decisions.len()),
        (None, Some(d)) => {
            let horizon = d
                .horizon
                .map_or_else(String::new, |h| format!(", horizon {h}"));
            format!(
                "t = {:.0} s, measurement {}, z = {}{horizon}",
                t.min(tl.end_time),
                decision.map_or(0, |i| i + 1),
                d.z
            )
        }
        (None, None) => format!("t = {t:.0} s"),
    };
    title
        .draw(&Text::new(
            status,
            (MAP_LEFT as i32, 28),
            ("sans-serif", 15).into_font().color(&BLACK),
        ))
        .map_err(plot_error)?;

    let (map_area, entropy_area) = below.split_vertically(MAP + MAP_BOTTOM + 8);
    let mut chart = ChartBuilder::on(&map_area)
        .margin_right(20)
        .margin_bottom(8)
        .x_label_area_size(MAP_BOTTOM)
        .y_label_area_size(MAP_LEFT)
        .build_cartesian_2d(0.0..gw as f64, 0.0..gh as f64)
        .map_err(plot_error)?;

    // The posterior, one pixel per pixel of the plotting area.
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (pw, ph) = (
        (xr.end - xr.start).max(1) as usize,
        (yr.end - yr.start).max(1) as usize,
    );
    let frame = current.and_then(|d| d.frame).map(|f| &tl.frames[f].probs);
    let mut buf = Vec::with_capacity(pw * ph * 3);
    for j in 0..ph {
        let y = gh - 1 - ((j * gh) / ph).min(gh - 1);
        for i in 0..pw {
            let x = ((i * gw) / pw).min(gw - 1);
            let k = frame.map_or(level(1.0 / (gw * gh) as f64), |p| level(p[y * gw + x]));
            let c = ramp(k);
            buf.extend_from_slice(&[c.0, c.1, c.2]);
        }
    }
    let image = BitMapElement::with_owned_buffer((0.0, gh as f64), (pw as u32, ph as u32), buf)
        .ok_or_else(|| crate::Error::Plot("posterior buffer of the wrong size".into()))?;
    chart
        .draw_series(std::iter::once(image))
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .label_style(("sans-serif", 13))
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(plot_error)?;

    // The path so far, then the plan made at the last decision, then the measurements.
    let path = tl.path[..path_len].iter().map(|&(_, c)| c);
    chart
        .draw_series(path_elements(path, centre, colour.stroke_width(2)))
        .map_err(plot_error)?;
    if let (Some(d), None) = (current, found) {
        if !d.plan.is_empty() {
            let plan = std::iter::once(d.cell).chain(d.plan.iter().copied());
            chart
                .draw_series(path_elements(plan, centre, PLAN.stroke_width(2)))
                .map_err(plot_error)?;
            if let Some(&end) = d.plan.last() {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(centre(end)) + Circle::new((0, 0), 4, PLAN.filled()),
                    ))
                    .map_err(plot_error)?;
            }
        }
    }
    let measured = decision.map_or(0, |i| i + 1);
    chart
        .draw_series(tl.decisions[..measured].iter().map(|d| {
            EmptyElement::at(centre(d.cell))
                + Circle::new((0, 0), 3, hit_colour(d.z).filled())
                + Circle::new((0, 0), 3, BLACK.stroke_width(1))
        }))
        .map_err(plot_error)?;
    let mut outline = star(9.0);
    outline.push(outline[0]);
    chart
        .draw_series(tl.sources.iter().map(|&(source, _)| {
            EmptyElement::at(centre(source))
                + Polygon::new(star(9.0), GOLD.filled())
                + PathElement::new(outline.clone(), BLACK.stroke_width(1))
        }))
        .map_err(plot_error)?;
    chart
        .draw_series(std::iter::once(
            EmptyElement::at(centre(robot))
                + Circle::new((0, 0), 5, ROBOT.filled())
                + Circle::new((0, 0), 5, BLACK.stroke_width(2)),
        ))
        .map_err(plot_error)?;

    // Entropy over time: the whole curve in grey, the part so far in the trace's colour.
    entropy_area
        .draw(&Text::new(
            "entropy H (bits) over time (s)",
            (MAP_LEFT as i32, 0),
            ("sans-serif", 12).into_font().color(&BLACK),
        ))
        .map_err(plot_error)?;
    let mut e = ChartBuilder::on(&entropy_area)
        .margin_top(16)
        .margin_right(20)
        .margin_bottom(4)
        .x_label_area_size(20)
        .y_label_area_size(MAP_LEFT)
        .build_cartesian_2d(
            0.0..scales.end_time.max(1.0),
            0.0..scales.max_entropy.max(1.0),
        )
        .map_err(plot_error)?;
    e.configure_mesh()
        .disable_mesh()
        .label_style(("sans-serif", 12))
        .x_labels(5)
        .y_labels(3)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(plot_error)?;
    let curve = |n: usize| -> Vec<(f64, f64)> {
        tl.decisions[..n]
            .iter()
            .map(|d| (d.time, d.entropy_bits))
            .collect()
    };
    e.draw_series(std::iter::once(PathElement::new(
        curve(tl.decisions.len()),
        GREY.stroke_width(1),
    )))
    .map_err(plot_error)?;
    e.draw_series(std::iter::once(PathElement::new(
        curve(measured),
        colour.stroke_width(2),
    )))
    .map_err(plot_error)?;
    if let Some(d) = current {
        e.draw_series(std::iter::once(Circle::new(
            (d.time, d.entropy_bits),
            3,
            colour.filled(),
        )))
        .map_err(plot_error)?;
    }
    Ok(())
}

fn draw_legend<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> Result<()> {
    let text = |s: &str, x: i32, y: i32, size: u32| {
        Text::new(
            s.to_owned(),
            (x, y),
            ("sans-serif", size).into_font().color(&BLACK),
        )
    };
    area.draw(&text("posterior π(x)", 10, 16, 15))
        .map_err(plot_error)?;
    area.draw(&text("log10, per cell", 10, 34, 13))
        .map_err(plot_error)?;
    // The colour bar: 0 at the top, the floor at the bottom.
    let (bx, by, bw, bh) = (14, 56, 22, 200);
    for k in 0..RAMP_LEVELS {
        let y1 = by + bh - (k as i32 * bh) / RAMP_LEVELS as i32;
        let y0 = by + bh - ((k as i32 + 1) * bh) / RAMP_LEVELS as i32;
        area.draw(&Rectangle::new([(bx, y0), (bx + bw, y1)], ramp(k).filled()))
            .map_err(plot_error)?;
    }
    area.draw(&Rectangle::new(
        [(bx, by), (bx + bw, by + bh)],
        BLACK.stroke_width(1),
    ))
    .map_err(plot_error)?;
    for v in 0..=4 {
        let y = by + (v * bh) / 4;
        let value = -2 * v;
        let label = if value == -8 {
            "<= -8".to_owned()
        } else {
            format!("{value}")
        };
        area.draw(&text(&label, bx + bw + 8, y - 7, 13))
            .map_err(plot_error)?;
    }
    let mut y = by + bh + 26;
    area.draw(&text("measurement z (hits)", 10, y, 14))
        .map_err(plot_error)?;
    y += 22;
    let bins = ["0", "1", "2", "3-4", "5-8", "9-16", ">= 17"];
    for (k, name) in bins.iter().enumerate() {
        let cy = y + 16 * k as i32;
        area.draw(
            &(EmptyElement::at((22, cy + 7))
                + Circle::new((0, 0), 4, HITS[k].filled())
                + Circle::new((0, 0), 4, BLACK.stroke_width(1))),
        )
        .map_err(plot_error)?;
        area.draw(&text(name, 36, cy, 13)).map_err(plot_error)?;
    }
    y += 16 * bins.len() as i32 + 14;
    let mut outline = star(8.0);
    outline.push(outline[0]);
    let items: [(&str, u8); 4] = [("source", 0), ("robot", 1), ("plan", 2), ("path", 3)];
    for (name, kind) in items {
        let at = (22, y + 7);
        match kind {
            0 => area
                .draw(
                    &(EmptyElement::at(at)
                        + Polygon::new(star(8.0), GOLD.filled())
                        + PathElement::new(outline.clone(), BLACK.stroke_width(1))),
                )
                .map_err(plot_error)?,
            1 => area
                .draw(
                    &(EmptyElement::at(at)
                        + Circle::new((0, 0), 5, ROBOT.filled())
                        + Circle::new((0, 0), 5, BLACK.stroke_width(2))),
                )
                .map_err(plot_error)?,
            2 => area
                .draw(&PathElement::new(
                    vec![(10, y + 7), (34, y + 7)],
                    PLAN.stroke_width(2),
                ))
                .map_err(plot_error)?,
            _ => area
                .draw(&PathElement::new(
                    vec![(10, y + 7), (34, y + 7)],
                    BLACK.stroke_width(2),
                ))
                .map_err(plot_error)?,
        }
        let name = if kind == 3 {
            "path (policy's colour)"
        } else {
            name
        };
        area.draw(&text(name, 44, y, 13)).map_err(plot_error)?;
        y += 20;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hits_fall_in_their_bins_and_probabilities_on_the_ramp() {
        let bins: Vec<usize> = [0, 1, 2, 3, 4, 5, 8, 9, 16, 17, 400]
            .iter()
            .map(|&z| HITS.iter().position(|&c| c == hit_colour(z)).unwrap())
            .collect();
        assert_eq!(bins, vec![0, 1, 2, 3, 3, 4, 4, 5, 5, 6, 6]);
        assert_eq!(level(0.0), 0);
        assert_eq!(level(1e-9), 0);
        assert_eq!(level(1.0), RAMP_LEVELS - 1);
        assert_eq!(level(1e-4), 64); // halfway up a scale of eight decades: 63.5 rounds up
    }
}
