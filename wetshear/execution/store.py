"""The run folder: everything one run leaves on disk, and the stable readers of it.

Layout of ``<output>/runs/<run_id>/``::

    params.json          run id, engine, resolved params, seed, axes, init, after, provenance
    status.json          state (pending | running | done | failed), strain, target, wall
                         seconds, cpu seconds, reason, stopped_by, host, pid, updated
    progress.json        the active process's strain, target, wall and cpu seconds, steps
                         per strain and strain per second over about the last minute, phase
                         (packing | shearing; the packing's minimisation and Phi): polled
                         for progress bars and the ETAs of ``wetshear status``
    log.txt              the run's log (python logging, appended by every session)
    lock                 see :mod:`wetshear.execution.lock`
    checkpoints/         <seq>.ckpt, newest + previous (see :mod:`wetshear.execution.checkpoint`)
    timeseries/          <k>.npz: segment k of the scalar time series (one array per column)
    microstructure/      <k>.npz: segment k of the microstructure samples
    result.json          steady-state summary (``statistics.steady.summarize`` + run fields)
    trajectory.gsd       snapshot frames (``sample.snapshots``), a GSD file standard viewers
                         open (see :mod:`wetshear.execution.trajectory`)

Crash safety of the samples: the samples taken since the last checkpoint are kept in memory;
at a checkpoint they are written as the next segment (atomically), and only then the
checkpoint that records the number of segments is written. A crash at any instant therefore
loses at most the samples since the last checkpoint, and the readers below never see a sample
that the checkpoint they trust does not cover. A segment written after that checkpoint (by a
session that crashed before its checkpoint) is ignored and later overwritten with identical
data when the run resumes.
"""

from __future__ import annotations

import logging
import os
import socket
import time
from pathlib import Path
from typing import Any

import numpy as np

from wetshear.atomic import npz_bytes, npz_load, read_json, write_bytes, write_json
from wetshear.execution.checkpoint import Checkpoint, CheckpointSet, CorruptCheckpoint

log = logging.getLogger("wetshear.store")

STATES = ("pending", "running", "done", "failed")


class _QuietFileHandler(logging.FileHandler):
    """The run's ``log.txt``: a line that cannot be written (disk full) is dropped instead
    of printing logging's "--- Logging error ---" traceback on the user's terminal; the
    failure itself is reported by the write that fails next (checkpoint, status)."""

    def handleError(self, record):  # noqa: N802 - logging's name
        self.dropped = getattr(self, "dropped", 0) + 1


