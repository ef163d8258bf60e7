//! One episode: measure, update, plan, move, until found or out of time.
//!
//! [`Episode`] is the episode as a value that advances one planning window at a time, so a
//! caller can look at the belief between decisions, step it with a policy, or hand it a plan
//! made elsewhere (a notebook, another language). [`run_episode`] is the loop over it.

use std::time::Instant;

use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use seek_bayes::{JointPosterior, Posterior};
use seek_core::{Cell, VisitCounts};
use seek_policy::{Plan, Policy, SearchState, SourceTerms};

use crate::initial::{positive_first_hit, positive_sample};
pub use crate::observer::Observer;
use crate::scenario::{InitialMeasurement, Scenario};
use crate::seeds::EpisodeSeeds;
use crate::world::{Picture, SourceValues, WorldRun};
use crate::{Error, Result};

/// The metrics of one episode (SPEC section 7; the names are fixed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Steps taken, stays included (each `move_time` seconds).
    pub trajectory_length: usize,
    /// Steps that changed cell.
    pub moves: usize,
    /// Measurements taken, the first one at the start included.
    pub measurements: usize,
    /// `trajectory_length * move_time + measurements * dt`, simulated seconds. An episode that
    /// fails by running out of time stops at the first step or measurement that reaches
    /// `max_time`, so its `search_time` can pass `max_time` by at most one measurement `dt`
    /// (or one step `move_time`): it is the time the robot actually spent, not capped.
    pub search_time: f64,
    /// Whether the source was found before `max_time` and the step cap.
    pub found: bool,
    /// Entropy of the final posterior, nats.
    pub final_entropy: f64,
    /// Real time the episode took, microseconds (the one field that measures the machine
    /// rather than the simulation).
    pub wall_us: u64,
    /// The robot's start.
    pub start: Cell,
    /// The true source.
    pub source: Cell,
    /// Plans the policy returned with `proven_optimal = Some(false)`: a search cut short by a
    /// node limit (BLMPC's solver); 0 for policies that do not search.
    pub unproven_plans: usize,
    /// The posterior mean of the release rate at the end, where it is estimated (SPEC
    /// section 13).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release_rate_mean: Option<f64>,
    /// The posterior mean of the wind angle at the end (radians), where it is estimated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind_angle_mean: Option<f64>,
    /// The world's release rate, where it is estimated and the world has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release_rate_true: Option<f64>,
    /// The world's wind angle, where it is estimated and the world has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind_angle_true: Option<f64>,
    /// Whether the episode ended because the belief was contradicted ([`Status::Contradicted`]).
    #[serde(default, skip_serializing_if = "is_false")]
    pub contradicted: bool,
    /// The robots of a team (SPEC section 14); absent for one robot. `trajectory_length`,
    /// `moves` and `measurements` are then totals over the robots, `search_time` the team's
    /// clock and `start` robot 0's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robots: Option<usize>,
    /// A team's measurement rounds (every robot measures at once); absent for one robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rounds: Option<usize>,
    /// The true sources with several (SPEC section 15); absent for one. `source` is then the
    /// first, `found` whether every one was found and `search_time` the time of the last.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sources: Option<Vec<Cell>>,
    /// How many of several sources were found; absent for one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sources_found: Option<usize>,
}

#[allow(
    clippy::trivially_copy_pass_by_ref,
    reason = "serde's skip_serializing_if signature"
)]
fn is_false(b: &bool) -> bool {
    !*b
}

/// Runs one episode of `policy` in `scenario` with the streams of `seeds`.
///
/// # Errors
/// A policy that fails to plan or returns an illegal plan, or an estimator update that is
/// refused (which a consistent model never causes).
pub fn run_episode(
    scenario: &Scenario,
    policy: &dyn Policy,
    seeds: EpisodeSeeds,
) -> Result<EpisodeResult> {
    run_episode_observed(scenario, policy, seeds, &mut ())
}

/// [`run_episode`] reporting to an [`Observer`].
///
/// # Errors
/// As [`run_episode`].
pub fn run_episode_observed(
    scenario: &Scenario,
    policy: &dyn Policy,
    seeds: EpisodeSeeds,
    observer: &mut dyn Observer,
) -> Result<EpisodeResult> {
    if let Some(team) = &scenario.team {
        return crate::team::run_team(scenario, team, policy, seeds, observer);
    }
    if let Some(sources) = &scenario.sources {
        return crate::sources::run_sources(scenario, sources, policy, seeds, observer);
    }
    let mut episode = Episode::start_observed(scenario, seeds, observer)?;
    while !episode.is_done() {
        episode.step(policy, observer)?;
    }
    Ok(episode.result())
}

