"""``execute_run``: advance one run, HOOMD-style, from wherever it stands to its stop rule.

The loop alternates compiled chunks (``Simulation.advance_to(next_event_strain)``) with
operations fired by triggers on a fixed strain grid:

* scalar sample      at ``k * sample.every_strain``                (k = 0, 1, 2, ...)
* microstructure     at ``k * sample.microstructure_every_strain`` (k = 0, 1, 2, ...)
* snapshot           at ``k * sample.snapshots.every_strain`` (k = 0, 1, 2, ...; off by
                     default): a frame of ``trajectory.gsd`` (:mod:`.trajectory`)
* checkpoint         at ``k * checkpoint.every_strain`` (k = 1, 2, ...), after
                     ``checkpoint.every_seconds`` of wall time, at the end, and when asked
                     to stop (SIGINT / SIGTERM / the parent's stop file)
* stop               at ``stop.strain``, or at a strain-grid checkpoint once
                     ``statistics.steady.relative_error_reached`` says the error bar of mu* is
                     below ``stop.rel_error`` (after ``stop.min_strain``), now and on the
                     window 1/1.25 as long, with no drifting key column

The event strains are multiples of the intervals (integer trigger indices are kept in the
checkpoint), and the engine contract makes the trajectory independent of where
``advance_to`` stops, so a run that is checkpointed, killed, resumed (with another thread
count, executor or machine) or extended to a larger ``stop.strain`` produces the same
samples and final state, bit for bit, as one that ran straight through. Wall-time
checkpoints only change *when* state is saved, never what is computed.
"""

from __future__ import annotations

import collections
import errno
import logging
import math
import os
import signal
import socket
import threading
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wetshear.atomic import DISK_FULL, WriteError, describe_oserror
from wetshear.campaign.spec import RunSpec
from wetshear.errors import RunFailure
from wetshear.execution.lock import LockBlocked, LockBusy, RunLock
from wetshear.execution.store import RunStore, concat_samples
from wetshear.execution.trajectory import Trajectory, reconcile, simulation_frame
from wetshear.provenance import provenance
from wetshear.statistics.steady import relative_error_reached, summarize

PROGRESS_SECONDS = 1.0  # how often the worker refreshes progress.json
RATE_WINDOW = 60  # progress updates over which progress.json's steps_per_strain is measured
RATE_MIN_SECONDS = 5.0  # a strain rate (for the ETA of `status`) needs this much of a window

_STOP = threading.Event()


def request_stop(*_args) -> None:
    """Ask every run of this process to checkpoint at the end of its current chunk and
    return (used as the SIGINT/SIGTERM handler of worker processes)."""
    _STOP.set()


def install_signal_handlers() -> None:
    """SIGINT and SIGTERM set the stop flag instead of killing the worker (main thread
    only; Dask worker threads rely on the stop file)."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, request_stop)
        signal.signal(signal.SIGTERM, request_stop)


class LockLost(Exception):
    """Another process took the run's lock over while this one was advancing it."""


def run_store(output: Path, run_id: str) -> RunStore:
    return RunStore(Path(output) / "runs" / run_id)


def params_record(run: RunSpec) -> dict[str, Any]:
    return {"run_id": run.run_id, "engine": run.engine, "params": run.params, "seed": run.seed,
            "axes": run.axes, "init": run.init, "after": run.after,
            "deterministic": run.deterministic, "provenance": provenance()}


def plan(output: Path, run: RunSpec) -> str:
    """What ``execute_run`` would do with ``run`` now: ``start``, ``resume``, ``extend``,
    ``retry`` (failed before) or ``done`` (a done run whose ``result.json`` is missing or
    corrupt is resumed: its result is rewritten from the final checkpoint)."""
    store = run_store(output, run.run_id)
    status = store.status()
    state = status.get("state", "pending")
    if state == "done":
        if store.result() is None:
            return "resume"
        return "extend" if _needs_extension(status, run) else "done"
    if state == "failed":
        return "retry"
    return "resume" if (run_store(output, run.run_id).checkpoints.paths()) else "start"


