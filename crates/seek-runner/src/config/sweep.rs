//! `[sweep]`: the Cartesian product over dotted keys, one labelled variant per point.
//!
//! Each key of `[sweep]` is a dotted path into the configuration (`"scenario.field.wind"`)
//! and each value a list. The variants are every combination of one element per key, the
//! first key varying slowest. An element is set at its key; an element that is a table, set
//! where the configuration already has a table, is merged into it key by key (recursively),
//! so one list can change several parameters together:
//!
//! ```toml
//! [sweep]
//! "scenario" = [
//!   { label = "no-wind", source = [15, 85], start = [85, 15], field = { wind = [0.0, 0.0] } },
//!   { label = "wind", source = [50, 10], start = [85, 95], field = { wind = [0.0, 1.0] } },
//! ]
//! ```
//!
//! A variant's label is its `scenario.label` when the sweep sets one, else made of one
//! `name=value` part per swept key (`wind=[0,1]`), after the base `scenario.label` if any.

use toml::{Table, Value};

use super::problem::Problem;
use crate::registry::{Seg, type_name};

/// Top-level keys a sweep may not change: they name and seed the whole run.
const FIXED: [&str; 3] = ["name", "seed", "sweep"];

/// One swept key's value in one variant, remembered so errors can point at it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Assignment {
    /// The key as written in `[sweep]`.
    pub(crate) key: String,
    /// Its dotted parts.
    pub(crate) path: Vec<String>,
    /// Which element of the key's list.
    pub(crate) index: usize,
}

/// A point of the sweep: the whole configuration with the swept values in place.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RawVariant {
    /// Its label (also written to `scenario.label` in `table`).
    pub(crate) label: String,
    /// The merged configuration, without `[sweep]`.
    pub(crate) table: Table,
    /// The swept values it got.
    pub(crate) assignments: Vec<Assignment>,
}

fn sweep_problem(key: &str, index: Option<usize>, message: impl Into<String>) -> Problem {
    let mut path = vec![Seg::Key("sweep".into()), Seg::Key(key.into())];
    let mut shown = format!("sweep.\"{key}\"");
    if let Some(i) = index {
        path.push(Seg::Index(i));
        shown.push_str(&format!("[{i}]"));
    }
    Problem::at(shown, path, message)
}