/// How an episode stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Waiting for the next plan.
    Running,
    /// The source was found.
    Found,
    /// `max_time` or the step cap was reached first, or no step fitted the time left.
    OutOfTime,
    /// The robot searched a cell its belief was certain held the source and did not find it
    /// there: a model so wrong that every other cell's probability underflowed (possible
    /// only when the world is not the model). The episode ends, not found.
    Contradicted,
}

/// One episode in progress: the robot's belief, cell, visits and clock, and the world's
/// source, advanced one planning window at a time.
///
/// [`Episode::start`] places the robot and the source and takes the first measurement; each
/// [`Episode::step`] asks a policy for a plan (with the episode's policy stream) and
/// [`Episode::execute`]s it: the steps one by one (found on arrival with probability
/// `detection`, the search-theory update after a visit that did not find it), then the next
/// measurement. [`run_episode`] is `start` followed by `step` until [`Episode::is_done`], so
/// stepping by hand with the same policy gives the same result to the bit.
///
/// # Example
/// ```
/// use std::sync::Arc;
/// use seek_bayes::ObservationModel;
/// use seek_core::{Cell, Connectivity, Grid, Motion};
/// use seek_field::{PlumeParams, PoissonSensor};
/// use seek_policy::Plan;
/// use seek_sim::{Episode, EpisodeSeeds, Placement, Scenario, SourcePlacement};
///
/// let grid = Grid::new(9, 9)?;
/// let model = ObservationModel::new(
///     grid,
///     Arc::new(PlumeParams::default().validate()?),
///     Arc::new(PoissonSensor::new(5.0)?),
/// )?;
/// let scenario = Scenario::new(Arc::new(model), Motion::new(Connectivity::Four, true))
///     .with_source(SourcePlacement::Cell(Cell::new(2, 4)))
///     .with_start(Placement::Cell(Cell::new(4, 4)))
///     .validate()?;
/// let mut episode = Episode::start(&scenario, EpisodeSeeds::derive(1, "demo", "by-hand", 0))?;
/// // Two steps west, chosen by hand: the second one arrives at the source.
/// episode.execute(&Plan::new(vec![Cell::new(3, 4), Cell::new(2, 4)]), &mut ())?;
/// assert!(episode.is_done() && episode.result().found);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct Episode {
    scenario: Scenario,
    start: Cell,
    source: Cell,
    posterior: Posterior,
    /// The belief over cells and parameter levels, with unknown source parameters;
    /// `posterior` is then its location marginal.
    joint: Option<JointPosterior>,
    visits: VisitCounts,
    robot: Cell,
    steps: usize,
    moves: usize,
    measurements: usize,
    elapsed: f64,
    unproven_plans: usize,
    status: Status,
    world: Box<dyn WorldRun>,
    noise: ChaCha8Rng,
    policy_rng: ChaCha8Rng,
    clock: Instant,
}

impl Episode {
    /// Places the robot and the source with the streams of `seeds` and takes the first
    /// measurement at the start.
    ///
    /// # Errors
    /// A scenario whose first measurement cannot be drawn (a positive first measurement where
    /// no hit is possible), or an estimator update that is refused.
    pub fn start(scenario: &Scenario, seeds: EpisodeSeeds) -> Result<Self> {
        Self::start_observed(scenario, seeds, &mut ())
    }

