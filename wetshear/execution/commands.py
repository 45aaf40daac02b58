"""``wetshear run`` and ``wetshear status``.

``status --json`` prints a list of objects
``{"run_id", "params", "axes", "state", "strain", "target", "steps_per_strain",
"wall_seconds", "elapsed_seconds", "cpu_seconds", "phase", "remaining_seconds",
"remaining_from", "mu", "mu_err", "Phi", "Phi_err", "reason", "lock", "note"}``;
``wall_seconds`` = ``elapsed_seconds`` is the run's wall time so far (live while it runs),
``remaining_seconds`` the predicted wall time to ``stop.strain`` (``remaining_from``:
``rate``, the running run's own strain rate over about the last minute, or ``plan``, the
prediction of ``wetshear plan`` for the layout ``wetshear run`` would use), ``phase``
``packing`` | ``shearing`` while running; ``state`` is ``pending`` | ``running`` |
``done`` | ``failed`` | ``localized`` (done, but the flow localized: SPEC §1.8) |
``blocked`` (its lock is in a state wetshear leaves to the user, e.g. a directory: see
``note``); ``mu``/``Phi`` come from ``result.json`` ``values`` (``null`` until the run is
done). ``lock`` is ``{"state": free|held|stale|blocked, "reason"}`` as
:func:`wetshear.execution.lock.inspect_lock` judges it (the rule ``wetshear run`` follows);
``note`` says in one sentence why a run is not simply pending or done (a lock found, a
failure reason, a disk that was full, ``drifting (Phi)`` for a finished run whose steady
window still trends: ``drifting`` lists those key columns, see
:func:`wetshear.statistics.steady.drift_test`), ``null`` otherwise. The table shows ``note`` as its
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
    wall = status.get("wall_seconds")
    remaining = phase = None
    if verdict.state == "held" and verdict.readable:
        if state != "done" or _extending(status, run):
            state = "running"
            p = store.progress() or {}
            strain = float(p.get("strain", strain))
            spu = p.get("steps_per_strain") or spu  # the last minute
            note = f"lock {verdict.reason}"
            wall, remaining, phase, detail = _live(p, wall, run)
            if detail:
                note = f"{detail}; {note}"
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
    drifting = _drifting(result) if state in ("done", "localized") else []
    if drifting:
        text = f"drifting ({', '.join(drifting)})"
        note = f"{note}; {text}" if note else text
    if state in ("done", "localized") and (result or {}).get("ordered"):
        q6 = (((result.get("microstructure") or {}).get("Q6") or {}).get("mean"))
        text = "ordered (Q6 = %.2f)" % q6 if isinstance(q6, (int, float)) else "ordered"
        note = f"{note}; {text}" if note else text
    mu, mu_err = _value(result, "mu")
    phi, phi_err = _value(result, "Phi")
    steady_spu, _ = _value(result, "steps_per_strain")  # adaptive-dt engines: steady window
    return {"run_id": run.run_id, "params": run.params, "axes": run.axes, "state": state,
            "strain": strain, "target": run.stop.strain,
            "steps_per_strain": steady_spu if steady_spu is not None else spu,
            "wall_seconds": wall, "elapsed_seconds": wall,
            "cpu_seconds": status.get("cpu_seconds"), "phase": phase,
            "remaining_seconds": remaining,
            "remaining_from": "rate" if remaining is not None else None,
            "mu": mu, "mu_err": mu_err,
            "Phi": phi, "Phi_err": phi_err, "drifting": drifting,
            "reason": status.get("reason"),
            "lock": {"state": verdict.state, "reason": verdict.reason or None}, "note": note}


def _drifting(result: dict | None) -> list[str]:
    """The key columns whose steady window still drifts (``steady.drift`` of result.json;
    none for results written before the drift test)."""
    drift = ((result or {}).get("steady") or {}).get("drift") or {}
    return [c for c, flag in drift.items() if flag]


#: progress.json older than this is not extrapolated (its process may be stuck or gone)
LIVE_SECONDS = 600.0


def _live(progress: dict, wall: float | None, run: RunSpec
          ) -> tuple[float | None, float | None, str | None, str | None]:
    """(elapsed wall seconds now, remaining seconds from the run's measured strain rate,
    phase, a note on the set-up phase) of a running run from its ``progress.json``.

    The worker refreshes ``progress.json`` after each compiled chunk (about once a second;
    less often when one chunk between two samples takes longer, e.g. at I = 1e-4), so the
    elapsed time is its ``wall_seconds`` plus the file's age; ``status.json`` is only
    rewritten at checkpoints."""
    import time

    if not progress:
        return wall, None, None, None
    age = time.time() - float(progress.get("updated", time.time()))
    live = 0.0 <= age <= LIVE_SECONDS
    wall = progress.get("wall_seconds", wall)
    if wall is not None and live:
        wall = float(wall) + age
    phase = progress.get("phase")
    detail = None
    if phase == "packing":
        detail = (f"packing: minimisation {progress.get('minimisations', '?')}, Phi "
                  f"{float(progress.get('Phi', math.nan)):.4f}")
    speed = progress.get("strain_per_second")
    remaining = None
    if speed and phase != "packing":
        left = max(float(run.stop.strain) - float(progress.get("strain", 0.0)), 0.0)
        remaining = max(left / float(speed) - (age if live else 0.0), 0.0)
    return wall, remaining, phase, detail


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
    if seconds is None or not math.isfinite(seconds):
        return "-"
    seconds = int(seconds)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def _left(record: dict[str, Any]) -> str:
    seconds = record.get("remaining_seconds")
    if record["state"] in ("done", "localized") or seconds is None:
        return "-"
    return _wall(seconds) + ("*" if record.get("remaining_from") == "plan" else "")


def status_table(campaign: Campaign, records: list[dict[str, Any]],
                 summary: dict[str, Any] | None = None) -> str:
    varying = [a for a, values in campaign.axes.items() if len(values) > 1]
    notes = any(r.get("note") for r in records)
    rates = any(r.get("steps_per_strain") for r in records)
    lefts = any(r.get("remaining_seconds") for r in records)
    header = (["run_id", *varying, "state", "strain", "wall"] + (["left"] if lefts else [])
              + (["steps/strain"] if rates else [])
              + ["mu*", "Phi"] + (["note"] if notes else []))
    rows = [[r["run_id"], *(_fmt(r["axes"].get(a)) for a in varying), r["state"],
             f"{r['strain']:.4g}/{r['target']:.4g}", _wall(r["wall_seconds"])]
            + ([_left(r)] if lefts else [])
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
    if summary and summary["remaining_seconds"] is not None and (
            summary["running"] or summary["pending"]):
        lines.append(_summary_line(summary))
    return "\n".join(lines)


def _summary_line(summary: dict[str, Any]) -> str:
    from wetshear.execution.plan import duration

    parts = []
    if summary["from_rate"]:
        parts.append(f"{summary['from_rate']} run(s) from their measured rate")
    if summary["from_plan"]:
        parts.append(f"{summary['from_plan']} from the plan (*)")
    return (f"campaign: elapsed {duration(summary['elapsed_seconds'])} of run time, "
            f"remaining ~{duration(summary['remaining_seconds'])} on {summary['layout_text']} "
            f"({', '.join(parts)}; calibration: {summary['calibration']})")


def campaign_eta(campaign: Campaign, runs: list[RunSpec], records: list[dict[str, Any]]
                 ) -> dict[str, Any] | None:
    """Fill the plan-based ``remaining_seconds`` of the records and return the campaign's
    remaining wall time on the layout ``wetshear run`` would use (:mod:`.plan`); ``None``
    when the plan cannot be made (an engine without a cost model)."""
    from wetshear.bench.calibration import load_calibration
    from wetshear.execution.plan import campaign_layout, remaining

    try:
        calibration = load_calibration()
        summary = remaining(campaign, runs, records, campaign_layout(campaign, len(runs)),
                            calibration)
    except Exception:  # an ETA must never stop `status`
        return None
    summary["elapsed_seconds"] = sum(float(r.get("elapsed_seconds") or 0.0) for r in records)
    summary["calibration"] = calibration.source
    return summary


def status_command(path: str | Path, as_json: bool = False) -> None:
    """Print the state of every run of the campaign at ``path`` (table or JSON list)."""
    campaign, runs = _load(path)
    records = [run_state(campaign.output, r) for r in runs]
    summary = campaign_eta(campaign, runs, records)
    from wetshear.execution.orphans import orphan_report

    orphans = orphan_report(campaign)
    if as_json:
        from wetshear.atomic import dumps

        click.echo(dumps(records))
    else:
        click.echo(status_table(campaign, records, summary))
    for line in orphans:  # on stderr with --json, so that stdout stays one JSON document
        click.echo(line, err=as_json)
