//! One line of `episodes.jsonl`: which episode, and its metrics (SPEC sections 7 and 9).

use serde::{Deserialize, Serialize};

use seek_core::Cell;
use seek_sim::{EpisodeResult, EpisodeSeeds};

/// The record of one episode. The first four fields say which episode it is, the next seven
/// are SPEC section 7's metrics (fixed names), the rest are extras.
///
/// Every field is a function of the configuration and the seed except `wall_us`, the real
/// time the episode took, which measures the machine: compare records with
/// [`EpisodeRecord::same_episode`], which leaves it out.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// The scenario's label.
    pub scenario: String,
    /// The policy's name.
    pub policy: String,
    /// Episode index, `0..episodes`.
    pub episode: u64,
    /// The experiment's master seed.
    pub seed: u64,
    /// Steps taken, stays included.
    pub trajectory_length: usize,
    /// Steps that changed cell.
    pub moves: usize,
    /// Measurements, the first at the start included.
    pub measurements: usize,
    /// `trajectory_length * move_time + measurements * dt`, simulated seconds.
    pub search_time: f64,
    /// Whether the source was found within `max_time` and the step cap.
    pub found: bool,
    /// Entropy of the final posterior, nats.
    pub final_entropy: f64,
    /// Real time the episode took, microseconds (differs between runs and machines).
    pub wall_us: u64,
    /// The robot's start.
    pub start: Cell,
    /// The true source.
    pub source: Cell,
    /// The seed of the placement stream (shared by the policies of a scenario).
    pub world_seed: u64,
    /// The seed of the measurement and policy streams.
    pub run_seed: u64,
    /// Plans returned without proof of optimality (a solver's node limit cut the search);
    /// 0 for policies that do not search. Absent in records of older runs, read as 0.
    #[serde(default)]
    pub unproven_plans: usize,
    /// With a prior on the release rate (SPEC section 13): its posterior mean at the end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release_rate_mean: Option<f64>,
    /// With a prior on the wind angle: its posterior mean at the end (radians).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind_angle_mean: Option<f64>,
    /// With a prior on the release rate: the world's (absent for a world without one, such
    /// as a puff plume).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release_rate_true: Option<f64>,
    /// With a prior on the wind angle: the world's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind_angle_true: Option<f64>,
    /// The episode ended because the belief was contradicted (a searched cell it was certain
    /// of held nothing; only in a world apart from the model); absent when not.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub contradicted: bool,
    /// A team's robots (SPEC section 14); absent for one robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robots: Option<usize>,
    /// A team's measurement rounds; absent for one robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rounds: Option<usize>,
    /// Every true source with several (SPEC section 15), `source` the first; absent for one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sources: Option<Vec<Cell>>,
    /// How many of several sources were found; absent for one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sources_found: Option<usize>,
}

impl EpisodeRecord {
    /// The record of an episode.
    #[must_use]
    pub fn new(
        scenario: &str,
        policy: &str,
        episode: u64,
        seed: u64,
        seeds: EpisodeSeeds,
        r: &EpisodeResult,
    ) -> Self {
        Self {
            scenario: scenario.to_owned(),
            policy: policy.to_owned(),
            episode,
            seed,
            trajectory_length: r.trajectory_length,
            moves: r.moves,
            measurements: r.measurements,
            search_time: r.search_time,
            found: r.found,
            final_entropy: r.final_entropy,
            wall_us: r.wall_us,
            start: r.start,
            source: r.source,
            world_seed: seeds.world,
            run_seed: seeds.run,
            unproven_plans: r.unproven_plans,
            release_rate_mean: r.release_rate_mean,
            wind_angle_mean: r.wind_angle_mean,
            release_rate_true: r.release_rate_true,
            wind_angle_true: r.wind_angle_true,
            contradicted: r.contradicted,
            robots: r.robots,
            rounds: r.rounds,
            sources: r.sources.clone(),
            sources_found: r.sources_found,
        }
    }

    /// Whether two records describe the same simulated episode: equal in every field but
    /// `wall_us`.
    #[must_use]
    pub fn same_episode(&self, other: &Self) -> bool {
        Self {
            wall_us: 0,
            ..self.clone()
        } == Self {
            wall_us: 0,
            ..other.clone()
        }
    }

    /// The record as one JSON line, without the newline.
    #[must_use]
    pub fn to_line(&self) -> String {
        serde_json::to_string(self).expect("a record is plain data")
    }
}
