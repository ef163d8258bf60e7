//! An episode with several sources (SPEC section 15).
//!
//! The world's rate at a cell is the sum of every true source's, found or not (plumes
//! superpose), and each measurement is drawn from the world model's sensor at that rate. The
//! robot's belief is a [`SourceSetBelief`] over the sets of unfound sources; the policy
//! plans on its occupancy marginal divided by the number left
//! ([`SourceSetBelief::marginal`]), with the robot's own single-source model, so every policy
//! runs unchanged. Arriving at an unfound source finds it with probability `detection`; the
//! belief then knows it ([`SourceSetBelief::found_at`]), the rest of the plan is dropped and
//! the robot measures where it stands. The episode ends when every source is found (`found`)
//! or at `max_time`; `sources_found` counts them and `search_time` is the time of the last.
//!
//! Streams: placement from the world stream (the start as for one source, then the sources
//! one by one, uniform among the cells left), measurement noise and detection draws from the
//! sensor stream, the policy's own, and the particle filter's draws from a stream of their
//! own, so the same seed gives the same episode on any thread count.

use std::time::Instant;

use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;

use seek_bayes::{
    EXACT_SET_LIMIT, MAX_SOURCES, ObservationModel, Posterior, SetEstimator, SourceSetBelief,
};
use seek_core::{Cell, ParamError, VisitCounts};
use seek_policy::{Policy, SearchState};

use crate::episode::{EpisodeResult, Status};
use crate::initial::positive_sample;
use crate::observer::Observer;
use crate::scenario::{
    InitialMeasurement, Placement, Scenario, ScenarioBuilder, SourcePlacement, parameter,
};
use crate::seeds::EpisodeSeeds;
use crate::{Error, Result};

/// Several sources (SPEC section 15): how many, where, and how the belief over them is held.
#[derive(Debug, Clone, PartialEq)]
pub struct Sources {
    /// `scenario.sources`, `2..=MAX_SOURCES` (one source is the plain scenario).
    pub count: usize,
    /// `scenario.source` as a list of `count` distinct cells; `None` for `"uniform"`: drawn
    /// distinct, apart from the start and at least `min_start_distance` from it.
    pub cells: Option<Vec<Cell>>,
    /// `scenario.source_estimator` (and `scenario.particles`).
    pub estimator: SetEstimator,
}

/// Runs an episode with several sources.
pub(crate) fn run_sources(
    scenario: &Scenario,
    sources: &Sources,
    policy: &dyn Policy,
    seeds: EpisodeSeeds,
    observer: &mut dyn Observer,
) -> Result<EpisodeResult> {
    let mut episode = SourcesEpisode::start(scenario, sources, seeds, observer)?;
    while episode.status == Status::Running {
        episode.step(policy, observer)?;
    }
    Ok(episode.result())
}

struct SourcesEpisode<'a> {
    scenario: &'a Scenario,
    /// The world's model: the rates the measurements are drawn from.
    world: &'a ObservationModel,
    start: Cell,
    sources: Vec<Cell>,
    found: Vec<bool>,
    belief: SourceSetBelief,
    posterior: Posterior,
    visits: VisitCounts,
    robot: Cell,
    steps: usize,
    moves: usize,
    measurements: usize,
    elapsed: f64,
    unproven_plans: usize,
    status: Status,
    noise: ChaCha8Rng,
    policy_rng: ChaCha8Rng,
    estimator_rng: ChaCha8Rng,
    clock: Instant,
}

