"""Fixtures of the execution tests: the toy engine, campaign files, subprocess runs.

The toy engine (``tests/toy_engine.py``) is registered through ``WETSHEAR_EXTRA_ENGINES``
for this process and for every subprocess / Dask worker it starts (``monkeypatch`` restores
the environment after each test, so no other area sees it).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
TOY = "toy=tests.toy_engine:ToyParams:ToySimulation"

if str(REPO) not in sys.path:  # tests.toy_engine must be importable by name
    sys.path.insert(0, str(REPO))


@pytest.fixture
def toy_env(monkeypatch, tmp_path):
    """Register the toy engine; returns the path of the toy's work counter file."""
    monkeypatch.setenv("WETSHEAR_EXTRA_ENGINES", TOY)
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [str(REPO)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    counter = tmp_path / "toy-counter.txt"
    monkeypatch.setenv("WETSHEAR_TOY_COUNTER", str(counter))
    monkeypatch.setenv("WETSHEAR_PROGRESS_SECONDS", "1")
    yield counter
    from wetshear import engine

    engine._ENGINES.pop("toy", None)  # registered from the environment: forget it again
