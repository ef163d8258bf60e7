//! `[scenario]`: the world of an experiment as it reads in TOML (SPEC sections 9 and 10).

use std::path::Path;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use seek_bayes::{JointPosterior, ObservationModel, SourceTermModel};
use seek_core::{Cell, Connectivity, Grid, Motion};
use seek_field::Field;
use seek_sim::{
    InitialMeasurement, ModelWorld, Placement, Scenario, SourcePlacement, Team, TeamMode, World,
};

use toml::{Table, Value};

use super::model::ModelSpec;
pub use super::placement::{
    InitialMeasurementParam, SourceEstimatorParam, SourceParam, StartParam, StartsParam, TeamParam,
};
use super::prior::{FieldPriors, field_at};
use super::problem::Problem;
use crate::registry::{Kinds, Registry, TableError, WorldContext, build_sensor};

mod defaults {
    use seek_core::Connectivity;

    pub(super) fn connectivity() -> Connectivity {
        Connectivity::Four
    }
    pub(super) fn one() -> f64 {
        1.0
    }
    pub(super) fn max_time() -> f64 {
        20_000.0
    }
    pub(super) fn yes() -> bool {
        true
    }
}

/// The largest team a configuration may ask for: each round plans and updates once per robot,
/// and a team of a billion robots would lay out a billion starts before the first episode.
pub(crate) const MAX_ROBOTS: usize = 256;

/// The `[scenario]` table (SPEC sections 9 and 10). Defaults are SPEC section 1's; only
/// `grid` is required.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioParams {
    /// The scenario's name in every output; in a sweep, generated from the swept values when
    /// not given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// `[W, H]`.
    pub grid: [usize; 2],
    /// Where the source is.
    #[serde(default)]
    pub source: SourceParam,
    /// Where the robot starts (a team: every robot, or a list of one per robot).
    #[serde(default)]
    pub start: StartsParam,
    /// The number of robots (SPEC section 14); absent, one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robots: Option<usize>,
    /// Whether a team's robots share one belief (default shared); only with `robots`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub team: Option<TeamParam>,
    /// The number of sources (SPEC section 15); absent, one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sources: Option<usize>,
    /// How the belief over several sources is held (default `auto`); only with `sources`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_estimator: Option<SourceEstimatorParam>,
    /// The particle filter's particles (default [`super::DEFAULT_PARTICLES`]); only with
    /// `sources` and a filter.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles: Option<usize>,
    /// Least Euclidean distance between start and source in uniform draws.
    #[serde(default)]
    pub min_start_distance: f64,
    /// 4 or 8.
    #[serde(default = "defaults::connectivity")]
    pub connectivity: Connectivity,
    /// Seconds per step, stays included.
    #[serde(default = "defaults::one")]
    pub move_time: f64,
    /// Simulated seconds after which an episode fails.
    #[serde(default = "defaults::max_time")]
    pub max_time: f64,
    /// Steps after which an episode fails (default `max_time / move_time`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<usize>,
    /// Probability of finding the source on arriving in its cell.
    #[serde(default = "defaults::one")]
    pub detection: f64,
    /// Whether staying in place is a step.
    #[serde(default = "defaults::yes")]
    pub stay: bool,
    /// How the first measurement is obtained.
    #[serde(default)]
    pub initial_measurement: InitialMeasurementParam,
    /// `[scenario.field]`: a field model of the registry and its parameters (a table
    /// without `model` is of the registry's default model, `plume`).
    pub field: ModelSpec,
    /// `[scenario.sensor]`: a sensor model of the registry and its parameters (default
    /// `poisson`), with the estimator's remedies for a wrong model, `background` and
    /// `temper` (SPEC section 12; absent, off).
    pub sensor: ModelSpec,
    /// `[scenario.world]`: the truth that generates the measurements (SPEC section 12), a
    /// world kind of the registry (`kind`, default `model`) and its keys; absent, the
    /// world is the model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<Table>,
}

/// Builds `spec` with `kinds`; errors are about the table at `table` (`scenario.field`).
/// Returns the model and the spec with its parameters resolved (defaults filled in).
fn build_model<T: ?Sized + 'static>(
    kinds: &Kinds<T>,
    spec: &ModelSpec,
    table: &str,
) -> Result<(Arc<T>, ModelSpec), Problem> {
    let built = kinds
        .build(&spec.model, &spec.params, &())
        .map_err(|e| Problem::in_table(table, e))?;
    let resolved = ModelSpec {
        model: spec.model.clone(),
        params: built.params,
    };
    Ok((Arc::from(built.value), resolved))
}

