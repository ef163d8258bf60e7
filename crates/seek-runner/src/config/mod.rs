//! Experiment configurations (SPEC section 9): TOML in, a validated [`Experiment`] out.
//!
//! One validation step, complete before any episode runs: the document is parsed (syntax
//! errors carry their line), `[sweep]` is expanded into variants, each variant is
//! deserialised with `deny_unknown_fields` everywhere and then validated into the
//! simulator's scenario and the policies of the [`Registry`]. Every error names the key,
//! its value and the line of the document where the key (or the swept value) is written.

mod document;
mod scenario;
mod sweep;

use std::path::Path;

use serde::Deserialize;
use toml::{Table, Value};

pub use scenario::{InitialMeasurementParam, ScenarioParams, SourceParam, StartParam};

use crate::experiment::{Experiment, NamedPolicy, Variant};
use crate::registry::{Registry, path_keys, unknown_field};
use crate::{ConfigError, Error, Result};
use document::Document;
use sweep::RawVariant;

/// One step of a path into the document.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Seg {
    /// A table key.
    Key(String),
    /// A list element.
    Index(usize),
}

/// A refused value before it is located in the document: its key and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Problem {
    /// The key as shown (`scenario.start`, `sweep."scenario.grid"[1]`).
    pub(crate) key: String,
    /// Its path, to find its line and value.
    pub(crate) path: Vec<Seg>,
    /// What is wrong.
    pub(crate) message: String,
}

impl Problem {
    /// A problem at a dotted key.
    pub(crate) fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        let key = key.into();
        let path = key.split('.').map(|k| Seg::Key(k.to_owned())).collect();
        Self {
            key,
            path,
            message: message.into(),
        }
    }

    /// A problem at an explicit path, shown as `key`.
    pub(crate) fn at(key: impl Into<String>, path: Vec<Seg>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            path,
            message: message.into(),
        }
    }
}

/// Values the command line sets over the file's (`--episodes`, `--seed`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Overrides {
    /// Episodes per (scenario, policy), for every variant.
    pub episodes: Option<u64>,
    /// The master seed.
    pub seed: Option<u64>,
}

/// One variant's configuration as TOML reads it (the sweep already applied).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VariantParams {
    name: String,
    episodes: u64,
    seed: u64,
    scenario: ScenarioParams,
    policies: Table,
}

/// Names that become folder and file names: letters, digits, `-`, `_` (and `.` inside).
fn check_name(key: &str, name: &str, dots: bool) -> std::result::Result<(), Problem> {
    let ok = !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_' || (dots && c == '.'));
    if ok {
        Ok(())
    } else {
        Err(Problem::new(
            key,
            "must be a non-empty name of letters, digits, '-' and '_'",
        ))
    }
}

/// `message` without a leading `name ` (lower crates start messages with the key's name,
/// which the error shows already).
fn strip_name(message: &str, name: &str) -> String {
    message
        .strip_prefix(name)
        .and_then(|m| m.strip_prefix(' '))
        .unwrap_or(message)
        .to_owned()
}

/// The key a serde `missing field` message names.
fn missing_field(message: &str) -> Option<&str> {
    message.strip_prefix("missing field `")?.split('`').next()
}

/// A deserialisation error as (dotted path, message).
fn deserialize_error(table: &Table) -> Option<(Vec<String>, String)> {
    let e =
        serde_path_to_error::deserialize::<_, VariantParams>(Value::Table(table.clone())).err()?;
    let message = e.inner().message().to_owned();
    let mut path = path_keys(e.path());
    // serde_path_to_error puts an unknown key in the path, except inside an internally
    // tagged enum (`[scenario.field]`), and never a missing one.
    if let Some(field) = unknown_field(&message).or_else(|| missing_field(&message)) {
        if path.last().map(String::as_str) != Some(field) {
            path.push(field.to_owned());
        }
    }
    Some((path, message))
}

/// Inside an internally tagged table (`[scenario.field]`, `[scenario.sensor]`) serde loses
/// the key of a wrong value; find it by leaving out one key at a time.
fn culprit(table: &Table, path: &[String], message: &str) -> Option<String> {
    let keys: Vec<Seg> = path.iter().map(|k| Seg::Key(k.clone())).collect();
    let inner = value_at(table, &keys)?.as_table()?;
    inner.keys().find_map(|k| {
        let mut trial = table.clone();
        let mut t = &mut trial;
        for p in path {
            t = t.get_mut(p)?.as_table_mut()?;
        }
        t.remove(k);
        // Leaving out the culprit removes the error (or uncovers another); leaving out a
        // required key (the `model` tag) only makes one of its own.
        match deserialize_error(&trial) {
            Some((p, m)) if p == path && m == message => None,
            Some((_, m)) if missing_field(&m).is_some() => None,
            _ => Some(k.clone()),
        }
    })
}

