//! `seek fit`: the robot's plume model fitted to a world's mean hit counts (SPEC section 12).
//!
//! A world apart from the model (the puff plume) has no release rate, diffusivity or
//! lifetime of eq. (16); a robot searching it needs some. The fit measures the world's mean
//! hits per measurement window at every cell from a long recording (frames of the sensor's
//! `dt`: a frame holds exactly what a measurement there would count), and chooses the
//! plume's `diffusivity` and `lifetime` on a grid of values (diffusivity `2^(k/2)` from 1/4
//! to 16 cells^2/s, lifetime `25 * 2^(k/2)` from 25 to 12,800 s) and, for each pair, the
//! `release_rate` in closed form, to minimise the Poisson deviance
//! `D = 2 sum_x [m ln(m / mu) - (m - mu)]` between the observed means `m(x)` and the model's
//! `mu(x) = R(x) dt`. The wind and the sensor size are the model's. For a Poisson model the
//! deviance-minimising scale makes the totals agree, `sum mu = sum m`.

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde::Serialize;

use seek_core::{Cell, Grid, math};
use seek_field::PlumeParams;

use crate::movie::Recording;
use crate::plot::{plot_error, register_fonts};
use crate::{Error, Result};

/// The fitted plume and what it was fitted to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlumeFit {
    /// Fitted release rate (particles per second).
    pub release_rate: f64,
    /// Fitted diffusivity (cells^2 per second).
    pub diffusivity: f64,
    /// Fitted lifetime (seconds).
    pub lifetime: f64,
    /// The model's wind, kept.
    pub wind: [f64; 2],
    /// The model's sensor size, kept.
    pub sensor_size: f64,
    /// The Poisson deviance at the fit.
    pub deviance: f64,
    /// The deviance of the model as configured (its own release rate, diffusivity, lifetime).
    pub deviance_as_configured: f64,
    /// Frames averaged.
    pub frames: usize,
    /// Seconds per frame (the sensor's `dt`).
    pub frame_time: f64,
    /// The source.
    pub source: Cell,
    /// Mean hits per window, row-major from `y = 0`.
    #[serde(skip)]
    pub observed: Vec<f64>,
    /// The fitted model's mean hits per window.
    #[serde(skip)]
    pub fitted: Vec<f64>,
    /// The grid.
    #[serde(skip)]
    pub grid: Grid,
}

/// `2 sum [m ln(m / mu) - (m - mu)]`; infinite where the model says a hit is impossible but
/// the world had one.
fn deviance(observed: &[f64], mu: &[f64]) -> f64 {
    observed
        .iter()
        .zip(mu)
        .map(|(&m, &u)| {
            if m > 0.0 {
                if u > 0.0 {
                    2.0 * (m * math::ln(m / u) - (m - u))
                } else {
                    f64::INFINITY
                }
            } else {
                2.0 * u
            }
        })
        .sum()
}

/// The plume's mean hits per window of `dt` seconds at every cell, for `params`; `None` if
/// the parameters are outside eq. (16)'s range.
fn mean_hits(grid: Grid, source: Cell, params: PlumeParams, dt: f64) -> Option<Vec<f64>> {
    let plume = params.validate().ok()?;
    Some(
        grid.cells()
            .map(|c| {
                let (dx, dy) = (source.x as i64 - c.x as i64, source.y as i64 - c.y as i64);
                plume.rate_offset(dx, dy) * dt
            })
            .collect(),
    )
}

