//! Python bindings of `seek`: the extension module `seek._seek`, which the Python package
//! `seek` (under `python/`) re-exports.
//!
//! - `run`: `seek.run`, `seek.check` and `seek.kinds`, whole experiments as the command
//!   line runs them, on the runner's library API;
//! - `config`: a configuration from Python, a path or a dict;
//! - `errors`: the exceptions, with the command line's messages.
//!
//! Every call that runs Rust for long releases the GIL. The module is built by maturin
//! (`pip install crates/seek-py`); see `docs/python.md`.

mod config;
mod episode;
mod errors;
mod run;
mod state;

use pyo3::prelude::*;

/// Bayesian source seeking, from Python (the extension module of the package `seek`).
#[pymodule]
fn _seek(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ConfigError", py.get_type::<errors::ConfigError>())?;
    m.add("PlanError", py.get_type::<errors::PlanError>())?;
    m.add("SeekError", py.get_type::<errors::SeekError>())?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::check, m)?)?;
    m.add_function(wrap_pyfunction!(run::kinds, m)?)?;
    m.add_class::<state::State>()?;
    m.add_class::<episode::Episode>()?;
    Ok(())
}
