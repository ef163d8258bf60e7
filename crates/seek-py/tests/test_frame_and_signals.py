"""The DataFrame helper, and Ctrl-C during a long run."""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

import pytest

import seek


def test_records_make_a_dataframe(root: Path) -> None:
    pandas = pytest.importorskip("pandas")
    records = seek.run(root / "configs" / "tiny.toml", episodes=2)
    frame = seek.dataframe(records)
    assert isinstance(frame, pandas.DataFrame)
    assert len(frame) == 8
    for column in ["scenario", "policy", "search_time", "found", "start_x", "source_y"]:
        assert column in frame.columns
    assert frame["start_x"].tolist() == [r["start"]["x"] for r in records]
    means = frame.groupby(["scenario", "policy"])["measurements"].mean()
    assert len(means) == 4


def test_ctrl_c_interrupts_a_long_run(root: Path) -> None:
    config = root / "configs" / "otto-isotropic-19.toml"
    # A process started with SIGINT ignored (a background job of a shell without job
    # control, as some CI runners start their steps) has no KeyboardInterrupt handler, and
    # the run below would go on for its million episodes: install Python's own.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        # Far more episodes than the test waits for: only an interrupt ends the call early.
        timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        start = time.perf_counter()
        with pytest.raises(KeyboardInterrupt):
            seek.run(config, episodes=1_000_000, threads=1)
        elapsed = time.perf_counter() - start
        timer.join()
    finally:
        signal.signal(signal.SIGINT, previous)
    assert elapsed < 30.0, elapsed