/// Fits the plume of `model` (its wind and sensor size kept) to `recording`, whose frames
/// last one measurement window each.
///
/// # Errors
/// A recording with no hit at all (nothing to fit), or no pair of the grid of values in
/// eq. (16)'s range.
pub fn fit_plume(recording: &Recording, source: Cell, model: &PlumeParams) -> Result<PlumeFit> {
    let grid = recording.grid;
    let frames = recording.frames.len();
    let mut observed = vec![0.0; grid.len()];
    for frame in &recording.frames {
        for (o, &v) in observed.iter_mut().zip(frame) {
            *o += f64::from(v);
        }
    }
    for o in &mut observed {
        *o /= frames as f64;
    }
    let total: f64 = observed.iter().sum();
    if !(total > 0.0) {
        return Err(Error::Usage(
            "the world gave no hit anywhere in the recording: nothing to fit (record more frames)"
                .into(),
        ));
    }
    let dt = recording.frame_time;
    let configured =
        mean_hits(grid, source, *model, dt).map_or(f64::INFINITY, |mu| deviance(&observed, &mu));
    let mut best: Option<(f64, PlumeParams, Vec<f64>)> = None;
    for kd in -4..=8 {
        for kt in 0..=18 {
            let diffusivity = math::exp2(f64::from(kd) / 2.0);
            let lifetime = 25.0 * math::exp2(f64::from(kt) / 2.0);
            let shape = PlumeParams {
                release_rate: 1.0,
                diffusivity,
                lifetime,
                ..*model
            };
            let Some(unit) = mean_hits(grid, source, shape, dt) else {
                continue;
            };
            let scale = total / unit.iter().sum::<f64>();
            if !(scale > 0.0 && scale.is_finite()) {
                continue;
            }
            let mu: Vec<f64> = unit.iter().map(|u| u * scale).collect();
            let d = deviance(&observed, &mu);
            if best.as_ref().is_none_or(|(b, _, _)| d < *b) {
                best = Some((
                    d,
                    PlumeParams {
                        release_rate: scale,
                        ..shape
                    },
                    mu,
                ));
            }
        }
    }
    let Some((d, params, fitted)) = best.filter(|(d, _, _)| d.is_finite()) else {
        return Err(Error::Usage(
            "no plume of the grid of diffusivities and lifetimes explains the hits (a hit where every plume gives none)".into(),
        ));
    };
    Ok(PlumeFit {
        release_rate: params.release_rate,
        diffusivity: params.diffusivity,
        lifetime: params.lifetime,
        wind: params.wind,
        sensor_size: params.sensor_size,
        deviance: d,
        deviance_as_configured: configured,
        frames,
        frame_time: dt,
        source,
        observed,
        fitted,
        grid,
    })
}

/// The fit as a figure, `PREFIX.svg` and `PREFIX.png`: the world's mean hits per window
/// (points) and the fitted plume's (line) along the wind through the source, and across it
/// at three distances downwind; log scale.
///
/// # Errors
/// A file that cannot be written.
pub fn plot_fit(fit: &PlumeFit, prefix: &Path) -> Result<(PathBuf, PathBuf)> {
    register_fonts();
    let with = |ext: &str| {
        let mut p = prefix.as_os_str().to_owned();
        p.push(ext);
        PathBuf::from(p)
    };
    if let Some(dir) = prefix.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let (svg, png) = (with(".svg"), with(".png"));
    let size = (1200, 520);
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        draw_fit(&root, fit)?;
    }
    {
        let backend = crate::plot::png::PngBackend::new(BitMapBackend::new(&png, size))
            .ok_or_else(|| Error::Plot("the embedded font does not parse".into()))?;
        draw_fit(&backend.into_drawing_area(), fit)?;
    }
    Ok((svg, png))
}

