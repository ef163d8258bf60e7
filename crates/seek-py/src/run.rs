//! `seek.run`, `seek.check` and `seek.kinds`: whole experiments, as the command line runs
//! them.
//!
//! `run` plays every episode of the experiment on a pool of worker threads without the
//! GIL, each episode with its own random streams (`run_job`, the command line's), so the
//! records equal the lines of the command line's `episodes.jsonl` in every field but
//! `wall_us`, whatever `threads` is. The calling thread waits for the records and, between
//! episodes (at most every 50 ms), asks Python whether a signal came: Ctrl-C stops the
//! workers after the episodes they are running and raises `KeyboardInterrupt`.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::{Duration, Instant};

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use seek_runner::run::run_job;
use seek_runner::{EpisodeRecord, Experiment, Overrides};

use crate::config::{experiment, registry};
use crate::errors::runner_error;

/// How often the waiting thread looks for signals.
const SIGNAL_CHECK: Duration = Duration::from_millis(50);

/// Why a run stopped early.
enum Stop {
    /// An episode failed.
    Failed(seek_runner::Error),
    /// Python raised while the run was checking for signals (`KeyboardInterrupt`).
    Interrupted(PyErr),
    /// The worker threads could not start.
    Pool(String),
}

/// Every episode of `experiment`, in canonical order (scenarios in sweep order, policies in
/// the configuration's order, episodes ascending). Called without the GIL.
fn run_all(experiment: &Experiment, threads: Option<usize>) -> Result<Vec<EpisodeRecord>, Stop> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| Stop::Pool(format!("cannot start worker threads: {e}")))?;
    let jobs = experiment.jobs();
    let mut records: Vec<(usize, EpisodeRecord)> = Vec::new();
    let cancel = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel();
    let mut stop: Option<Stop> = None;
    std::thread::scope(|scope| {
        let (cancel, jobs) = (&cancel, &jobs);
        scope.spawn(move || {
            pool.install(|| {
                jobs.par_iter()
                    .enumerate()
                    .for_each_with(tx, |tx, (i, &job)| {
                        if cancel.load(Ordering::Relaxed) {
                            return;
                        }
                        let result = run_job(experiment, job);
                        if result.is_err() {
                            cancel.store(true, Ordering::Relaxed);
                        }
                        // The receiver lives until every sender is gone.
                        let _ = tx.send((i, result));
                    });
            });
        });
        let mut checked = Instant::now();
        loop {
            match rx.recv_timeout(SIGNAL_CHECK) {
                Ok((i, Ok(record))) => records.push((i, record)),
                Ok((_, Err(e))) => {
                    cancel.store(true, Ordering::Relaxed);
                    stop.get_or_insert(Stop::Failed(e));
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if stop.is_none() && checked.elapsed() >= SIGNAL_CHECK {
                checked = Instant::now();
                if let Err(e) = Python::attach(|py| py.check_signals()) {
                    cancel.store(true, Ordering::Relaxed);
                    stop = Some(Stop::Interrupted(e));
                }
            }
        }
    });
    match stop {
        Some(stop) => Err(stop),
        None => {
            records.sort_unstable_by_key(|&(i, _)| i);
            Ok(records.into_iter().map(|(_, r)| r).collect())
        }
    }
}

/// A record as a dict with the keys of `episodes.jsonl` (cells as `{"x": .., "y": ..}`).
fn record_dict<'py>(py: Python<'py>, record: &EpisodeRecord) -> PyResult<Bound<'py, PyAny>> {
    Ok(pythonize::pythonize(py, record)?)
}

/// Runs every episode of an experiment and returns their records.
///
/// `config` is a path to a TOML configuration or the same document as a dict. `episodes`
/// and `seed` replace the configuration's, as `seek run --episodes --seed` do; `threads`
/// is the number of worker threads (default: one per core). The records are dicts with the
/// fields of the command line's `episodes.jsonl`, equal to its lines in every field but
/// `wall_us`, in canonical order. No file is written.
///
/// Raises `ConfigError` for a bad configuration, `SeekError` for an episode that fails,
/// `KeyboardInterrupt` on Ctrl-C (checked between episodes).
#[pyfunction]
#[pyo3(signature = (config, episodes=None, seed=None, threads=None))]
pub(crate) fn run<'py>(
    py: Python<'py>,
    config: &Bound<'py, PyAny>,
    episodes: Option<u64>,
    seed: Option<u64>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyList>> {
    if threads == Some(0) {
        return Err(PyValueError::new_err(
            "threads must be a whole number >= 1, got 0",
        ));
    }
    let experiment = experiment(config, Overrides { episodes, seed })?;
    let records = py
        .detach(|| run_all(&experiment, threads))
        .map_err(|stop| match stop {
            Stop::Failed(e) => runner_error(py, &e),
            Stop::Interrupted(e) => e,
            Stop::Pool(message) => crate::errors::SeekError::new_err(message),
        })?;
    let list = PyList::empty(py);
    for record in &records {
        list.append(record_dict(py, record)?)?;
    }
    Ok(list)
}

/// Validates a configuration (a path or a dict) and says what it runs, as `seek check`.
///
/// Returns `{"name", "seed", "episodes" (in all), "scenarios": [{"label", "episodes",
/// "policies": [{"name", "kind"}]}]}`. Raises `ConfigError` naming the key and the value.
#[pyfunction]
pub(crate) fn check<'py>(config: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let py = config.py();
    let experiment = experiment(config, Overrides::default())?;
    let scenarios = PyList::empty(py);
    for v in &experiment.variants {
        let policies = PyList::empty(py);
        for p in &v.policies {
            let policy = PyDict::new(py);
            policy.set_item("name", &p.name)?;
            policy.set_item("kind", &p.kind)?;
            policies.append(policy)?;
        }
        let scenario = PyDict::new(py);
        scenario.set_item("label", &v.label)?;
        scenario.set_item("episodes", v.episodes)?;
        scenario.set_item("policies", policies)?;
        scenarios.append(scenario)?;
    }
    let out = PyDict::new(py);
    out.set_item("name", &experiment.name)?;
    out.set_item("seed", experiment.seed)?;
    out.set_item("episodes", experiment.jobs().len())?;
    out.set_item("scenarios", scenarios)?;
    Ok(out)
}

/// The names a configuration may use, by registry, in registration order: `"field"`
/// (`[scenario.field] model = ...`), `"sensor"` (`[scenario.sensor] model = ...`), `"term"`
/// (BLMPC's `terms = [{ term = ... }]`) and `"policy"` (`[policies.NAME] kind = ...`).
#[pyfunction]
pub(crate) fn kinds(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let out = PyDict::new(py);
    let r = registry();
    out.set_item("field", r.fields.names().collect::<Vec<_>>())?;
    out.set_item("sensor", r.sensors.names().collect::<Vec<_>>())?;
    out.set_item("term", r.terms.names().collect::<Vec<_>>())?;
    out.set_item("policy", r.policies.names().collect::<Vec<_>>())?;
    out.set_item("world", r.worlds.names().collect::<Vec<_>>())?;
    Ok(out)
}
