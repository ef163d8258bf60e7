//! A full record of one episode, for `seek trace` and plots.

use serde::{Deserialize, Serialize};

use seek_bayes::{JointPosterior, Posterior, SourceTermModel};
use seek_core::Cell;
use seek_policy::Plan;

use crate::episode::Observer;
use crate::frame::CompactPosterior;

/// One event of an episode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "kebab-case")]
pub enum TraceEvent {
    /// A measurement and the posterior's state after it.
    Measurement {
        /// Simulated time after the measurement, seconds.
        time: f64,
        /// Where it was taken.
        cell: Cell,
        /// The outcome.
        z: u32,
        /// Posterior entropy after the update, bits.
        entropy_bits: f64,
        /// The posterior's most probable cell after the update.
        map_cell: Cell,
        /// The robot of a team that took it (SPEC section 14); absent for one robot.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        robot: Option<usize>,
    },
    /// A plan returned by the policy.
    Plan {
        /// Its steps.
        steps: Vec<Cell>,
        /// Planning horizon, if the policy reports one.
        horizon: Option<usize>,
        /// Objective value, if reported.
        objective: Option<f64>,
        /// Whether the solver proved it optimal, if reported.
        proven_optimal: Option<bool>,
        /// The robot of a team it is for (SPEC section 14); absent for one robot.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        robot: Option<usize>,
    },
    /// A step into a cell.
    Step {
        /// Simulated time after the step, seconds.
        time: f64,
        /// The cell entered.
        cell: Cell,
        /// Whether the source was found there.
        found: bool,
        /// The robot of a team that stepped (SPEC section 14); absent for one robot.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        robot: Option<usize>,
    },
    /// A snapshot of the posterior (grid index order, `y * W + x`).
    Posterior {
        /// Number of measurements so far.
        measurements: usize,
        /// The probabilities.
        probs: Vec<f64>,
    },
    /// The posterior after a measurement, compactly (16 bits per cell, for viewers).
    Frame {
        /// Number of measurements so far (this frame follows the measurement of that
        /// number).
        measurements: usize,
        /// Simulated time, seconds (that of the measurement).
        time: f64,
        /// The probabilities.
        posterior: CompactPosterior,
    },
    /// With unknown source parameters (SPEC section 13), the parameters' posterior after a
    /// measurement (it follows that measurement's event): the marginal of each estimated
    /// parameter over its levels, and its mean.
    SourceTerms {
        /// Simulated time of the measurement, seconds.
        time: f64,
        /// The release rate's levels, its posterior over them and its mean, if estimated.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        release_rate: Option<ParameterPosterior>,
        /// The wind angle's levels (radians), its posterior and its mean, if estimated.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wind_angle: Option<ParameterPosterior>,
    },
    /// A visit that did not find the source: the search-theory update was applied at
    /// `cell` (it follows the visit's `step`).
    Absence {
        /// The cell visited.
        cell: Cell,
        /// Its probability before the visit.
        prior: f64,
        /// Its probability after (0 when detection is certain).
        posterior: f64,
    },
}

/// One estimated parameter's posterior over its levels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParameterPosterior {
    /// The levels.
    pub levels: Vec<f64>,
    /// The posterior probability of each level.
    pub probs: Vec<f64>,
    /// The posterior mean.
    pub mean: f64,
}

/// The record of one episode.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Trace {
    /// The robot's start.
    pub start: Option<Cell>,
    /// The true source.
    pub source: Option<Cell>,
    /// A team's starts, robot by robot (SPEC section 14); empty for one robot.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub starts: Vec<Cell>,
    /// Every true source with several (SPEC section 15), `source` the first; empty for one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sources: Vec<Cell>,
    /// Grid width and height.
    pub grid: Option<[usize; 2]>,
    /// Events in order.
    pub events: Vec<TraceEvent>,
}

impl Trace {
    /// The robot's cells in order, the start first.
    #[must_use]
    pub fn path(&self) -> Vec<Cell> {
        self.start
            .into_iter()
            .chain(self.events.iter().filter_map(|e| match e {
                TraceEvent::Step { cell, .. } => Some(*cell),
                _ => None,
            }))
            .collect()
    }

    /// Each robot's cells in order, its start first: one path for one robot, one per robot
    /// of a team.
    #[must_use]
    pub fn robot_paths(&self) -> Vec<Vec<Cell>> {
        if self.starts.is_empty() {
            return vec![self.path()];
        }
        let mut paths: Vec<Vec<Cell>> = self.starts.iter().map(|&s| vec![s]).collect();
        for e in &self.events {
            if let TraceEvent::Step {
                cell,
                robot: Some(r),
                ..
            } = e
            {
                if let Some(p) = paths.get_mut(*r) {
                    p.push(*cell);
                }
            }
        }
        paths
    }

    /// Each robot's measurement cells in order (one list for one robot).
    #[must_use]
    pub fn robot_measurement_cells(&self) -> Vec<Vec<Cell>> {
        if self.starts.is_empty() {
            return vec![self.measurement_cells()];
        }
        let mut cells = vec![Vec::new(); self.starts.len()];
        for e in &self.events {
            if let TraceEvent::Measurement {
                cell,
                robot: Some(r),
                ..
            } = e
            {
                if let Some(c) = cells.get_mut(*r) {
                    c.push(*cell);
                }
            }
        }
        cells
    }

