"""Bayesian source seeking from Python.

A robot looks for the source of a plume from noisy measurements; ``seek`` runs the
workspace's policies (BLMPC, infotaxis, space-aware infotaxis, ...) and simulator at Rust
speed:

- :func:`run` plays every episode of a configuration (a TOML path or a dict) and returns
  the records of ``episodes.jsonl``; :func:`dataframe` makes them a ``pandas.DataFrame``;
- :class:`Episode` steps one episode: by its policy, by a plan, or by a policy written in
  Python, with the posterior as a NumPy array;
- :func:`check` validates a configuration, :func:`kinds` lists the names it may use.

Errors are exceptions: :class:`ConfigError` (a ``ValueError``) names the file, the line, the
key and the value, as the command line does; :class:`PlanError` (a ``ValueError``) an
invalid plan; :class:`SeekError` (a ``RuntimeError``) anything else.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Dict, Iterable, List

from ._seek import (
    ConfigError,
    Episode,
    PlanError,
    SeekError,
    State,
    check,
    kinds,
    run,
)

if TYPE_CHECKING:
    import pandas

__all__ = [
    "ConfigError",
    "Episode",
    "PlanError",
    "SeekError",
    "State",
    "check",
    "dataframe",
    "kinds",
    "run",
]


def dataframe(records: Iterable[Dict[str, Any]]) -> "pandas.DataFrame":
    """The records of :func:`run` as a ``pandas.DataFrame``, one row per episode.

    Cells become two columns each (``start_x``, ``start_y``, ``source_x``, ``source_y``);
    every other field of ``episodes.jsonl`` is a column of its own name. pandas is only
    needed for this function (``pip install pandas``); ``ImportError`` says so otherwise.
    """
    try:
        import pandas
    except ImportError as e:
        raise ImportError(
            "seek.dataframe needs pandas, which is optional: pip install pandas"
        ) from e
    rows: List[Dict[str, Any]] = list(records)
    return pandas.json_normalize(rows, sep="_")
