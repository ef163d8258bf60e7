//! `seek trace`: one episode in full, with what is needed to plot it.
//!
//! The episode is the one `seek run` records under the same (seed, scenario, policy,
//! episode): same streams, same result (the trace's `result` equals that line of
//! `episodes.jsonl` but for `wall_us`).

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use seek_core::{Cell, Connectivity};
use seek_field::Field;
use seek_sim::{TraceEvent, TraceRecorder, run_episode_observed};

use crate::config::ModelSpec;
use crate::config::prior::{FieldPriors, field_at};
use crate::experiment::{Experiment, Job};
use crate::record::EpisodeRecord;
use crate::registry::Registry;
use crate::{Error, Result};

/// One measurement of a trace, for plots and scripts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceMeasurement {
    /// Simulated time after it, seconds.
    pub time: f64,
    /// Where it was taken.
    pub cell: Cell,
    /// The outcome (hits).
    pub z: u32,
    /// Posterior entropy after it, bits.
    pub entropy_bits: f64,
    /// The robot of a team that took it (SPEC section 14); absent for one robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<usize>,
}

/// The trace format this version writes: 2 added compact posterior `frame` events,
/// `absence` events and this field. Traces without the field are format 1 and load too.
pub const TRACE_FORMAT: u32 = 2;

fn format_one() -> u32 {
    1
}

/// The JSON file `seek trace` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceFile {
    /// The trace format ([`TRACE_FORMAT`] when written by this version; 1 when absent).
    #[serde(default = "format_one")]
    pub format: u32,
    /// The experiment's name.
    pub experiment: String,
    /// The scenario's label.
    pub scenario: String,
    /// The policy's name.
    pub policy: String,
    /// The policy's kind.
    pub kind: String,
    /// Episode index.
    pub episode: u64,
    /// The master seed.
    pub seed: u64,
    /// `[W, H]`.
    pub grid: [usize; 2],
    /// 4 or 8.
    pub connectivity: Connectivity,
    /// Whether staying is a step.
    pub stay: bool,
    /// Seconds per step.
    pub move_time: f64,
    /// The field model by name and its parameters (`[scenario.field]`, resolved).
    pub field: ModelSpec,
    /// The sensor model by name and its parameters (`[scenario.sensor]`, resolved).
    pub sensor: ModelSpec,
    /// The robot's start.
    pub start: Cell,
    /// The true source.
    pub source: Cell,
    /// The episode's record, as in `episodes.jsonl`.
    pub result: EpisodeRecord,
    /// The robot's cells in order, the start first (a team's robot 0).
    pub path: Vec<Cell>,
    /// A team's cells robot by robot, each start first (SPEC section 14); absent for one
    /// robot.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub robot_paths: Vec<Vec<Cell>>,
    /// The measurements in order.
    pub measurements: Vec<TraceMeasurement>,
    /// Every event (measurements, plans with their horizons, steps, posterior snapshots).
    pub events: Vec<TraceEvent>,
    /// The world at chosen times (`seek trace --world-at`), for `seek plot --world-at`;
    /// absent when none was asked for.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub world: Vec<WorldSnapshot>,
}

/// The world of an episode at one moment: its puffs, or its movie's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldSnapshot {
    /// Simulated seconds since the episode started.
    pub time: f64,
    /// What the world looks like then.
    pub picture: seek_sim::Picture,
}

/// The world of `job`'s episode at each of `times`: the world's run made again from the
/// episode's world stream (it depends on time only, not on the robot), advanced to each.
///
/// # Errors
/// A time that is negative or not a number, or a world with nothing to draw (the model's).
pub fn world_snapshots(
    experiment: &Experiment,
    job: Job,
    source: Cell,
    times: &[f64],
) -> Result<Vec<WorldSnapshot>> {
    let variant = &experiment.variants[job.variant];
    let seeds = experiment.seeds(job);
    let mut sorted = times.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut run = variant
        .scenario
        .world()
        .begin(source, seeds.world_run_rng());
    let mut out = Vec::with_capacity(times.len());
    for time in sorted {
        if !(time >= 0.0 && time.is_finite()) {
            return Err(Error::Usage(format!(
                "--world-at {time}: must be a time in seconds >= 0"
            )));
        }
        let picture = run.picture(time).ok_or_else(|| {
            Error::Usage(format!(
                "scenario {}: its world draws from the model and has no puffs or frames to show (--world-at needs [scenario.world] kind = \"puff\" or \"replay\")",
                variant.label
            ))
        })?;
        out.push(WorldSnapshot { time, picture });
    }
    Ok(out)
}

impl TraceFile {
    /// The trace's field, built again by the registry entry it names.
    ///
    /// # Errors
    /// A model the registry does not know, or parameters it refuses.
    ///
    /// With priors on the field's release rate or wind angle (SPEC section 13), the field at
    /// the episode's true values where the trace has them, else at the posterior means.
    pub fn build_field(&self, registry: &Registry) -> Result<Arc<dyn Field>> {
        let bad = |e: crate::registry::TableError| Error::Usage(format!("the trace's field: {e}"));
        let priors = FieldPriors::of(&self.field.params).map_err(bad)?;
        if priors.any() {
            let r = &self.result;
            let values = (
                r.release_rate_true.or(r.release_rate_mean).unwrap_or(1.0),
                r.wind_angle_true.or(r.wind_angle_mean).unwrap_or(0.0),
            );
            return Ok(field_at(&registry.fields, &self.field, priors, values)
                .map_err(bad)?
                .0);
        }
        let built = registry
            .fields
            .build(&self.field.model, &self.field.params, &())
            .map_err(bad)?;
        Ok(Arc::from(built.value))
    }
}

