//! A configuration given from Python, a path or a dict, validated into an [`Experiment`].
//!
//! A dict is the TOML document as Python values (tables as dicts, arrays as lists); it is
//! written out as TOML and validated exactly as a file is, so both give the same
//! experiment and the same errors, naming the key and the value. A dict's errors carry no
//! line: the TOML text is made here, not written by the user.

use std::path::PathBuf;

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use seek_runner::{Experiment, Overrides, Registry, load_experiment, parse_experiment};

use crate::errors::{ConfigError, runner_error};

/// How a dict configuration is named in errors.
const DICT_ORIGIN: &str = "<dict>";

/// The policy kinds a configuration may name.
pub(crate) fn registry() -> Registry {
    Registry::standard()
}

/// Validates `config` (a path or a dict) with the command line's `--episodes` and `--seed`.
pub(crate) fn experiment(config: &Bound<'_, PyAny>, overrides: Overrides) -> PyResult<Experiment> {
    let py = config.py();
    let registry = registry();
    if let Ok(dict) = config.cast::<PyDict>() {
        let table: toml::Table = pythonize::depythonize(dict.as_any())
            .map_err(|e| ConfigError::new_err(format!("{DICT_ORIGIN}: {e}")))?;
        let text = toml::to_string(&table)
            .map_err(|e| ConfigError::new_err(format!("{DICT_ORIGIN}: {e}")))?;
        return py
            .detach(|| parse_experiment(&text, DICT_ORIGIN, overrides, &registry))
            .map_err(|e| match e {
                seek_runner::Error::Config(mut c) => {
                    c.line = None;
                    runner_error(py, &seek_runner::Error::Config(c))
                }
                e => runner_error(py, &e),
            });
    }
    let path: PathBuf = config.extract().map_err(|_| {
        let kind = config
            .get_type()
            .name()
            .map_or_else(|_| "?".to_owned(), |n| n.to_string());
        PyTypeError::new_err(format!(
            "config must be a path (str or os.PathLike) or a dict, got {kind}"
        ))
    })?;
    py.detach(|| load_experiment(&path, overrides, &registry))
        .map_err(|e| runner_error(py, &e))
}
