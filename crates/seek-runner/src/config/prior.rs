//! Priors on the source's parameters in a field table (SPEC section 13):
//! `release_rate = { prior = "log-uniform", min = 0.1, max = 10.0, levels = 16 }`,
//! `wind_angle = { prior = "uniform", min = -0.6, max = 0.6, levels = 9 }`.

use std::sync::Arc;

use toml::{Table, Value};

use seek_bayes::{Axis, MAX_LEVELS};
use seek_field::Field;
use seek_sim::{FieldAt, ParameterPrior};

use crate::config::ModelSpec;
use crate::registry::{Kinds, Seg, TableError, type_name};

/// The field keys that may be given a prior.
pub(crate) const PRIOR_KEYS: [&str; 2] = ["release_rate", "wind_angle"];

/// The most levels one parameter's prior may have (the product of both is at most
/// [`MAX_LEVELS`]).
pub(crate) const MAX_PRIOR_LEVELS: usize = 64;

/// The shape of a prior.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Shape {
    /// `prior = "uniform"`: levels evenly spaced from `min` to `max`.
    Uniform,
    /// `prior = "log-uniform"`: levels evenly spaced in `ln`, `min > 0`.
    LogUniform,
}

/// One parameter's prior: its shape, range and number of levels (both ends among them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Prior {
    pub(crate) shape: Shape,
    pub(crate) min: f64,
    pub(crate) max: f64,
    pub(crate) levels: usize,
}

impl Prior {
    /// The prior of the table `value` at the field key `key`; errors are at `key.*`.
    fn parse(key: &str, table: &Table) -> Result<Self, TableError> {
        let at = |k: &str, m: String| TableError::at(k, m).within([Seg::Key(key.into())]);
        if let Some(k) = table
            .keys()
            .find(|k| !["prior", "min", "max", "levels"].contains(&k.as_str()))
        {
            return Err(at(
                k,
                "unknown key: a prior takes prior, min, max and levels".into(),
            ));
        }
        let shape = match table.get("prior") {
            Some(Value::String(s)) if s == "uniform" => Shape::Uniform,
            Some(Value::String(s)) if s == "log-uniform" => Shape::LogUniform,
            Some(Value::String(s)) => {
                return Err(at(
                    "prior",
                    format!("unknown prior \"{s}\"; known: uniform, log-uniform"),
                ));
            }
            Some(v) => {
                return Err(at(
                    "prior",
                    format!("must be a prior's name (a string), not a {}", type_name(v)),
                ));
            }
            None => {
                return Err(at(
                    "prior",
                    "missing: say which prior (uniform, log-uniform)".into(),
                ));
            }
        };
        let number = |k: &str| -> Result<f64, TableError> {
            match table.get(k) {
                Some(Value::Float(f)) => Ok(*f),
                Some(Value::Integer(i)) => Ok(*i as f64),
                Some(v) => Err(at(k, format!("must be a number, not a {}", type_name(v)))),
                None => Err(at(k, "missing".into())),
            }
        };
        let (min, max) = (number("min")?, number("max")?);
        if !min.is_finite() {
            return Err(at("min", format!("must be finite, got {min}")));
        }
        if !max.is_finite() {
            return Err(at("max", format!("must be finite, got {max}")));
        }
        if shape == Shape::LogUniform && !(min > 0.0) {
            return Err(at(
                "min",
                format!("must be > 0 for a log-uniform prior, got {min}"),
            ));
        }
        if !(min < max) {
            return Err(at("max", format!("must be > min = {min}, got {max}")));
        }
        let levels = match table.get("levels") {
            Some(Value::Integer(n)) => *n,
            Some(v) => {
                return Err(at(
                    "levels",
                    format!("must be a whole number, not a {}", type_name(v)),
                ));
            }
            None => return Err(at("levels", "missing".into())),
        };
        if !(2..=MAX_PRIOR_LEVELS as i64).contains(&levels) {
            return Err(at(
                "levels",
                format!("must be from 2 to {MAX_PRIOR_LEVELS}, got {levels}"),
            ));
        }
        Ok(Self {
            shape,
            min,
            max,
            levels: levels as usize,
        })
    }

