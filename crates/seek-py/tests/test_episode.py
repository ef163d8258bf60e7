"""`seek.Episode`: stepping by the configured policy, by a plan, by a Python policy."""

from __future__ import annotations

from pathlib import Path
from typing import List, Tuple

import numpy as np
import pytest

import seek
from conftest import without_wall

Cell = Tuple[int, int]


def test_stepping_to_the_end_gives_the_record_of_run(root: Path) -> None:
    tiny = root / "configs" / "tiny.toml"
    iso = root / "configs" / "otto-isotropic-19.toml"
    records = seek.run(tiny) + seek.run(iso, episodes=3)
    cases = [
        (tiny, "wind", "blmpc", 1),
        (tiny, "no-wind", "expected-rate", 3),
        (iso, None, "space-aware-infotaxis", 2),
        (iso, None, "infotaxis", 0),
    ]
    for config, scenario, policy, episode in cases:
        ep = seek.Episode(config, scenario=scenario, policy=policy, episode=episode)
        decisions = 0
        while not ep.step():
            decisions += 1
        (record,) = [
            r
            for r in records
            if (r["policy"], r["episode"]) == (policy, episode)
            and r["scenario"] == (scenario or "default")
        ]
        result = without_wall(ep.result)
        assert result == {k: record[k] for k in result}, (scenario, policy, episode)
        assert ep.done and decisions >= 1
        assert len(ep.trajectory) == record["trajectory_length"] + 1
        assert len(ep.measured_at) == record["measurements"]
        start = record["start"]
        assert ep.trajectory[0] == (start["x"], start["y"])
        assert ep.source == (record["source"]["x"], record["source"]["y"])


def test_the_posterior_is_a_grid_shaped_array(root: Path) -> None:
    ep = seek.Episode(root / "configs" / "tiny.toml", scenario="wind", policy="blmpc")
    p = ep.posterior
    assert isinstance(p, np.ndarray) and p.dtype == np.float64
    assert p.shape == (21, 21)
    assert p.sum() == pytest.approx(1.0, abs=1e-12)
    x, y = ep.position
    # The start is a visit that did not find the source: no mass there.
    assert p[y, x] == 0.0
    assert ep.state().posterior.tolist() == p.tolist()


def iso_episode(root: Path, episode: int = 0) -> seek.Episode:
    return seek.Episode(
        root / "configs" / "otto-isotropic-19.toml",
        policy="space-aware-infotaxis",
        episode=episode,
    )


def test_a_plan_moves_the_robot_and_measures(root: Path) -> None:
    ep = iso_episode(root)
    assert ep.position == (9, 9)
    ep.execute([(9, 10), (10, 10)])
    assert ep.position == (10, 10)
    assert ep.trajectory == [(9, 9), (9, 10), (10, 10)]
    assert ep.measured_at == [(9, 9), (10, 10)]
    assert ep.result["trajectory_length"] == 2


def test_a_bad_plan_raises_and_stops_the_episode(root: Path) -> None:
    ep = iso_episode(root)
    with pytest.raises(seek.PlanError, match=r"step 1: .* is not a move"):
        ep.execute([(9, 10), (11, 10)])
    with pytest.raises(seek.SeekError, match="stopped at an error"):
        ep.step()
    with pytest.raises(seek.PlanError, match=r"\(-1, 3\) is outside the 19 x 19 grid"):
        iso_episode(root).execute([(-1, 3)])
    with pytest.raises(seek.PlanError, match="no steps"):
        iso_episode(root).execute([])
    with pytest.raises(seek.PlanError, match="list of cells"):
        iso_episode(root).execute("north")
    # The isotropic benchmark forbids staying.
    with pytest.raises(seek.PlanError, match="not a move"):
        iso_episode(root).execute([(9, 9)])


def to_the_map(state: seek.State) -> List[Cell]:
    """Greedy on the posterior: one step toward its most probable cell."""
    y, x = np.unravel_index(np.argmax(state.posterior), state.posterior.shape)
    goal = (int(x), int(y))
    best = min(
        state.successors, key=lambda c: abs(c[0] - goal[0]) + abs(c[1] - goal[1])
    )
    return [best]


def test_a_python_policy_completes_episodes_repeatably(root: Path) -> None:
    results = [iso_episode(root, i).run(to_the_map) for i in range(8)]
    assert all(r["found"] for r in results), results
    again = [iso_episode(root, i).run(to_the_map) for i in range(8)]
    assert [without_wall(r) for r in again] == [without_wall(r) for r in results]
    # Different episodes differ (the comparison above could fail).
    assert len({r["trajectory_length"] for r in results}) > 1


def test_a_random_python_policy_is_seeded_by_the_episode(root: Path) -> None:
    def wander(state: seek.State) -> List[Cell]:
        rng = np.random.default_rng(state.seed)
        return [state.successors[rng.integers(len(state.successors))]]

    def walk(episode: int) -> List[Cell]:
        ep = iso_episode(root, episode)
        for _ in range(30):
            if ep.step(wander):
                break
        return ep.trajectory

    assert walk(0) == walk(0)
    assert walk(0) != walk(1)


class Refused(Exception):
    pass


def test_a_raising_policy_stops_the_episode_with_its_exception(root: Path) -> None:
    calls = []

    def refuse(state: seek.State) -> List[Cell]:
        calls.append(state.measurements)
        if len(calls) == 3:
            raise Refused("no more")
        return to_the_map(state)

    ep = iso_episode(root)
    with pytest.raises(Refused, match="no more"):
        ep.run(refuse)
    assert calls == [1, 2, 3]
    assert len(ep.trajectory) == 3
    # A later step says why the episode stopped: the exception, its type first.
    with pytest.raises(seek.SeekError, match="stopped at an error: Refused: no more"):
        ep.step(refuse)


def test_a_python_policy_returning_a_bad_plan_raises(root: Path) -> None:
    with pytest.raises(seek.PlanError, match="list of cells"):
        iso_episode(root).step(lambda state: None)
    with pytest.raises(seek.PlanError, match="is not a move"):
        iso_episode(root).step(lambda state: [(0, 0)])


def test_an_episode_made_from_another_shares_its_experiment(root: Path) -> None:
    first = iso_episode(root)
    first.run()
    for episode in [0, 5]:
        shared = seek.Episode(first, policy="infotaxis", episode=episode)
        fresh = seek.Episode(
            root / "configs" / "otto-isotropic-19.toml", policy="infotaxis", episode=episode
        )
        assert without_wall(shared.run()) == without_wall(fresh.run())
        assert shared.trajectory == fresh.trajectory and shared.policy == "infotaxis"
    # A different episode differs (the comparison above could fail).
    other = seek.Episode(first, episode=1)
    assert (other.scenario, other.policy) == ("default", "space-aware-infotaxis")
    other.run()
    assert other.trajectory != first.trajectory
    with pytest.raises(ValueError, match="seed cannot be given with an Episode"):
        seek.Episode(first, seed=3)


def test_choosing_the_episode(root: Path) -> None:
    tiny = root / "configs" / "tiny.toml"
    with pytest.raises(ValueError, match="2 scenarios: say which with scenario="):
        seek.Episode(tiny, policy="blmpc")
    with pytest.raises(ValueError, match="2 policies: say which with policy="):
        seek.Episode(tiny, scenario="wind")
    with pytest.raises(ValueError, match='policy = "nope": no such policy'):
        seek.Episode(tiny, scenario="wind", policy="nope")
    ep = seek.Episode(tiny, scenario="wind", policy="blmpc", episode=2)
    assert (ep.scenario, ep.policy, ep.episode) == ("wind", "blmpc", 2)
