"""Pictures of the cell: ``wetshear show RUN_DIR --render`` and the snapshot figures of
``make figures`` (:func:`wetshear.plots.snapshot.snapshot_figure`).

The state drawn is the run's latest: the last frame of ``trajectory.gsd`` that the newest
checkpoint covers when it is that checkpoint's state, else the newest checkpoint itself
(loaded into the engine: runs without snapshots render too).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

from wetshear.analysis.export import run_frames
from wetshear.execution.store import RunStore
from wetshear.execution.trajectory import Trajectory
from wetshear.measure.snapshot import view_of_frame
from wetshear.plots.snapshot import write_snapshot

log = logging.getLogger("wetshear.render")


def latest_frame(run_dir: Path):
    """``gsd.hoomd.Frame`` of the run's latest state (see the module docstring)."""
    store = RunStore(Path(run_dir))
    n = store.snapshot_frames()
    if n:
        last = Trajectory(store.trajectory_path).read([n - 1])[0]
        newest = store.latest_checkpoint()
        if newest is None or int(last.configuration.step) >= int(newest.book["steps"]):
            return last
    return run_frames(run_dir, "final")[-1]


def _title(store: RunStore, view) -> str:
    record = store.params() or {}
    axes = record.get("axes") or {}
    where = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                      for k, v in axes.items())
    result = store.result() or {}
    flag = "  (localized)" if result.get("localized") else ""
    return (f"{record.get('engine', '?')} run {record.get('run_id', store.run_dir.name)}: "
            f"{where}  N = {len(view.diameters)}, strain {view.strain:.4g}{flag}")


def render_run(run_dir: Path, path: Path | None = None) -> Path:
    """Write the picture of the run's latest state to ``path`` (default
    ``RUN_DIR/plots/snapshot.png``); returns the path."""
    run_dir = Path(run_dir)
    view = view_of_frame(latest_frame(run_dir))
    path = Path(path) if path else run_dir / "plots" / "snapshot.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    return write_snapshot(view, path, _title(RunStore(run_dir), view))


def representative_runs(campaign) -> list:
    """The finished runs a campaign's snapshot figures show: the ends of its first axis
    (e.g. the smallest and largest I or Vi) and the localized run of smallest P* (the
    shear band), at most three."""
    from wetshear.execution.runner import run_store

    done = [(run, run_store(campaign.output, run.run_id).result()) for run in campaign.runs]
    done = [(run, result) for run, result in done if result]
    if not done:
        return []
    picked = []
    first = next(iter(campaign.axes), None)

    def value(run, axis, default=math.inf):
        v = run.axes.get(axis, default)
        return float(v) if isinstance(v, (int, float)) else default

    if first is not None:
        picked += [min(done, key=lambda d: value(d[0], first))[0],
                   max(done, key=lambda d: value(d[0], first, -math.inf))[0]]
    localized = [run for run, result in done if result.get("localized")]
    if localized:
        picked.append(min(localized, key=lambda run: value(run, "Pstar")))
    unique = []
    for run in picked or [done[0][0]]:
        if run.run_id not in {r.run_id for r in unique}:
            unique.append(run)
    return unique


def campaign_snapshots(campaign) -> list[Path]:
    """One picture per representative run into ``<output>/figures/snapshots/<run_id>.png``."""
    from wetshear.execution.runner import run_store

    written = []
    for run in representative_runs(campaign):
        target = Path(campaign.output) / "figures" / "snapshots" / f"{run.run_id}.png"
        try:
            written.append(render_run(run_store(campaign.output, run.run_id).run_dir, target))
        except Exception as exc:  # one unreadable run must not stop the figures
            log.warning("no snapshot picture of %s: %s", run.run_id, exc)
    return written
