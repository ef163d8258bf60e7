//! A refused value before it is located in the document: its key, its path and why.

use crate::registry::{Seg, TableError};

/// A refused value: its key as shown, its path (to find its line and value) and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Problem {
    /// The key as shown (`scenario.start`, `policies.b.terms[1].lambda`,
    /// `sweep."scenario.grid"[1]`).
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

    /// A constructor's error about the table at `table` (a dotted key such as
    /// `scenario.field`). A list element is shown as part of its key (`scenario.grid`, not
    /// `scenario.grid[0]`) unless a key follows it (`terms[1].lambda`).
    pub(crate) fn in_table(table: &str, error: TableError) -> Self {
        let mut path: Vec<Seg> = table.split('.').map(|k| Seg::Key(k.to_owned())).collect();
        path.extend(error.path);
        while matches!(path.last(), Some(Seg::Index(_))) {
            path.pop();
        }
        Self {
            key: show(&path),
            path,
            message: error.message,
        }
    }
}

/// `a.b[1].c`: a path as a key.
pub(crate) fn show(path: &[Seg]) -> String {
    let mut out = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) if out.is_empty() => out.push_str(k),
            Seg::Key(k) => {
                out.push('.');
                out.push_str(k);
            }
            Seg::Index(i) => out.push_str(&format!("[{i}]")),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_show_list_elements_only_inside() {
        let e = TableError {
            path: vec![Seg::Key("wind".into()), Seg::Index(0)],
            message: "must be finite, got NaN".into(),
        };
        let p = Problem::in_table("scenario.field", e);
        assert_eq!(p.key, "scenario.field.wind");
        assert_eq!(p.path.len(), 3);
        let e = TableError::at("lambda", "must be >= 0")
            .within([Seg::Key("terms".into()), Seg::Index(1)]);
        assert_eq!(
            Problem::in_table("policies.b", e).key,
            "policies.b.terms[1].lambda"
        );
    }
}
