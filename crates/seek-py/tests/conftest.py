"""Shared fixtures: the repository's root and the command line to compare with."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional

import pytest

ROOT = Path(__file__).resolve().parents[3]
"""The workspace's root (this file is crates/seek-py/tests/conftest.py)."""


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def seek_cli() -> List[str]:
    """The `seek` binary to compare with: $SEEK_BIN, else the workspace's release build,
    built (or found fresh) by the command `cargo xtask reproduce` uses, so the binary is
    always the one of the source under test."""
    given = os.environ.get("SEEK_BIN")
    if given:
        return [given]
    subprocess.run(
        ["cargo", "build", "--release", "--quiet", "--workspace", "--bin", "seek"],
        check=True,
        cwd=ROOT,
    )
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return [str(target / "release" / "seek")]


@pytest.fixture()
def cli_records(
    seek_cli: List[str], tmp_path: Path
) -> Callable[..., List[Dict[str, Any]]]:
    """Runs `seek run CONFIG --quiet [--episodes N]` and reads its episodes.jsonl."""

    def run(config: Path, episodes: Optional[int] = None) -> List[Dict[str, Any]]:
        args = [*seek_cli, "run", str(config), "--out", str(tmp_path), "--quiet"]
        if episodes is not None:
            args += ["--episodes", str(episodes)]
        subprocess.run(args, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
        lines = (folder / "episodes.jsonl").read_text().splitlines()
        return [json.loads(line) for line in lines]

    return run


def without_wall(record: Dict[str, Any]) -> Dict[str, Any]:
    """A record without `wall_us`, the one field that measures the machine."""
    return {k: v for k, v in record.items() if k != "wall_us"}


def by_episode(records: List[Dict[str, Any]]) -> Dict[Any, Dict[str, Any]]:
    """Records keyed by (scenario, policy, episode), `wall_us` left out."""
    return {(r["scenario"], r["policy"], r["episode"]): without_wall(r) for r in records}
