//! `seek trace`: one episode in full, with what is needed to plot it.
//!
//! The episode is the one `seek run` records under the same (seed, scenario, policy,
//! episode): same streams, same result (the trace's `result` equals that line of
//! `episodes.jsonl` but for `wall_us`).

use serde::{Deserialize, Serialize};

use seek_core::{Cell, Connectivity};
use seek_field::{FieldSpec, SensorSpec};
use seek_sim::{TraceEvent, TraceRecorder, run_episode_observed};

use crate::experiment::{Experiment, Job};
use crate::record::EpisodeRecord;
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
}

/// The JSON file `seek trace` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TraceFile {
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
    /// The field model and its parameters (`[scenario.field]`).
    pub field: FieldSpec,
    /// The sensor model (`[scenario.sensor]`).
    pub sensor: SensorSpec,
    /// The robot's start.
    pub start: Cell,
    /// The true source.
    pub source: Cell,
    /// The episode's record, as in `episodes.jsonl`.
    pub result: EpisodeRecord,
    /// The robot's cells in order, the start first.
    pub path: Vec<Cell>,
    /// The measurements in order.
    pub measurements: Vec<TraceMeasurement>,
    /// Every event (measurements, plans with their horizons, steps, posterior snapshots).
    pub events: Vec<TraceEvent>,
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
    let variant = &experiment.variants[job.variant];
    let policy = &variant.policies[job.policy];
    let seeds = experiment.seeds(job);
    let mut recorder = TraceRecorder::new(snapshots);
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
        cause,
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
                ..
            } => Some(TraceMeasurement {
                time: *time,
                cell: *cell,
                z: *z,
                entropy_bits: *entropy_bits,
            }),
            _ => None,
        })
        .collect();
    let p = &variant.params;
    Ok(TraceFile {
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
        field: p.field,
        sensor: p.sensor,
        start: result.start,
        source: result.source,
        path: trace.path(),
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
    })
}
