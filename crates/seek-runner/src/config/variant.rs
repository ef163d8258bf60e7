//! One variant (a point of the sweep) validated: its keys deserialised, its scenario and
//! its policies built with the registry.

use serde::Deserialize;
use toml::{Table, Value};

use super::problem::{Problem, show};
use super::scenario::ScenarioParams;
use super::sweep::RawVariant;
use crate::experiment::{NamedPolicy, Variant};
use crate::registry::{Registry, Seg, from_table, type_name};

/// One variant's configuration as TOML reads it (the sweep already applied).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct VariantParams {
    pub(crate) name: String,
    episodes: u64,
    pub(crate) seed: u64,
    scenario: ScenarioParams,
    policies: Table,
}

/// Names that become folder and file names: letters, digits, `-`, `_` (and `.` inside).
fn check_name(key: &str, name: &str, dots: bool) -> Result<(), Problem> {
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

/// `message` without a leading `name ` (serde's messages may repeat the key the error
/// shows already).
fn strip_name(message: &str, name: &str) -> String {
    message
        .strip_prefix(name)
        .and_then(|m| m.strip_prefix(' '))
        .unwrap_or(message)
        .to_owned()
}

/// Deserialises one variant, naming the key of any error.
fn deserialize_variant(table: &Table) -> Result<VariantParams, Problem> {
    from_table(table).map_err(|e| {
        let mut path = e.path;
        // A list element is shown as part of its key (`scenario.grid`), not as `[0]`.
        while matches!(path.last(), Some(Seg::Index(_))) {
            path.pop();
        }
        match path.last() {
            None => Problem::new("config", e.message),
            Some(last) => {
                let last = match last {
                    Seg::Key(k) => k.clone(),
                    Seg::Index(_) => String::new(),
                };
                Problem::at(show(&path), path.clone(), strip_name(&e.message, &last))
            }
        }
    })
}

/// Validates one variant's policies with the registry.
fn build_policies(policies: &Table, registry: &Registry) -> Result<Vec<NamedPolicy>, Problem> {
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
        if !table.contains_key("kind") {
            return Err(Problem::new(
                format!("{key}.kind"),
                format!(
                    "missing: say which policy this is ({})",
                    registry.policies.names().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        let (kind, built) = registry
            .policies
            .build_tagged(table, registry)
            .map_err(|e| Problem::in_table(&key, e))?;
        let mut params = table.clone();
        params.remove("kind");
        out.push(NamedPolicy {
            name: name.clone(),
            kind,
            params,
            policy: built.value,
        });
    }
    Ok(out)
}

/// The most episodes a variant may ask for: a run lays out every job before it starts, and
/// fuzzing found that `episodes = 10^10` asked for half a terabyte there. A million episodes
/// per policy is days of simulation already (the largest committed configuration has 10^4).
pub(crate) const MAX_EPISODES: u64 = 1_000_000;

/// Validates one variant.
pub(crate) fn build_variant(
    raw: &RawVariant,
    registry: &Registry,
    base: &std::path::Path,
) -> Result<(VariantParams, Variant), Problem> {
    let params = deserialize_variant(&raw.table)?;
    check_name("name", &params.name, true)?;
    if params.episodes == 0 {
        return Err(Problem::new("episodes", "must be >= 1"));
    }
    if params.episodes > MAX_EPISODES {
        return Err(Problem::new(
            "episodes",
            format!("must be <= {MAX_EPISODES}, got {}", params.episodes),
        ));
    }
    if raw.label.is_empty() || raw.label.chars().any(char::is_control) {
        return Err(Problem::new(
            "scenario.label",
            "must be a non-empty label without control characters",
        ));
    }
    let (scenario, resolved) = params.scenario.validate_in(registry, base)?;
    let policies = build_policies(&params.policies, registry)?;
    if let Some(team) = scenario.team() {
        if let Some(p) = policies.iter().find(|p| !p.policy.can_plan_team()) {
            return Err(Problem::new(
                format!("policies.{}.kind", p.name),
                format!(
                    "\"{}\" cannot decide for a team, got scenario.robots = {}",
                    p.kind,
                    team.starts.len()
                ),
            ));
        }
    }
    let variant = Variant {
        label: raw.label.clone(),
        episodes: params.episodes,
        params: resolved,
        scenario,
        policies,
    };
    Ok((params, variant))
}

/// A `[scenario.field]` or `[scenario.sensor]` table without `model` is of the registry's
/// default model, and so is a missing one: a sweep over `scenario.field.wind` needs no
/// field table.
pub(crate) fn default_models(table: &mut Table, registry: &Registry) {
    let Some(Value::Table(scenario)) = table.get_mut("scenario") else {
        return;
    };
    for (key, default) in [
        ("field", registry.fields.default_name()),
        ("sensor", registry.sensors.default_name()),
    ] {
        let Some(default) = default else { continue };
        let entry = scenario
            .entry(key)
            .or_insert_with(|| Value::Table(Table::new()));
        if let Value::Table(t) = entry {
            t.entry("model")
                .or_insert_with(|| Value::String(default.to_owned()));
        }
    }
}