/// Deserialises one variant, naming the key of any error.
fn deserialize_variant(table: &Table) -> std::result::Result<VariantParams, Problem> {
    let Some((mut path, message)) = deserialize_error(table) else {
        return Ok(
            serde_path_to_error::deserialize(Value::Table(table.clone()))
                .expect("deserialised once already"),
        );
    };
    if unknown_field(&message).is_none() && missing_field(&message).is_none() {
        if let Some(k) = culprit(table, &path, &message) {
            path.push(k);
        }
    }
    // A list element is shown as part of its key (`scenario.grid`), not as `.0`.
    while path.last().is_some_and(|p| p.parse::<usize>().is_ok()) {
        path.pop();
    }
    if path.is_empty() {
        return Err(Problem::new("config", message));
    }
    let last = path.last().cloned().unwrap_or_default();
    Err(Problem::new(path.join("."), strip_name(&message, &last)))
}

/// Validates one variant's policies with the registry.
fn build_policies(
    policies: &Table,
    registry: &Registry,
) -> std::result::Result<Vec<NamedPolicy>, Problem> {
    if policies.is_empty() {
        return Err(Problem::new(
            "policies",
            "must name at least one policy ([policies.NAME] with a kind)",
        ));
    }
    let mut out = Vec::with_capacity(policies.len());
    for (name, value) in policies {
        let key = format!("policies.{name}");
        check_name(&key, name, false)?;
        let Some(table) = value.as_table() else {
            return Err(Problem::new(
                key,
                format!("must be a table, not a {}", type_name(value)),
            ));
        };
        let mut params = table.clone();
        let kind = match params.remove("kind") {
            Some(Value::String(k)) => k,
            Some(other) => {
                return Err(Problem::new(
                    format!("{key}.kind"),
                    format!("must be a string, not a {}", type_name(&other)),
                ));
            }
            None => {
                return Err(Problem::new(
                    format!("{key}.kind"),
                    format!(
                        "missing: say which policy this is ({})",
                        registry.kinds().collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
        };
        let policy = registry
            .build(&kind, params.clone())
            .map_err(|p| match p.key {
                Some(k) => Problem::new(format!("{key}.{k}"), p.message),
                None => Problem::new(key.clone(), p.message),
            })?;
        out.push(NamedPolicy {
            name: name.clone(),
            kind,
            params,
            policy,
        });
    }
    Ok(out)
}

/// Validates one variant.
fn build_variant(
    raw: &RawVariant,
    registry: &Registry,
) -> std::result::Result<(VariantParams, Variant), Problem> {
    let params = deserialize_variant(&raw.table)?;
    check_name("name", &params.name, true)?;
    if params.episodes == 0 {
        return Err(Problem::new("episodes", "must be >= 1"));
    }
    if raw.label.is_empty() || raw.label.chars().any(char::is_control) {
        return Err(Problem::new(
            "scenario.label",
            "must be a non-empty label without control characters",
        ));
    }
    let scenario = params.scenario.validate()?;
    let policies = build_policies(&params.policies, registry)?;
    let variant = Variant {
        label: raw.label.clone(),
        episodes: params.episodes,
        params: params.scenario.clone(),
        scenario,
        policies,
    };
    Ok((params, variant))
}

/// A TOML value's type, in words.
pub(crate) fn type_name(v: &Value) -> &'static str {
    match v {
        Value::String(_) => "string",
        Value::Integer(_) => "number (integer)",
        Value::Float(_) => "number (float)",
        Value::Boolean(_) => "boolean",
        Value::Datetime(_) => "date",
        Value::Array(_) => "list",
        Value::Table(_) => "table",
    }
}

/// The value at `path` in `table`, if there is one.
fn value_at<'t>(table: &'t Table, path: &[Seg]) -> Option<&'t Value> {
    let (first, rest) = path.split_first()?;
    let Seg::Key(k) = first else { return None };
    let mut v = table.get(k)?;
    for seg in rest {
        v = match seg {
            Seg::Key(k) => v.as_table()?.get(k)?,
            Seg::Index(i) => v.as_array()?.get(*i)?,
        };
    }
    Some(v)
}

/// Whether `value` holds the path `rest`.
fn holds(value: &Value, rest: &[Seg]) -> bool {
    let mut v = value;
    for seg in rest {
        let next = match seg {
            Seg::Key(k) => v.as_table().and_then(|t| t.get(k)),
            Seg::Index(i) => v.as_array().and_then(|a| a.get(*i)),
        };
        match next {
            Some(n) => v = n,
            None => return false,
        }
    }
    true
}

/// Locates `problem` (found in `variant`, or in the document when `variant` is `None`).
fn locate(
    doc: &Document<'_>,
    document: &Table,
    variant: Option<&RawVariant>,
    problem: Problem,
) -> ConfigError {
    let keys: Vec<&str> = problem
        .path
        .iter()
        .map_while(|s| match s {
            Seg::Key(k) => Some(k.as_str()),
            Seg::Index(_) => None,
        })
        .collect();
    let mut line_path = problem.path.clone();
    let value;
    if let Some(v) = variant {
        value = value_at(&v.table, &problem.path);
        // A value set by the sweep is written in the sweep: point there.
        let from_sweep = v.assignments.iter().rev().find_map(|a| {
            let inside = a.path.len() <= keys.len()
                && a.path.iter().zip(&keys).all(|(p, k)| p == k)
                && holds(
                    &document_sweep_value(document, a)?,
                    &problem.path[a.path.len()..],
                );
            let created = a.path.len() > keys.len()
                && a.path.iter().zip(&keys).all(|(p, k)| p == k)
                && value_at(document, &problem.path).is_none();
            (inside || created).then(|| {
                let mut p = vec![
                    Seg::Key("sweep".into()),
                    Seg::Key(a.key.clone()),
                    Seg::Index(a.index),
                ];
                if inside {
                    p.extend(problem.path[a.path.len()..].iter().cloned());
                }
                p
            })
        });
        if let Some(p) = from_sweep {
            line_path = p;
        }
    } else {
        value = value_at(document, &problem.path);
    }
    let value = value
        .map(ToString::to_string)
        .filter(|v| v.len() <= 80 && !v.contains('\n'));
    ConfigError {
        origin: doc.origin().to_owned(),
        line: doc.line_of(&line_path),
        key: Some(problem.key),
        value,
        message: problem.message,
    }
}

fn document_sweep_value(document: &Table, a: &sweep::Assignment) -> Option<Value> {
    document
        .get("sweep")?
        .as_table()?
        .get(&a.key)?
        .as_array()?
        .get(a.index)
        .cloned()
}

/// Parses and validates a configuration held in `text`; `origin` names it in errors.
///
/// # Errors
/// [`Error::Config`] naming the file, line, key and value.
pub fn parse_experiment(
    text: &str,
    origin: &str,
    overrides: Overrides,
    registry: &Registry,
) -> Result<Experiment> {
    let (doc, document) = Document::parse(text, origin)?;
    let mut base = document.clone();
    let sweep = base.remove("sweep");
    let raws =
        sweep::expand(&base, sweep.as_ref()).map_err(|p| locate(&doc, &document, None, p))?;
    let mut variants = Vec::with_capacity(raws.len());
    let mut first: Option<VariantParams> = None;
    for mut raw in raws {
        default_models(&mut raw.table);
        if let Some(n) = overrides.episodes {
            raw.table
                .insert("episodes".into(), Value::Integer(clamp_i64(n)));
        }
        if let Some(s) = overrides.seed {
            raw.table
                .insert("seed".into(), Value::Integer(clamp_i64(s)));
        }
        let (params, variant) =
            build_variant(&raw, registry).map_err(|p| locate(&doc, &document, Some(&raw), p))?;
        if first.is_none() {
            first = Some(params);
        }
        variants.push(variant);
    }
    let first = first.expect("a sweep has at least one variant");
    // A seed above i64::MAX cannot be written in TOML; `--seed` may give one.
    let seed = overrides.seed.unwrap_or(first.seed);
    Ok(Experiment::new(first.name, seed, variants))
}

/// The `model` of a default spec (`"plume"`, `"poisson"`).
fn default_model<T: serde::Serialize + Default>() -> Option<Value> {
    Value::try_from(T::default()).ok()?.get("model").cloned()
}

/// A `[scenario.field]` or `[scenario.sensor]` table without `model` is of the default
/// model, as a missing table is: so a sweep over `scenario.field.wind` needs no field table.
fn default_models(table: &mut Table) {
    let Some(Value::Table(scenario)) = table.get_mut("scenario") else {
        return;
    };
    for (key, model) in [
        ("field", default_model::<seek_field::FieldSpec>()),
        ("sensor", default_model::<seek_field::SensorSpec>()),
    ] {
        if let (Some(Value::Table(t)), Some(m)) = (scenario.get_mut(key), model) {
            t.entry("model").or_insert(m);
        }
    }
}

fn clamp_i64(n: u64) -> i64 {
    i64::try_from(n).unwrap_or(i64::MAX)
}

/// Reads and validates the configuration file at `path`.
///
/// # Errors
/// The file cannot be read, or [`Error::Config`].
pub fn load_experiment(
    path: &Path,
    overrides: Overrides,
    registry: &Registry,
) -> Result<Experiment> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_experiment(&text, &path.display().to_string(), overrides, registry)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::registry::build_from;

    #[derive(Debug)]
    struct Still;

    impl seek_policy::Policy for Still {
        fn plan(
            &self,
            s: &seek_policy::SearchState<'_>,
            _: &mut dyn rand::Rng,
        ) -> seek_policy::Result<seek_policy::Plan> {
            Ok(seek_policy::Plan::new(vec![s.robot]))
        }
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct StillParams {
        #[serde(default)]
        alpha: f64,
    }

    fn registry() -> Registry {
        Registry::empty().with("still", |t| {
            build_from(t, |p: StillParams| {
                if (0.0..=1.0).contains(&p.alpha) {
                    Ok(Still)
                } else {
                    Err(format!("alpha must be in [0, 1], got {}", p.alpha))
                }
            })
        })
    }

    const BASE: &str = r#"name = "t"
episodes = 2
seed = 5

[scenario]
grid = [9, 7]
start = [0, 0]
source = [8, 6]

[scenario.field]
model = "plume"
wind = [0.0, 0.0]

[policies.a]
kind = "still"

[policies.b]
kind = "still"
alpha = 0.5
"#;

    fn parse(text: &str) -> Result<Experiment> {
        parse_experiment(text, "t.toml", Overrides::default(), &registry())
    }

    fn config_error(text: &str) -> ConfigError {
        match parse(text) {
            Err(Error::Config(e)) => *e,
            other => panic!("expected a configuration error, got {other:?}"),
        }
    }

    #[test]
    fn a_plain_configuration_has_one_default_variant() {
        let e = parse(BASE).unwrap();
        assert_eq!((e.name.as_str(), e.seed), ("t", 5));
        assert_eq!(e.variants.len(), 1);
        let v = &e.variants[0];
        assert_eq!((v.label.as_str(), v.episodes), ("default", 2));
        let names: Vec<&str> = v.policies.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["a", "b"], "policies keep the file's order");
        assert_eq!(e.jobs().len(), 4);
        assert_eq!(v.scenario.model().grid().width(), 9);
    }

    #[test]
    fn overrides_replace_episodes_and_seed() {
        let o = Overrides {
            episodes: Some(7),
            seed: Some(u64::MAX),
        };
        let e = parse_experiment(BASE, "t.toml", o, &registry()).unwrap();
        assert_eq!((e.variants[0].episodes, e.seed), (7, u64::MAX));
    }

    #[test]
    fn sweeps_make_labelled_variants() {
        let text = format!(
            "{BASE}\n[sweep]\n\"scenario.field.wind\" = [[0.0, 0.0], [0.0, 1.0]]\n\"policies.b.alpha\" = [0.1, 0.9]\n"
        );
        let e = parse(&text).unwrap();
        let labels: Vec<&str> = e.variants.iter().map(|v| v.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "wind=[0,0] alpha=0.1",
                "wind=[0,0] alpha=0.9",
                "wind=[0,1] alpha=0.1",
                "wind=[0,1] alpha=0.9"
            ]
        );
        assert_eq!(
            e.variants[3].policies[1].params["alpha"].as_float(),
            Some(0.9)
        );
        let resolved = e.resolved();
        assert_eq!(resolved["variants"][2]["label"], "wind=[0,1] alpha=0.1");
        assert_eq!(
            resolved["variants"][2]["scenario"]["field"]["wind"],
            serde_json::json!([0.0, 1.0])
        );
        let layout = crate::Layout::from_resolved(&resolved).unwrap();
        assert_eq!(layout, e.layout());
    }

    #[test]
    fn errors_name_file_line_key_and_value() {
        let e = config_error(&BASE.replace("grid = [9, 7]", "grid = [9, 7]\ncolour = 3"));
        assert_eq!(
            (e.line, e.key.as_deref(), e.value.as_deref()),
            (Some(7), Some("scenario.colour"), Some("3"))
        );
        assert!(
            e.to_string()
                .starts_with("t.toml:7: scenario.colour = 3: unknown field")
        );
        let e = config_error(&BASE.replace("episodes = 2", "episodes = \"two\""));
        assert_eq!((e.line, e.key.as_deref()), (Some(2), Some("episodes")));
        assert!(e.message.contains("invalid type"), "{}", e.message);
        let e = config_error(&BASE.replace("start = [0, 0]", "start = [9, 0]"));
        assert_eq!(
            e.to_string(),
            "t.toml:7: scenario.start = [9, 0]: must be a cell of the 9 x 7 grid"
        );
        let e = config_error(&BASE.replace("alpha = 0.5", "alpha = 2"));
        assert_eq!(
            e.to_string(),
            "t.toml:19: policies.b.alpha = 2: must be in [0, 1], got 2"
        );
        let e = config_error(&BASE.replace("wind = [0.0, 0.0]", "wind = [0.0, \"x\"]"));
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(12), Some("scenario.field.wind"))
        );
        let e = config_error(&BASE.replace("kind = \"still\"\n\n", "kind = \"walk\"\n\n"));
        assert_eq!(e.key.as_deref(), Some("policies.a.kind"));
        assert!(e.message.contains("known kinds: still"));
        let e = config_error(&BASE.replace("name = \"t\"", "name = \"../t\""));
        assert_eq!(e.key.as_deref(), Some("name"));
    }

    #[test]
    fn errors_in_swept_values_point_into_the_sweep() {
        let text = format!("{BASE}\n[sweep]\n\"scenario.start\" = [\n  [0, 1],\n  [0, 99],\n]\n");
        let e = config_error(&text);
        assert_eq!(e.key.as_deref(), Some("scenario.start"));
        assert_eq!(e.value.as_deref(), Some("[0, 99]"));
        assert_eq!(e.line, Some(24), "the line of the second element: {e}");
        let text = format!(
            "{BASE}\n[sweep]\nscenario = [\n  {{ label = \"x\" }},\n  {{ label = \"y\", field = {{ lifetime = -1.0 }} }},\n]\n"
        );
        let e = config_error(&text);
        assert_eq!(e.key.as_deref(), Some("scenario.field.lifetime"));
        assert_eq!(e.line, Some(24), "{e}");
        // A base value merged under a swept table is found in the base.
        let text = format!(
            "{}\n[sweep]\nscenario = [{{ label = \"x\" }}, {{ label = \"y\" }}]\n",
            BASE.replace("[9, 7]", "[0, 7]")
        );
        let e = config_error(&text);
        assert_eq!((e.key.as_deref(), e.line), (Some("scenario.grid"), Some(6)));
    }

    #[test]
    fn field_and_sensor_tables_default_their_model() {
        let text = format!("{BASE}\n[sweep]\n\"scenario.sensor.dt\" = [1.0, 2.0]\n")
            .replace("model = \"plume\"\n", "");
        let e = parse(&text).unwrap();
        assert_eq!(
            e.variants[1].params.sensor,
            seek_field::SensorSpec::Poisson { dt: 2.0 }
        );
        assert!(matches!(
            e.variants[0].params.field,
            seek_field::FieldSpec::Plume(_)
        ));
    }

    #[test]
    fn missing_pieces_are_named() {
        let e = config_error(&BASE.replace("seed = 5\n", ""));
        assert_eq!(e.key.as_deref(), Some("seed"));
        assert!(e.message.contains("missing"), "{e}");
        let no_policies = BASE.split("[policies.a]").next().unwrap();
        let e = config_error(no_policies);
        assert_eq!(e.key.as_deref(), Some("policies"));
        let e = config_error(&BASE.replace("[policies.b]\nkind = \"still\"\n", "[policies.b]\n"));
        assert_eq!(e.key.as_deref(), Some("policies.b.kind"));
    }
}