/// Finds the job of `policy`'s episode `episode` in the scenario labelled `scenario` (which
/// may be left out when the experiment has one scenario).
///
/// # Errors
/// [`Error::Usage`] naming what exists, for an unknown scenario or policy.
pub fn find_trace_job(
    experiment: &Experiment,
    scenario: Option<&str>,
    policy: &str,
    episode: u64,
) -> Result<Job> {
    let labels = || {
        experiment
            .variants
            .iter()
            .map(|v| format!("\"{}\"", v.label))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let variant = match scenario {
        Some(label) => experiment
            .variants
            .iter()
            .position(|v| v.label == label)
            .ok_or_else(|| {
                Error::Usage(format!(
                    "no scenario labelled \"{label}\"; the scenarios are {}",
                    labels()
                ))
            })?,
        None if experiment.variants.len() == 1 => 0,
        None => {
            return Err(Error::Usage(format!(
                "the experiment has {} scenarios: say which with --scenario ({})",
                experiment.variants.len(),
                labels()
            )));
        }
    };
    let v = &experiment.variants[variant];
    let policy = v
        .policies
        .iter()
        .position(|p| p.name == policy)
        .ok_or_else(|| {
            Error::Usage(format!(
                "no policy named \"{policy}\"; the policies are {}",
                v.policies
                    .iter()
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?;
    Ok(Job {
        variant,
        policy,
        episode,
    })
}

/// Runs `job` with a recorder, a posterior snapshot every `snapshots` measurements (0:
/// none).
///
/// # Errors
/// [`Error::Episode`] if the episode fails.
pub fn trace_episode(experiment: &Experiment, job: Job, snapshots: usize) -> Result<TraceFile> {
    trace_episode_with_frames(experiment, job, snapshots, 0)
}

/// [`trace_episode`] with, in addition, a compact posterior frame (16 bits per cell, see
/// [`seek_sim::frame`]) every `frames` measurements (0: none), for `seek animate` and
/// `seek view`.
///
/// # Errors
/// [`Error::Episode`] if the episode fails.
pub fn trace_episode_with_frames(
    experiment: &Experiment,
    job: Job,
    snapshots: usize,
    frames: usize,
) -> Result<TraceFile> {
    let variant = &experiment.variants[job.variant];
    let policy = &variant.policies[job.policy];
    let seeds = experiment.seeds(job);
    let mut recorder = TraceRecorder::new(snapshots).with_frames(frames);
    let result = run_episode_observed(
        &variant.scenario,
        policy.policy.as_ref(),
        seeds,
        &mut recorder,
    )
    .map_err(|cause| Error::Episode {
        scenario: variant.label.clone(),
        policy: policy.name.clone(),
        episode: job.episode,
        cause: Box::new(cause),
    })?;
    let trace = recorder.trace;
    let measurements = trace
        .events
        .iter()
        .filter_map(|e| match e {
            TraceEvent::Measurement {
                time,
                cell,
                z,
                entropy_bits,
                robot,
                ..
            } => Some(TraceMeasurement {
                time: *time,
                cell: *cell,
                z: *z,
                entropy_bits: *entropy_bits,
                robot: *robot,
            }),
            _ => None,
        })
        .collect();
    let p = &variant.params;
    Ok(TraceFile {
        format: TRACE_FORMAT,
        experiment: experiment.name.clone(),
        scenario: variant.label.clone(),
        policy: policy.name.clone(),
        kind: policy.kind.clone(),
        episode: job.episode,
        seed: experiment.seed,
        grid: p.grid,
        connectivity: p.connectivity,
        stay: p.stay,
        move_time: p.move_time,
        field: p.field.clone(),
        sensor: p.sensor.clone(),
        start: result.start,
        source: result.source,
        path: trace.robot_paths().swap_remove(0),
        robot_paths: if trace.starts.is_empty() {
            Vec::new()
        } else {
            trace.robot_paths()
        },
        measurements,
        result: EpisodeRecord::new(
            &variant.label,
            &policy.name,
            job.episode,
            experiment.seed,
            seeds,
            &result,
        ),
        events: trace.events,
        world: Vec::new(),
    })
}

/// Reads a trace file written by `seek trace` (any format up to [`TRACE_FORMAT`]).
///
/// # Errors
/// [`Error::Trace`] naming the file: it cannot be read, it is cut short, it is not a trace,
/// or it was written by a later version (a format above [`TRACE_FORMAT`]).
pub fn load_trace(path: &Path) -> Result<TraceFile> {
    let bad = |message: String| Error::Trace {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        if e.is_eof() {
            bad(format!(
                "truncated: the JSON ends at line {} column {} before it is complete",
                e.line(),
                e.column()
            ))
        } else {
            bad(format!("not a trace of seek trace (not JSON: {e})"))
        }
    })?;
    let format = match value.get("format") {
        None => 1,
        Some(v) => v
            .as_u64()
            .and_then(|f| u32::try_from(f).ok())
            .ok_or_else(|| bad(format!("format must be a whole number, got {v}")))?,
    };
    if !(1..=TRACE_FORMAT).contains(&format) {
        return Err(bad(format!(
            "trace format {format}, but this seek reads formats 1 to {TRACE_FORMAT} (written by another version of seek?)"
        )));
    }
    serde_path_to_error::deserialize(value).map_err(|e| {
        let at = e.path().to_string();
        bad(format!(
            "not a trace of seek trace format {format}: at {at}: {}",
            e.inner()
        ))
    })
}
