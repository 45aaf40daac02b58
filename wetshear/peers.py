"""Where the peer set-ups (LAMMPS, LF-DEM decks and start states) live.

They are not part of the package: benchmarks and peer cross-checks look for them in, in
order, ``$WETSHEAR_SHARED_BENCH`` (a folder holding ``lammps/`` and ``lfdem/``),
``../shared/bench`` next to the repository, and ``/work/shared/bench``; tests that need them
skip with the path they looked at.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV = "WETSHEAR_SHARED_BENCH"


def shared_bench_dir() -> Path:
    """The first existing candidate folder (or the first candidate, for messages)."""
    candidates = []
    if os.environ.get(ENV):
        candidates.append(Path(os.environ[ENV]))
    candidates.append(Path(__file__).resolve().parents[1].parent / "shared" / "bench")
    candidates.append(Path("/work/shared/bench"))
    for c in candidates:
        if c.is_dir():
            return c
    return candidates[0]


def peer_path(*parts: str) -> Path:
    """``shared_bench_dir() / parts``, e.g. ``peer_path("lammps", "tests")``."""
    return shared_bench_dir().joinpath(*parts)
