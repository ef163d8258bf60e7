//! The strip under a map of the source parameters' posterior over time (SPEC section 13).

use plotters::coord::Shift;
use plotters::prelude::*;

use seek_core::math;

use super::{PlotSeries, plot_error};
use crate::Result;

/// Height of the strip of the source parameters' posterior (SPEC section 13), pixels.
pub(super) const PANEL_HEIGHT: u32 = 300;

pub(super) fn has_source_terms(series: &[PlotSeries]) -> bool {
    series.iter().any(|s| {
        s.trace
            .events
            .iter()
            .any(|e| matches!(e, seek_sim::TraceEvent::SourceTerms { .. }))
    })
}

/// The posterior mean of each estimated parameter over time, one panel per parameter, with
/// its 5-95% range over the levels and the world's value dashed.
pub(super) fn draw_source_terms<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    series: &[PlotSeries],
) -> Result<()> {
    let panels = area.split_evenly((1, 2));
    for (panel, wind) in panels.iter().zip([false, true]) {
        let mut lines = Vec::new();
        let mut levels: Option<(f64, f64)> = None;
        for s in series {
            let mut points = Vec::new();
            for e in &s.trace.events {
                if let seek_sim::TraceEvent::SourceTerms {
                    time,
                    release_rate,
                    wind_angle,
                } = e
                {
                    let p = if wind { wind_angle } else { release_rate };
                    if let Some(p) = p {
                        let (lo, hi) = (p.levels[0], p.levels[p.levels.len() - 1]);
                        levels = Some((lo, hi));
                        points.push((*time, p.mean, quantile(p, 0.05), quantile(p, 0.95)));
                    }
                }
            }
            let truth = if wind {
                s.trace.result.wind_angle_true
            } else {
                s.trace.result.release_rate_true
            };
            lines.push((s.colour, points, truth));
        }
        let Some((lo, hi)) = levels else { continue };
        let t_end = lines
            .iter()
            .flat_map(|(_, p, _)| p.iter().map(|q| q.0))
            .fold(1.0_f64, f64::max);
        let (name, log) = if wind {
            ("wind angle (rad)", false)
        } else {
            ("release rate", true)
        };
        let mut chart = ChartBuilder::on(panel)
            .margin(12)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(
                0.0..t_end,
                if log {
                    math::log10(lo)..math::log10(hi)
                } else {
                    lo..hi
                },
            )
            .map_err(plot_error)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("time (s)")
            .y_desc(if log { "log10 release rate" } else { name })
            .axis_desc_style(("sans-serif", 18))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(plot_error)?;
        let y = |v: f64| if log { math::log10(v) } else { v };
        for (colour, points, truth) in &lines {
            let band: Vec<(f64, f64)> = points
                .iter()
                .map(|p| (p.0, y(p.3)))
                .chain(points.iter().rev().map(|p| (p.0, y(p.2))))
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(
                    band,
                    colour.mix(0.2).filled(),
                )))
                .map_err(plot_error)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    points.iter().map(|p| (p.0, y(p.1))).collect::<Vec<_>>(),
                    colour.stroke_width(2),
                )))
                .map_err(plot_error)?;
            if let Some(t) = truth {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(0.0, y(*t)), (t_end, y(*t))],
                        6,
                        4,
                        BLACK.stroke_width(2),
                    ))
                    .map_err(plot_error)?;
            }
        }
    }
    Ok(())
}

/// The smallest level whose cumulative posterior reaches `q`.
fn quantile(p: &seek_sim::ParameterPosterior, q: f64) -> f64 {
    let mut acc = 0.0;
    for (&v, &w) in p.levels.iter().zip(&p.probs) {
        acc += w;
        if acc >= q {
            return v;
        }
    }
    p.levels[p.levels.len() - 1]
}
