"""What the Python binding costs, side by side (the figures of docs/performance.md).

1. `seek.run` against the `seek` binary on 1,000 isotropic-53 episodes of space-aware
   infotaxis (OTTO's benchmark), on the same number of threads, in alternating rounds:
   the wall time of each, the binary's as a subprocess (start-up and its files included,
   as a user runs it), its CPU time, and the time inside the episodes (the records'
   `wall_us`); the median of the rounds' ratios of each.
2. The overhead of a policy written in Python, per decision: episodes stepped from Python
   by the built-in `random-walk` policy, then the same episodes by a Python policy that
   replays their moves (the same work in the simulator, checked); the difference per
   decision, beside the cost of a step of space-aware infotaxis stepped the same way. The
   episodes of each are made from one (`seek.Episode(base, ...)`), so they share its
   model's tables, as the episodes of `seek.run` do.

Run from the repository's root after `cargo xtask reproduce` (or `cargo build --release
--workspace --bin seek`) and `pip install crates/seek-py`:

    python crates/seek-py/bench/binding_cost.py [--rounds 9] [--episodes 1000] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import tempfile
import time
import tomllib
from pathlib import Path
from statistics import median
from typing import Tuple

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


def run_side_by_side(rounds: int, episodes: int, threads: int) -> float:
    """Rounds of the binary and `seek.run`, which goes first alternating; returns the
    median of the rounds' ratios of wall time. Also the ratio of the time inside the
    episodes (the sum of the records' `wall_us`), which leaves out the binary's start and
    its files."""
    config = sai_only(episodes)
    binary = ROOT / "target" / "release" / "seek"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "binding-cost.toml"
        path.write_text(to_toml(config))
        cli, py, cli_in, py_in, cli_cpu, py_cpu = [], [], [], [], [], []

        def cpu(who: int) -> float:
            usage = resource.getrusage(who)
            return usage.ru_utime + usage.ru_stime

        def binary_round(r: int) -> None:
            out = Path(tmp) / f"out-{r}"
            start, start_cpu = time.perf_counter(), cpu(resource.RUSAGE_CHILDREN)
            subprocess.run(
                [str(binary), "run", str(path), "--out", str(out), "--quiet"]
                + ["--threads", str(threads)],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            cli.append(time.perf_counter() - start)
            cli_cpu.append(cpu(resource.RUSAGE_CHILDREN) - start_cpu)
            lines = (out / "binding-cost" / "episodes.jsonl").read_text().splitlines()
            assert len(lines) == episodes
            cli_in.append(sum(json.loads(line)["wall_us"] for line in lines) / 1e6)

        def python_round() -> None:
            start, start_cpu = time.perf_counter(), cpu(resource.RUSAGE_SELF)
            records = seek.run(path, threads=threads)
            py.append(time.perf_counter() - start)
            py_cpu.append(cpu(resource.RUSAGE_SELF) - start_cpu)
            assert len(records) == episodes
            py_in.append(sum(r["wall_us"] for r in records) / 1e6)

        for r in range(rounds):
            if r % 2 == 0:
                binary_round(r)
                python_round()
            else:
                python_round()
                binary_round(r)
            print(
                f"round {r + 1}: seek binary {cli[-1]:.3f} s, seek.run {py[-1]:.3f} s "
                f"(CPU {cli_cpu[-1]:.3f} s and {py_cpu[-1]:.3f} s; inside episodes "
                f"{cli_in[-1]:.3f} s and {py_in[-1]:.3f} s)"
            )
    ratios = [p / c for p, c in zip(py, cli)]
    inside = [p / c for p, c in zip(py_in, cli_in)]
    on_cpu = [p / c for p, c in zip(py_cpu, cli_cpu)]
    print("per round seek.run / binary: " + ", ".join(f"{x:.3f}" for x in ratios))
    print(
        f"median: binary {median(cli):.3f} s, seek.run {median(py):.3f} s; "
        f"seek.run / binary = {median(ratios):.3f} in wall time, {median(on_cpu):.3f} in CPU "
        f"time, {median(inside):.3f} inside the episodes (medians of the rounds' ratios)"
    )
    return median(ratios)


def replay_cost(base: seek.Episode, episodes: int) -> Tuple[float, float, int]:
    """Seconds of stepping `episodes` episodes by the configured policy, then of stepping
    the same episodes by a Python policy that replays its moves (so the simulator does the
    same work), and the number of decisions. Every episode is made from `base`, so they
    share its model's tables; making them is not timed."""
    rust = python = 0.0
    decisions = 0
    for i in range(episodes):
        ep = seek.Episode(base, episode=i)
        start = time.perf_counter()
        while not ep.done:
            ep.step()
            decisions += 1
        rust += time.perf_counter() - start
        moves = iter(ep.trajectory[1:])

        def replay(state: seek.State) -> list:
            return [next(moves)]

        again = seek.Episode(base, episode=i)
        start = time.perf_counter()
        while not again.done:
            again.step(replay)
        python += time.perf_counter() - start
        assert again.trajectory == ep.trajectory and again.measured_at == ep.measured_at
    return rust, python, decisions


def warm(config: dict) -> seek.Episode:
    """An episode of `config` stepped once: the model's tables filled, NumPy imported (a
    second or so without byte-code), neither timed."""
    base = seek.Episode(config)
    base.state()
    base.step()
    return base


def run_policy_overhead(rounds: int, episodes: int) -> None:
    walk = sai_only(1)
    walk["policies"] = {"random-walk": {"kind": "random-walk"}}
    walk_base, sai_base = warm(walk), warm(sai_only(1))
    overhead, per_walk, per_sai = [], [], []
    for r in range(rounds):
        rust, python, n = replay_cost(walk_base, episodes)
        sai_time, n_sai = 0.0, 0
        for i in range(episodes):
            ep = seek.Episode(sai_base, episode=i)
            start = time.perf_counter()
            while not ep.done:
                ep.step()
                n_sai += 1
            sai_time += time.perf_counter() - start
        per_sai.append(sai_time / n_sai)
        per_walk.append(rust / n)
        overhead.append((python - rust) / n)
        print(
            f"round {r + 1} per decision: random-walk {per_walk[-1] * 1e6:.1f} us, "
            f"its moves replayed by a Python policy {python / n * 1e6:.1f} us "
            f"({n} decisions), space-aware infotaxis {per_sai[-1] * 1e6:.1f} us "
            f"({n_sai} decisions)"
        )
    o = median(overhead)
    print(
        f"median overhead of a Python policy: {o * 1e6:.1f} us per decision = "
        f"{o / median(per_walk):.2f} x a random-walk step ({median(per_walk) * 1e6:.1f} us) "
        f"= {o / median(per_sai):.3f} x a space-aware infotaxis step "
        f"({median(per_sai) * 1e6:.0f} us)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=9)
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--policy-episodes", type=int, default=20)
    args = parser.parse_args()
    run_side_by_side(args.rounds, args.episodes, args.threads)
    run_policy_overhead(args.rounds, args.policy_episodes)


if __name__ == "__main__":
    main()
