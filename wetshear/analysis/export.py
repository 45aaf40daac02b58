"""``wetshear export RUN_DIR``: a run's states as a trajectory that standard viewers open.

What is exported (``--frames``):

* ``final`` (default): the newest verified checkpoint (the final state of a finished run);
* ``checkpoints``: every kept checkpoint (the newest and the previous one), oldest first;
* ``snapshots``: the frames ``sample.snapshots`` recorded in ``trajectory.gsd`` (those the
  newest checkpoint covers), e.g. to convert them to extended XYZ.

Checkpoint frames are rebuilt by loading the state into the run's engine and taking its
configuration, so runs made before snapshots existed export too. Formats (``--format``):
``gsd`` (HOOMD schema: grains, pairs as bonds with their forces, the sheared cell as a
triclinic box; :mod:`wetshear.measure.snapshot`) or ``xyz`` (extended XYZ, grains only).
The file goes to ``RUN_DIR/export/<frames>.<format>`` unless ``--output`` names one; it is
written atomically.
"""

from __future__ import annotations

import logging
from pathlib import Path

import click

from wetshear.atomic import atomic_path, write_bytes
from wetshear.errors import InputError
from wetshear.execution.checkpoint import CorruptCheckpoint, decode
from wetshear.execution.store import RunStore
from wetshear.execution.trajectory import Trajectory, open_gsd, simulation_frame

log = logging.getLogger("wetshear.export")

FRAMES = ("final", "checkpoints", "snapshots")
FORMATS = ("gsd", "xyz")


def _store(run_dir: Path) -> RunStore:
    store = RunStore(Path(run_dir))
    if store.params() is None:
        raise InputError(f"{run_dir}: not a run folder (no params.json); pass "
                         "<output>/runs/<run_id>")
    return store


def run_simulation(store: RunStore):
    """A simulation of the run's engine and parameters (``params.json``), not initialized."""
    from wetshear.engine import get_engine

    record = store.params()
    entry = get_engine(record["engine"])
    params = entry.load_params_model().model_validate(record["params"])
    return entry.load_simulation()(params, threads=1,
                                   deterministic=bool(record.get("deterministic", True)))


def checkpoint_states(store: RunStore, which: str) -> list[dict]:
    """Engine states of the newest (``final``) or of every kept verified checkpoint
    (``checkpoints``, oldest first); a corrupt one is skipped with a warning."""
    states = []
    for _, path in store.checkpoints.paths():
        try:
            state, _book = decode(path.read_bytes())
        except (CorruptCheckpoint, FileNotFoundError) as exc:
            log.warning("%s: skipping checkpoint %s (%s)", store.run_dir, path.name, exc)
            continue
        states.append(state)
        if which == "final":
            break
    return states[::-1]


def run_frames(run_dir: Path, which: str = "final") -> list:
    """``gsd.hoomd.Frame`` s of a run (see the module docstring for ``which``)."""
    store = _store(run_dir)
    if which == "snapshots":
        n = store.snapshot_frames()
        if not n:
            raise InputError(f"{run_dir}: no snapshot frames (the campaign's sample block "
                             "has no `snapshots: {every_strain: X}`, or none is covered by a "
                             "checkpoint yet); use --frames final or checkpoints",
                             key="--frames", value=which)
        return Trajectory(store.trajectory_path).read(range(n))
    if which not in FRAMES:
        raise InputError("unknown frame selection", key="--frames", value=which,
                         allowed=" | ".join(FRAMES))
    states = checkpoint_states(store, which)
    if not states:
        raise InputError(f"{run_dir}: no valid checkpoint to export yet")
    sim = run_simulation(store)
    frames = []
    for state in states:
        sim.load_state(state)
        frames.append(simulation_frame(sim))
    return frames


def write_frames(frames: list, path: Path, fmt: str) -> Path:
    """Write ``frames`` to ``path`` atomically as ``gsd`` or extended ``xyz``."""
    from wetshear.measure.snapshot import extxyz_frame

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if fmt == "gsd":
        with atomic_path(path) as tmp:
            with open_gsd(tmp, "w") as traj:
                for frame in frames:
                    traj.append(frame)
    elif fmt == "xyz":
        write_bytes(path, "".join(extxyz_frame(f) for f in frames).encode())
    else:
        raise InputError("unknown format", key="--format", value=fmt, allowed=" | ".join(FORMATS))
    return path


def export_command(run_dir: Path, fmt: str = "gsd", frames: str = "final",
                   output: Path | None = None) -> Path:
    """Export the run's ``frames`` as ``fmt``; prints and returns the path written."""
    run_dir = Path(run_dir)
    selected = run_frames(run_dir, frames)
    path = Path(output) if output else run_dir / "export" / f"{frames}.{fmt}"
    write_frames(selected, path, fmt)
    strains = [float(f.log["wetshear/strain"][0]) for f in selected]
    click.echo(f"wrote {path} ({len(selected)} frame{'s' if len(selected) != 1 else ''}, "
               f"strain {min(strains):.6g} to {max(strains):.6g}, {selected[0].particles.N} "
               f"grains, {path.stat().st_size / 1e6:.3g} MB)")
    return path
