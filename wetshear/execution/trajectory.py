"""A run's snapshot trajectory: one GSD file (``<run_dir>/trajectory.gsd``) that standard
viewers open, kept consistent with the run's checkpoints.

Crash safety. GSD files are append-only, so the trajectory follows the rule of the sample
segments (:mod:`wetshear.execution.store`): the frames taken since the last checkpoint are
kept in memory; at a checkpoint they are appended to the file, which is then fsynced, and
only then is the checkpoint written, with the number of frames it covers
(``book["snapshot_frames"]``). A run that resumes (after SIGKILL, a power loss, a failed
write, a retry) first brings the file back to exactly that many frames: frames appended by a
session that died before its checkpoint (possibly a torn last frame: GSD only indexes
complete chunks) are cut by rewriting the covered frames into a temporary file that
replaces the trajectory atomically (:func:`wetshear.atomic.atomic_path`); they are taken
again, identically, when the run passes their strains again. So the file never holds a
duplicated or a missing frame once the run has resumed, and readers
(:meth:`wetshear.execution.store.RunStore.snapshot_frames`) read only covered frames
meanwhile. A trajectory that cannot be read at all is kept as ``trajectory.gsd.corrupt``
with a warning and a new one is started.
"""

from __future__ import annotations

import inspect
import os
from pathlib import Path
from typing import Iterable

from wetshear import __version__
from wetshear.atomic import WriteError, atomic_path, fsync_dir

SCHEMA = ("hoomd", [1, 4])  # the HOOMD schema version gsd.hoomd writes and reads


def snapshot_configuration(sim):
    """The configuration a frame records: the interacting pairs only where the engine can
    skip the others (the dem engine's ``full=False``: every pair that carries a force)."""
    method = sim.configuration
    if "full" in inspect.signature(method).parameters:
        return method(full=False)
    return method()


def simulation_frame(sim):
    """One ``gsd.hoomd.Frame`` of the simulation's current state."""
    from wetshear.measure.snapshot import gsd_frame

    return gsd_frame(snapshot_configuration(sim), sim.steps)


def open_gsd(path: Path | str, mode: str):
    """``gsd.hoomd.HOOMDTrajectory`` of ``path`` (``mode`` as ``gsd.fl.open``); new files are
    stamped with wetshear's name and version and the HOOMD schema 1.4 (single precision,
    what every HOOMD-schema reader accepts)."""
    import gsd.fl
    import gsd.hoomd

    schema, version = SCHEMA
    handle = gsd.fl.open(name=str(path), mode=mode, application=f"wetshear {__version__}",
                         schema=schema, schema_version=version)
    return gsd.hoomd.HOOMDTrajectory(handle)


def _fsync(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class Trajectory:
    """The GSD trajectory at ``path`` (need not exist)."""

    def __init__(self, path: Path | str):
        self.path = Path(path)

    def __len__(self) -> int:
        """Frames in the file (0 when there is none); raises ``RuntimeError`` / ``OSError``
        when the file is not a readable GSD file."""
        if not self.path.exists():
            return 0
        with open_gsd(self.path, "r") as traj:
            return len(traj)

    def append(self, frames: Iterable) -> int:
        """Append ``frames`` (``gsd.hoomd.Frame``) and make them durable (fsync of the file,
        and of the folder when the file is new); returns the number of frames now in the file.
        An ``OSError`` (disk full, ...) is raised as :class:`wetshear.atomic.WriteError`."""
        frames = list(frames)
        new = not self.path.exists()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open_gsd(self.path, "a") as traj:
                for frame in frames:
                    traj.append(frame)
                traj.flush()
                n = len(traj)
            _fsync(self.path)
        except WriteError:
            raise
        except OSError as exc:
            raise WriteError(self.path, exc) from exc
        if new:
            fsync_dir(self.path.parent)
        return n

    def keep(self, n: int) -> None:
        """Cut the file back to its first ``n`` frames, atomically (the covered frames are
        copied, chunk by chunk, into a temporary file that replaces the trajectory);
        ``n = 0`` removes it. The file must hold at least ``n`` frames."""
        import gsd.fl

        if n <= 0:
            if self.path.exists():
                self.path.unlink()
                fsync_dir(self.path.parent)
            return
        with gsd.fl.open(name=str(self.path), mode="r") as src:
            if src.nframes < n:
                raise ValueError(f"{self.path} holds {src.nframes} frames, fewer than {n}")
            names = src.find_matching_chunk_names("")
            with atomic_path(self.path) as tmp:
                with gsd.fl.open(name=str(tmp), mode="w", application=src.application,
                                 schema=src.schema, schema_version=list(src.schema_version)) as dst:
                    for frame in range(n):
                        for name in names:
                            if src.chunk_exists(frame=frame, name=name):
                                dst.write_chunk(name=name, data=src.read_chunk(frame=frame, name=name))
                        dst.end_frame()

    def read(self, indices: Iterable[int] | None = None) -> list:
        """Frames (``gsd.hoomd.Frame``) at ``indices`` (default: all)."""
        with open_gsd(self.path, "r") as traj:
            idx = range(len(traj)) if indices is None else indices
            return [traj[i] for i in idx]


def reconcile(traj: Trajectory, covered: int, warn) -> int:
    """Bring ``traj`` to the ``covered`` frames its run's checkpoint counts (on resume);
    returns the number of frames it holds afterwards (``covered``, or fewer when frames
    were lost: then ``warn(message)`` says so)."""
    if not traj.path.exists():
        if covered:
            warn(f"{traj.path.name} is missing: its {covered} frames are lost; new frames "
                 "go to a new file")
        return 0
    try:
        have = len(traj)
    except (RuntimeError, OSError) as exc:
        aside = traj.path.with_name(traj.path.name + ".corrupt")
        os.replace(traj.path, aside)
        warn(f"{traj.path.name} is unreadable ({exc}): kept as {aside.name}, new frames go "
             "to a new file")
        return 0
    if have == covered:
        return covered
    if have < covered:
        warn(f"{traj.path.name} holds {have} frames, its checkpoint counts {covered}: "
             f"frames {have} to {covered - 1} are lost")
        return have
    traj.keep(covered)
    return covered