    /// The levels, both ends included, evenly spaced (in `ln` for a log-uniform prior).
    pub(crate) fn axis(&self) -> Axis {
        let n = self.levels as f64 - 1.0;
        let values = match self.shape {
            Shape::Uniform => (0..self.levels)
                .map(|i| {
                    if i + 1 == self.levels {
                        self.max
                    } else {
                        self.min + (self.max - self.min) * i as f64 / n
                    }
                })
                .collect(),
            Shape::LogUniform => {
                let (a, b) = (seek_core::math::ln(self.min), seek_core::math::ln(self.max));
                (0..self.levels)
                    .map(|i| match i {
                        0 => self.min,
                        i if i + 1 == self.levels => self.max,
                        i => seek_core::math::exp(a + (b - a) * i as f64 / n),
                    })
                    .collect()
            }
        };
        Axis {
            values,
            log_spaced: self.shape == Shape::LogUniform,
        }
    }

    /// The prior as the world draws a truth from it.
    pub(crate) fn draw(&self) -> ParameterPrior {
        match self.shape {
            Shape::Uniform => ParameterPrior::Uniform {
                min: self.min,
                max: self.max,
            },
            Shape::LogUniform => ParameterPrior::LogUniform {
                min: self.min,
                max: self.max,
            },
        }
    }

    /// The prior as its table.
    fn to_table(self) -> Table {
        let mut t = Table::new();
        let name = match self.shape {
            Shape::Uniform => "uniform",
            Shape::LogUniform => "log-uniform",
        };
        t.insert("prior".into(), Value::String(name.into()));
        t.insert("min".into(), Value::Float(self.min));
        t.insert("max".into(), Value::Float(self.max));
        t.insert("levels".into(), Value::Integer(self.levels as i64));
        t
    }
}

/// The priors of a field table, by key (`PRIOR_KEYS` order).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct FieldPriors {
    pub(crate) release_rate: Option<Prior>,
    pub(crate) wind_angle: Option<Prior>,
}

impl FieldPriors {
    /// Whether any key has a prior.
    pub(crate) fn any(&self) -> bool {
        self.release_rate.is_some() || self.wind_angle.is_some()
    }

    fn get(&self, key: &str) -> Option<Prior> {
        match key {
            "release_rate" => self.release_rate,
            _ => self.wind_angle,
        }
    }

    /// The priors of `params`' prior keys whose value is a table; errors name the key.
    pub(crate) fn of(params: &Table) -> Result<Self, TableError> {
        let mut priors = Self::default();
        for key in PRIOR_KEYS {
            if let Some(Value::Table(t)) = params.get(key) {
                let p = Some(Prior::parse(key, t)?);
                match key {
                    "release_rate" => priors.release_rate = p,
                    _ => priors.wind_angle = p,
                }
            }
        }
        let count = |p: Option<Prior>| p.map_or(1, |p| p.levels);
        let total = count(priors.release_rate) * count(priors.wind_angle);
        if total > MAX_LEVELS {
            return Err(TableError::at(
                "wind_angle",
                format!(
                    "levels: {} x {} = {total} levels of release rate and wind angle, at most {MAX_LEVELS} together",
                    count(priors.release_rate),
                    count(priors.wind_angle)
                ),
            ));
        }
        Ok(priors)
    }

    /// `params` with each prior written back as its table (the resolved configuration).
    pub(crate) fn write_into(&self, params: &mut Table) {
        for key in PRIOR_KEYS {
            if let Some(p) = self.get(key) {
                params.insert(key.into(), Value::Table(p.to_table()));
            }
        }
    }
}

/// `spec` with the prior keys set to `(release_rate, wind_angle)`, each only where `priors`
/// has a prior on it.
pub(crate) fn at_level(spec: &ModelSpec, priors: FieldPriors, values: (f64, f64)) -> ModelSpec {
    let mut out = spec.clone();
    if priors.release_rate.is_some() {
        out.params
            .insert("release_rate".into(), Value::Float(values.0));
    }
    if priors.wind_angle.is_some() {
        out.params
            .insert("wind_angle".into(), Value::Float(values.1));
    }
    out
}

