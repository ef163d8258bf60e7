"""Typed stubs of the extension module ``seek._seek`` (re-exported by ``seek``)."""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

Cell = Tuple[int, int]
"""A grid cell ``(x, y)``; arrays of the grid are indexed ``array[y, x]``."""

Config = Union[str, "os.PathLike[str]", Mapping[str, Any]]
"""A TOML configuration's path, or the same document as a dict."""

Record = Dict[str, Any]
"""One episode's record: the keys of ``episodes.jsonl`` (``scenario``, ``policy``,
``episode``, ``seed``, ``trajectory_length``, ``moves``, ``measurements``, ``search_time``,
``found``, ``final_entropy``, ``wall_us``, ``start`` and ``source`` as ``{"x", "y"}``,
``world_seed``, ``run_seed``, ``unproven_plans``)."""

Plan = Sequence[Cell]
"""The cells to step through before the next measurement, each one move from the one
before (the first from the robot's cell)."""

class ConfigError(ValueError):
    """A configuration that cannot be run; ``str(e)`` is the command line's message
    (``FILE:LINE: KEY = VALUE: why``)."""

    origin: Optional[str]
    """The file as given, or ``<dict>``."""
    line: Optional[int]
    """The 1-based line of the offending key (None for a dict)."""
    key: Optional[str]
    """The dotted key, such as ``policies.blmpc.alpha``."""
    value: Optional[str]
    """The offending value as TOML writes it."""
    message: Optional[str]
    """What is wrong."""

class PlanError(ValueError):
    """A plan that is empty, leaves the grid or takes a step the motion model forbids."""

class SeekError(RuntimeError):
    """An episode that could not go on, or any other failure of a run."""

def run(
    config: Config,
    episodes: Optional[int] = None,
    seed: Optional[int] = None,
    threads: Optional[int] = None,
) -> List[Record]:
    """Runs every episode of a configuration and returns their records.

    ``episodes`` and ``seed`` replace the configuration's (``seek run --episodes --seed``);
    ``threads`` is the number of worker threads (default: one per core). The records equal
    the lines of the command line's ``episodes.jsonl`` in every field but ``wall_us``, in
    canonical order (scenarios, then policies, then episodes). The GIL is released while
    episodes run; Ctrl-C stops the run between episodes (``KeyboardInterrupt``).

    Raises ``ConfigError`` for a bad configuration, ``FileNotFoundError`` for a missing
    file, ``SeekError`` for an episode that fails.
    """

def check(config: Config) -> Dict[str, Any]:
    """Validates a configuration and says what it runs, as ``seek check``:
    ``{"name", "seed", "episodes", "scenarios": [{"label", "episodes", "policies":
    [{"name", "kind"}]}]}``. Raises ``ConfigError``."""

def kinds() -> Dict[str, List[str]]:
    """The names a configuration may use, by registry, in registration order: ``"field"``
    (``[scenario.field] model = ...``), ``"sensor"``, ``"term"`` (BLMPC's ``terms``) and
    ``"policy"`` (``[policies.NAME] kind = ...``), ``"world"``
    (``[scenario.world] kind = ...``)."""

class State:
    """What the robot knows when it decides: the argument of a policy written in Python.
    A copy; arrays have shape ``(H, W)`` and are indexed ``[y, x]``."""

    @property
    def posterior(self) -> npt.NDArray[np.float64]:
        """The posterior over the source's cell, after the latest measurement."""
    @property
    def visits(self) -> npt.NDArray[np.uint32]:
        """Visits of every cell so far, the current cell included."""
    @property
    def position(self) -> Cell:
        """The robot's cell, where the latest measurement was taken."""
    @property
    def successors(self) -> List[Cell]:
        """The cells one step reaches, in the motion model's tie-breaking order."""
    @property
    def grid(self) -> Tuple[int, int]:
        """The grid's ``(width, height)``."""
    @property
    def steps(self) -> int:
        """Steps taken so far."""
    @property
    def measurements(self) -> int:
        """Measurements taken so far."""
    @property
    def budget_left(self) -> Optional[float]:
        """Simulated seconds left before the episode's time limit."""
    @property
    def move_time(self) -> float:
        """Seconds per step."""
    @property
    def measurement_time(self) -> float:
        """Seconds per measurement."""
    @property
    def detection(self) -> float:
        """Probability of finding the source on arriving in its cell."""
    @property
    def seed(self) -> int:
        """Drawn from the episode's policy stream for this decision: seed a generator with
        it (``numpy.random.default_rng(state.seed)``) for repeatable random choices."""

PythonPolicy = Callable[[State], Plan]
"""A policy written in Python: from what the robot knows to a plan."""

class Episode:
    """One episode of a configuration, stepped from Python.

    ``scenario`` is a label of the configuration's sweep (needed if it has several);
    ``policy`` the name of one of its ``[policies.NAME]`` (needed if it has several): the
    episode draws the random streams the command line gives that (scenario, policy,
    episode), and ``step()`` asks that policy by default, so stepping to the end gives the
    record ``seek.run`` gives. ``seed`` replaces the configuration's.

    ``config`` may be another ``Episode``: the new one shares its validated experiment and
    the model's likelihood tables, which an episode's first steps fill (about 10 ms on a
    53 x 53 grid), instead of validating and filling them again; its scenario and policy are
    the defaults, and ``seed`` cannot be given. Stepping many episodes one by one, make each
    from the first.
    """

    def __init__(
        self,
        config: Union[Config, Episode],
        scenario: Optional[str] = None,
        policy: Optional[str] = None,
        episode: int = 0,
        seed: Optional[int] = None,
    ) -> None: ...
    def step(self, policy: Optional[PythonPolicy] = None) -> bool:
        """One decision: plan, execute the plan, measure where it ends. ``policy`` None
        asks the configured policy (without the GIL); a callable is asked instead. Returns
        whether the episode is over. The callable's exception, or ``PlanError`` for an
        invalid plan, stops the episode and is raised."""
    def execute(self, plan: Plan) -> bool:
        """Executes ``plan``, then measures where it ends; returns whether the episode is
        over. ``PlanError`` for an invalid plan, which stops the episode."""
    def run(self, policy: Optional[PythonPolicy] = None) -> Dict[str, Any]:
        """Steps until the episode is over (as ``step``) and returns ``result``; Ctrl-C
        interrupts it between decisions."""
    def state(self) -> State:
        """What a policy would see now (its ``seed`` is 0)."""
    @property
    def posterior(self) -> npt.NDArray[np.float64]:
        """The posterior over the source's cell, shape ``(H, W)``, a copy."""
    @property
    def position(self) -> Cell:
        """The robot's cell."""
    @property
    def source(self) -> Cell:
        """The true source's cell (which no policy sees)."""
    @property
    def done(self) -> bool:
        """Whether the source is found or a limit (time, steps) is reached."""
    @property
    def result(self) -> Dict[str, Any]:
        """The metrics so far (final once ``done``): ``trajectory_length``, ``moves``,
        ``measurements``, ``search_time``, ``found``, ``final_entropy``, ``wall_us``,
        ``start``, ``source``, ``unproven_plans``."""
    @property
    def trajectory(self) -> List[Cell]:
        """Every cell the robot has been in, from the start, one per step."""
    @property
    def measured_at(self) -> List[Cell]:
        """The cells where the robot measured, in order, the start first."""
    @property
    def scenario(self) -> str:
        """The scenario's label."""
    @property
    def policy(self) -> str:
        """The configured policy's name."""
    @property
    def episode(self) -> int:
        """The episode's index."""
