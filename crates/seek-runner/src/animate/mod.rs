//! `seek animate`: a search as it unfolds, as a GIF.
//!
//! Each trace gets a panel: its posterior as a heatmap (`log10 pi` over eight decades), the
//! true source (gold star), the path so far in the trace's colour, the measurement points
//! coloured by their hits, the plan made at the last decision (orange, BLMPC's whole
//! horizon) and the robot (white disc); under it, the entropy over time. Several traces are
//! shown side by side on one clock (simulated seconds), so a policy that finds the source
//! sooner stops sooner. A legend sits on the right.
//!
//! Frames are drawn by plotters with the embedded DejaVu font and encoded by the `gif`
//! crate on one fixed palette, each frame storing only the pixels that changed
//! (`encode`); the output depends on the traces and options only, byte for byte.

mod draw;
pub(crate) mod encode;

use std::path::Path;

use plotters::prelude::*;

use crate::plot::png::PngBackend;
use crate::plot::{PALETTE, register_fonts};
use crate::timeline::{Timeline, frame_times};
use crate::{Error, Result};

use draw::{GOLD, GREY, HITS, LEGEND_W, PANEL_H, PANEL_W, PLAN, RAMP_LEVELS, ROBOT, Scales};
use encode::{GifWriter, Palette};

/// One trace to animate, with its label and colour.
#[derive(Debug, Clone)]
pub struct AnimationSeries {
    /// The search.
    pub timeline: Timeline,
    /// The panel's title.
    pub label: String,
    /// The colour of its path and entropy curve.
    pub colour: RGBColor,
}

/// How to animate.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimateOptions {
    /// At most this many pictures (default 120): one per decision when the traces have
    /// fewer, else evenly spaced in simulated time.
    pub max_frames: usize,
    /// Each picture's display time, milliseconds (default 100; GIF counts in 10 ms).
    pub frame_ms: u32,
    /// How long the last picture stays before the loop restarts, milliseconds (default
    /// 3000).
    pub hold_ms: u32,
}

impl Default for AnimateOptions {
    fn default() -> Self {
        Self {
            max_frames: 120,
            frame_ms: 100,
            hold_ms: 3000,
        }
    }
}

/// An encoded animation.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Animation {
    /// The GIF file's bytes.
    pub bytes: Vec<u8>,
    /// Pictures in it.
    pub frames: usize,
    /// Width and height, pixels.
    pub size: (u32, u32),
}

/// The picture size for `n` panels.
fn picture_size(n: usize) -> (u32, u32) {
    (PANEL_W * n as u32 + LEGEND_W, PANEL_H)
}

fn scales(series: &[AnimationSeries]) -> Scales {
    Scales {
        end_time: series
            .iter()
            .map(|s| s.timeline.end_time)
            .fold(0.0, f64::max),
        max_entropy: series
            .iter()
            .map(|s| s.timeline.max_entropy())
            .fold(0.0, f64::max)
            * 1.05,
    }
}

/// Draws the picture at time `t` as RGB bytes.
fn render(series: &[AnimationSeries], scales: &Scales, t: f64) -> Result<Vec<u8>> {
    let (w, h) = picture_size(series.len());
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    {
        let backend = PngBackend::new(BitMapBackend::with_buffer(&mut rgb, (w, h)))
            .ok_or_else(|| Error::Plot("the embedded font does not parse".into()))?;
        let root = backend.into_drawing_area();
        let panels: Vec<(Timeline, String, RGBColor)> = series
            .iter()
            .map(|s| (s.timeline.clone(), s.label.clone(), s.colour))
            .collect();
        draw::draw_frame(&root, &panels, scales, t)?;
    }
    Ok(rgb)
}

/// Every colour the animation draws, and blends of the marker colours with white and
/// black for the edges of text and discs.
fn palette(series: &[AnimationSeries]) -> Palette {
    let mut colours: Vec<RGBColor> = (0..RAMP_LEVELS).map(draw::ramp).collect();
    colours.extend((0..=32).map(|k| {
        let v = (k * 255 / 32) as u8;
        RGBColor(v, v, v)
    }));
    let mut markers: Vec<RGBColor> = series.iter().map(|s| s.colour).collect();
    markers.extend(PALETTE);
    markers.extend(HITS);
    markers.extend([PLAN, GOLD, ROBOT, GREY]);
    let blend = |c: RGBColor, to: u8, f: f64| {
        let m = |a: u8| (f64::from(a) + f * (f64::from(to) - f64::from(a))).round() as u8;
        RGBColor(m(c.0), m(c.1), m(c.2))
    };
    for c in markers {
        colours.push(c);
        colours.extend([0.3, 0.6].map(|f| blend(c, 255, f)));
        colours.push(blend(c, 0, 0.5));
    }
    // At most 128 + 33 + 4 x 26 = 265 listed, some of them the same: keep 255.
    let mut seen = std::collections::HashSet::new();
    colours.retain(|c| seen.insert((c.0, c.1, c.2)));
    colours.truncate(255);
    Palette::new(colours)
}

/// Animates `series` side by side.
///
/// # Errors
/// No series, or a picture that cannot be drawn or encoded.
pub fn animate(series: &[AnimationSeries], options: &AnimateOptions) -> Result<Animation> {
    if series.is_empty() {
        return Err(Error::Plot("nothing to animate".into()));
    }
    register_fonts();
    let scales = scales(series);
    let timelines: Vec<Timeline> = series.iter().map(|s| s.timeline.clone()).collect();
    let times = frame_times(&timelines, options.max_frames);
    let (w, h) = picture_size(series.len());
    let mut palette = palette(series);
    let mut gif = GifWriter::new(w as usize, h as usize, &palette)?;
    let centis = |ms: u32| u16::try_from((ms / 10).max(1)).unwrap_or(u16::MAX);
    for (k, &t) in times.iter().enumerate() {
        let rgb = render(series, &scales, t)?;
        let indices: Vec<u8> = rgb
            .chunks_exact(3)
            .map(|p| palette.index([p[0], p[1], p[2]]))
            .collect();
        let delay = if k + 1 == times.len() {
            options.hold_ms
        } else {
            options.frame_ms
        };
        gif.push(indices, centis(delay))?;
    }
    Ok(Animation {
        bytes: gif.finish()?,
        frames: times.len(),
        size: (w, h),
    })
}

/// The times of the pictures [`animate`] draws.
#[must_use]
pub fn picture_times(series: &[AnimationSeries], options: &AnimateOptions) -> Vec<f64> {
    let timelines: Vec<Timeline> = series.iter().map(|s| s.timeline.clone()).collect();
    frame_times(&timelines, options.max_frames)
}

/// Writes the picture at simulated time `t` to `path` as PNG.
///
/// # Errors
/// No series, a picture that cannot be drawn, or a file that cannot be written.
pub fn write_picture(series: &[AnimationSeries], t: f64, path: &Path) -> Result<()> {
    if series.is_empty() {
        return Err(Error::Plot("nothing to draw".into()));
    }
    register_fonts();
    let (w, h) = picture_size(series.len());
    let rgb = render(series, &scales(series), t)?;
    let cannot = |e: String| Error::Trace {
        path: path.to_path_buf(),
        message: format!("cannot write: {e}"),
    };
    let mut backend = BitMapBackend::new(path, (w, h));
    backend
        .blit_bitmap((0, 0), (w, h), &rgb)
        .map_err(|e| cannot(e.to_string()))?;
    backend.present().map_err(|e| cannot(e.to_string()))
}