def _needs_extension(status: dict, run: RunSpec) -> bool:
    if status.get("stopped_by") == "rel_error" and run.stop.rel_error is not None \
            and status.get("rel_error") is not None and run.stop.rel_error >= status["rel_error"]:
        return False
    return float(status.get("strain", 0.0)) < run.stop.strain


def _interval(value: float | None) -> float:
    return math.inf if value is None or value <= 0 else float(value)


def _next_index(k: int, interval: float, strain: float) -> int:
    """The first trigger index after ``k`` whose grid strain lies beyond ``strain`` (one
    long step may cross several grid points; they fire once)."""
    k += 1
    while k * interval <= strain:
        k += 1
    return k


def _resume_index(book: dict, name: str, interval: float, strain: float, first: int) -> int:
    if book.get("intervals", {}).get(name) == interval:
        return int(book["next"][name])
    # the interval was edited in the campaign: continue on the new grid
    if not math.isfinite(interval):
        return first
    return _next_index(max(first - 1, int(strain // interval) - 1), interval, strain)


def _columns(rows: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    names = list(rows[0])
    return {n: np.asarray([r[n] for r in rows]) for n in names}


def _set_threads(threads: int) -> int:
    import numba

    threads = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(threads)
    return threads


def execute_run(output: Path | str, run: RunSpec, threads: int = 1, *,
                stop_file: Path | str | None = None) -> dict[str, Any]:
    """Advance ``run`` (start, resume or extend) until its stop rule, or until asked to stop.

    Parameters
    ----------
    output : path
        The campaign output folder (the run lives in ``output/runs/<run_id>``).
    run : RunSpec
    threads : int
        Numba threads for this run (clipped to ``NUMBA_NUM_THREADS``).
    stop_file : path, optional
        When this file exists, the run checkpoints after its current chunk and returns
        (how a parent stops Dask workers and pool processes alike).

    Returns
    -------
    dict
        ``run_id``, ``outcome`` (``done`` | ``skipped`` (already done) | ``interrupted`` |
        ``failed`` | ``busy`` (locked by another live process) | ``blocked`` (a lock or run
        folder wetshear does not resolve by itself: see ``reason``) | ``disk_full`` (a
        write hit ENOSPC / EDQUOT: the run stopped at its last checkpoint, resumable) |
        ``waiting`` (predecessor not done) | ``lost`` (lock taken over)), ``strain``,
        ``reason``, ``warnings``.
    """
    output = Path(output)
    store = run_store(output, run.run_id)
    outcome: dict[str, Any] = {"run_id": run.run_id, "outcome": None, "strain": None,
                               "reason": None, "warnings": []}
    try:
        store.run_dir.mkdir(parents=True, exist_ok=True)
        logger, handler = store.logger(f"{run.run_id}.{os.getpid()}.{threading.get_ident()}")
    except OSError as exc:
        return _unwritable(outcome, store.run_dir, exc)
    lock = RunLock(store.lock_path, logger=logger)
    try:
        try:
            lock.acquire()
        except LockBlocked as blocked:
            logger.error("not started: %s", blocked)
            outcome.update(outcome="blocked", reason=str(blocked))
            return outcome
        except LockBusy as busy:
            outcome.update(outcome="busy", reason=str(busy))
            return outcome
        except OSError as exc:
            return _unwritable(outcome, store.lock_path, exc)
        try:
            _Session(output, run, store, lock, logger, threads, stop_file, outcome).run()
        except LockLost as exc:
            logger.error("stopping without writing: %s", exc)
            outcome.update(outcome="lost", reason=str(exc))
        except OSError as exc:
            if exc.errno == errno.ENOENT and not store.params_path.exists():
                # the folder was moved away between the lock check and a write
                reason = _folder_gone(store)
                logger.error("stopping without writing: %s", reason)
                outcome.update(outcome="lost", reason=reason)
                return outcome
            if not isinstance(exc, WriteError):
                exc = WriteError(getattr(exc, "filename", None) or store.run_dir, exc)
            status = store.status()
            if exc.disk_full:
                # not a failure of the run: it stops at its last checkpoint and resumes
                # once there is space again
                reason = (f"stopped at its last checkpoint (strain "
                          f"{float(status.get('strain', 0.0)):.4g}): {exc}; free space and "
                          "rerun `wetshear run` to resume")
                logger.error("%s", reason)
                _best_effort(store.write_status, "pending",
                             strain=status.get("strain", 0.0), target=run.stop.strain,
                             wall_seconds=status.get("wall_seconds", 0.0), reason=reason)
                outcome.update(outcome="disk_full", reason=reason)
            else:
                reason = str(exc)
                logger.error("run failed: %s\n%s", reason, traceback.format_exc())
                _best_effort(store.write_status, "failed",
                             strain=outcome["strain"] or status.get("strain", 0.0),
                             target=run.stop.strain,
                             wall_seconds=status.get("wall_seconds", 0.0), reason=reason)
                outcome.update(outcome="failed", reason=reason)
        except Exception as exc:
            reason = f"{type(exc).__name__}: {exc}"
            logger.error("run failed: %s\n%s", reason, traceback.format_exc())
            status = store.status()
            _best_effort(store.write_status, "failed",
                         strain=outcome["strain"] or status.get("strain", 0.0),
                         target=run.stop.strain,
                         wall_seconds=status.get("wall_seconds", 0.0), reason=reason)
            outcome.update(outcome="failed", reason=reason)
        finally:
            lock.release()
        return outcome
    finally:
        logger.removeHandler(handler)
        handler.close()


def _folder_gone(store: RunStore) -> str:
    return (f"the run folder {store.run_dir} was deleted or moved while the run was running; "
            "it starts again from its last checkpoint there, or from scratch")


def _best_effort(write, *args, **kw) -> None:
    """A status write while reporting another error: when it fails too (the disk is still
    full), the previous status.json stays and the outcome carries the reason."""
    try:
        write(*args, **kw)
    except OSError:
        pass


def _unwritable(outcome: dict, path: Path, exc: OSError) -> dict:
    """The run cannot even start: its folder or lock cannot be written."""
    what = describe_oserror(exc)
    if exc.errno in DISK_FULL:
        outcome.update(outcome="disk_full", reason=f"not started: cannot write {path}: {what}")
    else:
        outcome.update(outcome="blocked", reason=f"cannot write {path}: {what} "
                       f"([Errno {exc.errno}])")
    return outcome


@dataclass
class _Triggers:
    """The strain grid of each operation (``dx``: interval, ``inf`` when off) and the
    index of its next event (``k``); keys ``sample``, ``microstructure``, ``snapshot``,
    ``checkpoint``."""

    dx: dict[str, float]
    k: dict[str, int]

    def next_strain(self, stop_strain: float) -> float:
        return min(*(self.k[name] * self.dx[name] for name in self.k), stop_strain)

    def due(self, name: str, strain: float) -> bool:
        return self.k[name] * self.dx[name] <= strain

    def advance(self, name: str, strain: float) -> None:
        self.k[name] = _next_index(self.k[name], self.dx[name], strain)


class _Session:
    """One process advancing one run (the body of :func:`execute_run`)."""

    def __init__(self, output, run, store, lock, logger, threads, stop_file, outcome):
        self.output, self.run_spec, self.store, self.lock = output, run, store, lock
        self.log, self.threads, self.outcome = logger, threads, outcome
        self.stop_file = Path(stop_file) if stop_file else None
        self.ts_rows: list[dict[str, Any]] = []
        self.ms_rows: list[dict[str, Any]] = []
        self.frames: list = []  # snapshot frames not yet in trajectory.gsd

    # -- setting up -----------------------------------------------------------------------
    def _warn(self, message: str, *args) -> None:
        text = message % args
        self.log.warning(text)
        self.outcome["warnings"].append(f"{self.run_spec.run_id}: {text}")

    def _make_simulation(self):
        from wetshear.engine import get_engine

        entry = get_engine(self.run_spec.engine)
        params = entry.load_params_model().model_validate(self.run_spec.params)
        return entry.load_simulation()(params, threads=self.threads,
                                       deterministic=self.run_spec.deterministic)

    def _predecessor_state(self):
        pred = run_store(self.output, self.run_spec.after)
        status = pred.status()
        if status.get("state") == "failed":
            raise RunFailure(f"predecessor run {self.run_spec.after} failed")
        if status.get("state") != "done":
            return None
        ckpt = pred.latest_checkpoint()
        if ckpt is None or ckpt.book.get("steps") != status.get("steps"):
            # e.g. its final checkpoint is corrupt: never start from an earlier state
            raise RunFailure(f"predecessor run {self.run_spec.after} has no valid final "
                             "checkpoint")
        self.log.info("starting from the final state of %s (strain %.6g)", self.run_spec.after,
                      ckpt.book["strain"])
        return ckpt.state

    def _stop_requested(self) -> bool:
        return _STOP.is_set() or (self.stop_file is not None and self.stop_file.exists())

    # -- the run: set-up, then the trigger loop -------------------------------------------
    def run(self) -> None:
        """Skip a finished run, else set up (resume, chain or start) and run the trigger
        loop to the stop rule; a run whose final checkpoint exists is only finished."""
        status = self.store.status()
        result_lost = self._result_lost(status)
        if (status.get("state") == "done" and not result_lost
                and not _needs_extension(status, self.run_spec)):
            self.outcome.update(outcome="skipped", strain=status.get("strain"))
            return
        ckpt = self.store.latest_checkpoint(
            on_corrupt=lambda p, why: self._warn(
                "checkpoint %s is corrupt (%s): kept as %s.corrupt, resuming from the previous one",
                p.name, why, p.name),
            quarantine=True)
        start_state = None
        if ckpt is None and self.run_spec.after:
            start_state = self._predecessor_state()
            if start_state is None:
                self.outcome.update(outcome="waiting", reason=f"waiting for {self.run_spec.after}")
                return
        triggers = self._set_up(ckpt, start_state, status)
        if ckpt is not None and self.book.get("stopped_by") and (
                status.get("state") != "done" or result_lost):
            # the run reached its stop rule and wrote its final checkpoint, but not its
            # result / status (e.g. the disk was full): only finish it
            self._finish(self.book["stopped_by"])
            return
        stopped_by = self._trigger_loop(triggers)
        if stopped_by is not None:
            self._finish(stopped_by)

    def _result_lost(self, status: dict) -> bool:
        """A done run without a readable ``result.json`` (a corrupt one is kept aside)."""
        store = self.store
        result_lost = status.get("state") == "done" and store.result() is None
        if result_lost and store.result_path.exists():
            aside = store.result_path.with_name("result.json.corrupt")
            os.replace(store.result_path, aside)
            self._warn("result.json is corrupt: kept as %s, rewritten from the final "
                       "checkpoint", aside.name)
        elif result_lost:
            self._warn("result.json is missing: rewritten from the final checkpoint")
        return result_lost

    def _set_up(self, ckpt, start_state, status: dict) -> _Triggers:
        """Threads, ``params.json``, the simulation (fresh or from ``ckpt``), the trigger
        grids and the ``running`` status."""
        run, store, log = self.run_spec, self.store, self.log
        # the run's clock starts here: a fresh packing (minutes at N = 4000) is run time
        self.wall_before = self.cpu_before = 0.0
        self.t_session, self.cpu_session = time.monotonic(), time.process_time()
        self._rate_marks: collections.deque = collections.deque(maxlen=RATE_WINDOW)
        self.threads = _set_threads(self.threads)
        if store.params() is None or ckpt is None:
            store.write_params(params_record(run))
        sim = self._make_simulation()
        if self.threads > 1 and not getattr(sim, "uses_threads", True):
            log.info("the %s engine is single-threaded: %d of this run's %d threads stay idle "
                     "(use more concurrent runs instead)", run.engine, self.threads - 1,
                     self.threads)
        snapshots = run.sample.snapshots
        dx = {"sample": _interval(run.sample.every_strain),
              "microstructure": _interval(run.sample.microstructure_every_strain),
              "snapshot": _interval(snapshots.every_strain if snapshots else None),
              "checkpoint": _interval(run.checkpoint.every_strain)}
        # an operation that is off waits at index 1 (k * inf would be NaN at k = 0)
        first = {"sample": 0, "microstructure": 0, "checkpoint": 1,
                 "snapshot": 0 if math.isfinite(dx["snapshot"]) else 1}
        if ckpt is None:
            if start_state is None:
                sim.progress_hook = self._setup_progress
            sim.initialize(run.seed, start=start_state)
            sim.progress_hook = None
            book = {"segments": {"timeseries": 0, "microstructure": 0}, "wall_seconds": 0.0,
                    "stopped_by": None}
            k = dict(first)
            log.info("initialized %s run (seed %d, %s), %d threads, host %s", run.engine,
                     run.seed, run.init, self.threads, socket.gethostname())
        else:
            sim.load_state(ckpt.state)
            book = ckpt.book
            k = {name: _resume_index(book, name, dx[name], sim.strain, first[name])
                 for name in first}
            what = "extending" if status.get("state") == "done" else "resuming"
            log.info("%s from checkpoint %s at strain %.6g (step %d) to %.6g, %d threads, host %s",
                     what, ckpt.path.name, sim.strain, sim.steps, run.stop.strain, self.threads,
                     socket.gethostname())
        log.info("provenance: %s", provenance())
        self.sim, self.book = sim, book
        self.segments = dict(book["segments"])
        # the trajectory holds exactly the frames the checkpoint covers (cut after a crash)
        self.trajectory = Trajectory(store.trajectory_path)
        self.frames_written = reconcile(self.trajectory, int(book.get("snapshot_frames", 0)),
                                        lambda text: self._warn("%s", text))
        self.wall_before = float(book.get("wall_seconds", 0.0))
        self.cpu_before = float(book.get("cpu_seconds", 0.0))
        self.outcome["strain"] = sim.strain
        store.write_status("running", strain=sim.strain, target=float(run.stop.strain),
                           wall_seconds=self._wall(), cpu_seconds=self._cpu(), reason=None)
        self._progress(sim.strain, float(run.stop.strain))  # this session's, from now on
        return _Triggers(dx, k)

    def _trigger_loop(self, triggers: _Triggers) -> str | None:
        """Advance to the next event, fire the due operations, checkpoint; returns what
        stopped the run (``strain`` | ``rel_error``), ``None`` when it was interrupted."""
        run, sim, store = self.run_spec, self.sim, self.store
        stop_strain = float(run.stop.strain)
        every_seconds = _interval(run.checkpoint.every_seconds)
        last_ckpt = last_progress = time.monotonic()
        while True:
            if sim.strain >= stop_strain:
                return "strain"
            sim.advance_to(triggers.next_strain(stop_strain))
            s = sim.strain
            self.outcome["strain"] = s
            if triggers.due("sample", s):
                self._sample()
                triggers.advance("sample", s)
            if triggers.due("microstructure", s):
                self._sample_microstructure()
                triggers.advance("microstructure", s)
            if triggers.due("snapshot", s):
                self.frames.append(simulation_frame(sim))
                triggers.advance("snapshot", s)
            on_grid = triggers.due("checkpoint", s)
            if on_grid:
                triggers.advance("checkpoint", s)
            indices, intervals = dict(triggers.k), dict(triggers.dx)
            if on_grid and run.stop.rel_error is not None and self._error_small_enough():
                self._checkpoint(indices, intervals, "rel_error")
                return "rel_error"
            if s >= stop_strain:
                self._checkpoint(indices, intervals, "strain")
                return "strain"
            now = time.monotonic()
            if on_grid or now - last_ckpt >= every_seconds or self._stop_requested():
                self._checkpoint(indices, intervals, None)
                last_ckpt = now
                store.write_status("running", strain=s, target=stop_strain,
                                   wall_seconds=self._wall(), cpu_seconds=self._cpu(),
                                   reason=None)
                if self._stop_requested():
                    store.write_status("pending", strain=s, target=stop_strain,
                                       wall_seconds=self._wall(), cpu_seconds=self._cpu(),
                                       reason="interrupted")
                    self.log.info("interrupted at strain %.6g (step %d): checkpointed", s,
                                  sim.steps)
                    self.outcome.update(outcome="interrupted", reason="interrupted")
                    self._progress(s, stop_strain)
                    return None
            if now - last_progress >= PROGRESS_SECONDS:
                self._progress(s, stop_strain)
                last_progress = now

    def _checkpointed_at(self, steps: int) -> bool:
        return int(self.book.get("steps", -1)) == steps

    # -- operations -----------------------------------------------------------------------
    def _sample(self) -> None:
        sim = self.sim
        row = sim.sample()
        required = getattr(sim, "finite_columns", None) or row
        bad = [k for k in required if not np.all(np.isfinite(row.get(k, np.nan)))]
        if bad:
            raise RunFailure(f"non-finite {', '.join(bad)} at strain {sim.strain:.6g} "
                             f"(step {sim.steps})")
        self.ts_rows.append({"strain": sim.strain, "time": sim.time, "steps": sim.steps, **row})

    def _sample_microstructure(self) -> None:
        sim = self.sim
        sample = sim.microstructure()
        if sample:
            self.ms_rows.append({"strain": sim.strain, "time": sim.time, **sample})

    def _wall(self) -> float:
        return self.wall_before + time.monotonic() - self.t_session

    def _cpu(self) -> float:
        """CPU seconds of the run so far (this process's, all its threads, since it took
        the run; a worker runs one run at a time)."""
        return self.cpu_before + time.process_time() - self.cpu_session

    def _checkpoint(self, indices: dict, intervals: dict, stopped_by: str | None) -> None:
        if not self.lock.still_held():
            if not self.store.params_path.exists():
                raise LockLost(_folder_gone(self.store))
            raise LockLost(f"lock {self.lock.path} is no longer ours")
        # Segments first, then the checkpoint that covers them (see store.py).
        for kind, rows in (("timeseries", self.ts_rows), ("microstructure", self.ms_rows)):
            if rows:
                self.store.write_segment(kind, self.segments[kind], _columns(rows))
                self.segments[kind] += 1
                rows.clear()
        if self.frames:  # appended and fsynced before the checkpoint that counts them
            self.frames_written = self.trajectory.append(self.frames)
            self.frames.clear()
        sim = self.sim
        self.book = {"run_id": self.run_spec.run_id, "strain": sim.strain, "time": sim.time,
                     "steps": sim.steps, "segments": dict(self.segments),
                     "snapshot_frames": self.frames_written, "next": dict(indices),
                     "intervals": {k: v if v is not None and math.isfinite(v) else None
                                   for k, v in intervals.items()},  # None: off (standard JSON)
                     "wall_seconds": self._wall(), "cpu_seconds": self._cpu(),
                     "stopped_by": stopped_by, "threads": self.threads,
                     "host": socket.gethostname(), "saved": time.time()}
        path = self.store.checkpoints.save(sim.state(), self.book)
        self.lock.touch()
        self.log.info("checkpoint %s at strain %.6g (step %d)", path.name, sim.strain, sim.steps)

    def _error_small_enough(self) -> bool:
        ts = self.store.timeseries()
        if self.ts_rows:
            more = _columns(self.ts_rows)
            ts = concat_samples([ts, more])
        stop = self.run_spec.stop
        return bool(relative_error_reached(ts, column="mu", target=stop.rel_error,
                                           min_strain=stop.min_strain or 0.0))

    def _progress(self, strain: float, target: float) -> None:
        now = time.monotonic()
        steps = int(self.sim.steps)
        # steps per unit strain and strain per second over the last RATE_WINDOW progress
        # updates (about a minute): what users plan campaigns with (adaptive-dt engines
        # change it as the flow evolves) and what `status` predicts the remaining time from
        marks = self._rate_marks
        if not marks or strain > marks[-1][0]:
            marks.append((strain, steps, now))
        d_strain = marks[-1][0] - marks[0][0]
        rate = (marks[-1][1] - marks[0][1]) / d_strain if d_strain > 0 else None
        d_time = now - marks[0][2]
        speed = d_strain / d_time if d_strain > 0 and d_time >= RATE_MIN_SECONDS else None
        try:
            self.store.write_progress(strain=strain, target=target, wall_seconds=self._wall(),
                                      cpu_seconds=self._cpu(),
                                      session_seconds=now - self.t_session, pid=os.getpid(),
                                      host=socket.gethostname(), steps=steps,
                                      steps_per_strain=rate, strain_per_second=speed,
                                      rate_seconds=d_time if speed else None,
                                      phase="shearing")
        except OSError:
            pass  # progress is for display only; the next checkpoint reports a full disk

    def _setup_progress(self, phase: str, **info) -> None:
        """The engine's set-up reports (``Simulation.progress_hook``: the dem packing)."""
        try:
            self.store.write_progress(strain=0.0, target=float(self.run_spec.stop.strain),
                                      wall_seconds=self._wall(), cpu_seconds=self._cpu(),
                                      session_seconds=time.monotonic() - self.t_session,
                                      pid=os.getpid(), host=socket.gethostname(), steps=0,
                                      steps_per_strain=None, strain_per_second=None,
                                      phase=phase, **info)
        except OSError:
            pass

    def _finish(self, stopped_by: str) -> None:
        run, sim, store = self.run_spec, self.sim, self.store
        if not self._checkpointed_at(sim.steps):
            self._checkpoint(self.book.get("next", {}), self.book.get("intervals", {}), stopped_by)
        derived = getattr(sim.params, "derived", None)
        result = _result(store, run, sim.strain, self.log, derived() if callable(derived) else {})
        store.write_result(result)
        store.write_status("done", strain=sim.strain, target=float(run.stop.strain),
                           wall_seconds=self._wall(), cpu_seconds=self._cpu(), reason=None,
                           stopped_by=stopped_by,
                           rel_error=run.stop.rel_error, steps=sim.steps)
        self._progress(sim.strain, float(run.stop.strain))
        self.log.info("done at strain %.6g (step %d, stopped by %s), wall %.1f s", sim.strain,
                      sim.steps, stopped_by, self._wall())
        self.outcome.update(outcome="done", strain=sim.strain)
        sim.close()


def _result(store: RunStore, run: RunSpec, strain: float, log: logging.Logger,
            derived: dict | None = None) -> dict:
    """``result.json``: ``statistics.steady.summarize`` of the samples plus the run fields
    (``derived``: the engine's derived control parameters, e.g. kappa0 and I_a)."""
    try:
        summary = summarize(store.timeseries(), store.microstructure())
    except Exception as exc:  # a bug in the analysis must not lose a finished run
        log.error("summarize failed: %s\n%s", exc, traceback.format_exc())
        summary = {"values": {}, "analysis_error": f"{type(exc).__name__}: {exc}"}
    return {**summary, "run_id": run.run_id, "engine": run.engine, "params": run.params,
            "axes": run.axes, "seed": run.seed, "strain": strain, "state": "done",
            "derived": dict(derived or {}),
            "provenance": provenance()}
