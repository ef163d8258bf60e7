//! A team's episode (SPEC section 14): several robots after one source, sharing one belief
//! in rounds, or each with its own.
//!
//! **Shared.** Every round, every robot measures at once over the same `dt` window
//! ([`WorldRun::measure_all`]); the belief takes the measurements one after another in robot
//! order (eq. (9) `N` times; the product of the likelihoods normalised, the same posterior
//! to rounding, `tests/team.rs`). The policy then plans for the team
//! ([`Policy::plan_team`]), one plan per robot of one length, and the robots execute them in
//! step: at each step every robot moves, in robot order each arrival may find the source
//! (with probability `detection`) and otherwise applies the search-theory absence update.
//! The team's clock advances `move_time` a step and `dt` a round, as one robot's does.
//!
//! **Independent.** Each robot searches alone (its own belief, measurements and visits) for
//! the same source in the same world realisation (the world's stream is the episode's, so
//! the same puffs); robot 0 draws the streams of a one-robot episode, robot `r` streams of
//! its own. The first to find the source ends the team's search: `search_time` is that
//! robot's clock, and the totals count what every robot did up to then.
//!
//! Metrics (SPEC section 14): `search_time` the team's clock, `trajectory_length`, `moves`
//! and `measurements` totals over the robots, `rounds` the measurement rounds (independent:
//! the most measurements any one robot took by the end), `robots` the team's size.

use std::time::Instant;

use rand::RngExt;
use rand_chacha::ChaCha8Rng;

use seek_bayes::{JointPosterior, Posterior};
use seek_core::{Cell, VisitCounts};
use seek_policy::{Plan, Policy, SearchState, cut_to_shortest};

use crate::episode::{
    Episode, EpisodeResult, Status, observe_absence, search_state, source_term_results,
    update_belief,
};
use crate::initial::positive_sample;
use crate::observer::Observer;
use crate::scenario::{InitialMeasurement, Scenario, Team, TeamMode};
use crate::seeds::{EpisodeSeeds, stream_seed};
use crate::world::WorldRun;
use crate::{Error, Result};

/// Runs a team's episode.
pub(crate) fn run_team(
    scenario: &Scenario,
    team: &Team,
    policy: &dyn Policy,
    seeds: EpisodeSeeds,
    observer: &mut dyn Observer,
) -> Result<EpisodeResult> {
    match team.mode {
        TeamMode::Shared => {
            let mut episode = SharedTeam::start(scenario, team, seeds, observer)?;
            while episode.status == Status::Running {
                episode.round(policy, observer)?;
            }
            Ok(episode.result())
        }
        TeamMode::Independent => run_independent(scenario, team, policy, seeds, observer),
    }
}

/// A shared team in progress.
struct SharedTeam {
    scenario: Scenario,
    starts: Vec<Cell>,
    source: Cell,
    robots: Vec<Cell>,
    posterior: Posterior,
    joint: Option<JointPosterior>,
    visits: VisitCounts,
    /// Steps of the team's clock (each robot takes one per clock step).
    clock_steps: usize,
    steps: usize,
    moves: usize,
    measurements: usize,
    rounds: usize,
    elapsed: f64,
    unproven_plans: usize,
    status: Status,
    world: Box<dyn WorldRun>,
    noise: ChaCha8Rng,
    policy_rng: ChaCha8Rng,
    clock: Instant,
}

impl SharedTeam {
    fn start(
        scenario: &Scenario,
        team: &Team,
        seeds: EpisodeSeeds,
        observer: &mut dyn Observer,
    ) -> Result<Self> {
        let clock = Instant::now();
        let grid = scenario.model.grid();
        let mut world = seeds.world_rng();
        let (starts, source) = scenario.place_team(team, &mut world)?;
        let joint = match &scenario.source_terms {
            Some(st) => Some(JointPosterior::uniform_except(st, &starts)?),
            None => None,
        };
        let posterior = match &joint {
            Some(j) => j.marginal().clone(),
            None => Posterior::uniform_except(grid, &starts)?,
        };
        let mut truth = scenario.world.begin(source, seeds.world_run_rng());
        let mut noise = seeds.sensor_rng();
        let dt = scenario.costs.measurement_time;
        let mut first = truth.measure_all(&starts, 0.0, dt, &mut noise);
        if let (InitialMeasurement::Positive, Some(world_model)) =
            (scenario.initial_measurement, scenario.world.model())
        {
            // Robot 0's first measurement conditioned on a hit, as one robot's.
            first[0] =
                positive_sample(world_model, world_model.rate(source, starts[0]), &mut world)?;
        }
        observer.on_team_start(&starts, source, &posterior);
        let mut visits = VisitCounts::new(grid);
        for &s in &starts {
            visits.visit(s);
        }
        let mut team = Self {
            scenario: scenario.clone(),
            robots: starts.clone(),
            starts,
            source,
            posterior,
            joint,
            visits,
            clock_steps: 0,
            steps: 0,
            moves: 0,
            measurements: 0,
            rounds: 0,
            elapsed: 0.0,
            unproven_plans: 0,
            status: Status::Running,
            world: truth,
            noise,
            policy_rng: seeds.policy_rng(),
            clock,
        };
        team.measure(&first, observer)?;
        Ok(team)
    }

