//! The configuration text with its spans, to find the line of a key after the fact.

use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::ConfigError;
use crate::registry::Seg;

/// A parsed TOML document that can say on which line a key (or a list element) is.
pub(crate) struct Document<'a> {
    text: &'a str,
    origin: String,
    root: Spanned<DeTable<'a>>,
}

impl<'a> Document<'a> {
    /// Parses `text` (named `origin` in errors) into its values and its spans.
    ///
    /// # Errors
    /// A TOML syntax error, with its line.
    pub(crate) fn parse(text: &'a str, origin: &str) -> Result<(Self, toml::Table), ConfigError> {
        let syntax = |e: toml::de::Error| ConfigError {
            origin: origin.to_owned(),
            line: e.span().map(|s| line_at(text, s.start)),
            key: None,
            value: None,
            message: e.message().trim().replace('\n', " "),
        };
        let root = DeTable::parse(text).map_err(syntax)?;
        let table: toml::Table = toml::from_str(text).map_err(syntax)?;
        Ok((
            Self {
                text,
                origin: origin.to_owned(),
                root,
            },
            table,
        ))
    }

    /// Where the document came from.
    pub(crate) fn origin(&self) -> &str {
        &self.origin
    }

    /// The line of the deepest part of `path` that the document holds: the key itself, or
    /// the closest table above it (a key left to its default has no line of its own).
    pub(crate) fn line_of(&self, path: &[Seg]) -> Option<usize> {
        let mut offset = None;
        // `None` is the root table.
        let mut current: Option<&DeValue<'_>> = None;
        for seg in path {
            let next = match seg {
                Seg::Key(k) => {
                    let table = match current {
                        None => Some(self.root.get_ref()),
                        Some(v) => v.as_table(),
                    };
                    table
                        .and_then(|t| t.iter().find(|(key, _)| key.get_ref().as_ref() == k))
                        .map(|(key, v)| (key.span().start, v))
                }
                Seg::Index(i) => current
                    .and_then(DeValue::as_array)
                    .and_then(|a| a.get(*i))
                    .map(|item| (item.span().start, item)),
            };
            let Some((at, value)) = next else { break };
            offset = Some(at);
            current = Some(value.get_ref());
        }
        offset.map(|o| line_at(self.text, o))
    }
}

/// The 1-based line of byte `offset`.
fn line_at(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(path: &str) -> Vec<Seg> {
        path.split('.').map(|k| Seg::Key(k.to_owned())).collect()
    }

    #[test]
    fn finds_keys_tables_and_list_elements() {
        let text = "name = \"x\"\n\n[scenario]\ngrid = [5, 5]\n\n[scenario.field]\nwind = [0.0, 1.0]\n\n[sweep]\n\"scenario.start\" = [\n  [0, 0],\n  [1, 1],\n]\n";
        let (doc, table) = Document::parse(text, "t.toml").unwrap();
        assert!(table.contains_key("sweep"));
        assert_eq!(doc.line_of(&keys("name")), Some(1));
        assert_eq!(doc.line_of(&keys("scenario")), Some(3));
        assert_eq!(doc.line_of(&keys("scenario.grid")), Some(4));
        assert_eq!(doc.line_of(&keys("scenario.field")), Some(6));
        assert_eq!(doc.line_of(&keys("scenario.field.wind")), Some(7));
        // A key left to its default: the closest table above it.
        assert_eq!(doc.line_of(&keys("scenario.field.lifetime")), Some(6));
        assert_eq!(doc.line_of(&keys("scenario.stay")), Some(3));
        let element = [
            Seg::Key("sweep".into()),
            Seg::Key("scenario.start".into()),
            Seg::Index(1),
        ];
        assert_eq!(doc.line_of(&element), Some(12));
        assert_eq!(doc.line_of(&keys("nothing")), None);
    }

    #[test]
    fn syntax_errors_have_a_line() {
        let e = Document::parse("a = 1\nb = = 2\n", "bad.toml")
            .err()
            .unwrap();
        assert_eq!(e.line, Some(2));
        assert!(!e.message.contains('\n'));
    }
}
