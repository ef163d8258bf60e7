"""`seek.run`, `seek.check` and `seek.kinds` against the command line."""

from __future__ import annotations

import threading
import time
import tomllib
from pathlib import Path

import pytest

import seek
from conftest import by_episode


def test_tiny_equals_the_command_line(root: Path, cli_records) -> None:
    config = root / "configs" / "tiny.toml"
    ours = seek.run(config)
    theirs = cli_records(config)
    assert len(ours) == 16
    assert by_episode(ours) == by_episode(theirs)
    # Every field of episodes.jsonl, and nothing else.
    assert all(set(r) == set(theirs[0]) for r in ours)
    assert all(isinstance(r["wall_us"], int) for r in ours)


def test_isotropic_equals_the_command_line_whatever_the_threads(
    root: Path, cli_records
) -> None:
    config = root / "configs" / "otto-isotropic-19.toml"
    theirs = by_episode(cli_records(config, episodes=20))
    one = seek.run(str(config), episodes=20, threads=1)
    two = seek.run(config, episodes=20, threads=2)
    assert len(one) == 60
    assert by_episode(one) == theirs
    assert by_episode(two) == theirs
    # Canonical order: policies in the configuration's order, episodes ascending.
    assert [(r["policy"], r["episode"]) for r in one[:2]] == [
        ("infotaxis", 0),
        ("infotaxis", 1),
    ]
    assert one[20]["policy"] == "space-aware-infotaxis"
    assert one[40]["policy"] == "tree-search"


def test_a_dict_is_the_same_configuration_as_its_file(root: Path) -> None:
    path = root / "configs" / "tiny.toml"
    document = tomllib.loads(path.read_text())
    from_dict = seek.run(document, episodes=2, seed=7)
    from_file = seek.run(path, episodes=2, seed=7)
    assert by_episode(from_dict) == by_episode(from_file)
    assert {r["seed"] for r in from_dict} == {7}
    # A different seed gives different episodes: the comparison can fail.
    other = seek.run(path, episodes=2, seed=8)
    assert by_episode(other) != by_episode(from_file)


def test_check_lists_what_a_configuration_runs(root: Path) -> None:
    info = seek.check(root / "configs" / "tiny.toml")
    assert (info["name"], info["seed"], info["episodes"]) == ("tiny", 2021, 16)
    assert [s["label"] for s in info["scenarios"]] == ["no-wind", "wind"]
    assert info["scenarios"][0]["policies"] == [
        {"name": "blmpc", "kind": "blmpc"},
        {"name": "expected-rate", "kind": "expected-rate"},
    ]


def test_kinds_lists_the_policy_registry() -> None:
    policies = seek.kinds()["policy"]
    for kind in ["blmpc", "expected-rate", "infotaxis", "space-aware-infotaxis"]:
        assert kind in policies
    assert seek.kinds()["world"] == ["model", "puff", "replay"]


BAD = """\
name = "bad"
episodes = 2
seed = 1

[scenario]
grid = [9, 9]

[policies.blmpc]
kind = "blmpc"
alpha = 1.5
"""


def test_a_bad_configuration_names_file_line_key_and_value(
    tmp_path: Path, seek_cli, root: Path
) -> None:
    import subprocess

    path = tmp_path / "bad.toml"
    path.write_text(BAD)
    with pytest.raises(seek.ConfigError) as caught:
        seek.run(path)
    e = caught.value
    assert isinstance(e, ValueError)
    assert (e.line, e.key, e.value) == (10, "policies.blmpc.alpha", "1.5")
    assert str(e).startswith(f"{path}:10: policies.blmpc.alpha = 1.5: ")
    # The command line's message, word for word.
    cli = subprocess.run(
        [*seek_cli, "run", str(path), "--out", str(tmp_path)],
        cwd=root,
        capture_output=True,
        text=True,
    )
    assert cli.returncode == 1
    assert cli.stderr.strip() == f"seek: error: {e}"
    with pytest.raises(seek.ConfigError, match="policies.blmpc.alpha = 1.5"):
        seek.check(path)


def test_a_bad_dict_names_the_key_and_the_value() -> None:
    document = tomllib.loads(BAD)
    document["scenario"]["grid"] = [0, 9]
    with pytest.raises(seek.ConfigError) as caught:
        seek.run(document)
    assert caught.value.key == "scenario.grid"
    assert caught.value.line is None
    assert str(caught.value).startswith("<dict>: scenario.grid = [0, 9]: ")


def test_other_bad_arguments() -> None:
    with pytest.raises(FileNotFoundError, match="no-such.toml"):
        seek.run("no-such.toml")
    with pytest.raises(TypeError, match="config must be a path"):
        seek.run(42)
    with pytest.raises(ValueError, match="threads must be"):
        seek.run({}, threads=0)


def test_the_gil_is_released_while_episodes_run(root: Path) -> None:
    """Another Python thread keeps running while `seek.run` works."""
    config = root / "configs" / "otto-isotropic-19.toml"
    ticks = []
    done = threading.Event()

    def tick() -> None:
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    ticker = threading.Thread(target=tick)
    ticker.start()
    # Runs of 150 episodes until a fifth of a second has passed: one run took 46 ms on a
    # quiet machine here, too short to count the ticker's ticks against.
    start = time.perf_counter()
    runs = 0
    elapsed = 0.0
    while elapsed < 0.2:
        seek.run(config, episodes=150, threads=1)
        runs += 1
        elapsed = time.perf_counter() - start
    # The same time with the GIL free (this thread asleep): the ticker's rate on this
    # machine at its present load.
    time.sleep(elapsed)
    done.set()
    ticker.join()
    during = [t for t in ticks if start < t < start + elapsed]
    idle = [t for t in ticks if start + elapsed < t < start + 2 * elapsed]
    # A thread that held the GIL for each whole run would leave the ticker a few ticks
    # between runs at most (a run has no Python code to switch out of); a released GIL
    # leaves it about as many as when idle.
    assert len(idle) > 10, (len(idle), elapsed)
    assert len(during) > 0.25 * len(idle), (len(during), len(idle), elapsed, runs)


