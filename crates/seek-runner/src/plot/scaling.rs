//! A scaling figure: a quantity against a count on log-log axes, one panel per case, with
//! reference lines (a team's search time against its robots beside `1/n` and `1/sqrt(n)`).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{plot_error, png, register_fonts};
use crate::{Error, Result};

/// One line of a scaling panel.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalingLine {
    /// Its legend entry.
    pub label: String,
    /// `(x, y, half-width of y's interval)`; an interval of 0 or NaN draws no bar.
    pub points: Vec<(f64, f64, f64)>,
    /// Its colour.
    pub colour: RGBColor,
    /// A reference line: dashed, no markers.
    pub reference: bool,
}

/// One panel: a case and its lines.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalingPanel {
    /// The panel's title.
    pub title: String,
    /// Its lines.
    pub lines: Vec<ScalingLine>,
}

/// Draws `panels` side by side on log-log axes into `PREFIX.svg` and `PREFIX.png`.
///
/// # Errors
/// No panels, a line without points or with a point not above 0, or a file that cannot be
/// written.
pub fn plot_scaling(
    panels: &[ScalingPanel],
    title: &str,
    (x_label, y_label): (&str, &str),
    prefix: &Path,
) -> Result<(PathBuf, PathBuf)> {
    if panels.is_empty() {
        return Err(Error::Plot("nothing to plot".into()));
    }
    let points = panels.iter().flat_map(|p| &p.lines).flat_map(|l| &l.points);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for &(x, y, ci) in points {
        if !(x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite()) {
            return Err(Error::Plot(format!(
                "a point ({x}, {y}) cannot go on log axes"
            )));
        }
        let ci = if ci.is_finite() { ci } else { 0.0 };
        (x0, x1) = (x0.min(x), x1.max(x));
        (y0, y1) = (y0.min((y - ci).max(y * 0.5)), y1.max(y + ci));
    }
    if x1 == 0.0 {
        return Err(Error::Plot("no points".into()));
    }
    let range = Range {
        x: (x0 / 1.15, x1 * 1.15),
        // Headroom above the data for the legend.
        y: (y0 / 1.1, y1 * 4.0),
    };
    register_fonts();
    let (w, h) = (560 * panels.len() as u32, 520);
    let with = |ext: &str| {
        let mut p = prefix.as_os_str().to_owned();
        p.push(ext);
        PathBuf::from(p)
    };
    if let Some(dir) = prefix.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let (svg, png_path) = (with(".svg"), with(".png"));
    {
        let root = SVGBackend::new(&svg, (w, h)).into_drawing_area();
        draw(&root, panels, title, (x_label, y_label), range)?;
    }
    {
        let backend = png::PngBackend::new(BitMapBackend::new(&png_path, (w, h)))
            .ok_or_else(|| Error::Plot("the embedded font does not parse".into()))?;
        draw(
            &backend.into_drawing_area(),
            panels,
            title,
            (x_label, y_label),
            range,
        )?;
    }
    Ok((svg, png_path))
}

#[derive(Debug, Clone, Copy)]
struct Range {
    x: (f64, f64),
    y: (f64, f64),
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[ScalingPanel],
    title: &str,
    (x_label, y_label): (&str, &str),
    range: Range,
) -> Result<()> {
    root.fill(&WHITE).map_err(plot_error)?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(plot_error)?;
    let areas = root.split_evenly((1, panels.len()));
    for (area, panel) in areas.iter().zip(panels) {
        let mut chart = ChartBuilder::on(area)
            .caption(&panel.title, ("sans-serif", 20))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(
                (range.x.0..range.x.1).log_scale(),
                (range.y.0..range.y.1).log_scale(),
            )
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 15))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .light_line_style(WHITE.mix(0.0))
            .bold_line_style(BLACK.mix(0.12))
            .draw()
            .map_err(plot_error)?;
        for line in &panel.lines {
            let colour = line.colour;
            let xy: Vec<(f64, f64)> = line.points.iter().map(|&(x, y, _)| (x, y)).collect();
            if line.reference {
                chart
                    .draw_series(DashedLineSeries::new(xy, 8, 6, colour.stroke_width(2)))
                    .map_err(plot_error)?
                    .label(line.label.clone())
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (10, 0)], colour.stroke_width(2))
                            + PathElement::new(vec![(16, 0), (24, 0)], colour.stroke_width(2))
                    });
            } else {
                chart
                    .draw_series(LineSeries::new(xy.clone(), colour.stroke_width(3)))
                    .map_err(plot_error)?
                    .label(line.label.clone())
                    .legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (24, 0)], colour.stroke_width(3))
                            + Circle::new((12, 0), 4, colour.filled())
                    });
                chart
                    .draw_series(xy.iter().map(|&p| Circle::new(p, 5, colour.filled())))
                    .map_err(plot_error)?;
                chart
                    .draw_series(line.points.iter().filter(|p| p.2 > 0.0).map(|&(x, y, ci)| {
                        PathElement::new(vec![(x, y - ci), (x, y + ci)], colour.stroke_width(2))
                    }))
                    .map_err(plot_error)?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 15))
            .margin(10)
            .draw()
            .map_err(plot_error)?;
    }
    root.present().map_err(plot_error)?;
    Ok(())
}
