"""What the Python binding costs, side by side (the figures of docs/performance.md).

1. `seek.run` against the `seek` binary on 1,000 isotropic-53 episodes of space-aware
   infotaxis (OTTO's benchmark), in alternating rounds: the wall time of each, the
   binary's as a subprocess (start-up and its files included, as a user runs it).
2. The overhead of a policy written in Python, per decision: the same episodes stepped by
   the built-in `random-walk` policy and by a Python policy that picks a successor from the
   decision's seed, the same work in the simulator; the difference over the decisions.

Run from the repository's root after `cargo build --release -p seek-runner` and
`pip install crates/seek-py`:

    python crates/seek-py/bench/binding_cost.py [--rounds 3] [--episodes 1000]
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import time
import tomllib
from pathlib import Path

import seek

ROOT = Path(__file__).resolve().parents[3]
CONFIG = ROOT / "configs" / "otto-isotropic-53.toml"


def sai_only(episodes: int) -> dict:
    with open(CONFIG, "rb") as f:
        config = tomllib.load(f)
    config["name"] = "binding-cost"
    config["episodes"] = episodes
    config["policies"] = {"space-aware-infotaxis": {"kind": "space-aware-infotaxis"}}
    return config


def to_toml(config: dict) -> str:
    """The few shapes the isotropic configuration has (no TOML writer in the standard
    library)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return f'"{v}"'
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(v)

    lines, tables = [], []

    def table(prefix, t):
        body = [f'"{k}" = {value(v)}' for k, v in t.items() if not isinstance(v, dict)]
        if prefix:
            tables.append((prefix, body))
        else:
            lines.extend(body)
        for k, v in t.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}" if prefix else k, v)

    table("", config)
    for name, body in tables:
        lines.append(f"[{name}]")
        lines.extend(body)
    return "\n".join(lines) + "\n"


def run_side_by_side(rounds: int, episodes: int) -> None:
    config = sai_only(episodes)
    binary = ROOT / "target" / "release" / "seek"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "binding-cost.toml"
        path.write_text(to_toml(config))
        cli, py = [], []
        for r in range(rounds):
            out = Path(tmp) / f"out-{r}"
            start = time.perf_counter()
            subprocess.run(
                [str(binary), "run", str(path), "--out", str(out), "--quiet"],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            cli.append(time.perf_counter() - start)
            start = time.perf_counter()
            records = seek.run(path)
            py.append(time.perf_counter() - start)
            assert len(records) == episodes
            print(f"round {r + 1}: seek binary {cli[-1]:.3f} s, seek.run {py[-1]:.3f} s")
    print(
        f"smallest: binary {min(cli):.3f} s, seek.run {min(py):.3f} s, "
        f"seek.run / binary = {min(py) / min(cli):.3f}"
    )
    ratios = [p / c for p, c in zip(py, cli)]
    print("per round seek.run / binary: " + ", ".join(f"{x:.3f}" for x in ratios))


def run_policy_overhead(rounds: int, episodes: int) -> None:
    config = sai_only(1)
    config["policies"] = {"random-walk": {"kind": "random-walk"}}

    def python_walk(state):
        return [state.successors[state.seed % len(state.successors)]]

    def timed(policy):
        decisions, start = 0, time.perf_counter()
        for i in range(episodes):
            ep = seek.Episode(config, episode=i)
            while not ep.done:
                ep.step(policy)
                decisions += 1
        return time.perf_counter() - start, decisions

    best_rust, best_py = None, None
    for _ in range(rounds):
        t_rust, n_rust = timed(None)
        t_py, n_py = timed(python_walk)
        rust, py = t_rust / n_rust, t_py / n_py
        best_rust = rust if best_rust is None else min(best_rust, rust)
        best_py = py if best_py is None else min(best_py, py)
        print(
            f"per decision: random-walk {rust * 1e6:.2f} us ({n_rust} decisions), "
            f"Python policy {py * 1e6:.2f} us ({n_py} decisions), "
            f"overhead {(py - rust) * 1e6:.2f} us"
        )
    print(
        f"smallest: random-walk {best_rust * 1e6:.2f} us, Python policy "
        f"{best_py * 1e6:.2f} us, overhead {(best_py - best_rust) * 1e6:.2f} us per decision"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--policy-episodes", type=int, default=20)
    args = parser.parse_args()
    run_side_by_side(args.rounds, args.episodes)
    run_policy_overhead(args.rounds, args.policy_episodes)


if __name__ == "__main__":
    main()
