//! One registry of named kinds: `name -> (description, constructor from a TOML table)`.
//!
//! A [`Kinds`] holds the entries of one extension point (field models, sensor models,
//! BLMPC reward terms, policy kinds). Each entry deserialises its table into its own
//! parameter type (with `deny_unknown_fields`), validates it once and returns the built
//! object with its parameters written out in full (defaults included), which is what the
//! resolved configuration records. Errors are [`TableError`]s: a path inside the table and
//! what is wrong, from which the configuration layer finds the file's line.

use std::fmt;
use std::sync::Arc;

use serde::Serialize;
use serde::de::DeserializeOwned;
use toml::{Table, Value};

use seek_core::ParamError;

/// One step of a path into a TOML document: a table key or a list element.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Seg {
    /// A table key.
    Key(String),
    /// A list element.
    Index(usize),
}

/// A table refused by a constructor: where inside the table, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TableError {
    /// The path inside the table (`[Key("alpha")]`; empty for the table as a whole).
    pub path: Vec<Seg>,
    /// What is wrong (`must be in (0, 1], got 2`).
    pub message: String,
}

impl TableError {
    /// An error at the key `key` of the table.
    #[must_use]
    pub fn at(key: &str, message: impl Into<String>) -> Self {
        Self {
            path: vec![Seg::Key(key.to_owned())],
            message: message.into(),
        }
    }

    /// The same error seen from a table that holds this one at `prefix`.
    #[must_use]
    pub fn within(mut self, prefix: impl IntoIterator<Item = Seg>) -> Self {
        let mut path: Vec<Seg> = prefix.into_iter().collect();
        path.append(&mut self.path);
        self.path = path;
        self
    }
}

impl From<ParamError> for TableError {
    /// The parameter's key is the path; the message is what it must be and what it is.
    fn from(e: ParamError) -> Self {
        let mut path = vec![Seg::Key(e.key.clone())];
        path.extend(e.index.map(Seg::Index));
        Self {
            path,
            message: e.reason(),
        }
    }
}