class RunStore:
    """Files of one run folder.

    Parameters
    ----------
    run_dir : path
        ``<output>/runs/<run_id>``; created on first write.
    """

    def __init__(self, run_dir: Path | str):
        self.run_dir = Path(run_dir)
        self.checkpoints = CheckpointSet(self.run_dir / "checkpoints")

    # -- paths ----------------------------------------------------------------------------
    @property
    def params_path(self) -> Path:
        return self.run_dir / "params.json"

    @property
    def status_path(self) -> Path:
        return self.run_dir / "status.json"

    @property
    def progress_path(self) -> Path:
        return self.run_dir / "progress.json"

    @property
    def result_path(self) -> Path:
        return self.run_dir / "result.json"

    @property
    def log_path(self) -> Path:
        return self.run_dir / "log.txt"

    @property
    def lock_path(self) -> Path:
        return self.run_dir / "lock"

    @property
    def trajectory_path(self) -> Path:
        return self.run_dir / "trajectory.gsd"

    # -- small JSON files -----------------------------------------------------------------
    def params(self) -> dict | None:
        return read_json(self.params_path)

    def write_params(self, record: dict) -> None:
        write_json(self.params_path, record)

    def status(self) -> dict:
        """``status.json``; a run never started reads as ``{"state": "pending", "strain": 0}``.

        An unreadable ``status.json`` (disk damage, a foreign edit: wetshear writes it
        atomically) reads as pending with the reason: the next ``wetshear run`` resumes the
        run from its last verified checkpoint, which rewrites it."""
        try:
            record = read_json(self.status_path)
        except (ValueError, UnicodeDecodeError, IsADirectoryError) as exc:
            return {"state": "pending", "strain": 0.0,
                    "reason": f"{self.status_path} is unreadable ({type(exc).__name__}); "
                              "the next run resumes from the last checkpoint"}
        if not isinstance(record, dict) or record.get("state") not in STATES:
            return {"state": "pending", "strain": 0.0} if record is None else {
                "state": "pending", "strain": 0.0,
                "reason": f"{self.status_path} holds no valid state; the next run resumes "
                          "from the last checkpoint"}
        return record

    def write_status(self, state: str, **fields: Any) -> None:
        if state not in STATES:
            raise ValueError(f"unknown run state {state!r}")
        record = {"state": state, **fields, "host": socket.gethostname(), "pid": os.getpid(),
                  "updated": time.time()}
        write_json(self.status_path, record)

    def progress(self) -> dict | None:
        try:
            return read_json(self.progress_path)
        except ValueError:
            return None

    def write_progress(self, **fields: Any) -> None:
        write_json(self.progress_path, {**fields, "updated": time.time()})

    def result(self) -> dict | None:
        try:
            return read_json(self.result_path)
        except ValueError:
            return None

    def write_result(self, result: dict) -> None:
        write_json(self.result_path, result)

    # -- per-run log ----------------------------------------------------------------------
    def logger(self, name: str) -> tuple[logging.Logger, logging.Handler]:
        """A logger that appends to ``log.txt`` only (not to the terminal); close the handler
        when done."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        logger = logging.getLogger(f"wetshear.run.{name}")
        logger.setLevel(logging.INFO)
        logger.propagate = False
        handler = _QuietFileHandler(self.log_path, encoding="utf-8")
        handler.setFormatter(logging.Formatter(
            f"%(asctime)s %(levelname)s [{socket.gethostname()}:%(process)d] %(message)s"))
        logger.addHandler(handler)
        return logger, handler

    # -- checkpoints ----------------------------------------------------------------------
    def latest_checkpoint(self, on_corrupt=None, quarantine: bool = False) -> Checkpoint | None:
        """The newest verified checkpoint (see :meth:`CheckpointSet.latest`)."""
        return self.checkpoints.latest(on_corrupt=on_corrupt, quarantine=quarantine)

    # -- samples --------------------------------------------------------------------------
    def _segment_path(self, kind: str, index: int) -> Path:
        return self.run_dir / kind / f"{index:08d}.npz"

    def write_segment(self, kind: str, index: int, columns: dict[str, np.ndarray]) -> None:
        """Write segment ``index`` of ``kind`` (``timeseries`` or ``microstructure``)."""
        write_bytes(self._segment_path(kind, index), npz_bytes(columns))

    def _covering_book(self) -> dict | None:
        def warn(path, reason):
            log.warning("%s: ignoring corrupt checkpoint %s (%s)", self.run_dir, path.name, reason)

        try:
            ckpt = self.latest_checkpoint(on_corrupt=warn)
        except CorruptCheckpoint as exc:
            log.warning("%s: %s", self.run_dir, exc)
            return None
        return None if ckpt is None else ckpt.book

    def _covered_segments(self, kind: str) -> int:
        book = self._covering_book()
        return 0 if book is None else int(book["segments"][kind])

    def snapshot_frames(self) -> int:
        """Frames of ``trajectory.gsd`` covered by the newest valid checkpoint (a running
        run's file may hold more, not yet covered; a resumed run cuts them)."""
        book = self._covering_book()
        return 0 if book is None else int(book.get("snapshot_frames", 0))

    def _read(self, kind: str) -> dict[str, np.ndarray]:
        parts = [npz_load(self._segment_path(kind, i)) for i in range(self._covered_segments(kind))]
        return concat_samples(parts)


    def timeseries(self) -> dict[str, np.ndarray]:
        """The scalar time series covered by the newest valid checkpoint (all of it once the
        run has finished).

        Returns
        -------
        dict of str -> ndarray, shape (n_samples,), float64
            ``strain`` (accumulated shear strain, 1), ``time`` (reduced time), ``steps``
            (time steps since initialization) and every column of ``Simulation.sample()``
            (``mu``, ``Phi``, ...). Samples are taken on the fixed strain grid
            ``k * sample.every_strain`` (the first step at or after each grid point).
            Empty dict when nothing has been checkpointed yet.
        """
        return self._read("timeseries")

    def microstructure(self) -> dict[str, np.ndarray]:
        """The microstructure samples covered by the newest valid checkpoint.

        Returns
        -------
        dict of str -> ndarray, shape (n_samples, *shape_of_one_sample)
            Every entry of ``Simulation.microstructure()`` stacked along a leading sample
            axis, plus ``strain`` and ``time`` of shape (n_samples,). Samples lie on the grid
            ``k * sample.microstructure_every_strain``. Empty dict when there are none.
        """
        return self._read("microstructure")


def concat_samples(parts: list[dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Concatenate sample segments along the leading axis.

    The set of columns may change during a run's life (a run resumed or extended by a newer
    wetshear that measures more, or renames a column): the result has the union of the
    columns, in first-seen order, and samples of a segment that lacks a column are NaN
    there — never a lost segment, never an exception."""
    parts = [p for p in parts if p]
    if not parts:
        return {}
    names: dict[str, None] = {}
    for part in parts:
        names.update(dict.fromkeys(part))
    out = {}
    for name in names:
        like = next(p[name] for p in parts if name in p)
        chunks = []
        for part in parts:
            if name in part:
                chunks.append(np.asarray(part[name]))
            else:
                n = len(next(iter(part.values())))
                chunks.append(np.full((n,) + like.shape[1:], np.nan))
        out[name] = np.concatenate(chunks)
    return out