def test_estimated_source_parameters_come_back_with_the_records(root: Path) -> None:
    # configs/source-term.toml (SPEC section 13) on fewer levels and a smaller grid: the
    # robot with priors reports its estimates and the world's values; the other does not.
    document = tomllib.loads((root / "configs" / "source-term.toml").read_text())
    document["scenario"].update(grid=[41, 41], source=[20, 4], start=[34, 38])
    document["policies"] = {"er": {"kind": "expected-rate"}}
    priors = document["sweep"]["scenario"][0]["field"]
    priors["release_rate"]["levels"] = 4
    priors["wind_angle"]["levels"] = 3
    records = seek.run(document, episodes=2)
    estimated = [r for r in records if r["scenario"] == "priors"]
    assumed = [r for r in records if r["scenario"] == "paper-values"]
    assert len(estimated) == 2 and len(assumed) == 2
    for r in estimated:
        assert r["release_rate_true"] == 3.0 and r["wind_angle_true"] == 0.3
        assert 0.1 <= r["release_rate_mean"] <= 10.0
        assert -0.6 <= r["wind_angle_mean"] <= 0.6
    assert all("release_rate_mean" not in r for r in assumed)
    bad = tomllib.loads((root / "configs" / "source-term.toml").read_text())
    bad["sweep"]["scenario"][0]["field"]["release_rate"]["min"] = 0.0
    with pytest.raises(seek.ConfigError, match=r"release_rate\.min"):
        seek.check(bad)


def test_a_team_runs_and_reports_its_rounds(root: Path) -> None:
    # configs/teams.toml (SPEC section 14) on a smaller grid: a shared team of three and an
    # independent one, two episodes each; one robot keeps its records without team keys.
    document = tomllib.loads((root / "configs" / "teams.toml").read_text())
    document["scenario"].update(grid=[31, 31], max_time=3000.0)
    document["policies"] = {"er": {"kind": "expected-rate"}}
    document["sweep"]["scenario"] = [
        {"label": "one", "source": [5, 25], "start": [25, 5]},
        {"label": "shared", "robots": 3, "team": "shared", "source": [5, 25], "start": [25, 5]},
        {
            "label": "independent",
            "robots": 3,
            "team": "independent",
            "source": [5, 25],
            "start": [[25, 5], [25, 6], "center"],
        },
    ]
    records = seek.run(document, episodes=2)
    by_label = {label: [r for r in records if r["scenario"] == label] for label in ("one", "shared", "independent")}
    assert all("rounds" not in r and "robots" not in r for r in by_label["one"])
    for label in ("shared", "independent"):
        assert len(by_label[label]) == 2
        for r in by_label[label]:
            assert r["robots"] == 3 and r["rounds"] >= 1
            assert r["measurements"] >= r["rounds"]
    for r in by_label["shared"]:
        assert r["measurements"] == 3 * r["rounds"] or not r["found"]
    bad = dict(document)
    bad["scenario"] = dict(document["scenario"], robots=0)
    bad.pop("sweep")
    with pytest.raises(seek.ConfigError, match=r"scenario\.robots"):
        seek.check(bad)
    team = dict(bad)
    team["scenario"] = dict(document["scenario"], robots=2, source=[5, 25], start=[25, 5])
    with pytest.raises(seek.SeekError, match=r"robots"):
        seek.Episode(team)


def test_several_sources_run_and_report_sources_found(root: Path) -> None:
    # configs/multi-source.toml (SPEC section 15) on a smaller grid: two given sources and
    # three uniform ones, a particle filter of 300 sets.
    document = tomllib.loads((root / "configs" / "multi-source.toml").read_text())
    document["scenario"].update(grid=[15, 15], start=[12, 2], max_time=3000.0, particles=300)
    document["policies"] = {"er": {"kind": "expected-rate"}}
    document["sweep"]["scenario"] = [
        {"label": "two", "sources": 2, "source": [[2, 12], [7, 7]]},
        {"label": "three", "sources": 3},
    ]
    records = seek.run(document, episodes=2)
    for r in records:
        k = 2 if r["scenario"] == "two" else 3
        assert len(r["sources"]) == k and 0 <= r["sources_found"] <= k
        assert r["found"] == (r["sources_found"] == k)
    assert all(r["sources"] == [{"x": 2, "y": 12}, {"x": 7, "y": 7}] for r in records if r["scenario"] == "two")
    bad = dict(document)
    bad.pop("sweep")
    bad["scenario"] = dict(document["scenario"], sources=2, source=[[2, 12], [2, 12]])
    with pytest.raises(seek.ConfigError, match=r"scenario\.source"):
        seek.check(bad)
    several = dict(bad)
    several["scenario"] = dict(document["scenario"], sources=2, source=[[2, 12], [7, 7]])
    with pytest.raises(seek.SeekError, match=r"sources"):
        seek.Episode(several)
