//! The world apart from the robot's model (SPEC section 12): what produces the measurements.
//!
//! A [`Scenario`](crate::Scenario) holds the robot's [`ObservationModel`] (what the
//! estimator and the policies reason with) and a [`World`] (the truth the simulator draws
//! measurements from). Without one the world is the model itself ([`ModelWorld`] of the same
//! model), which draws exactly the numbers the simulator drew before worlds existed.
//!
//! A world is a recipe; [`World::begin`] makes the [`WorldRun`] of one episode, given where
//! the source is and the episode's own world stream (the same for every policy of a
//! scenario, so every policy meets the same puffs: common random numbers). A run keeps its
//! own clock: the episode asks for a measurement over the window `(from, from + dt]` of
//! simulated seconds, and the run first catches up to `from` (the moves in between), then
//! measures. The world's evolution therefore depends on time only, never on where the
//! robot goes or when it measures.
//!
//! | world | measurement of `dt` s at cell `x` |
//! |---|---|
//! | [`ModelWorld`] | a draw of a sensor at a field's rate (the model, or the model with keys changed) |
//! | [`PuffWorld`] | distinct puffs whose disc covered `x`'s centre at some substep of the window |
//! | [`ReplayWorld`] | frames of a recorded movie in the window whose value at `x` exceeds a threshold |
//! | [`PriorWorld`] | a draw of a sensor at the rate of a field whose release rate and wind angle each episode drew from the robot's priors (SPEC section 13) |

mod prior;
mod puff;
mod replay;

use std::fmt::Debug;
use std::sync::Arc;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use seek_bayes::ObservationModel;
use seek_core::{Cell, Grid};

pub use prior::{FieldAt, ParameterPrior, PriorWorld};
pub use puff::{Puff, PuffParams, PuffRun, PuffWorld};
pub use replay::{Movie, ReplayWorld};

/// The truth of a scenario: makes the [`WorldRun`] of each episode.
pub trait World: Send + Sync + Debug {
    /// The world of one episode whose source is at `source`, with the episode's world stream
    /// `rng` for the world's own randomness (the same for every policy of the scenario).
    fn begin(&self, source: Cell, rng: ChaCha8Rng) -> Box<dyn WorldRun>;

    /// The observation model this world draws from, if it is one ([`ModelWorld`]): a
    /// first measurement conditioned on a hit (`initial_measurement = "positive"`) needs it.
    fn model(&self) -> Option<&ObservationModel> {
        None
    }

    /// The grid a world is made for, if it has one (a recorded movie): the scenario refuses a
    /// model on another grid.
    fn grid(&self) -> Option<Grid> {
        None
    }

    /// Whether the world needs the source to be placed by the scenario (a cell or uniform)
    /// rather than drawn from the robot's belief; every world but the model itself does.
    fn is_model_itself(&self) -> bool {
        false
    }
}

/// The world of one episode in progress.
pub trait WorldRun: Send + Sync + Debug {
    /// The measurement at `cell` over the window `(from, from + dt]` (simulated seconds since
    /// the episode started); `noise` is the episode's sensor stream, for worlds that draw
    /// measurement noise. Windows come in increasing order.
    fn measure(&mut self, cell: Cell, from: f64, dt: f64, noise: &mut dyn Rng) -> u32;

    /// The measurements at several cells over the same window (a team's round, SPEC
    /// section 14), in the order of `cells`, noise drawn in that order. The default measures
    /// cell by cell, right for a world without a clock of its own; a world that moves on as
    /// it measures (puffs) overrides it.
    fn measure_all(&mut self, cells: &[Cell], from: f64, dt: f64, noise: &mut dyn Rng) -> Vec<u32> {
        cells
            .iter()
            .map(|&c| self.measure(c, from, dt, noise))
            .collect()
    }

    /// A copy of the run in its present state.
    fn clone_run(&self) -> Box<dyn WorldRun>;

    /// The source parameters this episode's world has, where it knows them: what the
    /// estimated release rate and wind angle are compared with (SPEC section 13).
    fn source_values(&self) -> SourceValues {
        SourceValues::default()
    }

    /// What a plot draws under the trajectory at `time` (at or after the run's clock): the
    /// puffs as discs, or a frame of a movie as cells; `None` for a world with nothing to
    /// draw (the model's plume is drawn from the model).
    fn picture(&mut self, _time: f64) -> Option<Picture> {
        None
    }

