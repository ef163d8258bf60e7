"""The Python snippets of docs/python.md run, in order, as a reader would run them."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest


def test_the_guide_runs(root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    guide = (root / "docs" / "python.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", guide, flags=re.S)
    assert len(blocks) >= 6
    # The guide's paths are relative to the repository's root; its files go elsewhere.
    os.symlink(root / "configs", tmp_path / "configs")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for i, block in enumerate(blocks):
        exec(compile(block, f"docs/python.md, python block {i + 1}", "exec"), namespace)
    assert len(namespace["records"]) == 60
    assert namespace["a"].trajectory == namespace["b"].trajectory
    assert len(namespace["results"]) == 20