    /// [`Episode::start`] reporting to an [`Observer`].
    ///
    /// # Errors
    /// As [`Episode::start`].
    pub fn start_observed(
        scenario: &Scenario,
        seeds: EpisodeSeeds,
        observer: &mut dyn Observer,
    ) -> Result<Self> {
        if scenario.team.is_some() {
            return Err(Error::Episode(
                "a team's episode runs with run_episode (scenario.robots > 1): Episode steps one robot".into(),
            ));
        }
        if scenario.sources.is_some() {
            return Err(Error::Episode(
                "an episode with several sources runs with run_episode (scenario.sources > 1): Episode steps one source".into(),
            ));
        }
        let clock = Instant::now();
        let model = scenario.model.as_ref();
        let grid = model.grid();
        let mut world = seeds.world_rng();
        let mut noise = seeds.sensor_rng();

        // Placement and the first measurement. The start is a visit that did not find the
        // source: the prior excludes it, and no source is ever placed there.
        let (start, placed) = scenario.place(&mut world);
        let joint = match &scenario.source_terms {
            Some(st) => Some(JointPosterior::uniform_except(st, &[start])?),
            None => None,
        };
        let posterior = match &joint {
            Some(j) => j.marginal().clone(),
            None => Posterior::uniform_except(grid, &[start])?,
        };
        let dt = scenario.costs.measurement_time;
        let (source, first, truth) = match placed {
            Some(source) => {
                let mut truth = scenario.world.begin(source, seeds.world_run_rng());
                let z = match (scenario.initial_measurement, scenario.world.model()) {
                    (InitialMeasurement::Positive, Some(world_model)) => {
                        let rate = world_model.rate(source, start);
                        positive_sample(world_model, rate, &mut world)?
                    }
                    _ => truth.measure(start, 0.0, dt, &mut noise),
                };
                (source, z, truth)
            }
            None => {
                // Source from the belief after the first measurement (SPEC section 10).
                let z = match scenario.initial_measurement {
                    InitialMeasurement::Positive => positive_first_hit(scenario, &mut world)?,
                    InitialMeasurement::Sampled => {
                        // Drawn from the prior predictive: a source from the prior, then z.
                        let t = posterior.sample(&mut world);
                        model.sensor().sample(model.rate(t, start), &mut world)
                    }
                };
                let mut belief = posterior.clone();
                belief.update(model, start, z)?;
                let source = belief.sample(&mut world);
                (
                    source,
                    z,
                    scenario.world.begin(source, seeds.world_run_rng()),
                )
            }
        };
        observer.on_start(start, source, &posterior);
        let mut visits = VisitCounts::new(grid);
        visits.visit(start);
        let mut episode = Self {
            scenario: scenario.clone(),
            start,
            source,
            posterior,
            joint,
            visits,
            robot: start,
            steps: 0,
            moves: 0,
            measurements: 0,
            elapsed: 0.0,
            unproven_plans: 0,
            status: Status::Running,
            world: truth,
            noise,
            policy_rng: seeds.policy_rng(),
            clock,
        };
        episode.measure(first, observer)?;
        Ok(episode)
    }

