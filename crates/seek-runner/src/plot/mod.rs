//! `seek plot`: trajectories over the field, as SVG and PNG.
//!
//! The background is the mean hit rate `R_theta*(x)` of the true source over the grid
//! (a log10 colour map by default, with a colour bar); over it each trace's trajectory is a
//! coloured line with its measurement points marked, and the start and the source are
//! marked. Text is drawn with DejaVu Sans embedded in the binary (no system fonts), so the
//! PNG is the same on every machine; the SVG embeds the colour map as one PNG image (its
//! text is SVG text, drawn by the viewer's sans-serif font). A team's trace is drawn robot by
//! robot (`robots.rs`), estimated source parameters in a strip under the map
//! (`parameters.rs`); `scaling.rs` draws log-log scaling panels (the teams table's figure).

pub(crate) mod lines;
mod parameters;
pub(crate) mod png;
mod robots;
mod scaling;

use parameters::{PANEL_HEIGHT, draw_source_terms, has_source_terms};
pub use robots::GREY;
use robots::robot_series;

pub use scaling::{ScalingLine, ScalingPanel, plot_scaling};

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::element::BitMapElement;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};

use seek_core::{Cell, math};

use crate::registry::Registry;
use crate::trace::TraceFile;
use crate::{Error, Result};

/// One trajectory to draw.
#[derive(Debug, Clone)]
pub struct PlotSeries {
    /// The trace.
    pub trace: TraceFile,
    /// Its legend entry.
    pub label: String,
    /// Its colour.
    pub colour: RGBColor,
}

/// How to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotOptions {
    /// The title (default: the experiment and the scenario).
    pub title: Option<String>,
    /// Image height in pixels; the width follows from the grid's aspect.
    pub height: u32,
    /// Colour the field by `log10 R` (default) or by `R`.
    pub log_scale: bool,
    /// The world to draw under the trajectories (puffs, or a movie's frame), if any.
    pub world: Option<crate::trace::WorldSnapshot>,
}

impl Default for PlotOptions {
    fn default() -> Self {
        Self {
            world: None,
            title: None,
            height: 800,
            log_scale: true,
        }
    }
}

/// The colours given to traces without one: red, green, then others.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(220, 30, 30),
    RGBColor(20, 170, 40),
    RGBColor(255, 140, 0),
    RGBColor(200, 0, 200),
    RGBColor(0, 0, 0),
    RGBColor(0, 190, 210),
];

/// A colour by name (`red`, `green`, `blue`, `orange`, `magenta`, `purple`, `cyan`,
/// `yellow`, `black`, `white`, `gray`) or as `#rrggbb`.
#[must_use]
pub fn parse_colour(s: &str) -> Option<RGBColor> {
    let named = match s.to_ascii_lowercase().as_str() {
        "red" => Some(PALETTE[0]),
        "green" => Some(PALETTE[1]),
        "orange" => Some(PALETTE[2]),
        "magenta" => Some(PALETTE[3]),
        "black" => Some(PALETTE[4]),
        "cyan" => Some(PALETTE[5]),
        "blue" => Some(RGBColor(30, 80, 220)),
        "purple" => Some(RGBColor(120, 40, 170)),
        "yellow" => Some(RGBColor(240, 210, 0)),
        "white" => Some(RGBColor(255, 255, 255)),
        "gray" | "grey" => Some(RGBColor(128, 128, 128)),
        _ => None,
    };
    named.or_else(|| {
        let hex = s.strip_prefix('#')?;
        if hex.len() != 6 {
            return None;
        }
        let c = |i: usize| u8::from_str_radix(hex.get(i..i + 2)?, 16).ok();
        Some(RGBColor(c(0)?, c(2)?, c(4)?))
    })
}

/// ColorBrewer's sequential "Blues", light to dark: red and green read well over it.
const BLUES: [(u8, u8, u8); 9] = [
    (247, 251, 255),
    (222, 235, 247),
    (198, 219, 239),
    (158, 202, 225),
    (107, 174, 214),
    (66, 146, 198),
    (33, 113, 181),
    (8, 81, 156),
    (8, 48, 107),
];

