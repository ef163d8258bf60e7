//! A model named in a configuration with its parameters: `[scenario.field]` and
//! `[scenario.sensor]` as TOML, the resolved configuration and trace files hold them.

use std::fmt;

use serde::de::{self, Deserializer};
use serde::ser::{SerializeMap, Serializer};
use serde::{Deserialize, Serialize};
use toml::{Table, Value};

/// A model by name and its parameters: `model = "plume"` and the plume's keys.
///
/// Written out (in `experiment.json` and trace files) as one object, `model` first, then
/// the parameters as they resolved (every key, defaults included): the form the closed
/// `FieldSpec`/`SensorSpec` enums had, so files written before the registries read the
/// same.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    /// The registered name (`plume`, `poisson`, or an embedding crate's).
    pub model: String,
    /// The parameters, without `model`.
    pub params: Table,
}

impl ModelSpec {
    /// `model` with no parameters given (every key at its default).
    #[must_use]
    pub fn named(model: &str) -> Self {
        Self {
            model: model.to_owned(),
            params: Table::new(),
        }
    }

    /// The table as a configuration writes it: the parameters with `model`.
    #[must_use]
    pub fn to_table(&self) -> Table {
        let mut table = Table::new();
        table.insert("model".into(), Value::String(self.model.clone()));
        table.extend(self.params.clone());
        table
    }
}

impl Serialize for ModelSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut map = s.serialize_map(Some(self.params.len() + 1))?;
        map.serialize_entry("model", &self.model)?;
        for (k, v) in &self.params {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for ModelSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let mut params = Table::deserialize(d)?;
        match params.remove("model") {
            Some(Value::String(model)) => Ok(Self { model, params }),
            Some(other) => Err(de::Error::invalid_type(
                unexpected(&other),
                &"a model name (a string)",
            )),
            None => Err(de::Error::missing_field("model")),
        }
    }
}

fn unexpected(v: &Value) -> de::Unexpected<'_> {
    match v {
        Value::String(s) => de::Unexpected::Str(s),
        Value::Integer(i) => de::Unexpected::Signed(*i),
        Value::Float(f) => de::Unexpected::Float(*f),
        Value::Boolean(b) => de::Unexpected::Bool(*b),
        Value::Array(_) => de::Unexpected::Seq,
        Value::Table(_) => de::Unexpected::Map,
        Value::Datetime(_) => de::Unexpected::Other("a date"),
    }
}

impl fmt::Display for ModelSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_and_writes_the_closed_enums_json() {
        // What a trace file of the closed `FieldSpec` enum holds.
        let old = r#"{"model":"plume","release_rate":1.0,"lifetime":2500.0,"diffusivity":1.0,"wind":[0.0,1.0],"sensor_size":1.0}"#;
        let spec: ModelSpec = serde_json::from_str(old).unwrap();
        assert_eq!(spec.model, "plume");
        assert_eq!(spec.params["lifetime"].as_float(), Some(2500.0));
        assert_eq!(serde_json::to_string(&spec).unwrap(), old);
        let sensor: ModelSpec =
            serde_json::from_str(r#"{"model":"truncated","dt":1.0,"categories":3}"#).unwrap();
        assert_eq!(sensor.params["categories"].as_integer(), Some(3));
        assert!(serde_json::from_str::<ModelSpec>(r#"{"dt":1.0}"#).is_err());
        assert!(serde_json::from_str::<ModelSpec>(r#"{"model":3}"#).is_err());
        assert_eq!(
            ModelSpec::named("poisson").to_table()["model"].as_str(),
            Some("poisson")
        );
    }
}