/// Builds the field of `spec` at `values` with `fields`; an unknown prior key is reported as
/// a parameter the field does not have.
pub(crate) fn field_at(
    fields: &Kinds<dyn Field>,
    spec: &ModelSpec,
    priors: FieldPriors,
    values: (f64, f64),
) -> Result<(Arc<dyn Field>, Table), TableError> {
    let level = at_level(spec, priors, values);
    match fields.build(&level.model, &level.params, &()) {
        Ok(built) => Ok((Arc::from(built.value), built.params)),
        Err(e) => {
            let key = match e.path.first() {
                Some(Seg::Key(k)) if PRIOR_KEYS.contains(&k.as_str()) => Some(k.clone()),
                _ => None,
            };
            match key {
                Some(k) if e.message.contains("unknown") && priors.get(&k).is_some() => {
                    Err(TableError::at(
                        &k,
                        format!(
                            "has a prior, but the field model \"{}\" has no parameter {k}",
                            spec.model
                        ),
                    ))
                }
                Some(k) if priors.get(&k).is_some() => Err(TableError::at(
                    &k,
                    format!(
                        "the prior's level {} is refused by the field: {}",
                        if k == "release_rate" {
                            values.0
                        } else {
                            values.1
                        },
                        e.message
                    ),
                )),
                _ => Err(e),
            }
        }
    }
}

/// The world's field at `(release_rate, wind_angle)` drawn per episode: `spec` built with
/// `fields` at those values, for the keys `priors` names.
pub(crate) fn world_field_at(
    fields: Kinds<dyn Field>,
    spec: ModelSpec,
    priors: FieldPriors,
) -> FieldAt {
    Arc::new(move |q, a| {
        field_at(&fields, &spec, priors, (q, a))
            .map(|(f, _)| f)
            .map_err(|e| e.to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prior(text: &str) -> Result<FieldPriors, TableError> {
        FieldPriors::of(&toml::from_str::<Table>(text).unwrap())
    }

    #[test]
    fn levels_are_evenly_spaced_with_both_ends() {
        let p = prior(
            "release_rate = { prior = \"log-uniform\", min = 0.1, max = 10.0, levels = 3 }\n\
             wind_angle = { prior = \"uniform\", min = -0.6, max = 0.6, levels = 5 }",
        )
        .unwrap();
        let q = p.release_rate.unwrap().axis();
        assert_eq!(q.values[0], 0.1);
        assert!((q.values[1] - 1.0).abs() < 1e-15);
        assert_eq!(q.values[2], 10.0);
        assert!(q.log_spaced);
        let w = p.wind_angle.unwrap().axis();
        for (got, want) in w.values.iter().zip([-0.6, -0.3, 0.0, 0.3, 0.6]) {
            assert!((got - want).abs() < 1e-15, "{got} vs {want}");
        }
        assert_eq!((w.values[0], w.values[4]), (-0.6, 0.6), "both ends exactly");
        assert!(!prior("release_rate = 2.0").unwrap().any());
    }

    #[test]
    fn bad_priors_name_the_key_and_the_value() {
        let cases = [
            (
                "release_rate = { prior = \"log-uniform\", min = 0.0, max = 10.0, levels = 3 }",
                "release_rate.min: must be > 0 for a log-uniform prior, got 0",
            ),
            (
                "release_rate = { prior = \"uniform\", min = 2.0, max = 2.0, levels = 3 }",
                "release_rate.max: must be > min = 2, got 2",
            ),
            (
                "wind_angle = { prior = \"uniform\", min = -1, max = 1, levels = 1 }",
                "wind_angle.levels: must be from 2 to 64, got 1",
            ),
            (
                "wind_angle = { prior = \"uniform\", min = -1, max = 1, levels = 100000 }",
                "wind_angle.levels: must be from 2 to 64, got 100000",
            ),
            (
                "wind_angle = { prior = \"normal\", min = -1, max = 1, levels = 3 }",
                "wind_angle.prior: unknown prior \"normal\"; known: uniform, log-uniform",
            ),
            (
                "wind_angle = { prior = \"uniform\", min = -1, max = 1, levels = 3, mean = 0 }",
                "wind_angle.mean: unknown key: a prior takes prior, min, max and levels",
            ),
            (
                "wind_angle = { prior = \"uniform\", max = 1, levels = 3 }",
                "wind_angle.min: missing",
            ),
            (
                "release_rate = { prior = \"uniform\", min = 1, max = 2, levels = 64 }\n\
                 wind_angle = { prior = \"uniform\", min = -1, max = 1, levels = 64 }",
                "wind_angle: levels: 64 x 64 = 4096 levels of release rate and wind angle, at most 1024 together",
            ),
        ];
        for (text, want) in cases {
            assert_eq!(prior(text).unwrap_err().to_string(), want, "{text}");
        }
    }
}
