"""Helpers of the execution tests (campaign files, subprocess runs, bitwise comparisons)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]


def write_campaign(path: Path, *, output: str, grid: str = "mean: [0.5]", base: str = "N: 32",
                   stop: str = "{strain: 2.0}", sample: str = "{every_strain: 0.05, "
                   "microstructure_every_strain: 0.25}",
                   checkpoint: str = "{every_strain: 0.5, every_seconds: 300}",
                   extra: str = "") -> Path:
    """A toy campaign file (YAML fragments for each block)."""
    path.write_text(f"""name: {path.stem}
engine: toy
output: {output}
base: {{{base}}}
grid: {{{grid}}}
stop: {stop}
sample: {sample}
checkpoint: {checkpoint}
{extra}
""")
    return path


def wetshear(*args: str, wait: bool = True, timeout: float = 60, env_extra=None, **kw):
    """Run ``python -m wetshear.cli ARGS`` in its own process group (so SIGKILL reaches the
    pool workers too); returns the CompletedProcess or, with ``wait=False``, the Popen."""
    env = dict(os.environ, **(env_extra or {}))
    cmd = [sys.executable, "-m", "wetshear.cli", *map(str, args)]
    proc = subprocess.Popen(cmd, env=env, cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True, **kw)
    if not wait:
        return proc
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        raise
    proc.output = out
    return proc


def wait_for(predicate, timeout: float = 30.0, what: str = "condition"):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def assert_bitwise_equal(a: dict[str, np.ndarray], b: dict[str, np.ndarray]):
    assert sorted(a) == sorted(b)
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape, k
        assert a[k].tobytes() == b[k].tobytes(), f"{k} differs"


def assert_same_run(store_a, store_b):
    """Identical samples and identical final engine state, bit for bit."""
    ts = store_a.timeseries()
    assert len(ts["strain"]) > 0
    assert_bitwise_equal(ts, store_b.timeseries())
    assert_bitwise_equal(store_a.microstructure(), store_b.microstructure())
    assert_bitwise_equal(store_a.latest_checkpoint().state, store_b.latest_checkpoint().state)


def run_interrupted(out: Path, run, stop_file: Path, limit: int) -> list[str]:
    """Execute ``run`` in ``out`` with ``stop_file`` present (every call advances one trigger
    event, checkpoints and returns) until it is done, at most ``limit`` calls; the outcomes."""
    from wetshear.execution.runner import execute_run

    outcomes = []
    for _ in range(limit):
        outcomes.append(execute_run(out, run, stop_file=stop_file)["outcome"])
        if outcomes[-1] == "done":
            break
    return outcomes


def counter_lines(counter: Path) -> list[list[str]]:
    return [line.split() for line in counter.read_text().splitlines()] if counter.exists() else []


def toy_run(run_id: str = "toyrun", *, stop: float = 2.0, every: float = 0.05,
            micro_every: float = 0.25, checkpoint_every: float = 0.5,
            checkpoint_seconds: float = 300.0, seed: int = 1, after: str | None = None,
            rel_error: float | None = None, min_strain: float | None = None,
            snapshot_every: float | None = None, **params):
    """A RunSpec of the toy engine built directly (no campaign file)."""
    from tests.toy_engine import ToyParams
    from wetshear.campaign.schema import SnapshotRule
    from wetshear.campaign.spec import CheckpointRule, RunSpec, SampleRule, StopRule

    init = {"chain": "mean", "from_run": after} if after else {"packing": "random"}
    return RunSpec(run_id=run_id, engine="toy", params=ToyParams(**params).model_dump(),
                   seed=seed, axes={"mean": params.get("mean", 0.5)}, init=init,
                   stop=StopRule(strain=stop, rel_error=rel_error, min_strain=min_strain),
                   sample=SampleRule(every_strain=every, microstructure_every_strain=micro_every,
                                     snapshots=SnapshotRule(every_strain=snapshot_every)
                                     if snapshot_every else None),
                   checkpoint=CheckpointRule(every_strain=checkpoint_every,
                                             every_seconds=checkpoint_seconds),
                   after=after)
