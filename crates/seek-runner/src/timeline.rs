//! A trace as a viewer sees it: the search's decisions in simulated time, each with the
//! robot's cell, its measurement, the entropy, the plan made there and the posterior
//! frame, for `seek animate` and `seek view`.
//!
//! Frames come from a trace's compact `frame` events (format 2) or, in older traces, from
//! its full `posterior` snapshots (`seek trace --snapshots K`); a decision without a frame
//! of its own shows the latest earlier one.

use std::path::Path;

use seek_core::Cell;
use seek_sim::{CompactPosterior, TraceEvent};

use crate::trace::TraceFile;
use crate::{Error, Result};

/// One decision: a measurement, the posterior after it and the plan made on it.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// Simulated time after the measurement, seconds.
    pub time: f64,
    /// Where the robot measured.
    pub cell: Cell,
    /// The outcome (hits).
    pub z: u32,
    /// Posterior entropy after it, bits.
    pub entropy_bits: f64,
    /// The plan made on it (empty if the episode ended first).
    pub plan: Vec<Cell>,
    /// The planning horizon, if the policy reports one (BLMPC's `I_k`).
    pub horizon: Option<usize>,
    /// The index in [`Timeline::frames`] of the posterior shown at this decision: its own
    /// frame, or the latest earlier one.
    pub frame: Option<usize>,
}

/// A posterior frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Simulated time of the measurement it follows, seconds.
    pub time: f64,
    /// Measurements so far.
    pub measurements: usize,
    /// The posterior, compactly (as stored, or encoded from a full snapshot).
    pub compact: CompactPosterior,
    /// The probabilities in grid index order (`y * W + x`).
    pub probs: Vec<f64>,
}

/// One episode's search, ready to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeline {
    /// The policy's name.
    pub policy: String,
    /// The scenario's label.
    pub scenario: String,
    /// `[W, H]`.
    pub grid: [usize; 2],
    /// The true source.
    pub source: Cell,
    /// The robot's cells with the time it entered each, the start at time 0 first.
    pub path: Vec<(f64, Cell)>,
    /// The decisions in order.
    pub decisions: Vec<Decision>,
    /// The posterior frames in order.
    pub frames: Vec<Frame>,
    /// When the source was found, if it was (with several, when the last was).
    pub found: Option<f64>,
    /// Every true source with the time it was found: the one source, or each of several
    /// (SPEC section 15).
    pub sources: Vec<(Cell, Option<f64>)>,
    /// The episode's last simulated time, seconds.
    pub end_time: f64,
}