/// Merges `over` into `base`: tables key by key, recursively; anything else replaces.
pub(crate) fn deep_merge(base: &mut Value, over: Value) {
    match (base, over) {
        (Value::Table(b), Value::Table(o)) => {
            for (k, v) in o {
                match b.get_mut(&k) {
                    Some(existing) => deep_merge(existing, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, o) => *b = o,
    }
}

/// Sets `value` at `path` in `table`, creating tables on the way and merging tables.
fn assign(table: &mut Table, key: &str, path: &[String], value: Value) -> Result<(), Problem> {
    let (last, parents) = path
        .split_last()
        .expect("a sweep key has at least one part");
    let mut at = table;
    for (depth, part) in parents.iter().enumerate() {
        let entry = at
            .entry(part.clone())
            .or_insert_with(|| Value::Table(Table::new()));
        at = match entry {
            Value::Table(t) => t,
            other => {
                return Err(sweep_problem(
                    key,
                    None,
                    format!(
                        "{} is a {}, not a table",
                        path[..=depth].join("."),
                        type_name(other)
                    ),
                ));
            }
        };
    }
    match at.get_mut(last) {
        Some(existing) => deep_merge(existing, value),
        None => {
            at.insert(last.clone(), value);
        }
    }
    Ok(())
}

/// A value written compactly for a label: `0`, `1.5`, `plume`, `[0,1]`.
fn compact(value: &Value) -> String {
    match value {
        Value::String(s) => s.clone(),
        Value::Integer(i) => i.to_string(),
        Value::Float(f) => f.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::Datetime(d) => d.to_string(),
        Value::Array(a) => format!("[{}]", a.iter().map(compact).collect::<Vec<_>>().join(",")),
        Value::Table(t) => format!(
            "{{{}}}",
            t.iter()
                .map(|(k, v)| format!("{k}={}", compact(v)))
                .collect::<Vec<_>>()
                .join(",")
        ),
    }
}

/// The `scenario.label` a swept element sets, if any.
fn element_label(path: &[String], value: &Value) -> Option<String> {
    let mut v = value;
    // Walk from the element's key down to `scenario.label`.
    let target = ["scenario", "label"];
    let depth = path.len();
    if depth > target.len() || path.iter().zip(target).any(|(p, t)| p != t) {
        return None;
    }
    for part in &target[depth..] {
        v = v.as_table()?.get(*part)?;
    }
    v.as_str().map(str::to_owned)
}

/// The label part of one swept element.
fn label_part(key: &str, path: &[String], index: usize, value: &Value) -> String {
    if let Some(label) = element_label(path, value) {
        return label;
    }
    let name = path.last().map_or(key, String::as_str);
    match value {
        Value::Table(_) => format!("{name}#{index}"),
        v => format!("{name}={}", compact(v)),
    }
}

/// Expands `[sweep]` over `base` (the configuration without its `sweep` key).
///
/// Without a sweep there is one variant, labelled by `scenario.label` or `"default"`.
///
/// # Errors
/// A sweep that is not a table of non-empty lists, a key that a sweep may not change, a key
/// that runs through a value that is not a table, or two variants with the same label.
pub(crate) fn expand(base: &Table, sweep: Option<&Value>) -> Result<Vec<RawVariant>, Problem> {
    let base_label = base
        .get("scenario")
        .and_then(Value::as_table)
        .and_then(|s| s.get("label"))
        .and_then(Value::as_str)
        .map(str::to_owned);
    let Some(sweep) = sweep else {
        let label = base_label.unwrap_or_else(|| "default".to_owned());
        return Ok(vec![with_label(base.clone(), label, Vec::new())]);
    };
    let Some(sweep) = sweep.as_table() else {
        return Err(Problem::new(
            "sweep",
            format!(
                "must be a table of dotted keys and lists, not a {}",
                type_name(sweep)
            ),
        ));
    };
    let mut axes: Vec<(String, Vec<String>, &Vec<Value>)> = Vec::new();
    for (key, values) in sweep {
        let path: Vec<String> = key.split('.').map(str::to_owned).collect();
        if path.iter().any(String::is_empty) {
            return Err(sweep_problem(key, None, "is not a dotted key"));
        }
        if FIXED.contains(&path[0].as_str()) {
            return Err(sweep_problem(
                key,
                None,
                format!("{} cannot be swept: it names the whole run", path[0]),
            ));
        }
        let Some(list) = values.as_array() else {
            return Err(sweep_problem(
                key,
                None,
                format!("must be a list of values, not a {}", type_name(values)),
            ));
        };
        if list.is_empty() {
            return Err(sweep_problem(key, None, "must not be an empty list"));
        }
        axes.push((key.clone(), path, list));
    }
    if axes.is_empty() {
        return Err(Problem::new("sweep", "has no keys"));
    }
    let count: usize = axes.iter().map(|(_, _, l)| l.len()).product();
    let mut variants: Vec<RawVariant> = Vec::with_capacity(count);
    for n in 0..count {
        // Mixed radix, the first key slowest.
        let mut rest = n;
        let mut picks = vec![0usize; axes.len()];
        for (i, (_, _, list)) in axes.iter().enumerate().rev() {
            picks[i] = rest % list.len();
            rest /= list.len();
        }
        let mut table = base.clone();
        let mut parts: Vec<String> = base_label.iter().cloned().collect();
        let mut assignments = Vec::with_capacity(axes.len());
        for ((key, path, list), &index) in axes.iter().zip(&picks) {
            let value = list[index].clone();
            parts.push(label_part(key, path, index, &value));
            assign(&mut table, key, path, value)?;
            assignments.push(Assignment {
                key: key.clone(),
                path: path.clone(),
                index,
            });
        }
        let label = parts.join(" ");
        if let Some(other) = variants.iter().find(|v| v.label == label) {
            let first = other
                .assignments
                .iter()
                .map(|a| format!("{}[{}]", a.key, a.index))
                .collect::<Vec<_>>()
                .join(", ");
            return Err(Problem::new(
                "sweep",
                format!(
                    "two variants are both labelled \"{label}\" ({first} and another); give each a scenario.label"
                ),
            ));
        }
        variants.push(with_label(table, label, assignments));
    }
    Ok(variants)
}

fn with_label(mut table: Table, label: String, assignments: Vec<Assignment>) -> RawVariant {
    if let Some(Value::Table(s)) = table.get_mut("scenario") {
        s.insert("label".into(), Value::String(label.clone()));
    }
    RawVariant {
        label,
        table,
        assignments,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> (Table, Option<Value>) {
        let mut t: Table = toml::from_str(text).unwrap();
        let sweep = t.remove("sweep");
        (t, sweep)
    }

    #[test]
    fn no_sweep_is_one_default_variant() {
        let (t, s) = parse("[scenario]\ngrid = [3, 3]");
        let v = expand(&t, s.as_ref()).unwrap();
        assert_eq!(v.len(), 1);
        assert_eq!(v[0].label, "default");
        assert_eq!(v[0].table["scenario"]["label"].as_str(), Some("default"));
    }

    #[test]
    fn product_first_key_slowest_with_generated_labels() {
        let (t, s) = parse(
            "[scenario]\ngrid = [3, 3]\n[sweep]\n\"scenario.field.wind\" = [[0.0, 0.0], [0.0, 1.5]]\n\"scenario.max_time\" = [10, 20, 30]\n",
        );
        let v = expand(&t, s.as_ref()).unwrap();
        let labels: Vec<&str> = v.iter().map(|v| v.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "wind=[0,0] max_time=10",
                "wind=[0,0] max_time=20",
                "wind=[0,0] max_time=30",
                "wind=[0,1.5] max_time=10",
                "wind=[0,1.5] max_time=20",
                "wind=[0,1.5] max_time=30",
            ]
        );
        assert_eq!(v[4].table["scenario"]["max_time"].as_integer(), Some(20));
        assert_eq!(
            v[4].table["scenario"]["field"]["wind"],
            toml::Value::Array(vec![0.0.into(), 1.5.into()])
        );
        assert_eq!(v[4].assignments[1].index, 1);
    }

    #[test]
    fn table_elements_merge_and_name_the_variant() {
        let (t, s) = parse(
            "[scenario]\ngrid = [3, 3]\nstart = [0, 0]\n[scenario.field]\nmodel = \"plume\"\nlifetime = 9.0\n[sweep]\nscenario = [{ label = \"a\", field = { wind = [0.0, 1.0] } }, { label = \"b\", start = [1, 1] }]\n",
        );
        let v = expand(&t, s.as_ref()).unwrap();
        assert_eq!((v[0].label.as_str(), v[1].label.as_str()), ("a", "b"));
        let a = &v[0].table["scenario"];
        assert_eq!(a["field"]["lifetime"].as_float(), Some(9.0));
        assert_eq!(a["field"]["model"].as_str(), Some("plume"));
        assert!(a["field"].get("wind").is_some());
        assert_eq!(a["start"][0].as_integer(), Some(0));
        assert_eq!(v[1].table["scenario"]["start"][0].as_integer(), Some(1));
        assert!(v[1].table["scenario"]["field"].get("wind").is_none());
    }

    #[test]
    fn bad_sweeps_are_refused() {
        let err = |text: &str| {
            let (t, s) = parse(text);
            expand(&t, s.as_ref()).unwrap_err()
        };
        let e = err("[scenario]\ngrid = [3, 3]\n[sweep]\n\"scenario.grid.x\" = [3, 4]\n");
        assert_eq!(e.key, "sweep.\"scenario.grid.x\"");
        assert!(
            e.message.contains("scenario.grid is a list, not a table"),
            "{}",
            e.message
        );
        // Both elements are tables without labels: `scenario#0`, `scenario#1` are distinct.
        let ok = parse(
            "[scenario]\ngrid = [3, 3]\n[sweep]\nscenario = [{ stay = true }, { stay = false }]\n",
        );
        let v = expand(&ok.0, ok.1.as_ref()).unwrap();
        assert_eq!(v[1].label, "scenario#1");
        let e = err(
            "[scenario]\ngrid = [3, 3]\n[sweep]\nscenario = [{ label = \"x\" }, { label = \"x\" }]\n",
        );
        assert!(e.message.contains("both labelled \"x\""), "{}", e.message);
        let e = err("[sweep]\nseed = [1, 2]\n");
        assert!(e.message.contains("cannot be swept"));
        let e = err("[sweep]\n\"scenario.stay\" = []\n");
        assert!(e.message.contains("empty"));
        let e = err("[sweep]\n\"scenario.stay\" = true\n");
        assert!(e.message.contains("list"));
    }
}