    /// A frame of the world's concentration movie over `(from, from + span]` (at or after
    /// the run's clock), one value per cell of `grid`, row-major from `y = 0`: what
    /// `seek world` records and a replay world reads back. `None` for a world without a
    /// concentration (the model's).
    fn frame(&mut self, _grid: Grid, _from: f64, _span: f64) -> Option<Vec<f32>> {
        None
    }
}

impl Clone for Box<dyn WorldRun> {
    fn clone(&self) -> Self {
        self.clone_run()
    }
}

/// What a world looks like at one moment, for plots.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Picture {
    /// Discs `[x, y, radius]` in cell units (a cell's centre at its integer coordinates).
    Discs(Vec<[f64; 3]>),
    /// One value per cell, row-major from `y = 0` (a movie's frame: 1 where it exceeds the
    /// threshold, else 0).
    Cells(Vec<f32>),
}

/// The true release rate and wind angle of an episode's world, each where the world knows it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SourceValues {
    /// The release rate.
    pub release_rate: Option<f64>,
    /// The wind angle (radians, a rotation of `wind`).
    pub wind_angle: Option<f64>,
}

/// A world that draws measurements from an observation model: the robot's own (the default,
/// when the configuration has no world), or one with some field or sensor keys changed
/// (`[scenario.world] kind = "model"`, a mismatch).
#[derive(Debug, Clone)]
pub struct ModelWorld {
    model: Arc<ObservationModel>,
    itself: bool,
    truth: SourceValues,
}

impl ModelWorld {
    /// The robot's own model as the world.
    #[must_use]
    pub fn itself(model: Arc<ObservationModel>) -> Self {
        Self {
            model,
            itself: true,
            truth: SourceValues::default(),
        }
    }

    /// Another model as the world (a mismatch: its measurements follow `model`, the robot
    /// reasons with its own).
    #[must_use]
    pub fn new(model: Arc<ObservationModel>) -> Self {
        Self {
            model,
            itself: false,
            truth: SourceValues::default(),
        }
    }

    /// With the source parameters its field has, for the outputs of an episode that
    /// estimates them.
    #[must_use]
    pub fn with_truth(mut self, truth: SourceValues) -> Self {
        self.truth = truth;
        self
    }
}

impl World for ModelWorld {
    fn begin(&self, source: Cell, _: ChaCha8Rng) -> Box<dyn WorldRun> {
        Box::new(ModelRun {
            model: Arc::clone(&self.model),
            source,
            truth: self.truth,
        })
    }

    fn model(&self) -> Option<&ObservationModel> {
        Some(&self.model)
    }

    fn grid(&self) -> Option<Grid> {
        Some(self.model.grid())
    }

    fn is_model_itself(&self) -> bool {
        self.itself
    }
}

/// A [`ModelWorld`]'s episode: timeless, every measurement a fresh draw of the sensor.
#[derive(Debug, Clone)]
struct ModelRun {
    model: Arc<ObservationModel>,
    source: Cell,
    truth: SourceValues,
}

impl WorldRun for ModelRun {
    fn measure(&mut self, cell: Cell, _from: f64, _dt: f64, noise: &mut dyn Rng) -> u32 {
        self.model
            .sensor()
            .sample(self.model.rate(self.source, cell), noise)
    }

    fn clone_run(&self) -> Box<dyn WorldRun> {
        Box::new(self.clone())
    }

    fn source_values(&self) -> SourceValues {
        self.truth
    }
}

/// The substeps `j` (times `j * substep`) inside the window `(from, to]`: `first..=last`.
fn substeps_in(from: f64, to: f64, substep: f64) -> (i64, i64) {
    (steps_until(from, substep) + 1, steps_until(to, substep))
}

/// The last substep `j` with `j * substep <= time` (time in simulated seconds, a little slack
/// for sums of step times that are not exact in binary).
fn steps_until(time: f64, substep: f64) -> i64 {
    let j = (time / substep).floor();
    let j = if (j + 1.0) * substep <= time * (1.0 + 1e-12) + 1e-12 {
        j + 1.0
    } else {
        j
    };
    j as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_hold_the_substeps_after_their_start_up_to_their_end() {
        assert_eq!(substeps_in(0.0, 5.0, 1.0), (1, 5));
        assert_eq!(substeps_in(5.0, 10.0, 0.5), (11, 20));
        // 0.1 is not exact in binary: ten of them still end at substep 10.
        let t: f64 = (0..10).map(|_| 0.1).sum();
        assert_eq!(steps_until(t, 0.1), 10);
        assert_eq!(substeps_in(0.3, 0.3, 0.1), (4, 3), "an empty window");
        assert_eq!(steps_until(2.99, 1.0), 2);
    }
}
