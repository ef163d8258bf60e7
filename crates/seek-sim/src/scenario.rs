//! The world of an episode and how it is placed.

use std::sync::Arc;

use rand::{Rng, RngExt};
use seek_bayes::{ObservationModel, SourceTermModel};
use seek_core::{Cell, Motion, ParamError};
use seek_policy::Costs;

use crate::sources::{Sources, check_sources};
use crate::world::{ModelWorld, World};
use crate::{Error, Result};

/// Where the robot starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Placement {
    /// A given cell.
    Cell(Cell),
    /// Uniform over the cells allowed by `min_start_distance`.
    Uniform,
    /// The centre cell (`W / 2`, `H / 2`), as in the isotropic benchmark.
    Center,
}

/// Where the true source is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SourcePlacement {
    /// A given cell (Table I).
    Cell(Cell),
    /// Uniform over the cells allowed by `min_start_distance` (never the start cell).
    Uniform,
    /// Drawn from the belief after the first measurement (SPEC section 10).
    Posterior,
}

/// How the first measurement, at the start cell, is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitialMeasurement {
    /// Drawn from the sensor at the true source, like every other.
    Sampled,
    /// Conditioned on at least one hit (SPEC section 10): with a source drawn from the
    /// belief, from the shell-weighted distribution of [`positive_first_hit_distribution`](crate::positive_first_hit_distribution);
    /// with a placed source, from the sensor conditioned on `z >= 1`.
    Positive,
}

/// A team of robots (SPEC section 14): where each starts and whether they share one belief.
#[derive(Debug, Clone, PartialEq)]
pub struct Team {
    /// One placement per robot (`scenario.start`, a list or one value for every robot).
    pub starts: Vec<Placement>,
    /// `scenario.team`.
    pub mode: TeamMode,
}

/// Whether a team's robots share one belief (`scenario.team`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TeamMode {
    /// One belief, every robot's measurements and visits fused; the policy plans for the
    /// team ([`seek_policy::Policy::plan_team`]) in rounds.
    Shared,
    /// Each robot its own belief, measurements and visits (the comparator): as many
    /// single-robot searches of the same source and world at once, the first to find it
    /// ending the team's.
    Independent,
}

/// A scenario before validation; build it with [`Scenario::new`] and the `with_*` methods.
#[derive(Debug, Clone)]
pub struct ScenarioBuilder {
    pub(crate) model: Arc<ObservationModel>,
    pub(crate) source_terms: Option<Arc<SourceTermModel>>,
    pub(crate) world: Option<Arc<dyn World>>,
    pub(crate) temper: f64,
    pub(crate) motion: Motion,
    pub(crate) move_time: f64,
    pub(crate) detection: f64,
    pub(crate) max_time: f64,
    pub(crate) max_steps: Option<usize>,
    pub(crate) start: Placement,
    pub(crate) source: SourcePlacement,
    pub(crate) min_start_distance: f64,
    pub(crate) initial_measurement: InitialMeasurement,
    pub(crate) team: Option<Team>,
    pub(crate) sources: Option<Sources>,
}

/// A validated scenario: everything [`run_episode`](crate::run_episode) needs.
#[derive(Debug, Clone)]
pub struct Scenario {
    pub(crate) model: Arc<ObservationModel>,
    pub(crate) source_terms: Option<Arc<SourceTermModel>>,
    pub(crate) world: Arc<dyn World>,
    pub(crate) temper: f64,
    pub(crate) motion: Motion,
    pub(crate) costs: Costs,
    pub(crate) detection: f64,
    pub(crate) max_time: f64,
    pub(crate) max_steps: usize,
    pub(crate) start: Placement,
    pub(crate) source: SourcePlacement,
    pub(crate) min_start_distance: f64,
    pub(crate) initial_measurement: InitialMeasurement,
    pub(crate) team: Option<Team>,
    pub(crate) sources: Option<Sources>,
}

pub(crate) fn parameter(
    key: &'static str,
    value: impl std::fmt::Display,
    expected: impl Into<String>,
) -> Error {
    Error::Param(ParamError::new(key, value, expected))
}