impl<'a> SourcesEpisode<'a> {
    fn start(
        scenario: &'a Scenario,
        sources: &Sources,
        seeds: EpisodeSeeds,
        observer: &mut dyn Observer,
    ) -> Result<Self> {
        let clock = Instant::now();
        let world = scenario.world.model().ok_or_else(|| {
            Error::Episode("several sources need a world of kind \"model\"".into())
        })?;
        let mut placement = seeds.world_rng();
        let (start, cells) = place(scenario, sources, &mut placement);
        let mut estimator_rng = seeds.estimator_rng();
        let belief = SourceSetBelief::new(
            scenario.model.grid(),
            sources.count,
            &[start],
            sources.estimator,
            &mut estimator_rng,
        )?;
        let posterior = belief.marginal()?;
        observer.on_sources_start(start, &cells, &posterior);
        let mut visits = VisitCounts::new(scenario.model.grid());
        visits.visit(start);
        let mut episode = Self {
            scenario,
            world,
            start,
            found: vec![false; cells.len()],
            sources: cells,
            belief,
            posterior,
            visits,
            robot: start,
            steps: 0,
            moves: 0,
            measurements: 0,
            elapsed: 0.0,
            unproven_plans: 0,
            status: Status::Running,
            noise: seeds.sensor_rng(),
            policy_rng: seeds.policy_rng(),
            estimator_rng,
            clock,
        };
        let z = match scenario.initial_measurement {
            InitialMeasurement::Positive => {
                positive_sample(world, episode.true_rate(start), &mut placement)?
            }
            InitialMeasurement::Sampled => episode.draw(start),
        };
        episode.measure(z, observer)?;
        Ok(episode)
    }

    /// The world's rate at `at`: every true source's, found or not.
    fn true_rate(&self, at: Cell) -> f64 {
        self.sources.iter().map(|&s| self.world.rate(s, at)).sum()
    }

    fn draw(&mut self, at: Cell) -> u32 {
        let rate = self.true_rate(at);
        self.world.sensor().sample(rate, &mut self.noise)
    }

    fn measure(&mut self, z: u32, observer: &mut dyn Observer) -> Result<()> {
        self.measurements += 1;
        self.elapsed += self.scenario.costs.measurement_time;
        self.belief.update(
            &self.scenario.model,
            self.robot,
            z,
            self.scenario.temper,
            &mut self.estimator_rng,
        )?;
        self.posterior = self.belief.marginal()?;
        observer.on_measurement(self.elapsed, self.robot, z, &self.posterior);
        if self.elapsed >= self.scenario.max_time {
            self.status = Status::OutOfTime;
        }
        Ok(())
    }

    fn step(&mut self, policy: &dyn Policy, observer: &mut dyn Observer) -> Result<()> {
        let scenario = self.scenario;
        let state = SearchState {
            model: scenario.model.as_ref(),
            motion: scenario.motion,
            posterior: &self.posterior,
            robot: self.robot,
            visits: &self.visits,
            detection: scenario.detection,
            costs: scenario.costs,
            budget_left: Some(scenario.max_time - self.elapsed),
            steps_taken: self.steps,
            measurements_taken: self.measurements,
            source_terms: None,
        };
        let plan = match policy.plan(&state, &mut self.policy_rng) {
            Ok(plan) => plan,
            Err(seek_policy::Error::Infeasible { .. }) => {
                self.status = Status::OutOfTime;
                return Ok(());
            }
            Err(e) => return Err(e.into()),
        };
        plan.check(scenario.model.grid(), scenario.motion, self.robot)?;
        if plan.info.proven_optimal == Some(false) {
            self.unproven_plans += 1;
        }
        observer.on_plan(&plan);
        for &next in &plan.steps {
            self.steps += 1;
            self.elapsed += scenario.costs.move_time;
            if next != self.robot {
                self.moves += 1;
            }
            self.robot = next;
            self.visits.visit(next);
            if self.elapsed > scenario.max_time {
                observer.on_step(self.elapsed, next, false);
                self.status = Status::OutOfTime;
                return Ok(());
            }
            let source = self
                .sources
                .iter()
                .zip(&self.found)
                .position(|(&s, &f)| s == next && !f);
            let detected = source.is_some()
                && (scenario.detection >= 1.0 || self.noise.random::<f64>() < scenario.detection);
            observer.on_step(self.elapsed, next, detected);
            if let (Some(i), true) = (source, detected) {
                self.found[i] = true;
                self.belief
                    .found_at(&scenario.model, next, &mut self.estimator_rng)?;
                self.posterior = self.belief.marginal()?;
                if self.found.iter().all(|&f| f) {
                    self.status = Status::Found;
                    return Ok(());
                }
                // The belief has changed: the rest of the plan is dropped.
                break;
            }
            let prior = self.posterior.prob(next);
            match self.belief.observe_absence(
                &scenario.model,
                next,
                scenario.detection,
                &mut self.estimator_rng,
            ) {
                Ok(()) => {}
                Err(seek_bayes::Error::Contradiction { .. })
                    if !scenario.world.is_model_itself() =>
                {
                    self.status = Status::Contradicted;
                    return Ok(());
                }
                Err(e) => return Err(e.into()),
            }
            self.posterior = self.belief.marginal()?;
            observer.on_absence(next, prior, &self.posterior);
            if self.elapsed >= scenario.max_time || self.steps >= scenario.max_steps {
                self.status = Status::OutOfTime;
                return Ok(());
            }
        }
        let z = self.draw(self.robot);
        self.measure(z, observer)
    }

