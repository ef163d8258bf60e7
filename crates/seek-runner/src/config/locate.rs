//! Finding a refused value in the document: the line it is written on and its value.

use toml::{Table, Value};

use super::document::Document;
use super::problem::Problem;
use super::sweep::{Assignment, RawVariant};
use crate::ConfigError;
use crate::registry::Seg;

/// The value at `path` in `table`, if there is one.
pub(crate) fn value_at<'t>(table: &'t Table, path: &[Seg]) -> Option<&'t Value> {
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

fn document_sweep_value(document: &Table, a: &Assignment) -> Option<Value> {
    document
        .get("sweep")?
        .as_table()?
        .get(&a.key)?
        .as_array()?
        .get(a.index)
        .cloned()
}

/// Locates `problem` (found in `variant`, or in the document when `variant` is `None`).
pub(crate) fn locate(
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
