"""``wetshear run`` and ``wetshear status``.

``status --json`` prints a list of objects
``{"run_id", "params", "axes", "state", "strain", "target", "wall_seconds", "mu", "mu_err",
"Phi", "Phi_err", "reason", "lock", "note"}``; ``state`` is ``pending`` | ``running`` |
``done`` | ``failed`` | ``localized`` (done, but the flow localized: SPEC §1.8) |
``blocked`` (its lock is in a state wetshear leaves to the user, e.g. a directory: see
``note``); ``mu``/``Phi`` come from ``result.json`` ``values`` (``null`` until the run is
done). ``lock`` is ``{"state": free|held|stale|blocked, "reason"}`` as
:func:`wetshear.execution.lock.inspect_lock` judges it (the rule ``wetshear run`` follows);
``note`` says in one sentence why a run is not simply pending or done (a lock found, a
failure reason, a disk that was full), ``null`` otherwise. The table shows ``note`` as its
last column. The output is standard JSON: infinite values are the strings ``"inf"`` /
``"-inf"`` and NaN is ``null``, like ``expand --json`` and every JSON file wetshear writes.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click

from wetshear.campaign.spec import Campaign, RunSpec
from wetshear.execution.lock import inspect_lock
from wetshear.execution.runner import run_store


def _load(path, only=None) -> tuple[Campaign, list[RunSpec]]:
    from wetshear.campaign.expand import load_campaign
    from wetshear.campaign.select import select_runs

    campaign = load_campaign(path)
    runs = select_runs(campaign.runs, only) if only else list(campaign.runs)
    return campaign, runs


def run_command(path: str | Path, jobs: int | None = None, executor: str | None = None,
                scheduler: str | None = None, only: str | None = None,
                dry_run: bool = False) -> int:
    """Run, resume or extend the (selected) runs of the campaign at ``path``.

    Returns the exit status: 0 all selected runs done, 1 some failed, 128 + signal number
    when interrupted by SIGINT/SIGTERM (every active run checkpointed first)."""
    from wetshear.execution.executors import make_executor
    from wetshear.execution.schedule import dry_run as plan_runs
    from wetshear.execution.schedule import run_campaign

    campaign, runs = _load(path, only)
    if dry_run:
        for run, action in plan_runs(campaign, runs):
            axes = " ".join(f"{k}={_fmt(v)}" for k, v in run.axes.items())
            wait = f" (after {run.after})" if run.after and action != "done" else ""
            click.echo(f"{run.run_id}  {axes}  {action}{wait}")
        return 0
    kind = executor or campaign.executor.kind
    ex = make_executor(kind, jobs=jobs, n_runs=len(runs), scheduler=scheduler,
                       spec=campaign.executor)
    return run_campaign(campaign, runs, executor=ex)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "inf" if math.isinf(v) and v > 0 else f"{v:.4g}"
    return str(v)


def _value(result: dict | None, column: str) -> tuple[float | None, float | None]:
    entry = ((result or {}).get("values") or {}).get(column) or {}
    return entry.get("mean"), entry.get("err")


def run_state(campaign_output: Path, run: RunSpec) -> dict[str, Any]:
    """The status record of one run as ``status --json`` prints it."""
    store = run_store(campaign_output, run.run_id)
    status = store.status()
    state = status.get("state", "pending")
    strain = float(status.get("strain", 0.0))
    verdict = inspect_lock(store.lock_path)
    note = None
    steps = status.get("steps")
    spu = steps / strain if steps and strain > 0 else None  # whole run so far
    if verdict.state == "held" and verdict.readable:
        if state != "done" or _extending(status, run):
            state = "running"
            p = store.progress()
            strain = float(p.get("strain", strain)) if p else strain
            spu = (p or {}).get("steps_per_strain") or spu  # the last minute
            note = f"lock {verdict.reason}"
    elif verdict.state == "held":  # an unreadable record within its grace period
        if state != "done":
            state = "pending"
        note = f"lock {verdict.reason}"
    elif verdict.state == "stale":
        if state == "running":
            state = "pending"  # its process died; the next `wetshear run` resumes it
        if state != "done":
            note = f"stale lock ({verdict.reason}): the next `wetshear run` takes it over"
    elif verdict.state == "blocked":
        if state != "done":
            state = "blocked"
        note = verdict.reason
    elif state == "running":
        state = "pending"  # its process died and its lock is gone
    if note is None and state in ("failed", "pending") and status.get("reason"):
        note = status["reason"] if state == "failed" or status["reason"] != "interrupted" \
            else None
    result = store.result() if state == "done" else None
    if state == "done" and result and result.get("localized"):
        state = "localized"
    if state == "done" and result is None:
        state = "pending"
        note = "result.json is missing or corrupt: the next `wetshear run` rewrites it"
    if state == "done" and _extending(status, run):
        state = "pending"  # stop.strain grew: will be extended
    mu, mu_err = _value(result, "mu")
    phi, phi_err = _value(result, "Phi")
    steady_spu, _ = _value(result, "steps_per_strain")  # adaptive-dt engines: steady window
    return {"run_id": run.run_id, "params": run.params, "axes": run.axes, "state": state,
            "strain": strain, "target": run.stop.strain,
            "steps_per_strain": steady_spu if steady_spu is not None else spu,
            "wall_seconds": status.get("wall_seconds"), "mu": mu, "mu_err": mu_err,
            "Phi": phi, "Phi_err": phi_err, "reason": status.get("reason"),
            "lock": {"state": verdict.state, "reason": verdict.reason or None}, "note": note}


def _extending(status: dict, run: RunSpec) -> bool:
    return (float(status.get("strain", 0.0)) < run.stop.strain
            and status.get("stopped_by") != "rel_error")


def _pm(mean, err) -> str:
    if mean is None:
        return "-"
    return f"{mean:.4g} ± {err:.2g}" if err is not None else f"{mean:.4g}"


def _rate(steps_per_strain) -> str:
    return f"{steps_per_strain:.3g}" if steps_per_strain else "-"


def _wall(seconds) -> str:
    if seconds is None:
        return "-"
    seconds = int(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def status_table(campaign: Campaign, records: list[dict[str, Any]]) -> str:
    varying = [a for a, values in campaign.axes.items() if len(values) > 1]
    notes = any(r.get("note") for r in records)
    rates = any(r.get("steps_per_strain") for r in records)
    header = (["run_id", *varying, "state", "strain", "wall"] + (["steps/strain"] if rates else [])
              + ["mu*", "Phi"] + (["note"] if notes else []))
    rows = [[r["run_id"], *(_fmt(r["axes"].get(a)) for a in varying), r["state"],
             f"{r['strain']:.4g}/{r['target']:.4g}", _wall(r["wall_seconds"])]
            + ([_rate(r.get("steps_per_strain"))] if rates else [])
            + [_pm(r["mu"], r["mu_err"]), _pm(r["Phi"], r["Phi_err"])]
            + ([r.get("note") or ""] if notes else []) for r in records]
    widths = [max([len(h)] + [len(row[i]) for row in rows]) for i, h in enumerate(header)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(header, widths, strict=True)).rstrip()]
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip() for row in rows]
    counts: dict[str, int] = {}
    for r in records:
        counts[r["state"]] = counts.get(r["state"], 0) + 1
    lines.append(", ".join(f"{n} {s}" for s, n in sorted(counts.items())) or "no runs")
    return "\n".join(lines)


def status_command(path: str | Path, as_json: bool = False) -> None:
    """Print the state of every run of the campaign at ``path`` (table or JSON list)."""
    campaign, runs = _load(path)
    records = [run_state(campaign.output, r) for r in runs]
    from wetshear.execution.orphans import orphan_report

    orphans = orphan_report(campaign)
    if as_json:
        from wetshear.atomic import dumps

        click.echo(dumps(records))
    else:
        click.echo(status_table(campaign, records))
    for line in orphans:  # on stderr with --json, so that stdout stays one JSON document
        click.echo(line, err=as_json)