impl Timeline {
    /// The timeline of `trace`, read from `path` (named in errors).
    ///
    /// # Errors
    /// [`Error::Trace`] naming `path`: a trace without posterior frames, or a frame that
    /// does not decode to the trace's grid.
    pub fn from_trace(trace: &TraceFile, path: &Path) -> Result<Self> {
        let bad = |message: String| Error::Trace {
            path: path.to_path_buf(),
            message,
        };
        let [w, h] = trace.grid;
        let cells = w * h;
        let mut decisions: Vec<Decision> = Vec::new();
        let mut frames: Vec<Frame> = Vec::new();
        let mut path_cells = vec![(0.0, trace.start)];
        let mut sources: Vec<(Cell, Option<f64>)> = trace
            .result
            .sources
            .clone()
            .unwrap_or_else(|| vec![trace.source])
            .into_iter()
            .map(|c| (c, None))
            .collect();
        let mut end_time = 0.0_f64;
        for event in &trace.events {
            match event {
                // The viewer follows one robot: a team's robot 0 (its belief is the team's).
                TraceEvent::Measurement { robot: Some(r), .. }
                | TraceEvent::Plan { robot: Some(r), .. }
                | TraceEvent::Step { robot: Some(r), .. }
                    if *r > 0 => {}
                TraceEvent::Measurement {
                    time,
                    cell,
                    z,
                    entropy_bits,
                    ..
                } => {
                    end_time = end_time.max(*time);
                    decisions.push(Decision {
                        time: *time,
                        cell: *cell,
                        z: *z,
                        entropy_bits: *entropy_bits,
                        plan: Vec::new(),
                        horizon: None,
                        frame: None,
                    });
                }
                TraceEvent::Plan { steps, horizon, .. } => {
                    if let Some(d) = decisions.last_mut() {
                        d.plan.clone_from(steps);
                        d.horizon = *horizon;
                    }
                }
                TraceEvent::Step {
                    time,
                    cell,
                    found: f,
                    ..
                } => {
                    end_time = end_time.max(*time);
                    path_cells.push((*time, *cell));
                    if *f {
                        if let Some(s) = sources.iter_mut().find(|s| s.0 == *cell && s.1.is_none())
                        {
                            s.1 = Some(*time);
                        }
                    }
                }
                TraceEvent::Posterior {
                    measurements,
                    probs,
                } => {
                    if probs.len() != cells {
                        return Err(bad(format!(
                            "a posterior snapshot after measurement {measurements} has {} cells, the grid {w} x {h} has {cells}",
                            probs.len()
                        )));
                    }
                    let compact = CompactPosterior::encode(probs);
                    let probs = compact.decode(cells).map_err(&bad)?;
                    push_frame(&mut frames, &mut decisions, *measurements, compact, probs);
                }
                TraceEvent::Frame {
                    measurements,
                    posterior,
                    ..
                } => {
                    let probs = posterior.decode(cells).map_err(|e| {
                        bad(format!("the frame after measurement {measurements}: {e}"))
                    })?;
                    push_frame(
                        &mut frames,
                        &mut decisions,
                        *measurements,
                        posterior.clone(),
                        probs,
                    );
                }
                TraceEvent::Absence { .. } | TraceEvent::SourceTerms { .. } => {}
            }
        }
        if frames.is_empty() {
            return Err(bad(
                "no posterior frames to show: write the trace with `seek trace --frames 1` (or --snapshots K)"
                    .into(),
            ));
        }
        // Frame times from their measurements, then every decision shows the latest frame.
        for f in &mut frames {
            if let Some(d) = decisions.get(f.measurements.wrapping_sub(1)) {
                f.time = d.time;
            }
        }
        let mut latest = None;
        for d in &mut decisions {
            if d.frame.is_some() {
                latest = d.frame;
            } else {
                d.frame = latest;
            }
        }
        Ok(Self {
            policy: trace.policy.clone(),
            scenario: trace.scenario.clone(),
            grid: trace.grid,
            source: trace.source,
            path: path_cells,
            decisions,
            frames,
            found: sources
                .iter()
                .map(|s| s.1)
                .try_fold(0.0_f64, |last, f| f.map(|f| last.max(f))),
            sources,
            end_time,
        })
    }

    /// The index of the last decision taken by time `t` (`None` before the first).
    #[must_use]
    pub fn decision_at(&self, t: f64) -> Option<usize> {
        self.decisions
            .partition_point(|d| d.time <= t)
            .checked_sub(1)
    }

    /// How many cells of [`path`](Self::path) the robot has entered by time `t`.
    #[must_use]
    pub fn path_len_at(&self, t: f64) -> usize {
        self.path.partition_point(|(time, _)| *time <= t).max(1)
    }

    /// The largest entropy of the episode, bits.
    #[must_use]
    pub fn max_entropy(&self) -> f64 {
        self.decisions
            .iter()
            .map(|d| d.entropy_bits)
            .fold(0.0, f64::max)
    }
}

/// Adds a frame for measurement `measurements` unless it has one (a trace may hold both a
/// full snapshot and a compact frame of the same posterior; the first is kept).
fn push_frame(
    frames: &mut Vec<Frame>,
    decisions: &mut [Decision],
    measurements: usize,
    compact: CompactPosterior,
    probs: Vec<f64>,
) {
    if frames
        .last()
        .is_some_and(|f| f.measurements == measurements)
    {
        return;
    }
    let index = frames.len();
    frames.push(Frame {
        time: 0.0,
        measurements,
        compact,
        probs,
    });
    if let Some(d) = measurements
        .checked_sub(1)
        .and_then(|i| decisions.get_mut(i))
    {
        d.frame = Some(index);
    }
}

/// The times at which to show `timelines` side by side: every decision of any of them,
/// or, when there are more than `max_frames`, `max_frames` times evenly spaced from the
/// first decision to the last moment of the longest episode.
#[must_use]
pub fn frame_times(timelines: &[Timeline], max_frames: usize) -> Vec<f64> {
    let mut times: Vec<f64> = timelines
        .iter()
        .flat_map(|t| t.decisions.iter().map(|d| d.time))
        .collect();
    let end = timelines.iter().map(|t| t.end_time).fold(0.0, f64::max);
    times.push(end);
    times.sort_by(f64::total_cmp);
    times.dedup();
    let max_frames = max_frames.max(2);
    if times.len() <= max_frames {
        return times;
    }
    let first = times[0];
    (0..max_frames)
        .map(|i| first + (end - first) * i as f64 / (max_frames - 1) as f64)
        .collect()
}
