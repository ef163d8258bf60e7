//! `seek.Episode`: one episode of a configuration, stepped from Python.
//!
//! The episode is the simulator's own (`seek_sim::Episode`), with the random streams the
//! command line gives the same (scenario, policy, episode), so stepping it to the end by
//! its policy gives the record `seek.run` gives. Each step is a decision: the policy (the
//! configured one, or a Python callable) plans, the plan is executed, and the robot
//! measures where it ends. A step by the configured policy runs without the GIL.

use std::sync::{Arc, Mutex};

use numpy::PyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use seek_bayes::Posterior;
use seek_core::Cell;
use seek_policy::{Plan, Policy, SearchState};
use seek_runner::{Experiment, Job, Overrides};
use seek_sim::Observer;

use crate::config::experiment;
use crate::errors::{SeekError, sim_error};
use crate::state::{State, XY, grid_array, plan_cells, xy};

/// The path walked and where the robot measured, as the simulator reports them.
#[derive(Debug, Default)]
struct Path {
    trajectory: Vec<Cell>,
    measured_at: Vec<Cell>,
}

impl Observer for Path {
    fn on_measurement(&mut self, _time: f64, cell: Cell, _z: u32, _posterior: &Posterior) {
        self.measured_at.push(cell);
    }

    fn on_step(&mut self, _time: f64, cell: Cell, _found: bool) {
        self.trajectory.push(cell);
    }
}

/// A policy written in Python: a callable from a [`State`] to a plan (a list of cells).
///
/// The callable's exception (or the [`PlanError`](crate::errors::PlanError) of a plan that
/// does not parse) is kept in `raised` and the episode stops with it.
#[derive(Debug)]
struct PythonPolicy {
    callable: Py<PyAny>,
    raised: Mutex<Option<PyErr>>,
}

impl PythonPolicy {
    fn new(callable: Py<PyAny>) -> Self {
        Self {
            callable,
            raised: Mutex::new(None),
        }
    }

    fn take_raised(&self) -> Option<PyErr> {
        self.raised.lock().map_or(None, |mut r| r.take())
    }
}

impl Policy for PythonPolicy {
    fn plan(&self, s: &SearchState<'_>, rng: &mut dyn rand::Rng) -> seek_policy::Result<Plan> {
        let seed = rng.next_u64();
        Python::attach(|py| {
            let planned = State::new(py, s, seed)
                .and_then(|state| self.callable.bind(py).call1((state,)))
                .and_then(|plan| plan_cells(&plan, s.model.grid()));
            planned.map(Plan::new).map_err(|e| {
                if let Ok(mut raised) = self.raised.lock() {
                    *raised = Some(e);
                }
                seek_policy::Error::InvalidPlan("the Python policy raised".into())
            })
        })
    }
}

/// One episode of a configuration, stepped from Python.
///
/// `Episode(config, scenario=None, policy=None, episode=0, seed=None)`: `config` is a path
/// or a dict; `scenario` is a label of its sweep (needed when it has several), `policy` the
/// name of one of its `[policies.NAME]` (needed when it has several), whose random streams
/// the episode uses and which `step()` asks by default; `seed` replaces the configuration's.
/// `config` may also be another `Episode`, whose validated experiment the new one shares
/// (and with it the model's likelihood tables, filled by the first steps), as the episodes
/// of `seek.run` share theirs; its scenario and policy are then the defaults.
#[pyclass(module = "seek")]
pub(crate) struct Episode {
    experiment: Arc<Experiment>,
    job: Job,
    inner: seek_sim::Episode,
    path: Path,
    /// Why the episode stopped early: a failed step.
    stopped: Option<String>,
}

