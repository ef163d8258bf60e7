//! `seek world`: a world's concentration movie (SPEC section 12), recorded as a NumPy `.npy`
//! file a replay world reads back, and as a short animated GIF to look at.

use std::path::Path;

use seek_core::{Cell, Grid};
use seek_sim::{Episode, EpisodeSeeds};

use crate::animate::encode::{GifWriter, Palette};
use crate::experiment::{Experiment, Variant};
use crate::plot::blues;
use crate::{Error, Result};

/// The frames of a recorded movie and the grid they cover.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    /// The scenario's grid.
    pub grid: Grid,
    /// `frames[k][y * W + x]`: the distinct puffs that covered `(x, y)` over
    /// `(k ft, (k + 1) ft]`.
    pub frames: Vec<Vec<f32>>,
    /// Seconds per frame.
    pub frame_time: f64,
}

/// Records `frames` frames of `frame_time` seconds of the world of episode `episode` of the
/// scenario labelled `label` (the only one when `None`): the world stream of that episode,
/// its source where the scenario places it, from the episode's start.
///
/// # Errors
/// An unknown label, a sweep without `label`, no frames, a frame time that is not a
/// positive number, or a world with no concentration to record (the model's).
pub fn record(
    experiment: &Experiment,
    label: Option<&str>,
    episode: u64,
    frames: usize,
    frame_time: f64,
) -> Result<Recording> {
    let variant = variant(experiment, label)?;
    if frames == 0 {
        return Err(Error::Usage(
            "--frames 0: a movie needs at least one frame".into(),
        ));
    }
    if !(frame_time > 0.0 && frame_time.is_finite()) {
        return Err(Error::Usage(format!(
            "--frame-time {frame_time}: must be a number of seconds > 0"
        )));
    }
    let scenario = &variant.scenario;
    let seeds = EpisodeSeeds::derive(experiment.seed, &variant.label, "world", episode);
    let source = source_of(experiment, variant, episode)?;
    let mut run = scenario.world().begin(source, seeds.world_run_rng());
    let grid = scenario.model().grid();
    let mut out = Vec::with_capacity(frames);
    for k in 0..frames {
        let Some(frame) = run.frame(grid, k as f64 * frame_time, frame_time) else {
            return Err(Error::Usage(format!(
                "scenario {}: its world has no concentration to record (a world of kind \"model\" draws from the model; give [scenario.world] kind = \"puff\")",
                variant.label
            )));
        };
        out.push(frame);
    }
    Ok(Recording {
        grid,
        frames: out,
        frame_time,
    })
}

/// The variant labelled `label`, or the only one.
///
/// # Errors
/// An unknown label, or none given for a sweep.
pub fn variant<'a>(experiment: &'a Experiment, label: Option<&str>) -> Result<&'a Variant> {
    let labels = || {
        experiment
            .variants
            .iter()
            .map(|v| v.label.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    match label {
        Some(l) => experiment
            .variants
            .iter()
            .find(|v| v.label == l)
            .ok_or_else(|| {
                Error::Usage(format!(
                    "--scenario {l}: no such scenario; known: {}",
                    labels()
                ))
            }),
        None if experiment.variants.len() == 1 => Ok(&experiment.variants[0]),
        None => Err(Error::Usage(format!(
            "the configuration has {} scenarios: say which with --scenario ({})",
            experiment.variants.len(),
            labels()
        ))),
    }
}

/// Where the scenario places the source in episode `episode` (placement draws from the
/// world stream only, so every policy's episode has this source).
///
/// # Errors
/// A scenario whose first measurement cannot be drawn.
pub fn source_of(experiment: &Experiment, variant: &Variant, episode: u64) -> Result<Cell> {
    let seeds = EpisodeSeeds::derive(experiment.seed, &variant.label, "world", episode);
    Episode::start(&variant.scenario, seeds)
        .map(|e| e.source())
        .map_err(|e| Error::Episode {
            scenario: variant.label.clone(),
            policy: "world".into(),
            episode,
            cause: Box::new(e),
        })
}

/// The recording as a float32 `.npy` file of shape `(T, H, W)`, written atomically.
///
/// # Errors
/// The file cannot be written.
pub fn write_npy(recording: &Recording, path: &Path) -> Result<()> {
    let bytes = crate::registry::encode_movie(recording.grid, &recording.frames)
        .map_err(|e| Error::io(path, e))?;
    crate::files::write_atomic(path, &bytes)
}

/// The recording as a looping GIF, `scale` pixels per cell, `y` up, one frame per movie
/// frame shown for `delay` hundredths of a second; the colour is the count of puffs over
/// the cell on a fixed scale (white: none; darkest: `saturation` or more).
///
/// # Errors
/// A picture too large for a GIF.
pub fn encode_gif(recording: &Recording, scale: usize, delay: u16) -> Result<Vec<u8>> {
    const LEVELS: usize = 32;
    let saturation = recording
        .frames
        .iter()
        .flat_map(|f| f.iter().copied())
        .fold(1.0f32, f32::max)
        .min(8.0);
    let ramp: Vec<_> = (0..LEVELS)
        .map(|i| blues(i as f64 / (LEVELS - 1) as f64))
        .collect();
    let mut palette = Palette::new(ramp.iter().copied());
    let (w, h) = (recording.grid.width(), recording.grid.height());
    let (pw, ph) = (w * scale, h * scale);
    let mut writer = GifWriter::new(pw, ph, &palette)?;
    for frame in &recording.frames {
        let mut indices = vec![0u8; pw * ph];
        for py in 0..ph {
            let y = h - 1 - py / scale;
            for px in 0..pw {
                let v = frame[y * w + px / scale];
                let level = ((f64::from(v.min(saturation)) / f64::from(saturation))
                    * (LEVELS - 1) as f64)
                    .round() as usize;
                let c = ramp[level];
                indices[py * pw + px] = palette.index([c.0, c.1, c.2]);
            }
        }
        writer.push(indices, delay)?;
    }
    writer.finish()
}