    fn result(&self) -> EpisodeResult {
        let costs = self.scenario.costs;
        EpisodeResult {
            trajectory_length: self.steps,
            moves: self.moves,
            measurements: self.measurements,
            search_time: self.steps as f64 * costs.move_time
                + self.measurements as f64 * costs.measurement_time,
            found: self.status == Status::Found,
            // Every source found: nothing left uncertain.
            final_entropy: if self.belief.unfound() == 0 {
                0.0
            } else {
                self.posterior.entropy()
            },
            wall_us: u64::try_from(self.clock.elapsed().as_micros()).unwrap_or(u64::MAX),
            start: self.start,
            source: self.sources[0],
            unproven_plans: self.unproven_plans,
            release_rate_mean: None,
            wind_angle_mean: None,
            release_rate_true: None,
            wind_angle_true: None,
            contradicted: self.status == Status::Contradicted,
            robots: None,
            rounds: None,
            sources: Some(self.sources.clone()),
            sources_found: Some(self.found.iter().filter(|&&f| f).count()),
        }
    }
}

/// The start (as for one source) and the sources: the given cells, or drawn one by one,
/// uniform among the cells at least `min_start_distance` from the start and not taken.
fn place(scenario: &Scenario, sources: &Sources, rng: &mut dyn Rng) -> (Cell, Vec<Cell>) {
    let grid = scenario.model.grid();
    let far_enough = |c: Cell, from: Cell| c.euclidean(from) >= scenario.min_start_distance;
    match &sources.cells {
        Some(cells) => {
            let start = match scenario.start {
                Placement::Cell(c) => c,
                Placement::Center => grid.center(),
                Placement::Uniform => {
                    let allowed: Vec<Cell> = grid
                        .cells()
                        .filter(|&c| cells.iter().all(|&s| s != c && far_enough(s, c)))
                        .collect();
                    allowed[rng.random_range(0..allowed.len())]
                }
            };
            (start, cells.clone())
        }
        None => {
            let allowed_from = |start: Cell| -> Vec<Cell> {
                grid.cells()
                    .filter(|&c| c != start && far_enough(c, start))
                    .collect()
            };
            let (start, mut allowed) = match scenario.start {
                Placement::Cell(c) => (c, allowed_from(c)),
                Placement::Center => (grid.center(), allowed_from(grid.center())),
                // A start with room for every source: the centre has (validated), and the
                // draws are repeated until one does.
                Placement::Uniform => loop {
                    let start = grid.cell(rng.random_range(0..grid.len()));
                    let allowed = allowed_from(start);
                    if allowed.len() >= sources.count {
                        break (start, allowed);
                    }
                },
            };
            let mut cells = Vec::with_capacity(sources.count);
            for _ in 0..sources.count {
                let i = rng.random_range(0..allowed.len());
                cells.push(allowed.remove(i));
            }
            (start, cells)
        }
    }
}