    /// Every robot's measurement of a round into the belief; ends the episode at `max_time`.
    fn measure(&mut self, zs: &[u32], observer: &mut dyn Observer) -> Result<()> {
        self.rounds += 1;
        self.measurements += zs.len();
        self.elapsed += self.scenario.costs.measurement_time;
        for (r, (&cell, &z)) in self.robots.iter().zip(zs).enumerate() {
            update_belief(
                &self.scenario,
                &mut self.posterior,
                self.joint.as_mut(),
                cell,
                z,
            )?;
            observer.on_robot_measurement(self.elapsed, r, cell, z, &self.posterior);
        }
        if let (Some(joint), Some(model)) = (&self.joint, &self.scenario.source_terms) {
            observer.on_source_terms(self.elapsed, model, joint);
        }
        if self.elapsed >= self.scenario.max_time {
            self.status = Status::OutOfTime;
        }
        Ok(())
    }

    /// One round: the team's plans, executed in step, then every robot's measurement.
    fn round(&mut self, policy: &dyn Policy, observer: &mut dyn Observer) -> Result<()> {
        let lead = search_state(
            &self.scenario,
            &self.posterior,
            self.joint.as_ref(),
            &self.visits,
            self.robots[0],
            self.elapsed,
            (self.steps, self.measurements),
        );
        let states: Vec<SearchState<'_>> = self
            .robots
            .iter()
            .map(|&robot| SearchState { robot, ..lead })
            .collect();
        let mut plans = match policy.plan_team(&states, &mut self.policy_rng) {
            Ok(plans) => plans,
            Err(seek_policy::Error::Infeasible { .. }) => {
                self.status = Status::OutOfTime;
                return Ok(());
            }
            Err(e) => return Err(e.into()),
        };
        if plans.len() != self.robots.len() {
            return Err(Error::Episode(format!(
                "the policy planned for {} robots of a team of {}",
                plans.len(),
                self.robots.len()
            )));
        }
        let (grid, motion) = (self.scenario.model.grid(), self.scenario.motion);
        for (plan, &from) in plans.iter().zip(&self.robots) {
            plan.check(grid, motion, from)?;
        }
        cut_to_shortest(&mut plans);
        for (r, plan) in plans.iter().enumerate() {
            if plan.info.proven_optimal == Some(false) {
                self.unproven_plans += 1;
            }
            observer.on_robot_plan(r, plan);
        }
        if self.execute(&plans, observer)? {
            let dt = self.scenario.costs.measurement_time;
            let zs = self
                .world
                .measure_all(&self.robots, self.elapsed, dt, &mut self.noise);
            self.measure(&zs, observer)?;
        }
        Ok(())
    }

    /// The plans' steps in step; whether the team is still searching after them.
    fn execute(&mut self, plans: &[Plan], observer: &mut dyn Observer) -> Result<bool> {
        let s = &self.scenario;
        let (move_time, max_time, max_steps, detection) =
            (s.costs.move_time, s.max_time, s.max_steps, s.detection);
        let len = plans[0].steps.len();
        for i in 0..len {
            self.clock_steps += 1;
            self.elapsed += move_time;
            for (robot, plan) in self.robots.iter_mut().zip(plans) {
                let next = plan.steps[i];
                self.steps += 1;
                if next != *robot {
                    self.moves += 1;
                }
                *robot = next;
                self.visits.visit(next);
            }
            if self.elapsed > max_time {
                for (r, &cell) in self.robots.iter().enumerate() {
                    observer.on_robot_step(self.elapsed, r, cell, false);
                }
                self.status = Status::OutOfTime;
                return Ok(false);
            }
            for r in 0..self.robots.len() {
                let next = self.robots[r];
                let found = next == self.source
                    && (detection >= 1.0 || self.noise.random::<f64>() < detection);
                observer.on_robot_step(self.elapsed, r, next, found);
                if found {
                    self.status = Status::Found;
                    return Ok(false);
                }
                let prior = self.posterior.prob(next);
                if !observe_absence(
                    &self.scenario,
                    &mut self.posterior,
                    self.joint.as_mut(),
                    next,
                )? {
                    self.status = Status::Contradicted;
                    return Ok(false);
                }
                observer.on_absence(next, prior, &self.posterior);
            }
            if self.elapsed >= max_time || self.clock_steps >= max_steps {
                self.status = Status::OutOfTime;
                return Ok(false);
            }
        }
        Ok(true)
    }

    fn result(&self) -> EpisodeResult {
        EpisodeResult {
            trajectory_length: self.steps,
            moves: self.moves,
            measurements: self.measurements,
            search_time: self.clock_steps as f64 * self.scenario.costs.move_time
                + self.rounds as f64 * self.scenario.costs.measurement_time,
            found: self.status == Status::Found,
            final_entropy: self.posterior.entropy(),
            wall_us: u64::try_from(self.clock.elapsed().as_micros()).unwrap_or(u64::MAX),
            unproven_plans: self.unproven_plans,
            robots: Some(self.robots.len()),
            rounds: Some(self.rounds),
            sources: None,
            sources_found: None,
            ..source_term_results(
                &self.scenario,
                self.joint.as_ref(),
                self.world.as_ref(),
                (self.starts[0], self.source),
                self.status,
            )
        }
    }
}

