//! One episode: measure, update, plan, move, until found or out of time.

use std::time::Instant;

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use seek_bayes::Posterior;
use seek_core::{Cell, VisitCounts};
use seek_policy::{Plan, Policy, SearchState};

use crate::Result;
use crate::initial::positive_first_hit_distribution;
use crate::scenario::{InitialMeasurement, Scenario};
use crate::seeds::EpisodeSeeds;

/// The metrics of one episode (SPEC section 7; the names are fixed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Steps taken, stays included (each `move_time` seconds).
    pub trajectory_length: usize,
    /// Steps that changed cell.
    pub moves: usize,
    /// Measurements taken, the first one at the start included.
    pub measurements: usize,
    /// `trajectory_length * move_time + measurements * dt`, simulated seconds.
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
}

/// Watches an episode as it unfolds (traces, plots, progress); every hook is optional.
pub trait Observer {
    /// The episode is placed; `posterior` is the prior.
    fn on_start(&mut self, _start: Cell, _source: Cell, _posterior: &Posterior) {}
    /// A measurement `z` was taken at `cell` and the posterior updated with it.
    fn on_measurement(&mut self, _time: f64, _cell: Cell, _z: u32, _posterior: &Posterior) {}
    /// The policy returned a plan.
    fn on_plan(&mut self, _plan: &Plan) {}
    /// The robot stepped into `cell`.
    fn on_step(&mut self, _time: f64, _cell: Cell, _found: bool) {}
    /// A visit to `cell` did not find the source, and the search-theory update took its
    /// probability from `prior` to `posterior.prob(cell)`.
    fn on_absence(&mut self, _cell: Cell, _prior: f64, _posterior: &Posterior) {}
}

/// The observer that watches nothing.
impl Observer for () {}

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

/// Draws the first measurement conditioned on `z >= 1` from `p(z | rate)`.
fn positive_sample(scenario: &Scenario, rate: f64, rng: &mut dyn Rng) -> u32 {
    let sensor = scenario.model.sensor();
    let n = scenario.model.outcome_count().max(2);
    let weights: Vec<f64> = (1..n).map(|z| sensor.likelihood(z, rate)).collect();
    categorical(&weights, rng).map_or(1, |i| i as u32 + 1)
}

/// Index drawn with probability proportional to `weights` (inverse CDF); `None` if all zero.
fn categorical(weights: &[f64], rng: &mut dyn Rng) -> Option<usize> {
    let total: f64 = weights.iter().sum();
    if !(total > 0.0) {
        return None;
    }
    let u = rng.random::<f64>() * total;
    let mut acc = 0.0;
    for (i, &w) in weights.iter().enumerate() {
        acc += w;
        if acc > u {
            return Some(i);
        }
    }
    weights.iter().rposition(|&w| w > 0.0)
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
    let clock = Instant::now();
    let model = scenario.model.as_ref();
    let grid = model.grid();
    let sensor = model.sensor();
    let mut world = seeds.world_rng();
    let mut noise = seeds.sensor_rng();
    let mut policy_rng = seeds.policy_rng();

    // Placement and the first measurement. The start is a visit that did not find the
    // source: the prior excludes it, and no source is ever placed there.
    let (start, placed) = scenario.place(&mut world);
    let mut posterior = Posterior::uniform_except(grid, &[start])?;
    let (source, first) = match placed {
        Some(source) => {
            let rate = model.rate(source, start);
            let z = match scenario.initial_measurement {
                InitialMeasurement::Sampled => sensor.sample(rate, &mut noise),
                InitialMeasurement::Positive => positive_sample(scenario, rate, &mut world),
            };
            (source, z)
        }
        None => {
            // Source from the belief after the first measurement (SPEC section 10).
            let z = match scenario.initial_measurement {
                InitialMeasurement::Positive => positive_first_hit_distribution(model)
                    .and_then(|p| categorical(&p, &mut world))
                    .map_or(1, |h| h as u32),
                InitialMeasurement::Sampled => {
                    // Drawn from the prior predictive: a source from the prior, then z.
                    let t = posterior.sample(&mut world);
                    sensor.sample(model.rate(t, start), &mut world)
                }
            };
            let mut belief = posterior.clone();
            belief.update(model, start, z)?;
            (belief.sample(&mut world), z)
        }
    };
    observer.on_start(start, source, &posterior);

    let motion = scenario.motion;
    let mut visits = VisitCounts::new(grid);
    visits.visit(start);
    let (mut robot, mut steps, mut moves, mut measurements) = (start, 0usize, 0usize, 0usize);
    let mut elapsed = 0.0_f64;
    let mut z = first;
    let mut unproven_plans = 0;
    let found = 'episode: loop {
        measurements += 1;
        elapsed += scenario.costs.measurement_time;
        posterior.update(model, robot, z)?;
        observer.on_measurement(elapsed, robot, z, &posterior);
        if elapsed >= scenario.max_time {
            break false;
        }
        let state = SearchState {
            model,
            motion,
            posterior: &posterior,
            robot,
            visits: &visits,
            detection: scenario.detection,
            costs: scenario.costs,
            budget_left: Some(scenario.max_time - elapsed),
            steps_taken: steps,
            measurements_taken: measurements,
        };
        let plan = match policy.plan(&state, &mut policy_rng) {
            Ok(plan) => plan,
            // No step fits in the time left: the episode has run out of time.
            Err(seek_policy::Error::Infeasible { .. }) => break false,
            Err(e) => return Err(e.into()),
        };
        plan.check(motion, robot)?;
        if plan.info.proven_optimal == Some(false) {
            unproven_plans += 1;
        }
        observer.on_plan(&plan);
        for &next in &plan.steps {
            steps += 1;
            elapsed += scenario.costs.move_time;
            if next != robot {
                moves += 1;
            }
            robot = next;
            visits.visit(robot);
            if elapsed > scenario.max_time {
                observer.on_step(elapsed, robot, false);
                break 'episode false;
            }
            let found = robot == source
                && (scenario.detection >= 1.0 || noise.random::<f64>() < scenario.detection);
            observer.on_step(elapsed, robot, found);
            if found {
                break 'episode true;
            }
            let prior = posterior.prob(robot);
            posterior.observe_absence(robot, scenario.detection)?;
            observer.on_absence(robot, prior, &posterior);
            if elapsed >= scenario.max_time || steps >= scenario.max_steps {
                break 'episode false;
            }
        }
        z = sensor.sample(model.rate(source, robot), &mut noise);
    };
    Ok(EpisodeResult {
        trajectory_length: steps,
        moves,
        measurements,
        search_time: steps as f64 * scenario.costs.move_time
            + measurements as f64 * scenario.costs.measurement_time,
        found,
        final_entropy: posterior.entropy(),
        wall_us: u64::try_from(clock.elapsed().as_micros()).unwrap_or(u64::MAX),
        start,
        source,
        unproven_plans,
    })
}