/// The colour map at `t` in `[0, 1]`.
pub(crate) fn blues(t: f64) -> RGBColor {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (BLUES.len() - 1) as f64;
    let i = (x.floor() as usize).min(BLUES.len() - 2);
    let f = x - i as f64;
    let mix = |a: u8, b: u8| (f64::from(a) + f * (f64::from(b) - f64::from(a))).round() as u8;
    let (a, b) = (BLUES[i], BLUES[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

pub(crate) fn register_fonts() {
    static FONTS: Once = Once::new();
    FONTS.call_once(|| {
        // The embedded fonts are valid TrueType files: registration cannot fail.
        let _ = register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular());
        let _ = register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// The field behind the traces: rates on the grid, and the colour scale.
struct FieldMap {
    width: usize,
    height: usize,
    /// Colour values (log10 R or R) in grid index order.
    values: Vec<f64>,
    lo: f64,
    hi: f64,
}

impl FieldMap {
    fn new(trace: &TraceFile, registry: &Registry, log_scale: bool) -> Result<Self> {
        let [width, height] = trace.grid;
        let field = trace
            .build_field(registry)
            .map_err(|e| Error::Plot(e.to_string()))?;
        let sources = trace_sources(trace);
        let rates: Vec<f64> = (0..width * height)
            .map(|i| {
                let at = Cell::new(i % width, i / width);
                // Several sources: their plumes superpose (SPEC section 15).
                sources.iter().map(|&s| field.rate(s, at)).sum()
            })
            .collect();
        let max = rates.iter().copied().fold(0.0_f64, f64::max);
        if !(max > 0.0 && max.is_finite()) {
            return Err(Error::Plot("the field is zero everywhere".into()));
        }
        if log_scale {
            // Six decades below the peak are enough to see the plume's shape.
            let min_positive = rates
                .iter()
                .copied()
                .filter(|&r| r > 0.0)
                .fold(max, f64::min);
            let hi = math::log10(max);
            let lo = math::log10(min_positive).max(hi - 6.0);
            let lo = if hi - lo < 1e-9 { hi - 1.0 } else { lo };
            let values = rates
                .iter()
                .map(|&r| if r > 0.0 { math::log10(r).max(lo) } else { lo })
                .collect();
            Ok(Self {
                width,
                height,
                values,
                lo,
                hi,
            })
        } else {
            Ok(Self {
                width,
                height,
                values: rates,
                lo: 0.0,
                hi: max,
            })
        }
    }

    fn colour_at(&self, x: usize, y: usize) -> RGBColor {
        let v = self.values[y * self.width + x];
        blues((v - self.lo) / (self.hi - self.lo))
    }
}

/// The world's puffs (translucent orange discs of their radius) or its movie's frame (the
/// cells above the threshold), over the field and under the trajectories.
fn draw_world<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    world: &crate::trace::WorldSnapshot,
    plot_width_px: u32,
    width_cells: usize,
) -> Result<()> {
    let puff = RGBColor(230, 120, 20);
    let px_per_cell = f64::from(plot_width_px) / width_cells as f64;
    let (x_range, y_range) = (chart.x_range(), chart.y_range());
    match &world.picture {
        seek_sim::Picture::Discs(discs) => {
            // Puffs whose centre has left the grid are not drawn (they would spill over the
            // axes and the title).
            let inside = move |&&[x, y, _]: &&[f64; 3]| {
                x_range.contains(&(x + 0.5)) && y_range.contains(&(y + 0.5))
            };
            chart
                .draw_series(discs.iter().filter(inside).map(|&[x, y, r]| {
                    let radius = (r * px_per_cell).round().max(1.0) as i32;
                    Circle::new((x + 0.5, y + 0.5), radius, puff.mix(0.35).filled())
                }))
                .map_err(plot_error)?
                .label(format!("puffs at t = {} s", world.time))
                .legend(move |(x, y)| Circle::new((x, y), 5, puff.mix(0.6).filled()));
        }
        seek_sim::Picture::Cells(cells) => {
            chart
                .draw_series(
                    cells
                        .iter()
                        .enumerate()
                        .filter(|(_, v)| **v > 0.0)
                        .map(|(i, _)| {
                            let (x, y) = ((i % width_cells) as f64, (i / width_cells) as f64);
                            Rectangle::new([(x, y), (x + 1.0, y + 1.0)], puff.mix(0.5).filled())
                        }),
                )
                .map_err(plot_error)?
                .label(format!("movie frame at t = {} s", world.time))
                .legend(move |(x, y)| {
                    Rectangle::new([(x - 5, y - 5), (x + 5, y + 5)], puff.mix(0.6).filled())
                });
        }
    }
    Ok(())
}

pub(crate) fn plot_error<E: std::fmt::Display>(e: E) -> Error {
    Error::Plot(e.to_string())
}

/// The true sources of a trace: every one with several (SPEC section 15), else the one.
fn trace_sources(trace: &TraceFile) -> Vec<Cell> {
    trace
        .result
        .sources
        .clone()
        .unwrap_or_else(|| vec![trace.source])
}

/// The centre of a cell in chart coordinates.
fn centre(c: Cell) -> (f64, f64) {
    (c.x as f64 + 0.5, c.y as f64 + 0.5)
}

/// The corner of the plot where the trajectories pass least: where the legend goes.
fn emptiest_corner(series: &[PlotSeries], w: usize, h: usize) -> SeriesLabelPosition {
    let mut counts = [0usize; 4];
    for s in series {
        let sources = trace_sources(&s.trace);
        for c in s.trace.path.iter().chain(&sources).chain([&s.trace.start]) {
            let right = usize::from(c.x * 2 >= w);
            let upper = usize::from(c.y * 2 >= h);
            counts[upper * 2 + right] += 1;
        }
    }
    // Ties go to the first in this order.
    let order = [
        (3, SeriesLabelPosition::UpperRight),
        (2, SeriesLabelPosition::UpperLeft),
        (1, SeriesLabelPosition::LowerRight),
        (0, SeriesLabelPosition::LowerLeft),
    ];
    order
        .into_iter()
        .min_by_key(|(i, _)| counts[*i])
        .map_or(SeriesLabelPosition::UpperRight, |(_, p)| p)
}

/// A five-pointed star of outer radius `r` pixels, centred on the origin.
pub(crate) fn star(r: f64) -> Vec<(i32, i32)> {
    (0..10)
        .map(|k| {
            let radius = if k % 2 == 0 { r } else { r * 0.45 };
            let a = std::f64::consts::FRAC_PI_2 + k as f64 * std::f64::consts::PI / 5.0;
            (
                (radius * math::cos(a)).round() as i32,
                (-radius * math::sin(a)).round() as i32,
            )
        })
        .collect()
}

const COLOUR_BAR_WIDTH: u32 = 150;

/// Draws the figure on `root`.
fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    (series, offsets): (&[PlotSeries], &[(f64, f64)]),
    map: &FieldMap,
    title: &str,
    log_scale: bool,
    world: Option<&crate::trace::WorldSnapshot>,
) -> Result<()> {
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(plot_error)?;
    // With estimated source parameters, a strip under the map shows their posterior over time.
    let root = if has_source_terms(series) {
        let (_, total_h) = root.dim_in_pixel();
        let (top, bottom) = root.split_vertically(total_h.saturating_sub(PANEL_HEIGHT));
        draw_source_terms(&bottom, series)?;
        top
    } else {
        root
    };
    let (total_w, _) = root.dim_in_pixel();
    let (left, right) = root.split_horizontally(total_w.saturating_sub(COLOUR_BAR_WIDTH));
    let (w, h) = (map.width as f64, map.height as f64);
    let mut chart = ChartBuilder::on(&left)
        .margin(12)
        .x_label_area_size(56)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..w, 0.0..h)
        .map_err(plot_error)?;

    // The field, one pixel per pixel of the plotting area.
    let (xr, yr) = chart.plotting_area().get_pixel_range();
    let (pw, ph) = (
        (xr.end - xr.start).max(1) as u32,
        (yr.end - yr.start).max(1) as u32,
    );
    let mut buf = Vec::with_capacity((pw * ph * 3) as usize);
    for j in 0..ph {
        let y = map.height - 1 - ((f64::from(j) + 0.5) / f64::from(ph) * h).floor() as usize;
        for i in 0..pw {
            let x = ((f64::from(i) + 0.5) / f64::from(pw) * w).floor() as usize;
            let c = map.colour_at(x.min(map.width - 1), y.min(map.height - 1));
            buf.extend_from_slice(&[c.0, c.1, c.2]);
        }
    }
    let image = BitMapElement::with_owned_buffer((0.0, h), (pw, ph), buf)
        .ok_or_else(|| Error::Plot("colour map buffer of the wrong size".into()))?;
    chart
        .draw_series(std::iter::once(image))
        .map_err(plot_error)?;
    if let Some(world) = world {
        draw_world(&mut chart, world, pw, map.width)?;
    }
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (cells)")
        .y_desc("y (cells)")
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 16))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.0}"))
        .draw()
        .map_err(plot_error)?;

    // Every line first, then every trace's measurement points over the lines.
    let at = |c: Cell, (dx, dy): (f64, f64)| {
        let (x, y) = centre(c);
        (x + dx, y + dy)
    };
    for (s, &offset) in series.iter().zip(offsets) {
        let colour = s.colour;
        let line = lines::path_elements(
            s.trace.path.iter().copied(),
            |c| at(c, offset),
            colour.stroke_width(3),
        );
        chart
            .draw_series(line)
            .map_err(plot_error)?
            .label(s.label.clone())
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (24, 0)], colour.stroke_width(3))
                    + Circle::new((12, 0), 4, colour.filled())
            });
    }
    for (s, &offset) in series.iter().zip(offsets) {
        let colour = s.colour;
        chart
            .draw_series(s.trace.measurements.iter().map(|m| {
                EmptyElement::at(at(m.cell, offset))
                    + Circle::new((0, 0), 4, colour.filled())
                    + Circle::new((0, 0), 4, WHITE.stroke_width(1))
            }))
            .map_err(plot_error)?;
    }
    let first = &series[0].trace;
    let mut starts: Vec<Cell> = series
        .iter()
        .map(|s| s.trace.path.first().copied().unwrap_or(s.trace.start))
        .collect();
    starts.dedup();
    chart
        .draw_series(starts.into_iter().map(|start| {
            EmptyElement::at(centre(start))
                + Rectangle::new([(-8, -8), (8, 8)], BLACK.filled())
                + Rectangle::new([(-8, -8), (8, 8)], WHITE.stroke_width(2))
        }))
        .map_err(plot_error)?
        .label("start")
        .legend(|(x, y)| {
            EmptyElement::at((x + 12, y)) + Rectangle::new([(-6, -6), (6, 6)], BLACK.filled())
        });
    let gold = RGBColor(255, 200, 0);
    chart
        .draw_series(trace_sources(first).into_iter().map(|source| {
            EmptyElement::at(centre(source))
                + Polygon::new(star(14.0), gold.filled())
                + PathElement::new(
                    {
                        let mut p = star(14.0);
                        p.push(p[0]);
                        p
                    },
                    BLACK.stroke_width(2),
                )
        }))
        .map_err(plot_error)?
        .label(if trace_sources(first).len() > 1 {
            "sources"
        } else {
            "source"
        })
        .legend(move |(x, y)| {
            EmptyElement::at((x + 12, y))
                + Polygon::new(star(9.0), gold.filled())
                + PathElement::new(
                    {
                        let mut p = star(9.0);
                        p.push(p[0]);
                        p
                    },
                    BLACK.stroke_width(1),
                )
        });
    chart
        .draw_series(std::iter::once(EmptyElement::at((0.0, 0.0))))
        .map_err(plot_error)?
        .label("measurement")
        .legend(|(x, y)| EmptyElement::at((x + 12, y)) + Circle::new((0, 0), 5, BLACK.filled()));
    chart
        .configure_series_labels()
        .position(emptiest_corner(series, map.width, map.height))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 18))
        .margin(12)
        .draw()
        .map_err(plot_error)?;

    // The colour bar, level with the plotting area.
    let top = yr.start - right.get_base_pixel().1;
    let (_, right_h) = right.dim_in_pixel();
    let bottom = (right.get_base_pixel().1 + right_h as i32) - yr.end;
    let mut bar = ChartBuilder::on(&right)
        .margin_top(top.max(0))
        .margin_left(8)
        .margin_right(8)
        .set_label_area_size(LabelAreaPosition::Right, 96)
        .x_label_area_size(bottom.max(0))
        .build_cartesian_2d(0.0..1.0, map.lo..map.hi)
        .map_err(plot_error)?;
    let steps = 256;
    bar.draw_series((0..steps).map(|k| {
        let a = map.lo + (map.hi - map.lo) * k as f64 / steps as f64;
        let b = map.lo + (map.hi - map.lo) * (k + 1) as f64 / steps as f64;
        let t = (k as f64 + 0.5) / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], blues(t).filled())
    }))
    .map_err(plot_error)?;
    bar.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(if log_scale {
            "log10 R (hits/s)"
        } else {
            "R (hits/s)"
        })
        .axis_desc_style(("sans-serif", 20))
        .label_style(("sans-serif", 16))
        .y_label_formatter(&|v| {
            if log_scale {
                let s = format!("{v:.1}");
                if s == "-0.0" { "0.0".to_owned() } else { s }
            } else {
                format!("{v:.2e}")
            }
        })
        .draw()
        .map_err(plot_error)?;
    root.present().map_err(plot_error)?;
    Ok(())
}