/// The field of every level of the priors (level `a * R + r`, release levels first) and the
/// resolved field table, the priors written back in it.
fn level_fields(
    registry: &Registry,
    spec: &ModelSpec,
    priors: FieldPriors,
) -> Result<(Vec<Arc<dyn Field>>, ModelSpec), Problem> {
    let in_field = |e| Problem::in_table("scenario.field", e);
    let values =
        |p: Option<super::prior::Prior>| p.map_or_else(|| vec![f64::NAN], |p| p.axis().values);
    let mut fields = Vec::new();
    let mut resolved = None;
    for &a in &values(priors.wind_angle) {
        for &q in &values(priors.release_rate) {
            let (field, params) =
                field_at(&registry.fields, spec, priors, (q, a)).map_err(in_field)?;
            if !field.is_translation_invariant() {
                return Err(Problem::new(
                    "scenario.field.model",
                    format!(
                        "a prior on release_rate or wind_angle needs a translation-invariant field, and \"{}\" is not",
                        spec.model
                    ),
                ));
            }
            fields.push(field);
            resolved.get_or_insert(params);
        }
    }
    let mut params = resolved.unwrap_or_default();
    priors.write_into(&mut params);
    Ok((
        fields,
        ModelSpec {
            model: spec.model.clone(),
            params,
        },
    ))
}

/// A sensor table's `temper` (the likelihood's exponent in eq. (9)), removed from `params`.
fn take_temper(params: &mut Table) -> Result<Option<f64>, TableError> {
    let Some(v) = params.remove("temper") else {
        return Ok(None);
    };
    let t = v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
    match t {
        Some(t) if t > 0.0 && t <= 1.0 => Ok(Some(t)),
        Some(t) => Err(TableError::at(
            "temper",
            format!("must be in (0, 1], got {t}"),
        )),
        None => Err(TableError::at(
            "temper",
            format!(
                "must be a number in (0, 1], not a {}",
                crate::registry::type_name(&v)
            ),
        )),
    }
}

impl ScenarioParams {
    /// Builds the models with the registry's field and sensor entries and checks every
    /// parameter once, into the simulator's [`Scenario`]; also returns these parameters with
    /// the models' parameters resolved (every key, defaults included), as the resolved
    /// configuration records them.
    ///
    /// # Errors
    /// A [`Problem`] naming the offending `scenario.*` key.
    #[cfg(test)]
    pub(crate) fn validate(&self, registry: &Registry) -> Result<(Scenario, Self), Problem> {
        self.validate_in(registry, Path::new("."))
    }