    /// The cells where measurements were taken, in order.
    #[must_use]
    pub fn measurement_cells(&self) -> Vec<Cell> {
        self.events
            .iter()
            .filter_map(|e| match e {
                TraceEvent::Measurement { cell, .. } => Some(*cell),
                _ => None,
            })
            .collect()
    }
}

/// An [`Observer`] that records a [`Trace`], with a posterior snapshot every
/// `snapshot_every` measurements (0: none) and, with [`with_frames`](Self::with_frames), a
/// compact posterior frame every so many.
#[derive(Debug, Clone, Default)]
pub struct TraceRecorder {
    /// The trace so far.
    pub trace: Trace,
    snapshot_every: usize,
    frame_every: usize,
    measurements: usize,
}

impl TraceRecorder {
    /// A recorder taking a posterior snapshot every `snapshot_every` measurements (0: never).
    #[must_use]
    pub fn new(snapshot_every: usize) -> Self {
        Self {
            snapshot_every,
            ..Self::default()
        }
    }

    /// Also records a [`CompactPosterior`] frame every `every` measurements (0: never): after
    /// measurements 1, 1 + every, 1 + 2 every, ...
    #[must_use]
    pub fn with_frames(mut self, every: usize) -> Self {
        self.frame_every = every;
        self
    }

    fn record_plan(&mut self, robot: Option<usize>, plan: &Plan) {
        self.trace.events.push(TraceEvent::Plan {
            steps: plan.steps.clone(),
            horizon: plan.info.horizon,
            objective: plan.info.objective,
            proven_optimal: plan.info.proven_optimal,
            robot,
        });
    }

    fn record_measurement(
        &mut self,
        time: f64,
        robot: Option<usize>,
        cell: Cell,
        z: u32,
        posterior: &Posterior,
    ) {
        self.measurements += 1;
        self.trace.events.push(TraceEvent::Measurement {
            time,
            cell,
            z,
            entropy_bits: posterior.entropy_bits(),
            map_cell: posterior.map_cell(),
            robot,
        });
        if self.snapshot_every > 0 && (self.measurements - 1) % self.snapshot_every == 0 {
            self.trace.events.push(TraceEvent::Posterior {
                measurements: self.measurements,
                probs: posterior.to_vec(),
            });
        }
        if self.frame_every > 0 && (self.measurements - 1) % self.frame_every == 0 {
            self.trace.events.push(TraceEvent::Frame {
                measurements: self.measurements,
                time,
                posterior: CompactPosterior::encode(&posterior.to_vec()),
            });
        }
    }
}

impl Observer for TraceRecorder {
    fn on_start(&mut self, start: Cell, source: Cell, posterior: &Posterior) {
        let grid = posterior.grid();
        self.trace.start = Some(start);
        self.trace.source = Some(source);
        self.trace.grid = Some([grid.width(), grid.height()]);
    }

    fn on_measurement(&mut self, time: f64, cell: Cell, z: u32, posterior: &Posterior) {
        self.record_measurement(time, None, cell, z, posterior);
    }

    fn on_sources_start(&mut self, start: Cell, sources: &[Cell], posterior: &Posterior) {
        self.on_start(start, sources[0], posterior);
        self.trace.sources = sources.to_vec();
    }

    fn on_team_start(&mut self, starts: &[Cell], source: Cell, posterior: &Posterior) {
        self.on_start(starts[0], source, posterior);
        self.trace.starts = starts.to_vec();
    }

    fn on_robot_measurement(
        &mut self,
        time: f64,
        robot: usize,
        cell: Cell,
        z: u32,
        posterior: &Posterior,
    ) {
        self.record_measurement(time, Some(robot), cell, z, posterior);
    }

    fn on_robot_plan(&mut self, robot: usize, plan: &Plan) {
        self.record_plan(Some(robot), plan);
    }

    fn on_robot_step(&mut self, time: f64, robot: usize, cell: Cell, found: bool) {
        self.trace.events.push(TraceEvent::Step {
            time,
            cell,
            found,
            robot: Some(robot),
        });
    }

    fn on_plan(&mut self, plan: &Plan) {
        self.record_plan(None, plan);
    }

    fn on_step(&mut self, time: f64, cell: Cell, found: bool) {
        self.trace.events.push(TraceEvent::Step {
            time,
            cell,
            found,
            robot: None,
        });
    }

    fn on_source_terms(&mut self, time: f64, model: &SourceTermModel, belief: &JointPosterior) {
        let of = |axis: &seek_bayes::Axis, probs: Vec<f64>, mean: f64| {
            axis.is_unknown().then(|| ParameterPosterior {
                levels: axis.values.clone(),
                probs,
                mean,
            })
        };
        self.trace.events.push(TraceEvent::SourceTerms {
            time,
            release_rate: of(
                model.release_rate(),
                belief.release_rate_marginal(model),
                belief.release_rate_mean(model),
            ),
            wind_angle: of(
                model.wind_angle(),
                belief.wind_angle_marginal(model),
                belief.wind_angle_mean(model),
            ),
        });
    }

    fn on_absence(&mut self, cell: Cell, prior: f64, posterior: &Posterior) {
        self.trace.events.push(TraceEvent::Absence {
            cell,
            prior,
            posterior: posterior.prob(cell),
        });
    }
}
