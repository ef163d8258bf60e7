//! The one parameter error of the workspace: a key, its value and what it must be.

use std::fmt;

/// A parameter out of its range, found by a `validate()` (or a constructor that checks).
///
/// Every crate of the workspace returns this type from its parameter checks, so the layer
/// that knows where the parameters came from (the runner, with its TOML file) can attach the
/// path and line from [`key`](Self::key) without reading the message back. `key` is the
/// name of the parameter inside its own table (`diffusivity`, not
/// `scenario.field.diffusivity`); `index` is set when the value is one element of a list
/// (`wind[0]`).
///
/// Displays as `KEY must be ..., got VALUE`:
///
/// ```
/// use seek_core::ParamError;
///
/// let e = ParamError::new("diffusivity", -1.0, "must be > 0");
/// assert_eq!(e.to_string(), "diffusivity must be > 0, got -1");
/// let e = ParamError::new("wind", f64::NAN, "must be finite").at_index(1);
/// assert_eq!(e.to_string(), "wind[1] must be finite, got NaN");
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamError {
    /// The parameter's key in its table, as a configuration writes it.
    pub key: String,
    /// The element of a list parameter, if the error is about one element.
    pub index: Option<usize>,
    /// The offending value, printed.
    pub value: String,
    /// What the value must be (`"must be in (0, 1]"`).
    pub expected: String,
}

impl ParamError {
    /// `key` holds `value`, which is not what `expected` says.
    #[must_use]
    pub fn new(
        key: impl Into<String>,
        value: impl fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        Self {
            key: key.into(),
            index: None,
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// The same error about element `index` of the list `key`.
    #[must_use]
    pub fn at_index(mut self, index: usize) -> Self {
        self.index = Some(index);
        self
    }

    /// What is wrong without the key: `must be > 0, got -1`.
    #[must_use]
    pub fn reason(&self) -> String {
        format!("{}, got {}", self.expected, self.value)
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.key)?;
        if let Some(i) = self.index {
            write!(f, "[{i}]")?;
        }
        write!(f, " {}", self.reason())
    }
}

impl std::error::Error for ParamError {}