/// The checks of several sources: their number, their cells (on the grid, distinct, apart
/// from the start), a belief that can hold them, and what they cannot run with yet.
pub(crate) fn check_sources(
    builder: &ScenarioBuilder,
    sources: &Sources,
    start: Option<Cell>,
    off_grid: &str,
) -> Result<()> {
    let grid = builder.model.grid();
    let k = sources.count;
    if !(2..=MAX_SOURCES).contains(&k) {
        return Err(parameter(
            "sources",
            k,
            format!("must be in 2..={MAX_SOURCES} (one source needs no Sources)"),
        ));
    }
    if let Some(cells) = &sources.cells {
        if cells.len() != k {
            return Err(parameter(
                "source",
                format!("a list of {}", cells.len()),
                format!("must be \"uniform\" or a list of scenario.sources = {k} cells"),
            ));
        }
        for (i, &c) in cells.iter().enumerate() {
            let cell = format!("[{}, {}]", c.x, c.y);
            if grid.check(c).is_err() {
                return Err(Error::Param(
                    ParamError::new("source", cell, off_grid).at_index(i),
                ));
            }
            if cells[..i].contains(&c) {
                return Err(Error::Param(
                    ParamError::new("source", cell, "must differ from every other source")
                        .at_index(i),
                ));
            }
            if start == Some(c) {
                return Err(Error::Param(
                    ParamError::new("source", cell, "must differ from scenario.start").at_index(i),
                ));
            }
        }
    }
    let far_enough =
        |c: Cell, from: Cell| c != from && c.euclidean(from) >= builder.min_start_distance;
    let room = match (&sources.cells, builder.start) {
        (Some(cells), Placement::Uniform) => grid
            .cells()
            .any(|c| cells.iter().all(|&s| far_enough(s, c))),
        (Some(_), _) => true,
        // The centre has the fewest cells far from it: if it has room, every start has.
        (None, _) => {
            let from = start.unwrap_or(grid.center());
            grid.cells().filter(|&c| far_enough(c, from)).count() >= k
        }
    };
    if !room {
        return Err(parameter(
            "min_start_distance",
            builder.min_start_distance,
            format!("leaves no start with scenario.sources = {k} sources far enough from it"),
        ));
    }
    let free = grid.len() - 1;
    match sources.estimator {
        SetEstimator::Exact => {
            let mut sets: u64 = 1;
            for j in 0..k as u64 {
                sets = sets.saturating_mul(free as u64 - j) / (j + 1);
            }
            if sets > EXACT_SET_LIMIT {
                return Err(parameter(
                    "source_estimator",
                    "\"exact\"",
                    format!(
                        "holds at most {EXACT_SET_LIMIT} sets, and {k} sources on a {} x {} grid make {sets}: use \"particles\"",
                        grid.width(),
                        grid.height()
                    ),
                ));
            }
        }
        SetEstimator::Particles(n) => {
            if !(seek_bayes::MIN_PARTICLES..=seek_bayes::MAX_PARTICLES).contains(&n) {
                return Err(parameter(
                    "particles",
                    n,
                    format!(
                        "must be in {}..={}",
                        seek_bayes::MIN_PARTICLES,
                        seek_bayes::MAX_PARTICLES
                    ),
                ));
            }
        }
    }
    if k >= free {
        return Err(parameter(
            "sources",
            k,
            format!("must be below the {free} cells a source can be in"),
        ));
    }
    let refuse = |key: &'static str, value: &str, why: &str| Err(parameter(key, value, why));
    if builder.team.is_some() {
        return refuse(
            "robots",
            "a team",
            "searches one source: several sources run with one robot",
        );
    }
    if builder.source_terms.is_some() {
        return refuse(
            "field",
            "a prior on a field key",
            "is estimated for one source: several sources need known source terms",
        );
    }
    if builder.world.as_ref().is_some_and(|w| w.model().is_none()) {
        return refuse(
            "world",
            "a puff or replay world",
            "carries one source: several sources need a world of kind \"model\"",
        );
    }
    if builder.source == SourcePlacement::Posterior {
        return refuse(
            "source",
            "\"posterior\"",
            "draws one source from the belief: give a list of cells or \"uniform\"",
        );
    }
    Ok(())
}