impl fmt::Display for TableError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, seg) in self.path.iter().enumerate() {
            match seg {
                Seg::Key(k) if i == 0 => write!(f, "{k}")?,
                Seg::Key(k) => write!(f, ".{k}")?,
                Seg::Index(n) => write!(f, "[{n}]")?,
            }
        }
        if !self.path.is_empty() {
            write!(f, ": ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for TableError {}

/// A TOML value's type, in words.
#[must_use]
pub fn type_name(v: &Value) -> &'static str {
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

/// The keys and indices of a deserialisation error's path, outermost first.
fn error_path(path: &serde_path_to_error::Path) -> Vec<Seg> {
    path.iter()
        .filter_map(|s| match s {
            serde_path_to_error::Segment::Map { key } => Some(Seg::Key(key.clone())),
            serde_path_to_error::Segment::Seq { index } => Some(Seg::Index(*index)),
            _ => None,
        })
        .collect()
}

/// The key a serde `missing field` message names (serde reports a missing key in its
/// message only, never in the error's path).
fn missing_field(message: &str) -> Option<&str> {
    message.strip_prefix("missing field `")?.split('`').next()
}

/// Deserialises `table` into `P`; an error names the key (unknown, missing or of the wrong
/// type) in its path.
///
/// # Errors
/// Unknown keys (when `P` denies them), missing keys and wrong types.
pub fn from_table<P: DeserializeOwned>(table: &Table) -> Result<P, TableError> {
    serde_path_to_error::deserialize(Value::Table(table.clone())).map_err(|e| {
        let message = e.inner().message().to_owned();
        let mut path = error_path(e.path());
        if let Some(field) = missing_field(&message) {
            path.push(Seg::Key(field.to_owned()));
        }
        TableError { path, message }
    })
}

/// `params` written out as a table (every key, defaults included).
fn to_table<P: Serialize>(params: &P) -> Result<Table, TableError> {
    match Value::try_from(params) {
        Ok(Value::Table(t)) => Ok(t),
        Ok(other) => Err(TableError {
            path: Vec::new(),
            message: format!("parameters must be a table, not a {}", type_name(&other)),
        }),
        Err(e) => Err(TableError {
            path: Vec::new(),
            message: format!("parameters that cannot be written back: {e}"),
        }),
    }
}

/// What a constructor returns: the object and its parameters in full.
#[derive(Debug)]
pub struct Built<T: ?Sized> {
    /// The validated object.
    pub value: Box<T>,
    /// Its parameters as they resolve (defaults filled in), without the name key.
    pub params: Table,
}

/// A constructor from a table, given the registry's context `C`.
type Build<T, C> = dyn Fn(&Table, &C) -> Result<Built<T>, TableError> + Send + Sync;

/// One named entry.
struct Entry<T: ?Sized, C: ?Sized> {
    name: String,
    description: String,
    build: Arc<Build<T, C>>,
}

impl<T: ?Sized, C: ?Sized> Clone for Entry<T, C> {
    fn clone(&self) -> Self {
        Self {
            name: self.name.clone(),
            description: self.description.clone(),
            build: Arc::clone(&self.build),
        }
    }
}

/// The registered kinds of one extension point, by name, in registration order.
///
/// `T` is what the entries build (`dyn Field`, `dyn Policy`, ...), `C` what a constructor
/// is given besides its table (the policy's parameters for a reward term, the whole
/// [`Registry`](super::Registry) for a policy, which may look up its terms there).
///
/// # Example
/// ```
/// use std::sync::Arc;
/// use seek_core::ParamError;
/// use seek_runner::registry::Kinds;
///
/// #[derive(Debug, serde::Serialize, serde::Deserialize)]
/// #[serde(deny_unknown_fields)]
/// struct Gain { gain: f64 }
///
/// let kinds: Kinds<f64> = Kinds::new("gain", "model").with(
///     "gain",
///     "a number that must be positive",
///     |p: Gain, _: &()| {
///         if p.gain > 0.0 { Ok(Box::new(p.gain)) } else { Err(ParamError::new("gain", p.gain, "must be > 0")) }
///     },
/// );
/// let table: toml::Table = toml::from_str("gain = 2.0")?;
/// assert_eq!(*kinds.build("gain", &table, &())?.value, 2.0);
/// let bad: toml::Table = toml::from_str("gain = -1.0")?;
/// assert_eq!(kinds.build("gain", &bad, &()).unwrap_err().to_string(), "gain: must be > 0, got -1");
/// assert!(kinds.build("loss", &table, &()).unwrap_err().message.contains("known: gain (a number"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Kinds<T: ?Sized, C: ?Sized = ()> {
    what: &'static str,
    tag: &'static str,
    default: Option<String>,
    entries: Vec<Entry<T, C>>,
}

impl<T: ?Sized, C: ?Sized> Clone for Kinds<T, C> {
    fn clone(&self) -> Self {
        Self {
            what: self.what,
            tag: self.tag,
            default: self.default.clone(),
            entries: self.entries.clone(),
        }
    }
}

impl<T: ?Sized, C: ?Sized> fmt::Debug for Kinds<T, C> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Kinds")
            .field("what", &self.what)
            .field("default", &self.default)
            .field(
                "names",
                &self.entries.iter().map(|e| &e.name).collect::<Vec<_>>(),
            )
            .finish()
    }
}

impl<T: ?Sized + 'static, C: ?Sized + 'static> Kinds<T, C> {
    /// No entries. `what` names the extension point in messages (`"field model"`); `tag`
    /// is the key that names an entry in a configuration (`"model"`, `"kind"`, `"term"`).
    #[must_use]
    pub fn new(what: &'static str, tag: &'static str) -> Self {
        Self {
            what,
            tag,
            default: None,
            entries: Vec::new(),
        }
    }

    /// Registers `name`: its table deserialises into `P` (give `P` `deny_unknown_fields`),
    /// `build` validates it once into the object. Replaces an entry of the same name.
    pub fn register<P>(
        &mut self,
        name: &str,
        description: &str,
        build: impl Fn(P, &C) -> Result<Box<T>, ParamError> + Send + Sync + 'static,
    ) where
        P: DeserializeOwned + Serialize,
    {
        self.register_table(name, description, move |table, context| {
            let params: P = from_table(table)?;
            let resolved = to_table(&params)?;
            let value = build(params, context)?;
            Ok(Built {
                value,
                params: resolved,
            })
        });
    }