fn draw_fit<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    fit: &PlumeFit,
) -> Result<()> {
    root.fill(&WHITE).map_err(plot_error)?;
    let title = format!(
        "Plume fitted to the world: release rate {:.3}, diffusivity {:.3}, lifetime {:.0} s ({} windows of {} s)",
        fit.release_rate, fit.diffusivity, fit.lifetime, fit.frames, fit.frame_time
    );
    let root = root
        .titled(&title, ("sans-serif", 20))
        .map_err(plot_error)?;
    let (left, right) = root.split_horizontally(600);
    let (w, h) = (fit.grid.width(), fit.grid.height());
    let at = |x: usize, y: usize| y * w + x;
    let floor: f64 = 1e-4;
    let lo = floor;
    let hi = fit
        .observed
        .iter()
        .chain(&fit.fitted)
        .fold(floor, |a, &b| a.max(b))
        * 2.0;
    // Along the wind: the column of the source (the wind of the Table I scenario is along y).
    let mut chart = ChartBuilder::on(&left)
        .margin(12)
        .caption(
            format!("along x = {} (through the source)", fit.source.x),
            ("sans-serif", 18),
        )
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(0f64..h as f64, (lo..hi).log_scale())
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("y (cells)")
        .y_desc("mean hits per window")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(plot_error)?;
    let column = |v: &[f64]| -> Vec<(f64, f64)> {
        (0..h)
            .map(|y| (y as f64, v[at(fit.source.x, y)].max(floor)))
            .collect()
    };
    chart
        .draw_series(
            column(&fit.observed)
                .into_iter()
                .map(|p| Circle::new(p, 3, BLACK.filled())),
        )
        .map_err(plot_error)?
        .label("world")
        .legend(|(x, y)| Circle::new((x, y), 3, BLACK.filled()));
    chart
        .draw_series(LineSeries::new(column(&fit.fitted), RED.stroke_width(2)))
        .map_err(plot_error)?
        .label("fitted plume")
        .legend(|(x, y)| PathElement::new(vec![(x - 8, y), (x + 8, y)], RED.stroke_width(2)));
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(plot_error)?;
    // Across the wind at three distances downwind.
    let rows: Vec<usize> = [0.2, 0.5, 0.85]
        .iter()
        .map(|f| (fit.source.y + ((h - 1 - fit.source.y) as f64 * f) as usize).min(h - 1))
        .collect();
    let mut chart = ChartBuilder::on(&right)
        .margin(12)
        .caption("across the wind", ("sans-serif", 18))
        .x_label_area_size(44)
        .y_label_area_size(64)
        .build_cartesian_2d(0f64..w as f64, (lo..hi).log_scale())
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("x (cells)")
        .y_desc("mean hits per window")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(plot_error)?;
    let colours = [BLUE, GREEN, MAGENTA];
    for (&y, colour) in rows.iter().zip(colours) {
        let row = |v: &[f64]| -> Vec<(f64, f64)> {
            (0..w).map(|x| (x as f64, v[at(x, y)].max(floor))).collect()
        };
        chart
            .draw_series(
                row(&fit.observed)
                    .into_iter()
                    .map(move |p| Circle::new(p, 2, colour.filled())),
            )
            .map_err(plot_error)?
            .label(format!("y = {y}"))
            .legend(move |(x, yy)| Circle::new((x, yy), 3, colour.filled()));
        chart
            .draw_series(LineSeries::new(row(&fit.fitted), colour.stroke_width(2)))
            .map_err(plot_error)?;
    }
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .background_style(WHITE.mix(0.9))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(plot_error)?;
    root.present().map_err(plot_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A recording made from a plume's own means is fitted back to that plume's grid values.
    #[test]
    fn a_plume_is_fitted_back_to_itself() {
        let grid = Grid::new(41, 41).unwrap();
        let source = Cell::new(20, 4);
        let truth = PlumeParams {
            release_rate: 3.0,
            diffusivity: 2.0,
            lifetime: 200.0,
            wind: [0.0, 1.0],
            wind_angle: 0.0,
            sensor_size: 1.0,
        };
        let mu = mean_hits(grid, source, truth, 5.0).unwrap();
        let recording = Recording {
            grid,
            frames: vec![mu.iter().map(|&m| m as f32).collect()],
            frame_time: 5.0,
        };
        let model = PlumeParams {
            wind: [0.0, 1.0],
            ..PlumeParams::default()
        };
        let fit = fit_plume(&recording, source, &model).unwrap();
        assert_eq!((fit.diffusivity, fit.lifetime), (2.0, 200.0));
        assert!(
            (fit.release_rate - 3.0).abs() < 1e-4,
            "{}",
            fit.release_rate
        );
        assert!(fit.deviance < 1e-6 && fit.deviance_as_configured > 1.0);
        let empty = Recording {
            frames: vec![vec![0.0; grid.len()]],
            ..recording
        };
        assert!(fit_plume(&empty, source, &model).is_err());
    }
}