    /// [`ScenarioParams::validate`] with `base`, the configuration's folder, where a
    /// world's relative paths start.
    ///
    /// # Errors
    /// As [`ScenarioParams::validate`].
    pub(crate) fn validate_in(
        &self,
        registry: &Registry,
        base: &Path,
    ) -> Result<(Scenario, Self), Problem> {
        let [w, h] = self.grid;
        let grid = Grid::new(w, h).map_err(|e| Problem::new("scenario.grid", e.to_string()))?;
        let priors = FieldPriors::of(&self.field.params)
            .map_err(|e| Problem::in_table("scenario.field", e))?;
        let (field, field_spec, level_fields) = if priors.any() {
            let (fields, spec) = level_fields(registry, &self.field, priors)?;
            (Arc::clone(&fields[0]), spec, Some(fields))
        } else {
            let (field, spec) = build_model(&registry.fields, &self.field, "scenario.field")?;
            (field, spec, None)
        };
        // The estimator's remedies are keys of the sensor table but not of any sensor model.
        let mut plain = self.sensor.clone();
        let temper =
            take_temper(&mut plain.params).map_err(|e| Problem::in_table("scenario.sensor", e))?;
        let background = plain.params.remove("background");
        let (sensor, sensor_spec) = build_model(&registry.sensors, &plain, "scenario.sensor")?;
        let mut robot_sensor = self.sensor.clone();
        robot_sensor.params = sensor_spec.params.clone();
        if let Some(b) = background {
            robot_sensor.params.insert("background".into(), b);
        }
        let robot = if robot_sensor.params.contains_key("background") {
            build_sensor(&registry.sensors, &robot_sensor)
                .map_err(|e| Problem::in_table("scenario.sensor", e))?
                .0
        } else {
            Arc::clone(&sensor)
        };
        if let Some(t) = temper {
            robot_sensor.params.insert("temper".into(), Value::Float(t));
        }
        // Unknown source parameters: the levels' models, and the scenario's model is the
        // level a policy plans with before any measurement.
        let (source_terms, field) = match level_fields {
            Some(fields) => {
                let axis = |p: Option<super::prior::Prior>, default: f64| {
                    p.map_or_else(|| seek_bayes::Axis::known(default), |p| p.axis())
                };
                let linear = fields.iter().all(|f| f.is_linear_in_release_rate());
                let st = SourceTermModel::new(
                    grid,
                    Arc::clone(&robot),
                    axis(priors.release_rate, 1.0),
                    axis(priors.wind_angle, 0.0),
                    fields.clone(),
                    linear,
                )
                .map_err(|e| Problem::new("scenario.field", e.to_string()))?;
                let start = JointPosterior::uniform_except(&st, &[])
                    .map_err(|e| Problem::new("scenario.field", e.to_string()))?;
                let planning = Arc::clone(&fields[start.planning_level(&st)]);
                (Some(Arc::new(st)), planning)
            }
            None => (None, field),
        };
        let model = ObservationModel::new(grid, Arc::clone(&field), robot)
            .map_err(|e| Problem::new("scenario.field", e.to_string()))?;
        // The world: the table's, or the model itself (without the estimator's background,
        // which is the robot's allowance for error, not a property of the world).
        let mut resolved_world = None;
        // With priors and no world table, the world draws its parameters from the priors
        // (built as a world of kind "model" that changes nothing; not written out).
        let no_changes = Table::new();
        let world_table = match (&self.world, priors.any()) {
            (Some(table), _) => Some(table),
            (None, true) => Some(&no_changes),
            (None, false) => None,
        };
        let world: Option<Arc<dyn World>> = match world_table {
            Some(table) => {
                let context = WorldContext {
                    grid,
                    field: field_spec.clone(),
                    sensor: sensor_spec.clone(),
                    base: base.to_path_buf(),
                    fields: registry.fields.clone(),
                    sensors: registry.sensors.clone(),
                };
                let (kind, built) = registry
                    .worlds
                    .build_tagged(table, &context)
                    .map_err(|e| Problem::in_table("scenario.world", e))?;
                let mut params = Table::new();
                params.insert("kind".into(), Value::String(kind));
                params.extend(built.params);
                if self.world.is_some() {
                    resolved_world = Some(params);
                }
                Some(Arc::from(built.value))
            }
            None if robot_sensor.params.contains_key("background") => {
                let truth = ObservationModel::new(grid, field, sensor)
                    .map_err(|e| Problem::new("scenario.field", e.to_string()))?;
                Some(Arc::new(ModelWorld::itself(Arc::new(truth))))
            }
            None => None,
        };
        let cell = |[x, y]: [usize; 2]| Cell::new(x, y);
        let placement = |p: StartParam| match p {
            StartParam::Cell(c) => Placement::Cell(cell(c)),
            StartParam::Uniform => Placement::Uniform,
            StartParam::Center => Placement::Center,
        };
        let (start, team) = self.starts()?;
        let sources = self.several_sources(grid)?;
        let mut builder = Scenario::new(Arc::new(model), Motion::new(self.connectivity, self.stay))
            .with_source(match &self.source {
                SourceParam::Cell(c) => SourcePlacement::Cell(cell(*c)),
                SourceParam::Uniform => SourcePlacement::Uniform,
                SourceParam::Posterior => SourcePlacement::Posterior,
                // Several sources place themselves; the first stands for them in the checks
                // of one source (apart from the start).
                SourceParam::List(cells) => SourcePlacement::Cell(cell(cells[0])),
            })
            .with_start(placement(start))
            .with_min_start_distance(self.min_start_distance)
            .with_move_time(self.move_time)
            .with_max_time(self.max_time)
            .with_detection(self.detection)
            .with_initial_measurement(match self.initial_measurement {
                InitialMeasurementParam::Sampled => InitialMeasurement::Sampled,
                InitialMeasurementParam::Positive => InitialMeasurement::Positive,
            });
        if let Some(n) = self.max_steps {
            builder = builder.with_max_steps(n);
        }
        if let Some(world) = world {
            builder = builder.with_world(world);
        }
        if let Some(t) = temper {
            builder = builder.with_temper(t);
        }
        if let Some(st) = source_terms {
            builder = builder.with_source_terms(st);
        }
        if let Some(sources) = sources {
            builder = builder.with_sources(sources);
        }
        if let Some((starts, mode)) = team {
            builder = builder.with_team(Team {
                starts: starts.into_iter().map(placement).collect(),
                mode: match mode {
                    TeamParam::Shared => TeamMode::Shared,
                    TeamParam::Independent => TeamMode::Independent,
                },
            });
        }
        let scenario = builder.validate().map_err(|e| match e {
            seek_sim::Error::Param(e) => Problem::in_table("scenario", TableError::from(e)),
            other => Problem::new("scenario", other.to_string()),
        })?;
        let resolved = Self {
            field: field_spec,
            sensor: robot_sensor,
            world: resolved_world,
            ..self.clone()
        };
        Ok((scenario, resolved))
    }