    /// Registers `name` with a constructor that reads its table itself (for parameters
    /// that hold other registries' entries, such as BLMPC's `terms`). Replaces an entry of
    /// the same name.
    pub fn register_table(
        &mut self,
        name: &str,
        description: &str,
        build: impl Fn(&Table, &C) -> Result<Built<T>, TableError> + Send + Sync + 'static,
    ) {
        self.entries.retain(|e| e.name != name);
        self.entries.push(Entry {
            name: name.to_owned(),
            description: description.to_owned(),
            build: Arc::new(build),
        });
    }

    /// With `name` registered, as [`Kinds::register`].
    #[must_use]
    pub fn with<P>(
        mut self,
        name: &str,
        description: &str,
        build: impl Fn(P, &C) -> Result<Box<T>, ParamError> + Send + Sync + 'static,
    ) -> Self
    where
        P: DeserializeOwned + Serialize,
    {
        self.register(name, description, build);
        self
    }

    /// The entry a table without the tag key is of (`model = "plume"` for fields).
    pub fn set_default(&mut self, name: &str) {
        self.default = Some(name.to_owned());
    }

    /// The default entry's name, if there is one.
    #[must_use]
    pub fn default_name(&self) -> Option<&str> {
        self.default.as_deref()
    }

    /// What the entries are, in messages (`"field model"`).
    #[must_use]
    pub fn what(&self) -> &'static str {
        self.what
    }

    /// The key that names an entry in a table (`"model"`).
    #[must_use]
    pub fn tag(&self) -> &'static str {
        self.tag
    }

    /// The names, in registration order.
    pub fn names(&self) -> impl Iterator<Item = &str> + '_ {
        self.entries.iter().map(|e| e.name.as_str())
    }

    /// `(name, description)` of every entry, in registration order.
    pub fn entries(&self) -> impl Iterator<Item = (&str, &str)> + '_ {
        self.entries
            .iter()
            .map(|e| (e.name.as_str(), e.description.as_str()))
    }

    /// Whether `name` is registered.
    #[must_use]
    pub fn contains(&self, name: &str) -> bool {
        self.entries.iter().any(|e| e.name == name)
    }

    /// `plume (turbulent plume), exponential (...)`: the entries for a message.
    #[must_use]
    pub fn listing(&self) -> String {
        if self.entries.is_empty() {
            return "none".into();
        }
        self.entries
            .iter()
            .map(|e| format!("{} ({})", e.name, e.description))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// Builds the entry `name` from `params` (the table without the tag key).
    ///
    /// # Errors
    /// An unknown name (at the tag key, listing the registered ones), or the entry's
    /// errors.
    pub fn build(&self, name: &str, params: &Table, context: &C) -> Result<Built<T>, TableError> {
        match self.entries.iter().find(|e| e.name == name) {
            Some(entry) => (entry.build)(params, context),
            None => Err(TableError::at(
                self.tag,
                format!(
                    "unknown {} \"{name}\"; known: {}",
                    self.what,
                    self.listing()
                ),
            )),
        }
    }

    /// Reads the tag key of `table` (or takes the default) and builds that entry from the
    /// rest; returns the name with what was built.
    ///
    /// # Errors
    /// A missing or non-string tag, an unknown name, or the entry's errors.
    pub fn build_tagged(
        &self,
        table: &Table,
        context: &C,
    ) -> Result<(String, Built<T>), TableError> {
        let mut params = table.clone();
        let name = match params.remove(self.tag) {
            Some(Value::String(name)) => name,
            Some(other) => {
                return Err(TableError::at(
                    self.tag,
                    format!("must be a string, not a {}", type_name(&other)),
                ));
            }
            None => match &self.default {
                Some(d) => d.clone(),
                None => {
                    return Err(TableError::at(
                        self.tag,
                        format!(
                            "missing: say which {} this is ({})",
                            self.what,
                            self.listing()
                        ),
                    ));
                }
            },
        };
        let built = self.build(&name, &params, context)?;
        Ok((name, built))
    }
}