impl Scenario {
    /// A scenario with SPEC section 1's defaults: `move_time = 1`, `detection = 1`,
    /// `max_time = 20000`, a step cap of `max_time / move_time`, uniform start and source,
    /// no minimum distance, sampled first measurement.
    #[must_use]
    #[allow(clippy::new_ret_no_self)] // the builder validates into a Scenario
    pub fn new(model: Arc<ObservationModel>, motion: Motion) -> ScenarioBuilder {
        ScenarioBuilder {
            model,
            source_terms: None,
            world: None,
            temper: 1.0,
            motion,
            move_time: 1.0,
            detection: 1.0,
            max_time: 20_000.0,
            max_steps: None,
            start: Placement::Uniform,
            source: SourcePlacement::Uniform,
            min_start_distance: 0.0,
            initial_measurement: InitialMeasurement::Sampled,
            team: None,
            sources: None,
        }
    }

    /// The sources, if more than one (SPEC section 15).
    #[must_use]
    pub fn sources(&self) -> Option<&Sources> {
        self.sources.as_ref()
    }

    /// The team of robots, if more than one robot searches (SPEC section 14).
    #[must_use]
    pub fn team(&self) -> Option<&Team> {
        self.team.as_ref()
    }

    /// The scenario of one robot of a team, starting at `start` with the source at `source`
    /// (what an independent team's robots each search).
    pub(crate) fn one_robot(&self, start: Cell, source: Cell) -> Scenario {
        Scenario {
            start: Placement::Cell(start),
            source: SourcePlacement::Cell(source),
            team: None,
            ..self.clone()
        }
    }

    /// The observation model.
    #[must_use]
    pub fn model(&self) -> &Arc<ObservationModel> {
        &self.model
    }

    /// The models of the levels of the unknown source parameters, when the robot estimates
    /// them (SPEC section 13).
    #[must_use]
    pub fn source_terms(&self) -> Option<&Arc<SourceTermModel>> {
        self.source_terms.as_ref()
    }

    /// The world the measurements come from: the model itself unless
    /// [`ScenarioBuilder::with_world`] gave another.
    #[must_use]
    pub fn world(&self) -> &Arc<dyn World> {
        &self.world
    }

    /// The exponent of the likelihood in the estimator's update (1: eq. (9) as it is).
    #[must_use]
    pub fn temper(&self) -> f64 {
        self.temper
    }

    /// The motion model.
    #[must_use]
    pub fn motion(&self) -> Motion {
        self.motion
    }

    /// Step and measurement times.
    #[must_use]
    pub fn costs(&self) -> Costs {
        self.costs
    }

    /// Probability of finding the source on arrival.
    #[must_use]
    pub fn detection(&self) -> f64 {
        self.detection
    }

    /// Simulated seconds after which an episode that has not found the source fails.
    #[must_use]
    pub fn max_time(&self) -> f64 {
        self.max_time
    }

