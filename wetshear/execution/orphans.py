"""Run folders the campaign no longer names: listed, adopted or archived, never deleted.

A run id changes only when the physics of the run changes (:mod:`wetshear.campaign.identity`):
after an upgrade that changes a default, or an edit of the campaign file, the finished runs
computed before are still under ``<output>/runs/`` but under ids the campaign does not
name. ``wetshear status`` and ``wetshear run`` list them, each with the campaign run it is
closest to (same engine and seed, fewest differing parameters) and the parameters that
differ. Then, by the user's decision:

``wetshear orphans adopt CAMPAIGN.yaml OLD_ID [--into NEW_ID]``
    The old folder becomes the campaign run ``NEW_ID`` (default: its closest run): it is
    renamed ``runs/NEW_ID``; ``params.json`` is rewritten for the new run with the old
    record kept under ``adopted_from`` (and as ``params.adopted-from-OLD_ID.json``);
    ``result.json`` gets the new id. Adopt only when the differing parameters do not change
    this run's physics (e.g. a parameter that did not exist yet and whose value reproduces
    the old behaviour): a later extension continues it with the new parameters. Refused
    when ``runs/NEW_ID`` already holds a run.
``wetshear orphans archive CAMPAIGN.yaml OLD_ID|--all``
    The folder moves to ``<output>/archive/OLD_ID`` (kept, no longer listed).
``wetshear orphans list CAMPAIGN.yaml``
    The list ``status`` prints.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from wetshear.atomic import write_json
from wetshear.campaign.spec import Campaign, RunSpec
from wetshear.errors import InputError
from wetshear.execution.store import RunStore

MISSING = "(absent)"


@dataclass
class Orphan:
    """A run folder under ``<output>/runs`` whose id the campaign does not name."""

    run_id: str
    path: Path
    state: str
    strain: float
    engine: str | None
    params: dict[str, Any]
    seed: int | None
    closest: RunSpec | None = None
    differences: list[tuple[str, Any, Any]] = field(default_factory=list)

    def describe(self) -> str:
        head = f"{self.run_id} ({self.state}, strain {self.strain:.4g})"
        if self.closest is None:
            return f"{head}: no run of this campaign has its engine and seed"
        axes = " ".join(f"{k}={v}" for k, v in self.closest.axes.items())
        diff = "; ".join(f"{k}: {_fmt(old)} -> {_fmt(new)}" for k, old, new in self.differences)
        return f"{head}: closest {self.closest.run_id} ({axes}), differs in {diff or 'nothing'}"


def _fmt(v: Any) -> str:
    return v if v == MISSING else json.dumps(v)


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(d, dict):
        return {prefix[:-1]: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _same(a: Any, b: Any) -> bool:
    from wetshear.campaign.identity import canonical

    try:
        return canonical(a) == canonical(b)
    except TypeError:
        return a == b


def differences(old: dict[str, Any], new: dict[str, Any]) -> list[tuple[str, Any, Any]]:
    """``(dotted parameter, old value, new value)`` for every parameter that differs
    (``MISSING`` where one side lacks it)."""
    a, b = _flatten(old), _flatten(new)
    out = []
    for key in list(a) + [k for k in b if k not in a]:
        va, vb = a.get(key, MISSING), b.get(key, MISSING)
        if not _same(va, vb):
            out.append((key, va, vb))
    return out


def find_orphans(campaign: Campaign, only_done: bool = True) -> list[Orphan]:
    """The run folders under ``<output>/runs`` that ``campaign`` does not name (finished
    ones only unless ``only_done`` is false), each with its closest campaign run."""
    runs_dir = Path(campaign.output) / "runs"
    named = {r.run_id for r in campaign.runs}
    try:
        folders = sorted(p for p in runs_dir.iterdir() if p.is_dir() and p.name not in named)
    except OSError:
        return []
    out = []
    for folder in folders:
        store = RunStore(folder)
        status = store.status()
        if only_done and status.get("state") != "done":
            continue
        try:
            record = store.params() or {}
        except ValueError:
            record = {}
        orphan = Orphan(folder.name, folder, status.get("state", "pending"),
                        float(status.get("strain", 0.0)), record.get("engine"),
                        record.get("params") or {}, record.get("seed"))
        candidates = [r for r in campaign.runs
                      if r.engine == orphan.engine and r.seed == orphan.seed]
        if candidates:
            scored = [(len(differences(orphan.params, r.params)), i, r)
                      for i, r in enumerate(candidates)]
            _, _, best = min(scored, key=lambda t: (t[0], t[1]))
            orphan.closest = best
            orphan.differences = differences(orphan.params, best.params)
        out.append(orphan)
    return out


def orphan_report(campaign: Campaign, limit: int = 20) -> list[str]:
    """Lines telling the user about orphaned finished runs (empty when there are none)."""
    orphans = find_orphans(campaign)
    if not orphans:
        return []
    lines = [f"{len(orphans)} finished run(s) under {Path(campaign.output) / 'runs'} are not "
             "named by this campaign (their parameters differ: an upgrade changed a default, "
             "or the campaign was edited); they are kept as they are, never deleted:"]
    lines += [f"  {o.describe()}" for o in orphans[:limit]]
    if len(orphans) > limit:
        lines.append(f"  ... and {len(orphans) - limit} more")
    lines.append("  adopt one as a campaign run: wetshear orphans adopt "
                 f"{campaign.path} OLD_ID [--into NEW_ID]; or move it aside: wetshear orphans "
                 f"archive {campaign.path} OLD_ID (see "
                 "docs/campaigns.md, 'Upgrades')")
    return lines


def _orphan(campaign: Campaign, run_id: str) -> Orphan:
    for o in find_orphans(campaign, only_done=False):
        if o.run_id == run_id:
            return o
    named = {r.run_id for r in campaign.runs}
    why = ("it is a run of this campaign" if run_id in named
           else f"there is no folder {Path(campaign.output) / 'runs' / run_id}")
    raise InputError(f"{run_id} is not an orphaned run: {why}", file=str(campaign.path))


def adopt(campaign: Campaign, old_id: str, into: str | None = None) -> Path:
    """Make the orphaned run ``old_id`` the campaign run ``into`` (see the module
    docstring); returns the new run folder."""
    from wetshear.execution.runner import params_record

    orphan = _orphan(campaign, old_id)
    target = next((r for r in campaign.runs if r.run_id == into), None) if into \
        else orphan.closest
    if target is None:
        raise InputError(f"no run of this campaign to adopt {old_id} into", file=str(
            campaign.path), value=into, allowed="a run id listed by `wetshear status`")
    new_dir = Path(campaign.output) / "runs" / target.run_id
    if new_dir.exists():
        if any(p.name != "log.txt" for p in new_dir.iterdir()):
            raise InputError(f"{new_dir} already holds a run; archive one of the two first",
                             file=str(campaign.path))
    old_store = RunStore(orphan.path)
    if old_store.lock_path.exists():
        raise InputError(f"{old_store.lock_path} exists: a process may be using the run",
                         file=str(campaign.path))
    old_record = old_store.params() or {}
    diffs = differences(orphan.params, target.params)
    write_json(orphan.path / f"params.adopted-from-{old_id}.json", old_record)
    record = params_record(target)
    record["adopted_from"] = {"run_id": old_id, "time": time.time(), "record": old_record,
                              "differences": [{"param": k, "old": a, "new": b}
                                              for k, a, b in diffs]}
    result = old_store.result()
    if result is not None:
        result.update(run_id=target.run_id, params=target.params, axes=target.axes,
                      adopted_from=old_id)
    if new_dir.exists():  # only a log.txt of a run that never got its lock
        os.replace(new_dir / "log.txt", orphan.path / f"log.{target.run_id}.txt")
        new_dir.rmdir()
    os.rename(orphan.path, new_dir)
    store = RunStore(new_dir)
    store.write_params(record)
    if result is not None:
        store.write_result(result)
    with open(store.log_path, "a", encoding="utf-8") as fh:
        fh.write(f"{time.strftime('%Y-%m-%d %H:%M:%S')} INFO adopted run {old_id} as "
                 f"{target.run_id}; differences: {record['adopted_from']['differences']}\n")
    return new_dir


def archive(campaign: Campaign, old_id: str) -> Path:
    """Move the orphaned run ``old_id`` to ``<output>/archive/`` (never deleted)."""
    orphan = _orphan(campaign, old_id)
    dest_dir = Path(campaign.output) / "archive"
    dest_dir.mkdir(parents=True, exist_ok=True)
    dest = dest_dir / old_id
    n = 1
    while dest.exists():
        dest = dest_dir / f"{old_id}.{n}"
        n += 1
    os.rename(orphan.path, dest)
    return dest
