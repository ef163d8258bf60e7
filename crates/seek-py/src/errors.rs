//! The package's exceptions, and the workspace's errors turned into them.
//!
//! Each exception's message is the one the `seek` binary prints after `seek: error: `, so a
//! configuration error names the file, the line, the key and the value in both.

use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    seek,
    ConfigError,
    PyValueError,
    "A configuration that cannot be run. `str(e)` is the command line's message \
     (`FILE:LINE: KEY = VALUE: why`); the parts are the attributes `origin`, `line`, `key`, \
     `value` and `message` (None where unknown)."
);
pyo3::create_exception!(
    seek,
    PlanError,
    PyValueError,
    "A plan that is empty, leaves the grid, or takes a step the motion model does not allow."
);
pyo3::create_exception!(
    seek,
    SeekError,
    PyRuntimeError,
    "An episode that could not go on, or any other failure of a run."
);

/// A configuration error as [`ConfigError`], its parts as attributes.
pub(crate) fn config_error(py: Python<'_>, e: &seek_runner::ConfigError) -> PyErr {
    let err = ConfigError::new_err(e.to_string());
    let value = err.value(py);
    // Setting an attribute of a fresh exception does not fail.
    let _ = value.setattr("origin", &e.origin);
    let _ = value.setattr("key", e.key.as_deref());
    let _ = value.setattr("value", e.value.as_deref());
    let _ = value.setattr("message", &e.message);
    let _ = value.setattr("line", e.line);
    err
}

/// A policy's error as an exception: an invalid plan is a [`PlanError`].
pub(crate) fn policy_error(e: &seek_policy::Error) -> PyErr {
    match e {
        seek_policy::Error::InvalidPlan(_) => PlanError::new_err(e.to_string()),
        _ => SeekError::new_err(e.to_string()),
    }
}

/// A simulator's error as an exception.
pub(crate) fn sim_error(e: &seek_sim::Error) -> PyErr {
    match e {
        seek_sim::Error::Policy(p) => policy_error(p),
        seek_sim::Error::Grid(seek_core::Error::OutsideGrid { .. }) => {
            PlanError::new_err(e.to_string())
        }
        _ => SeekError::new_err(e.to_string()),
    }
}

/// A runner's error as an exception: [`ConfigError`], `FileNotFoundError` or `OSError` for
/// files, [`PlanError`] for an episode stopped by an invalid plan, [`SeekError`] otherwise.
pub(crate) fn runner_error(py: Python<'_>, e: &seek_runner::Error) -> PyErr {
    match e {
        seek_runner::Error::Config(c) => config_error(py, c),
        seek_runner::Error::Io { cause, .. } if cause.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(e.to_string())
        }
        seek_runner::Error::Io { .. } => PyOSError::new_err(e.to_string()),
        seek_runner::Error::Episode { cause, .. }
            if matches!(
                **cause,
                seek_sim::Error::Policy(seek_policy::Error::InvalidPlan(_))
            ) =>
        {
            PlanError::new_err(e.to_string())
        }
        _ => SeekError::new_err(e.to_string()),
    }
}