    /// Steps after which an episode that has not found the source fails.
    #[must_use]
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// Cells allowed for a start given the source (or for a source given the start).
    fn allowed(&self, other: Cell) -> impl Iterator<Item = Cell> + '_ {
        self.model
            .grid()
            .cells()
            .filter(move |&c| c != other && c.euclidean(other) >= self.min_start_distance)
    }

    /// Cells a source may take given the robots' starts: none of them, and at least
    /// `min_start_distance` from each.
    pub(crate) fn team_sources<'a>(
        &'a self,
        starts: &'a [Cell],
    ) -> impl Iterator<Item = Cell> + 'a {
        self.model.grid().cells().filter(move |&c| {
            starts
                .iter()
                .all(|&s| c != s && c.euclidean(s) >= self.min_start_distance)
        })
    }

    /// Draws a team's starts and source (SPEC section 14): with a source cell, uniform
    /// starts among the cells allowed by it; otherwise the starts in order, then a uniform
    /// source among the cells allowed by all of them.
    pub(crate) fn place_team(&self, team: &Team, rng: &mut dyn Rng) -> Result<(Vec<Cell>, Cell)> {
        let grid = self.model.grid();
        let draw_start = |p: &Placement, rng: &mut dyn Rng| match (p, self.source) {
            (Placement::Cell(c), _) => *c,
            (Placement::Center, _) => grid.center(),
            (Placement::Uniform, SourcePlacement::Cell(t)) => {
                Self::uniform_among(self.allowed(t).collect(), rng)
            }
            (Placement::Uniform, _) => grid.cell(rng.random_range(0..grid.len())),
        };
        let starts: Vec<Cell> = team.starts.iter().map(|p| draw_start(p, rng)).collect();
        let source = match self.source {
            SourcePlacement::Cell(t) => t,
            _ => {
                let cells: Vec<Cell> = self.team_sources(&starts).collect();
                if cells.is_empty() {
                    return Err(Error::Episode(format!(
                        "scenario.min_start_distance = {}: no source cell is that far from every start",
                        self.min_start_distance
                    )));
                }
                Self::uniform_among(cells, rng)
            }
        };
        Ok((starts, source))
    }

    fn uniform_among(cells: Vec<Cell>, rng: &mut dyn Rng) -> Cell {
        cells[rng.random_range(0..cells.len())]
    }

    /// Draws (start, source) for placements that do not need the first measurement; the
    /// source is `None` for [`SourcePlacement::Posterior`].
    pub(crate) fn place(&self, rng: &mut dyn Rng) -> (Cell, Option<Cell>) {
        let grid = self.model.grid();
        match (self.start, self.source) {
            (Placement::Cell(s), SourcePlacement::Cell(t)) => (s, Some(t)),
            (Placement::Center, SourcePlacement::Cell(t)) => (grid.center(), Some(t)),
            (Placement::Uniform, SourcePlacement::Cell(t)) => {
                (Self::uniform_among(self.allowed(t).collect(), rng), Some(t))
            }
            (Placement::Uniform, SourcePlacement::Uniform) => {
                let sources: Vec<Cell> = grid
                    .cells()
                    .filter(|&t| self.allowed(t).next().is_some())
                    .collect();
                let t = Self::uniform_among(sources, rng);
                (Self::uniform_among(self.allowed(t).collect(), rng), Some(t))
            }
            (start, source) => {
                let s = match start {
                    Placement::Cell(s) => s,
                    Placement::Center => grid.center(),
                    Placement::Uniform => grid.cell(rng.random_range(0..grid.len())),
                };
                match source {
                    SourcePlacement::Uniform => {
                        (s, Some(Self::uniform_among(self.allowed(s).collect(), rng)))
                    }
                    _ => (s, None),
                }
            }
        }
    }
}

impl ScenarioBuilder {
    /// The truth the measurements are drawn from (SPEC section 12); without it, the robot's
    /// own model.
    #[must_use]
    pub fn with_world(mut self, world: Arc<dyn World>) -> Self {
        self.world = Some(world);
        self
    }

    /// Unknown source parameters (SPEC section 13): the robot's belief is over the grid
    /// times these levels, and the scenario's model should be one of them (the one a
    /// policy plans with before any measurement).
    #[must_use]
    pub fn with_source_terms(mut self, source_terms: Arc<SourceTermModel>) -> Self {
        self.source_terms = Some(source_terms);
        self
    }

    /// The likelihood's exponent in the estimator's update, in `(0, 1]`
    /// (`scenario.sensor.temper`, SPEC section 12); default 1.
    #[must_use]
    pub fn with_temper(mut self, temper: f64) -> Self {
        self.temper = temper;
        self
    }

    /// Seconds per step (`scenario.move_time`).
    #[must_use]
    pub fn with_move_time(mut self, move_time: f64) -> Self {
        self.move_time = move_time;
        self
    }

    /// Probability of finding the source on arrival (`scenario.detection`).
    #[must_use]
    pub fn with_detection(mut self, detection: f64) -> Self {
        self.detection = detection;
        self
    }

    /// Simulated time limit (`scenario.max_time`).
    #[must_use]
    pub fn with_max_time(mut self, max_time: f64) -> Self {
        self.max_time = max_time;
        self
    }

    /// Step cap (`scenario.max_steps`); default `max_time / move_time`.
    #[must_use]
    pub fn with_max_steps(mut self, max_steps: usize) -> Self {
        self.max_steps = Some(max_steps);
        self
    }

    /// Where the robot starts (`scenario.start`).
    #[must_use]
    pub fn with_start(mut self, start: Placement) -> Self {
        self.start = start;
        self
    }

    /// Where the source is (`scenario.source`).
    #[must_use]
    pub fn with_source(mut self, source: SourcePlacement) -> Self {
        self.source = source;
        self
    }