/// The seeds of robot `robot` of an independent team: robot 0's are the episode's, so that
/// it searches exactly as one robot would; the world seed is everyone's.
fn robot_seeds(seeds: EpisodeSeeds, robot: usize) -> EpisodeSeeds {
    if robot == 0 {
        seeds
    } else {
        EpisodeSeeds {
            world: seeds.world,
            run: stream_seed(seeds.run, &["robot"], robot as u64),
        }
    }
}

/// What one robot of an independent team did, by simulated time.
#[derive(Debug, Default)]
struct Tally {
    /// Times at the end of each step, and whether it changed cell.
    steps: Vec<(f64, bool)>,
    /// Times at the end of each measurement.
    measurements: Vec<f64>,
    last: Option<Cell>,
}

/// Reports one robot's events to the team's observer, with its index, and keeps its tally.
struct RobotObserver<'o> {
    inner: &'o mut dyn Observer,
    robot: usize,
    tally: Tally,
}

impl Observer for RobotObserver<'_> {
    fn on_start(&mut self, start: Cell, _source: Cell, _posterior: &Posterior) {
        self.tally.last = Some(start);
    }

    fn on_measurement(&mut self, time: f64, cell: Cell, z: u32, posterior: &Posterior) {
        self.tally.measurements.push(time);
        self.inner
            .on_robot_measurement(time, self.robot, cell, z, posterior);
    }

    fn on_plan(&mut self, plan: &Plan) {
        self.inner.on_robot_plan(self.robot, plan);
    }

    fn on_step(&mut self, time: f64, cell: Cell, found: bool) {
        let moved = self.tally.last != Some(cell);
        self.tally.last = Some(cell);
        self.tally.steps.push((time, moved));
        self.inner.on_robot_step(time, self.robot, cell, found);
    }

    fn on_absence(&mut self, cell: Cell, prior: f64, posterior: &Posterior) {
        if self.robot == 0 {
            self.inner.on_absence(cell, prior, posterior);
        }
    }

    fn on_source_terms(
        &mut self,
        time: f64,
        model: &seek_bayes::SourceTermModel,
        belief: &JointPosterior,
    ) {
        if self.robot == 0 {
            self.inner.on_source_terms(time, model, belief);
        }
    }
}

/// An independent team: each robot's one-robot episode, each cut at the earliest time any
/// robot so far found the source.
fn run_independent(
    scenario: &Scenario,
    team: &Team,
    policy: &dyn Policy,
    seeds: EpisodeSeeds,
    observer: &mut dyn Observer,
) -> Result<EpisodeResult> {
    let clock = Instant::now();
    let (starts, source) = scenario.place_team(team, &mut seeds.world_rng())?;
    let grid = scenario.model.grid();
    observer.on_team_start(&starts, source, &Posterior::uniform_except(grid, &starts)?);
    let dt = scenario.costs.measurement_time;
    let mut best = f64::INFINITY;
    let mut finder = None;
    let mut robots = Vec::with_capacity(starts.len());
    for (r, &start) in starts.iter().enumerate() {
        let one = scenario.one_robot(start, source);
        let mut watch = RobotObserver {
            inner: &mut *observer,
            robot: r,
            tally: Tally::default(),
        };
        let mut episode = Episode::start_observed(&one, robot_seeds(seeds, r), &mut watch)?;
        while !episode.is_done() && episode.elapsed() < best {
            episode.step(policy, &mut watch)?;
        }
        if episode.status() == Status::Found && episode.elapsed() < best {
            best = episode.elapsed();
            finder = Some(r);
        }
        robots.push((episode, watch.tally));
    }
    // Every robot's work up to the team's end: steps ended by then, measurements begun.
    let end = best;
    let (mut steps, mut moves, mut measurements, mut rounds) = (0, 0, 0, 0);
    let mut unproven = 0;
    let mut last = 0.0f64;
    for (episode, tally) in &robots {
        let s = tally.steps.iter().filter(|(t, _)| *t <= end);
        steps += s.clone().count();
        moves += s.filter(|(_, moved)| *moved).count();
        let m = tally.measurements.iter().filter(|&&t| t - dt < end).count();
        measurements += m;
        rounds = rounds.max(m);
        unproven += episode.result().unproven_plans;
        last = last.max(episode.elapsed());
    }
    let lead = &robots[finder.unwrap_or(0)].0;
    let result = lead.result();
    Ok(EpisodeResult {
        trajectory_length: steps,
        moves,
        measurements,
        search_time: if finder.is_some() { best } else { last },
        found: finder.is_some(),
        wall_us: u64::try_from(clock.elapsed().as_micros()).unwrap_or(u64::MAX),
        start: starts[0],
        unproven_plans: unproven,
        robots: Some(starts.len()),
        rounds: Some(rounds),
        sources: None,
        sources_found: None,
        ..result
    })
}