/// The index of `wanted` among `names`, or the one name when `wanted` is None.
fn pick(what: &str, plural: &str, names: &[&str], wanted: Option<&str>) -> PyResult<usize> {
    let list = || {
        names
            .iter()
            .map(|n| format!("\"{n}\""))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match wanted {
        Some(w) => names.iter().position(|n| *n == w).ok_or_else(|| {
            PyValueError::new_err(format!(
                "{what} = \"{w}\": no such {what}; the configuration's are {}",
                list()
            ))
        }),
        None if names.len() == 1 => Ok(0),
        None => Err(PyValueError::new_err(format!(
            "the configuration has {} {plural}: say which with {what}= ({})",
            names.len(),
            list()
        ))),
    }
}

impl Episode {
    fn check_running(&self) -> PyResult<()> {
        if let Some(why) = &self.stopped {
            return Err(SeekError::new_err(format!(
                "the episode stopped at an error: {why}"
            )));
        }
        if self.inner.is_done() {
            return Err(SeekError::new_err("the episode is over"));
        }
        Ok(())
    }

    /// Records how a step ended: an error stops the episode.
    fn finish(&mut self, outcome: PyResult<()>) -> PyResult<bool> {
        match outcome {
            Ok(()) => Ok(self.inner.is_done()),
            Err(e) => {
                self.stopped = Some(e.to_string());
                Err(e)
            }
        }
    }

    fn step_configured(&mut self, py: Python<'_>) -> PyResult<()> {
        let Self {
            experiment,
            job,
            inner,
            path,
            ..
        } = self;
        let policy = experiment.variants[job.variant].policies[job.policy]
            .policy
            .as_ref();
        py.detach(|| inner.step(policy, path))
            .map_err(|e| sim_error(&e))
    }

    fn step_python(&mut self, callable: &Bound<'_, PyAny>) -> PyResult<()> {
        let policy = PythonPolicy::new(callable.clone().unbind());
        let outcome = self.inner.step(&policy, &mut self.path);
        match policy.take_raised() {
            Some(e) => Err(e),
            None => outcome.map_err(|e| sim_error(&e)),
        }
    }
}

#[pymethods]
impl Episode {
    #[new]
    #[pyo3(signature = (config, scenario=None, policy=None, episode=0, seed=None))]
    fn new(
        py: Python<'_>,
        config: &Bound<'_, PyAny>,
        scenario: Option<&str>,
        policy: Option<&str>,
        episode: u64,
        seed: Option<u64>,
    ) -> PyResult<Self> {
        // Another episode's experiment, and its scenario and policy as the defaults.
        let (experiment, scenario, policy) = match config.cast::<Self>() {
            Ok(_) if seed.is_some() => {
                return Err(PyValueError::new_err(
                    "seed cannot be given with an Episode as config: it shares that \
                     episode's experiment, seed included",
                ));
            }
            Ok(other) => {
                let other = other.try_borrow()?;
                (
                    Arc::clone(&other.experiment),
                    Some(scenario.map_or_else(|| other.scenario().to_owned(), str::to_owned)),
                    Some(policy.map_or_else(|| other.policy().to_owned(), str::to_owned)),
                )
            }
            Err(_) => (
                Arc::new(experiment(
                    config,
                    Overrides {
                        episodes: None,
                        seed,
                    },
                )?),
                scenario.map(str::to_owned),
                policy.map(str::to_owned),
            ),
        };
        let labels: Vec<&str> = experiment
            .variants
            .iter()
            .map(|v| v.label.as_str())
            .collect();
        let variant = pick("scenario", "scenarios", &labels, scenario.as_deref())?;
        let names: Vec<&str> = experiment.variants[variant]
            .policies
            .iter()
            .map(|p| p.name.as_str())
            .collect();
        let policy = pick("policy", "policies", &names, policy.as_deref())?;
        let job = Job {
            variant,
            policy,
            episode,
        };
        let seeds = experiment.seeds(job);
        let inner = py
            .detach(|| seek_sim::Episode::start(&experiment.variants[variant].scenario, seeds))
            .map_err(|e| sim_error(&e))?;
        let start = inner.robot();
        Ok(Self {
            experiment,
            job,
            path: Path {
                trajectory: vec![start],
                measured_at: vec![start],
            },
            inner,
            stopped: None,
        })
    }

    /// One decision: the policy plans, the plan is executed, the robot measures where it
    /// ends (unless the episode ends first). `policy` is None for the configured policy, or
    /// a callable taking a `State` and returning a plan, a list of cells `(x, y)`. Returns
    /// whether the episode is over. An exception of the callable, or an invalid plan
    /// (`PlanError`), stops the episode and is raised here.
    #[pyo3(signature = (policy=None))]
    fn step(&mut self, py: Python<'_>, policy: Option<&Bound<'_, PyAny>>) -> PyResult<bool> {
        self.check_running()?;
        let outcome = match policy {
            None => self.step_configured(py),
            Some(callable) => self.step_python(callable),
        };
        self.finish(outcome)
    }

    /// Executes `plan` (a list of cells `(x, y)`, each one move from the one before, the
    /// first from `position`), then measures where it ends. Returns whether the episode is
    /// over; an invalid plan raises `PlanError` and stops the episode.
    fn execute(&mut self, plan: &Bound<'_, PyAny>) -> PyResult<bool> {
        self.check_running()?;
        let outcome = plan_cells(plan, self.inner.posterior().grid()).and_then(|cells| {
            self.inner
                .execute(&Plan::new(cells), &mut self.path)
                .map_err(|e| sim_error(&e))
        });
        self.finish(outcome)
    }

    /// Steps until the episode is over (by `policy`, as `step`) and returns `result`.
    /// Ctrl-C interrupts it between decisions.
    #[pyo3(signature = (policy=None))]
    fn run<'py>(
        &mut self,
        py: Python<'py>,
        policy: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        while !self.inner.is_done() {
            self.step(py, policy)?;
            py.check_signals()?;
        }
        self.result(py)
    }

    /// What a policy would see now (a `State`).
    fn state(&mut self, py: Python<'_>) -> PyResult<State> {
        State::new(py, &self.inner.state(), 0)
    }

    /// The posterior over the source's cell, a NumPy array of shape `(H, W)` (a copy):
    /// `posterior[y, x]`.
    #[getter]
    fn posterior<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.inner.posterior();
        grid_array(py, p.grid(), p.to_vec())
    }

    /// The robot's cell `(x, y)`.
    #[getter]
    fn position(&self) -> XY {
        xy(self.inner.robot())
    }

    /// The true source's cell `(x, y)` (which no policy sees).
    #[getter]
    fn source(&self) -> XY {
        xy(self.inner.source())
    }

    /// Whether the episode is over: the source found, or the time or step limit reached.
    #[getter]
    fn done(&self) -> bool {
        self.inner.is_done()
    }

    /// The episode's metrics so far (final once `done`): the fields of `episodes.jsonl`
    /// from `trajectory_length` to `unproven_plans`, but `seed` and the seeds.
    #[getter]
    fn result<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let any = pythonize::pythonize(py, &self.inner.result())?;
        Ok(any.cast_into::<PyDict>()?)
    }

    /// Every cell the robot has been in, from the start, one per step.
    #[getter]
    fn trajectory(&self) -> Vec<XY> {
        self.path.trajectory.iter().copied().map(xy).collect()
    }

    /// The cells where the robot measured, in order, the start first.
    #[getter]
    fn measured_at(&self) -> Vec<XY> {
        self.path.measured_at.iter().copied().map(xy).collect()
    }

    /// The scenario's label.
    #[getter]
    fn scenario(&self) -> &str {
        &self.experiment.variants[self.job.variant].label
    }

    /// The configured policy's name.
    #[getter]
    fn policy(&self) -> &str {
        &self.experiment.variants[self.job.variant].policies[self.job.policy].name
    }

    /// The episode's index.
    #[getter]
    fn episode(&self) -> u64 {
        self.job.episode
    }

    fn __repr__(&self) -> String {
        format!(
            "Episode(scenario={:?}, policy={:?}, episode={}, position={:?}, done={})",
            self.scenario(),
            self.policy(),
            self.job.episode,
            self.position(),
            self.done()
        )
    }
}