    /// The scenario.
    #[must_use]
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// What the robot knows now: what a policy is given to decide.
    #[must_use]
    pub fn state(&self) -> SearchState<'_> {
        search_state(
            &self.scenario,
            &self.posterior,
            self.joint.as_ref(),
            &self.visits,
            self.robot,
            self.elapsed,
            (self.steps, self.measurements),
        )
    }

    /// The posterior `pi_k`, updated with the latest measurement.
    #[must_use]
    pub fn posterior(&self) -> &Posterior {
        &self.posterior
    }

    /// The belief over cells and levels of the unknown source parameters (SPEC section 13);
    /// `None` when they are known.
    #[must_use]
    pub fn source_terms(&self) -> Option<&JointPosterior> {
        self.joint.as_ref()
    }

    /// The robot's cell.
    #[must_use]
    pub fn robot(&self) -> Cell {
        self.robot
    }

    /// The robot's start.
    #[must_use]
    pub fn start_cell(&self) -> Cell {
        self.start
    }

    /// The true source (the simulator's secret: a policy never sees it).
    #[must_use]
    pub fn source(&self) -> Cell {
        self.source
    }

    /// What the world looks like at `time` (at or after the last measurement), for plots:
    /// the puffs of a puff world, the frame of a replayed movie; `None` for a model world.
    /// The world's run is copied, so the episode itself does not move on.
    #[must_use]
    pub fn world_picture(&self, time: f64) -> Option<Picture> {
        self.world.clone_run().picture(time)
    }

    /// Visits of every cell so far, the start included.
    #[must_use]
    pub fn visits(&self) -> &VisitCounts {
        &self.visits
    }

    /// Simulated seconds so far.
    #[must_use]
    pub fn elapsed(&self) -> f64 {
        self.elapsed
    }

    /// How the episode stands.
    #[must_use]
    pub fn status(&self) -> Status {
        self.status
    }

    /// Whether the episode has ended (source found, or out of time).
    #[must_use]
    pub fn is_done(&self) -> bool {
        self.status != Status::Running
    }

    /// The episode's policy stream, for a policy driven from outside [`Episode::step`] that
    /// should draw the same numbers as it would inside.
    pub fn policy_rng(&mut self) -> &mut dyn Rng {
        &mut self.policy_rng
    }

    /// The metrics so far; final once [`Episode::is_done`].
    #[must_use]
    pub fn result(&self) -> EpisodeResult {
        let costs = self.scenario.costs;
        EpisodeResult {
            trajectory_length: self.steps,
            moves: self.moves,
            measurements: self.measurements,
            search_time: self.steps as f64 * costs.move_time
                + self.measurements as f64 * costs.measurement_time,
            found: self.status == Status::Found,
            final_entropy: self.posterior.entropy(),
            wall_us: u64::try_from(self.clock.elapsed().as_micros()).unwrap_or(u64::MAX),
            start: self.start,
            source: self.source,
            unproven_plans: self.unproven_plans,
            ..self.source_term_results()
        }
    }

    /// The estimated and true source parameters of [`EpisodeResult`] (all `None` when they
    /// are known).
    fn source_term_results(&self) -> EpisodeResult {
        source_term_results(
            &self.scenario,
            self.joint.as_ref(),
            self.world.as_ref(),
            (self.start, self.source),
            self.status,
        )
    }

    /// Asks `policy` for a plan (with the episode's policy stream) and executes it. A policy
    /// that finds no step fitting the time left ([`seek_policy::Error::Infeasible`]) ends the
    /// episode out of time. Does nothing once the episode is done.
    ///
    /// # Errors
    /// The policy's other errors, an illegal plan, or a refused estimator update; the episode
    /// is then left as it was before the plan's first illegal step.
    pub fn step(&mut self, policy: &dyn Policy, observer: &mut dyn Observer) -> Result<()> {
        if self.is_done() {
            return Ok(());
        }
        let state = search_state(
            &self.scenario,
            &self.posterior,
            self.joint.as_ref(),
            &self.visits,
            self.robot,
            self.elapsed,
            (self.steps, self.measurements),
        );
        match policy.plan(&state, &mut self.policy_rng) {
            Ok(plan) => self.execute(&plan, observer),
            // No step fits in the time left: the episode has run out of time.
            Err(seek_policy::Error::Infeasible { .. }) => {
                self.status = Status::OutOfTime;
                Ok(())
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Executes `plan` (steps from the robot's cell, one move of the motion model each, on
    /// the grid), then takes the next measurement unless the episode ended on the way.
    ///
    /// # Errors
    /// [`Error::Episode`] once the episode is done, or a plan that is empty, leaves the grid
    /// or is not a sequence of moves (checked before any step is taken), or a refused
    /// estimator update.
    pub fn execute(&mut self, plan: &Plan, observer: &mut dyn Observer) -> Result<()> {
        if self.is_done() {
            return Err(Error::Episode(
                "the episode is over: no plan can be executed".into(),
            ));
        }
        let scenario = &self.scenario;
        plan.check(scenario.model.grid(), scenario.motion, self.robot)?;
        if plan.info.proven_optimal == Some(false) {
            self.unproven_plans += 1;
        }
        observer.on_plan(plan);
        let (move_time, max_time, max_steps) = (
            scenario.costs.move_time,
            scenario.max_time,
            scenario.max_steps,
        );
        let detection = scenario.detection;
        for &next in &plan.steps {
            self.steps += 1;
            self.elapsed += move_time;
            if next != self.robot {
                self.moves += 1;
            }
            self.robot = next;
            self.visits.visit(next);
            if self.elapsed > max_time {
                observer.on_step(self.elapsed, next, false);
                self.status = Status::OutOfTime;
                return Ok(());
            }
            let found =
                next == self.source && (detection >= 1.0 || self.noise.random::<f64>() < detection);
            observer.on_step(self.elapsed, next, found);
            if found {
                self.status = Status::Found;
                return Ok(());
            }
            let prior = self.posterior.prob(next);
            if !observe_absence(
                &self.scenario,
                &mut self.posterior,
                self.joint.as_mut(),
                next,
            )? {
                self.status = Status::Contradicted;
                return Ok(());
            }
            observer.on_absence(next, prior, &self.posterior);
            if self.elapsed >= max_time || self.steps >= max_steps {
                self.status = Status::OutOfTime;
                return Ok(());
            }
        }
        let z = self.world.measure(
            self.robot,
            self.elapsed,
            self.scenario.costs.measurement_time,
            &mut self.noise,
        );
        self.measure(z, observer)
    }

    /// Takes the measurement `z` at the robot's cell: `dt` seconds, eq. (9); ends the episode
    /// when that reaches `max_time`.
    fn measure(&mut self, z: u32, observer: &mut dyn Observer) -> Result<()> {
        self.measurements += 1;
        self.elapsed += self.scenario.costs.measurement_time;
        update_belief(
            &self.scenario,
            &mut self.posterior,
            self.joint.as_mut(),
            self.robot,
            z,
        )?;
        observer.on_measurement(self.elapsed, self.robot, z, &self.posterior);
        if let (Some(joint), Some(model)) = (&self.joint, &self.scenario.source_terms) {
            observer.on_source_terms(self.elapsed, model, joint);
        }
        if self.elapsed >= self.scenario.max_time {
            self.status = Status::OutOfTime;
        }
        Ok(())
    }
}

/// Eq. (9) for the measurement `z` at `cell`, tempered by the scenario's exponent: on the
/// joint belief over cells and levels (then `posterior` is its new location marginal) when
/// the source parameters are unknown, on `posterior` otherwise.
pub(crate) fn update_belief(
    scenario: &Scenario,
    posterior: &mut Posterior,
    joint: Option<&mut JointPosterior>,
    cell: Cell,
    z: u32,
) -> Result<()> {
    match (joint, &scenario.source_terms) {
        (Some(joint), Some(model)) => {
            joint.update_tempered(model, cell, z, scenario.temper)?;
            posterior.clone_from(joint.marginal());
        }
        _ => {
            posterior.update_tempered(scenario.model.as_ref(), cell, z, scenario.temper)?;
        }
    }
    Ok(())
}

/// The search-theory update after a visit of `cell` that did not find the source (with the
/// scenario's `detection`), on the joint belief and its marginal or on `posterior`.
/// `Ok(false)`: the belief was certain of `cell`, so the update is a contradiction, which
/// in a world apart from the model ends the episode (not found); in the model's own world
/// it is an error.
pub(crate) fn observe_absence(
    scenario: &Scenario,
    posterior: &mut Posterior,
    joint: Option<&mut JointPosterior>,
    cell: Cell,
) -> Result<bool> {
    let detection = scenario.detection;
    let absence = match (joint, &scenario.source_terms) {
        (Some(joint), Some(_)) => joint
            .observe_absence(cell, detection)
            .map(|()| posterior.clone_from(joint.marginal())),
        _ => posterior.observe_absence(cell, detection),
    };
    match absence {
        Ok(()) => Ok(true),
        Err(seek_bayes::Error::Contradiction { .. }) if !scenario.world.is_model_itself() => {
            Ok(false)
        }
        Err(e) => Err(e.into()),
    }
}

/// The parts of an [`EpisodeResult`] an episode's belief over unknown source parameters and
/// its world give (all `None` when they are known), the counts zero.
pub(crate) fn source_term_results(
    scenario: &Scenario,
    joint: Option<&JointPosterior>,
    world: &dyn WorldRun,
    (start, source): (Cell, Cell),
    status: Status,
) -> EpisodeResult {
    let (mut release_rate_mean, mut wind_angle_mean) = (None, None);
    let (mut release_rate_true, mut wind_angle_true) = (None, None);
    if let (Some(joint), Some(model)) = (joint, &scenario.source_terms) {
        let truth: SourceValues = world.source_values();
        if model.release_rate().is_unknown() {
            release_rate_mean = Some(joint.release_rate_mean(model));
            release_rate_true = truth.release_rate;
        }
        if model.wind_angle().is_unknown() {
            wind_angle_mean = Some(joint.wind_angle_mean(model));
            wind_angle_true = truth.wind_angle;
        }
    }
    EpisodeResult {
        trajectory_length: 0,
        moves: 0,
        measurements: 0,
        search_time: 0.0,
        found: false,
        final_entropy: 0.0,
        wall_us: 0,
        start,
        source,
        unproven_plans: 0,
        contradicted: status == Status::Contradicted,
        release_rate_mean,
        wind_angle_mean,
        release_rate_true,
        wind_angle_true,
        robots: None,
        rounds: None,
        sources: None,
        sources_found: None,
    }
}

/// What the robot knows, from the parts of an [`Episode`] (a function of fields rather than a
/// method, so the policy stream can be borrowed beside it).
pub(crate) fn search_state<'a>(
    scenario: &'a Scenario,
    posterior: &'a Posterior,
    joint: Option<&'a JointPosterior>,
    visits: &'a VisitCounts,
    robot: Cell,
    elapsed: f64,
    (steps, measurements): (usize, usize),
) -> SearchState<'a> {
    // With unknown source parameters, policies plan on the location marginal with the model
    // of the planning level (SPEC section 13).
    let source_terms = match (joint, &scenario.source_terms) {
        (Some(belief), Some(model)) => Some(SourceTerms {
            model: model.as_ref(),
            belief,
        }),
        _ => None,
    };
    let model = match source_terms {
        Some(st) => st.model.level(st.belief.planning_level(st.model)),
        None => scenario.model.as_ref(),
    };
    SearchState {
        model,
        motion: scenario.motion,
        posterior,
        robot,
        visits,
        detection: scenario.detection,
        costs: scenario.costs,
        budget_left: Some(scenario.max_time - elapsed),
        steps_taken: steps,
        measurements_taken: measurements,
        source_terms,
    }
}