    /// Minimum Euclidean distance between start and source for uniform draws
    /// (`scenario.min_start_distance`).
    #[must_use]
    pub fn with_min_start_distance(mut self, distance: f64) -> Self {
        self.min_start_distance = distance;
        self
    }

    /// With several sources (SPEC section 15).
    #[must_use]
    pub fn with_sources(mut self, sources: Sources) -> Self {
        self.sources = Some(sources);
        self
    }

    /// A team of robots instead of the one of [`ScenarioBuilder::with_start`] (SPEC
    /// section 14): `scenario.robots`, `scenario.start` as a list, `scenario.team`.
    #[must_use]
    pub fn with_team(mut self, team: Team) -> Self {
        self.team = Some(team);
        self
    }

    /// How the first measurement is obtained (`scenario.initial_measurement`).
    #[must_use]
    pub fn with_initial_measurement(mut self, initial: InitialMeasurement) -> Self {
        self.initial_measurement = initial;
        self
    }

    /// Checks every parameter once; errors name the key in `[scenario]` and the value.
    ///
    /// # Errors
    /// [`Error::Param`] for an out-of-range value, a cell off the grid, a source on the
    /// start, a minimum distance no pair of cells satisfies, or a positive first measurement
    /// with a source drawn from the belief in a field that is not translation invariant.
    pub fn validate(self) -> Result<Scenario> {
        let grid = self.model.grid();
        if !(self.move_time > 0.0 && self.move_time.is_finite()) {
            return Err(parameter("move_time", self.move_time, "must be > 0"));
        }
        if !(self.detection > 0.0 && self.detection <= 1.0) {
            return Err(parameter("detection", self.detection, "must be in (0, 1]"));
        }
        if !(self.max_time > 0.0) || self.max_time.is_nan() {
            return Err(parameter("max_time", self.max_time, "must be > 0"));
        }
        if !(self.min_start_distance >= 0.0 && self.min_start_distance.is_finite()) {
            return Err(parameter(
                "min_start_distance",
                self.min_start_distance,
                "must be a finite number >= 0",
            ));
        }
        let off_grid = format!(
            "must be a cell of the {} x {} grid",
            grid.width(),
            grid.height()
        );
        if let Placement::Cell(c) = self.start {
            if grid.check(c).is_err() {
                return Err(parameter("start", format!("[{}, {}]", c.x, c.y), off_grid));
            }
        }
        if let SourcePlacement::Cell(c) = self.source {
            if grid.check(c).is_err() {
                return Err(parameter("source", format!("[{}, {}]", c.x, c.y), off_grid));
            }
        }
        let start_cell = match self.start {
            Placement::Cell(c) => Some(c),
            Placement::Center => Some(grid.center()),
            Placement::Uniform => None,
        };
        if let (Some(s), SourcePlacement::Cell(t)) = (start_cell, self.source) {
            if s == t {
                return Err(parameter(
                    "source",
                    format!("[{}, {}]", t.x, t.y),
                    "must differ from scenario.start",
                ));
            }
        }
        if let Some(team) = &self.team {
            check_team(team, grid, self.source, &off_grid)?;
        }
        if let Some(sources) = &self.sources {
            check_sources(&self, sources, start_cell, &off_grid)?;
        }
        let max_steps = match self.max_steps {
            Some(0) => return Err(parameter("max_steps", 0, "must be >= 1")),
            Some(n) => n,
            None => (self.max_time / self.move_time).ceil().min(1e12) as usize,
        };
        if self.source == SourcePlacement::Posterior
            && self.initial_measurement == InitialMeasurement::Positive
            && !self.model.is_translation_invariant()
        {
            return Err(parameter(
                "initial_measurement",
                "\"positive\"",
                "needs a translation-invariant field when scenario.source = \"posterior\"",
            ));
        }
        if !(self.temper > 0.0 && self.temper <= 1.0) {
            return Err(parameter("temper", self.temper, "must be in (0, 1]"));
        }
        if let Some(st) = &self.source_terms {
            if st.grid() != grid {
                return Err(parameter(
                    "field",
                    format!(
                        "levels on a {} x {} grid",
                        st.grid().width(),
                        st.grid().height()
                    ),
                    format!(
                        "must be on the model's grid, {} x {}",
                        grid.width(),
                        grid.height()
                    ),
                ));
            }
            if self.source == SourcePlacement::Posterior {
                return Err(parameter(
                    "source",
                    "\"posterior\"",
                    "draws the source from the robot's belief, which cannot hold a release rate or wind angle drawn apart from it: place the source (a cell or \"uniform\") when a field key has a prior",
                ));
            }
        }
        let world = match self.world {
            Some(world) => {
                if let Some(g) = world.grid() {
                    if g != grid {
                        return Err(parameter(
                            "world",
                            format!("a world on a {} x {} grid", g.width(), g.height()),
                            format!(
                                "must be on the model's grid, {} x {}",
                                grid.width(),
                                grid.height()
                            ),
                        ));
                    }
                }
                if !world.is_model_itself() && self.source == SourcePlacement::Posterior {
                    return Err(parameter(
                        "source",
                        "\"posterior\"",
                        "draws the source from the robot's own model: with a world, place it (a cell or \"uniform\")",
                    ));
                }
                if world.model().is_none()
                    && self.initial_measurement == InitialMeasurement::Positive
                {
                    return Err(parameter(
                        "initial_measurement",
                        "\"positive\"",
                        "needs a world of kind \"model\" (a hit is conditioned on the world's sensor)",
                    ));
                }
                world
            }
            None => Arc::new(ModelWorld::itself(Arc::clone(&self.model))) as Arc<dyn World>,
        };
        let scenario = Scenario {
            source_terms: self.source_terms,
            world,
            temper: self.temper,
            costs: Costs {
                move_time: self.move_time,
                measurement_time: self.model.sensor().dt(),
            },
            model: self.model,
            motion: self.motion,
            detection: self.detection,
            max_time: self.max_time,
            max_steps,
            start: self.start,
            source: self.source,
            min_start_distance: self.min_start_distance,
            initial_measurement: self.initial_measurement,
            team: self.team,
            sources: self.sources,
        };
        // Some placement must satisfy the minimum distance.
        let feasible = match (start_cell, scenario.source) {
            (_, SourcePlacement::Posterior) => true,
            (Some(_), SourcePlacement::Cell(_)) => true,
            (Some(s), SourcePlacement::Uniform) => scenario.allowed(s).next().is_some(),
            (None, SourcePlacement::Cell(t)) => scenario.allowed(t).next().is_some(),
            (None, SourcePlacement::Uniform) => {
                grid.cells().any(|t| scenario.allowed(t).next().is_some())
            }
        };
        let feasible = feasible
            && scenario.team.as_ref().is_none_or(|team| {
                // Fixed starts need a source cell far enough from all of them.
                let fixed: Vec<Cell> = team
                    .starts
                    .iter()
                    .filter_map(|p| match p {
                        Placement::Cell(c) => Some(*c),
                        Placement::Center => Some(grid.center()),
                        Placement::Uniform => None,
                    })
                    .collect();
                !matches!(scenario.source, SourcePlacement::Uniform)
                    || scenario.team_sources(&fixed).next().is_some()
            });
        if !feasible {
            return Err(parameter(
                "min_start_distance",
                scenario.min_start_distance,
                "leaves no start and source far enough apart on this grid",
            ));
        }
        Ok(scenario)
    }
}

/// The checks of a team: robots, their starts on the grid, and a source apart from them.
fn check_team(
    team: &Team,
    grid: seek_core::Grid,
    source: SourcePlacement,
    off_grid: &str,
) -> Result<()> {
    if team.starts.is_empty() {
        return Err(parameter("robots", 0, "must be >= 1"));
    }
    for (i, p) in team.starts.iter().enumerate() {
        if let Placement::Cell(c) = p {
            if grid.check(*c).is_err() {
                return Err(Error::Param(
                    ParamError::new("start", format!("[{}, {}]", c.x, c.y), off_grid).at_index(i),
                ));
            }
            if source == SourcePlacement::Cell(*c) {
                return Err(parameter(
                    "source",
                    format!("[{}, {}]", c.x, c.y),
                    format!("must differ from every robot's start (robot {i} starts there)"),
                ));
            }
        }
    }
    if source == SourcePlacement::Posterior {
        return Err(parameter(
            "source",
            "\"posterior\"",
            "draws the source from one robot's first measurement: place it (a cell or \"uniform\") for a team",
        ));
    }
    Ok(())
}