    /// The robot's start, and a team's starts and mode when `robots > 1` (SPEC section 14).
    ///
    /// # Errors
    /// `robots = 0` or a start list of another length than `robots`.
    #[allow(clippy::type_complexity, reason = "read once, where it is built")]
    fn starts(&self) -> Result<(StartParam, Option<(Vec<StartParam>, TeamParam)>), Problem> {
        let robots = self.robots.unwrap_or(1);
        if robots == 0 {
            return Err(Problem::new("scenario.robots", "must be >= 1, got 0"));
        }
        if robots > MAX_ROBOTS {
            return Err(Problem::new(
                "scenario.robots",
                format!("must be <= {MAX_ROBOTS}, got {robots}"),
            ));
        }
        let list = match &self.start {
            StartsParam::Every(one) => vec![*one; robots],
            StartsParam::Each(list) if list.len() == robots => list.clone(),
            StartsParam::Each(list) => {
                return Err(Problem::new(
                    "scenario.start",
                    format!(
                        "must be one start for every robot or a list of scenario.robots = {robots}, got a list of {}",
                        list.len()
                    ),
                ));
            }
        };
        // One robot is a team of one, shared or independent alike (the same search to the
        // bit): a sweep over robots may keep its team key.
        if robots == 1 {
            return Ok((list[0], None));
        }
        Ok((list[0], Some((list, self.team.unwrap_or_default()))))
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    #[test]
    fn placements_parse_from_cells_and_words() {
        #[derive(Deserialize)]
        struct T {
            s: SourceParam,
            t: StartParam,
        }
        let v: T = toml::from_str("s = [1, 2]\nt = \"center\"").unwrap();
        assert_eq!((v.s, v.t), (SourceParam::Cell([1, 2]), StartParam::Center));
        let v: T = toml::from_str("s = \"posterior\"\nt = [3, 4]").unwrap();
        assert_eq!(
            (v.s, v.t),
            (SourceParam::Posterior, StartParam::Cell([3, 4]))
        );
        let e = toml::from_str::<T>("s = \"center\"\nt = [3, 4]")
            .err()
            .unwrap()
            .to_string();
        assert!(
            e.contains("\"uniform\", \"posterior\" or a list of cells"),
            "{e}"
        );
        // Several sources (SPEC section 15): a list of cells.
        let v: T = toml::from_str("s = [[1, 2], [5, 6]]\nt = [3, 4]").unwrap();
        assert_eq!(v.s, SourceParam::List(vec![[1, 2], [5, 6]]));
        assert!(toml::from_str::<T>("s = [[1, 2], 5]\nt = [3, 4]").is_err());
        assert!(toml::from_str::<T>("s = [[1, 2, 3]]\nt = [3, 4]").is_err());
        assert!(toml::from_str::<T>("s = [1, 2, 3]\nt = [3, 4]").is_err());
        assert!(toml::from_str::<T>("s = [1]\nt = [3, 4]").is_err());
        assert!(toml::from_str::<T>("s = [-1, 2]\nt = [3, 4]").is_err());
    }

    /// `[scenario]` with the given keys and default field and sensor tables.
    pub(in crate::config) fn params(text: &str) -> ScenarioParams {
        toml::from_str(&format!(
            "{text}\n[field]\nmodel = \"plume\"\n[sensor]\nmodel = \"poisson\"\n"
        ))
        .unwrap()
    }

    #[test]
    fn defaults_are_spec_section_1() {
        let p = params("grid = [11, 9]");
        assert_eq!(p.connectivity, Connectivity::Four);
        assert_eq!((p.move_time, p.max_time, p.detection), (1.0, 20_000.0, 1.0));
        assert!(p.stay);
        let (s, resolved) = p.validate(&Registry::standard()).unwrap();
        assert_eq!(s.max_steps(), 20_000);
        assert_eq!(s.costs().measurement_time, 5.0);
        assert_eq!(resolved.sensor.params["dt"].as_float(), Some(5.0));
        assert_eq!(resolved.field.params["lifetime"].as_float(), Some(2500.0));
        assert_eq!(
            resolved.field.params.len(),
            5,
            "every plume key, defaults included"
        );
    }

    #[test]
    fn validation_names_the_key() {
        let registry = Registry::standard();
        let mut p = params("grid = [11, 9]\nstart = [11, 0]");
        let e = p.validate(&registry).unwrap_err();
        assert_eq!(e.key, "scenario.start");
        assert!(e.message.contains("11 x 9"), "{}", e.message);
        p.start = StartsParam::Every(StartParam::Center);
        p.field = toml::from_str("model = \"plume\"\ndiffusivity = -1.0").unwrap();
        let e = p.validate(&registry).unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.message.as_str()),
            ("scenario.field.diffusivity", "must be > 0, got -1")
        );
        p.field = toml::from_str("model = \"plume\"\nwind = [0.0, nan]").unwrap();
        let e = p.validate(&registry).unwrap_err();
        assert_eq!(e.key, "scenario.field.wind");
        p.field = ModelSpec::named("gauss");
        let e = p.validate(&registry).unwrap_err();
        assert_eq!(e.key, "scenario.field.model");
        assert!(
            e.message.contains("plume") && e.message.contains("exponential"),
            "{}",
            e.message
        );
        p.field = ModelSpec::named("plume");
        p.sensor = toml::from_str("model = \"truncated\"\ndt = 1.0\ncategories = 1").unwrap();
        assert_eq!(
            p.validate(&registry).unwrap_err().key,
            "scenario.sensor.categories"
        );
        p.sensor = toml::from_str("model = \"poisson\"\nk = 1").unwrap();
        assert_eq!(p.validate(&registry).unwrap_err().key, "scenario.sensor.k");
        p.sensor = ModelSpec::named("poisson");
        p.grid = [0, 3];
        assert_eq!(p.validate(&registry).unwrap_err().key, "scenario.grid");
    }

    #[test]
    fn teams_parse_and_bad_teams_name_the_key() {
        let registry = Registry::standard();
        let team = |text: &str| params(&format!("grid = [11, 9]\nsource = [1, 1]\n{text}"));
        let p = team("robots = 3\nstart = [[2, 2], \"center\", [8, 8]]\nteam = \"independent\"");
        assert_eq!(
            p.start,
            StartsParam::Each(vec![
                StartParam::Cell([2, 2]),
                StartParam::Center,
                StartParam::Cell([8, 8])
            ])
        );
        let (s, resolved) = p.validate(&registry).unwrap();
        let t = s.team().unwrap();
        assert_eq!(t.mode, TeamMode::Independent);
        assert_eq!(t.starts[1], Placement::Center);
        assert_eq!(resolved.robots, Some(3));
        let (s, _) = team("robots = 4\nstart = [5, 5]")
            .validate(&registry)
            .unwrap();
        let t = s.team().unwrap();
        assert_eq!((t.starts.len(), t.mode), (4, TeamMode::Shared));
        assert_eq!(t.starts[3], Placement::Cell(Cell::new(5, 5)));
        // One robot: no team, whatever the form of the start.
        let (s, _) = team("start = [[5, 5]]").validate(&registry).unwrap();
        assert!(s.team().is_none());
        let error = |text: &str| {
            let e = team(text).validate(&registry).unwrap_err();
            (e.key, e.message)
        };
        let (key, message) = error("robots = 0");
        assert_eq!(
            (key.as_str(), message.as_str()),
            ("scenario.robots", "must be >= 1, got 0")
        );
        let (key, message) = error("robots = 4\nstart = [[2, 2], [3, 3]]");
        assert_eq!(key, "scenario.start");
        assert!(
            message.contains("robots = 4") && message.contains("list of 2"),
            "{message}"
        );
        let (key, message) = error("robots = 2\nstart = [[2, 2], [30, 3]]");
        assert_eq!(key, "scenario.start");
        assert!(
            message.contains("[30, 3]") && message.contains("11 x 9"),
            "{message}"
        );
        let (key, message) = error("robots = 2\nstart = [[2, 2], [1, 1]]");
        assert_eq!(key, "scenario.source");
        assert!(message.contains("robot 1"), "{message}");
        let (s, _) = team("team = \"independent\"").validate(&registry).unwrap();
        assert!(s.team().is_none(), "a team of one is one robot");
        let bad = toml::from_str::<ScenarioParams>(
            "grid = [5, 5]\nrobots = 2\nteam = \"together\"\n[field]\n[sensor]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(
            bad.contains("together") && bad.contains("independent"),
            "{bad}"
        );
        let mixed = toml::from_str::<ScenarioParams>(
            "grid = [5, 5]\nstart = [1, [2, 2]]\n[field]\n[sensor]\n",
        );
        assert!(mixed.is_err());
    }
}