/// Draws `series` over the field of the first one's source into `PREFIX.svg` and
/// `PREFIX.png` (the suffixes appended to `prefix`); returns the two paths. The field is
/// built again from the trace by the `registry` entry it names.
///
/// # Errors
/// No series, series of different grids, fields or sources, a field the registry cannot
/// build, or a file that cannot be written.
pub fn plot_traces(
    series: &[PlotSeries],
    options: &PlotOptions,
    prefix: &Path,
    registry: &Registry,
) -> Result<(PathBuf, PathBuf)> {
    let Some(first) = series.first() else {
        return Err(Error::Plot("nothing to plot".into()));
    };
    for s in &series[1..] {
        let t = &s.trace;
        if t.grid != first.trace.grid
            || t.field != first.trace.field
            || t.source != first.trace.source
        {
            return Err(Error::Plot(format!(
                "{} ({}, {}) has another grid, field or source than {} ({}, {}): one figure shows one field",
                s.label,
                t.scenario,
                t.policy,
                first.label,
                first.trace.scenario,
                first.trace.policy
            )));
        }
    }
    // A team's trace is drawn robot by robot, each in its own colour.
    let (expanded, offsets) = robot_series(series);
    let series = expanded.as_slice();
    register_fonts();
    let map = FieldMap::new(&first.trace, registry, options.log_scale)?;
    let title = options
        .title
        .clone()
        .unwrap_or_else(|| format!("{}: {}", first.trace.experiment, first.trace.scenario));
    // The plotting area about square per cell: width from the grid's aspect.
    let panel = if has_source_terms(series) {
        PANEL_HEIGHT
    } else {
        0
    };
    let height = options.height.max(200) + panel;
    let plot_h = f64::from(height - panel) - 36.0 - 24.0 - 56.0;
    let plot_w = plot_h * map.width as f64 / map.height as f64;
    let width = (plot_w + 64.0 + 24.0) as u32 + COLOUR_BAR_WIDTH;
    if let Some(dir) = prefix.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let with = |ext: &str| {
        let mut p = prefix.as_os_str().to_owned();
        p.push(ext);
        PathBuf::from(p)
    };
    let (svg, png) = (with(".svg"), with(".png"));
    {
        let root = SVGBackend::new(&svg, (width, height)).into_drawing_area();
        draw(
            &root,
            (series, &offsets),
            &map,
            &title,
            options.log_scale,
            options.world.as_ref(),
        )?;
    }
    {
        let backend = png::PngBackend::new(BitMapBackend::new(&png, (width, height)))
            .ok_or_else(|| Error::Plot("the embedded font does not parse".into()))?;
        let root = backend.into_drawing_area();
        draw(
            &root,
            (series, &offsets),
            &map,
            &title,
            options.log_scale,
            options.world.as_ref(),
        )?;
    }
    Ok((svg, png))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_parse_by_name_and_hex() {
        assert_eq!(parse_colour("red"), Some(PALETTE[0]));
        assert_eq!(parse_colour("Green"), Some(PALETTE[1]));
        assert_eq!(parse_colour("#0a0B0c"), Some(RGBColor(10, 11, 12)));
        assert_eq!(parse_colour("#12345"), None);
        assert_eq!(parse_colour("mauve"), None);
    }

    #[test]
    fn the_colour_map_runs_light_to_dark() {
        assert_eq!(blues(0.0), RGBColor(247, 251, 255));
        assert_eq!(blues(1.0), RGBColor(8, 48, 107));
        assert_eq!(blues(f64::NAN), blues(0.0));
        let lum = |c: RGBColor| u32::from(c.0) + u32::from(c.1) + u32::from(c.2);
        assert!((0..10).all(|k| lum(blues(k as f64 / 10.0)) > lum(blues((k + 1) as f64 / 10.0))));
    }
}
