"""``wetshear plan``: what a campaign will cost before it runs, and what is left while it runs.

Per run, :func:`wetshear.bench.cost.run_cost` predicts the steps per unit strain, the
particle-steps, the wall time on the layout's threads and the peak memory (from the
machine's throughput calibration, :mod:`wetshear.bench.calibration`). For the campaign,
:func:`schedule` replays the scheduling rule of :mod:`wetshear.execution.schedule` on the
layout's slots (``nodes x jobs`` concurrent runs of ``threads`` threads each): whenever a
slot is free it takes the first run, in campaign order, whose chain predecessor is done. The
campaign's wall time is when the last run ends (the workers' start-up, imports and the numba
cache load, first); the *critical path* is the chain with the longest summed wall time
(what no number of slots can shorten); CPU hours are core-hours,
the wall time of each run times the cores it holds (what a cluster bills).

Runs stop at ``stop.strain`` at the latest: that is the plan's figure (an upper bound).
With ``stop.rel_error`` a run may stop earlier, but not before ``stop.min_strain``: the
``*_min`` figures are the plan at that strain (a lower bound).

:func:`remaining` is the same replay from now, for ``wetshear status``: a run that is
running holds its slot for its remaining strain at its own measured rate (at the plan's
before it has one), pending runs take their predicted time for what is left of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from wetshear.bench.calibration import Calibration, load_calibration
from wetshear.bench.cost import RunCost, run_cost
from wetshear.campaign.spec import Campaign, RunSpec
from wetshear.errors import InputError


@dataclass(frozen=True)
class Layout:
    """Where the runs execute: ``nodes`` machines of ``cores`` cores, ``jobs`` concurrent
    runs per machine, ``threads`` threads per run; ``kind`` local | slurm | dask."""

    nodes: int
    cores: int
    jobs: int
    threads: int
    kind: str = "local"

    @property
    def slots(self) -> int:
        return self.nodes * self.jobs

    def describe(self) -> str:
        where = (f"{self.nodes} SLURM node{'s' * (self.nodes != 1)} of {self.cores} cores"
                 if self.kind == "slurm" else
                 f"{self.nodes} node{'s' * (self.nodes != 1)} of {self.cores} cores"
                 if self.nodes > 1 else f"one machine of {self.cores} cores")
        return (f"{where}: {self.jobs} concurrent run{'s' * (self.jobs != 1)} x "
                f"{self.threads} thread{'s' * (self.threads != 1)}"
                + (" per node" if self.nodes > 1 else ""))

    def as_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "nodes": self.nodes, "cores": self.cores, "jobs": self.jobs,
                "threads": self.threads}


def _available_cores() -> int:
    from wetshear.execution.executors import available_cores

    return available_cores()


def layout_for(campaign: Campaign, n_runs: int, *, cores: int | None = None,
               jobs: int | None = None, threads: int | None = None,
               nodes: int | None = None) -> Layout:
    """The layout of the command-line options, the gaps filled as ``wetshear run`` fills
    them (:func:`wetshear.execution.executors.make_executor`): a local campaign on this
    machine's cores, ``executor.jobs`` (else one run per core, at most one per run) and
    ``cores // jobs`` threads per run; a ``cluster: slurm`` campaign from its ``options``
    (``cores``, ``processes`` = runs per node, ``jobs`` = nodes; threads per run from
    ``WETSHEAR_THREADS_PER_RUN=N`` in ``job_script_prologue``, else 1, as the workers do)."""
    spec = campaign.executor
    options = spec.options or {}
    slurm = spec.kind == "dask" and spec.cluster == "slurm"
    kind = "slurm" if slurm or (nodes or 1) > 1 else "dask" if spec.kind == "dask" else "local"
    if cores is None:
        cores = int(options.get("cores") or 0) if slurm else 0
        cores = cores or _available_cores()
    if nodes is None:
        nodes = int(options.get("jobs", 1)) if slurm else 1
    if jobs is None:
        if threads is not None:
            jobs = max(1, cores // threads)
        elif slurm and options.get("processes"):
            jobs = int(options["processes"])
        elif slurm:
            jobs = cores
        else:
            jobs = spec.jobs or min(max(n_runs, 1), cores)
    if threads is None:
        # a Dask worker's runs take WETSHEAR_THREADS_PER_RUN from its environment (1 unless
        # the job script exports it); the local executor gives each run cores // jobs
        threads = (_prologue_threads(options) or 1) if spec.kind == "dask" \
            else max(1, cores // jobs)
    for name, value in (("cores", cores), ("jobs", jobs), ("threads", threads), ("nodes", nodes)):
        if value < 1:
            raise InputError(f"--{name} must be at least 1", key=name, value=value)
    if jobs * threads > cores:
        raise InputError("jobs x threads exceeds the cores of a node", key="jobs",
                         value=f"{jobs} x {threads} > {cores}",
                         allowed=f"jobs x threads <= {cores}")
    return Layout(nodes=int(nodes), cores=int(cores), jobs=int(jobs), threads=int(threads),
                  kind=kind)


def _prologue_threads(options: dict[str, Any]) -> int | None:
    """``WETSHEAR_THREADS_PER_RUN=N`` exported by a SLURM job's ``job_script_prologue``."""
    import re

    lines = options.get("job_script_prologue") or []
    for line in [lines] if isinstance(lines, str) else lines:
        m = re.search(r"WETSHEAR_THREADS_PER_RUN=(\d+)", str(line))
        if m:
            return int(m.group(1))
    return None


# -- the replay of the scheduling loop ---------------------------------------------------
@dataclass
class Work:
    """One run for :func:`schedule`: ``seconds`` on its slot; ``running`` ones start at 0."""

    run_id: str
    after: str | None
    seconds: float
    memory_bytes: float = 0.0
    running: bool = False


def schedule(work: list[Work], slots: int, jobs_per_node: int | None = None,
             start: float = 0.0) -> tuple[dict[str, tuple[float, float, int]], float]:
    """Replay the scheduling loop: ``{run_id: (start, end, slot)}`` and the peak memory
    of one node (slots ``k * jobs_per_node ... (k + 1) * jobs_per_node - 1`` are node k).

    A run's predecessor that is not in ``work`` counts as done. Runs that are ``running``
    take the first slots at time 0; then, whenever a slot is free (the first time at
    ``start``: the workers' start-up), it takes the first ready run in list order."""
    jobs_per_node = jobs_per_node or slots
    ids = {w.run_id for w in work}
    end: dict[str, float] = {}
    placed: dict[str, tuple[float, float, int]] = {}
    free_at = [float(start)] * slots
    todo = [w for w in work if not w.running]
    t = float(start)
    for w in (w for w in work if w.running):
        slot = min(range(slots), key=lambda s: free_at[s])
        placed[w.run_id] = (0.0, w.seconds, slot)
        free_at[slot] = max(free_at[slot], w.seconds)
        end[w.run_id] = w.seconds
    while todo:
        free = [s for s in range(slots) if free_at[s] <= t]
        started = False
        for slot in free:
            ready = next((w for w in todo if w.after is None or w.after not in ids
                          or end.get(w.after, math.inf) <= t), None)
            if ready is None:
                break
            todo.remove(ready)
            placed[ready.run_id] = (t, t + ready.seconds, slot)
            free_at[slot] = t + ready.seconds
            end[ready.run_id] = t + ready.seconds
            started = True
        if not todo:
            break
        # next event: a slot frees up or a predecessor finishes
        later = [x for x in list(free_at) + list(end.values()) if x > t]
        if not later:
            if started:
                continue
            raise ValueError("a run waits for a predecessor that never ends")  # cycle
        t = min(later)
    # peak memory of one node: the largest sum over the runs active at any start time
    peak = 0.0
    mem = {w.run_id: w.memory_bytes for w in work}
    for rid, (t0, _, slot) in placed.items():
        node = slot // jobs_per_node
        total = sum(mem[r] for r, (a, b, s) in placed.items()
                    if s // jobs_per_node == node and a <= t0 < b or r == rid)
        peak = max(peak, total)
    return placed, peak


def critical_path(work: list[Work]) -> tuple[list[str], float]:
    """The chain (predecessor first) with the largest summed seconds."""
    by_id = {w.run_id: w for w in work}
    best: dict[str, float] = {}

    def total(rid: str) -> float:
        if rid not in best:
            w = by_id[rid]
            best[rid] = w.seconds + (total(w.after) if w.after in by_id else 0.0)
        return best[rid]

    if not work:
        return [], 0.0
    last = max(by_id, key=total)
    path = [last]
    while by_id[path[-1]].after in by_id:
        path.append(by_id[path[-1]].after)
    return path[::-1], total(last)


# -- the plan --------------------------------------------------------------------------
def _efficiency(layout: Layout, calibration: Calibration, engine: str) -> float:
    """Slow-down of a run that shares its machine with others (two 1-thread processes at
    once against one alone: the calibration's measured efficiency). The suspension
    engine's runs keep one core busy whatever their threads."""
    busy = layout.jobs * (1 if engine == "suspension" else layout.threads)
    return calibration.dem.concurrency_efficiency if busy > 1 else 1.0


def _cost(run: RunSpec, strain: float, layout: Layout, calibration: Calibration,
          fresh: bool) -> RunCost:
    return run_cost(run.engine, run.params, strain, run.sample, calibration,
                    threads=layout.threads, fresh=fresh)


def _min_strain(run: RunSpec) -> float:
    if run.stop.rel_error is None:
        return float(run.stop.strain)
    return min(float(run.stop.min_strain or 0.0), float(run.stop.strain))


def plan_runs(campaign: Campaign, runs: list[RunSpec], layout: Layout,
              calibration: Calibration) -> dict[str, Any]:
    """The plan of ``runs`` on ``layout`` (the object ``plan --json`` prints)."""
    eff = _efficiency(layout, calibration, campaign.engine)
    records, work, work_min, modelled = [], [], [], []
    for run in runs:
        fresh = run.after is None
        full = _cost(run, run.stop.strain, layout, calibration, fresh)
        low = _cost(run, _min_strain(run), layout, calibration, fresh)
        wall, wall_min = full.seconds / eff, low.seconds / eff
        work.append(Work(run.run_id, run.after, wall, full.memory_bytes))
        work_min.append(Work(run.run_id, run.after, wall_min, low.memory_bytes))
        modelled += [m for m in full.modelled if m not in modelled]
        records.append({
            "run_id": run.run_id, "axes": run.axes, "after": run.after,
            "steps_per_strain": full.steps_per_strain, "strain": full.strain,
            "steps": full.steps, "particle_steps": full.particle_steps,
            "step_seconds": full.step_seconds / eff, "threads": layout.threads,
            "cpu_hours": wall * layout.threads / 3600.0, "wall_seconds": wall,
            "memory_bytes": full.memory_bytes,
            "strain_min": low.strain, "cpu_hours_min": wall_min * layout.threads / 3600.0,
            "wall_seconds_min": wall_min, "modelled": full.modelled})
    startup = calibration.startup_seconds
    placed, peak = schedule(work, layout.slots, layout.jobs, start=startup)
    placed_min, _ = schedule(work_min, layout.slots, layout.jobs, start=startup)
    for rec in records:
        rec["start_seconds"], rec["end_seconds"], _slot = placed[rec["run_id"]]
    path, path_seconds = critical_path(work)
    path_min, path_min_seconds = critical_path(work_min)
    path_seconds, path_min_seconds = path_seconds + startup, path_min_seconds + startup
    engines = sorted({r.engine for r in runs})
    if "suspension" in engines and layout.threads > 1:
        modelled.append(f"the suspension engine is single-threaded: {layout.threads - 1} of "
                        "each run's threads stay idle")
    busy = layout.jobs * (1 if campaign.engine == "suspension" else layout.threads)
    if busy > 2:
        modelled.append(f"{busy} busy cores per node: the 2-process efficiency of the "
                        "calibration assumed")
    return {
        "campaign": campaign.name, "engine": campaign.engine, "layout": layout.as_dict(),
        "layout_text": layout.describe(),
        "calibration": {"source": calibration.source, "description": calibration.description,
                        "measured_utc": calibration.measured_utc,
                        "wetshear_version": calibration.wetshear_version},
        "runs": records,
        "wall_seconds": max((p[1] for p in placed.values()), default=0.0),
        "cpu_hours": sum(r["cpu_hours"] for r in records),
        "critical_path": {"runs": path, "wall_seconds": path_seconds},
        "peak_memory_bytes": peak,
        "wall_seconds_min": max((p[1] for p in placed_min.values()), default=0.0),
        "cpu_hours_min": sum(r["cpu_hours_min"] for r in records),
        "critical_path_min": {"runs": path_min, "wall_seconds": path_min_seconds},
        "modelled": modelled,
    }


def remaining(campaign: Campaign, runs: list[RunSpec], records: list[dict[str, Any]],
              layout: Layout, calibration: Calibration) -> dict[str, Any]:
    """Fill ``remaining_seconds`` / ``remaining_from`` of the ``status`` records (measured
    rate of a running run, else the plan for what is left; ``None`` for an engine without a
    cost model) and return the campaign's remaining wall time on ``layout`` (``None`` when
    some run has no estimate): ``{"remaining_seconds", "critical_path", "running",
    "pending", "from_rate", "from_plan"}``."""
    eff = _efficiency(layout, calibration, campaign.engine)
    by_id = {r.run_id: r for r in runs}
    work = []
    from_rate = from_plan = unknown = 0
    for rec in records:
        run = by_id[rec["run_id"]]
        state = rec["state"]
        if state in ("done", "localized"):
            rec.setdefault("remaining_seconds", 0.0)
            continue
        left = max(float(run.stop.strain) - float(rec.get("strain") or 0.0), 0.0)
        if state == "running" and rec.get("remaining_seconds") is not None:
            seconds = float(rec["remaining_seconds"])
            from_rate += 1
        else:
            fresh = run.after is None and not (rec.get("strain") or 0.0) > 0 \
                and rec.get("phase") != "shearing"
            seconds = _cost(run, left, layout, calibration, fresh).seconds / eff
            if not math.isfinite(seconds):  # an engine without a cost model
                rec["remaining_seconds"] = rec["remaining_from"] = None
                unknown += 1
                continue
            rec["remaining_seconds"], rec["remaining_from"] = seconds, "plan"
            from_plan += 1
        work.append(Work(run.run_id, run.after if run.after in by_id else None, seconds,
                         running=state == "running"))
    placed, _ = schedule(work, layout.slots, layout.jobs)
    path, path_seconds = critical_path(work)
    return {"remaining_seconds": None if unknown else max((p[1] for p in placed.values()),
                                                          default=0.0),
            "critical_path": {"runs": path, "wall_seconds": path_seconds},
            "running": sum(r["state"] == "running" for r in records),
            "pending": sum(r["state"] not in ("running", "done", "localized") for r in records),
            "from_rate": from_rate, "from_plan": from_plan, "layout": layout.as_dict(),
            "layout_text": layout.describe()}


# -- text ------------------------------------------------------------------------------
def duration(seconds: float | None) -> str:
    """``1d 02:03:04`` / ``2:03:04``; ``-`` for None."""
    if seconds is None or not math.isfinite(seconds):
        return "-"
    s = int(round(seconds))
    days, s = divmod(s, 86400)
    text = f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"
    if days >= 365:
        return f"{days / 365.25:.1f} y"
    return f"{days}d {text}" if days else text


def _bytes(n: float) -> str:
    for unit, size in (("GB", 1e9), ("MB", 1e6)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n / 1e3:.3g} kB"


def plan_table(campaign: Campaign, plan: dict[str, Any]) -> str:
    from wetshear.campaign.commands import format_value

    varying = [a for a, values in campaign.axes.items() if len(values) > 1]
    header = ["run_id", *varying, "steps/strain", "strain", "particle-steps", "CPU h", "wall",
              "memory", "start", "end"]
    rows = []
    for r in plan["runs"]:
        rows.append([r["run_id"], *(format_value(r["axes"].get(a)) for a in varying),
                     f"{r['steps_per_strain']:.4g}", f"{r['strain']:.4g}",
                     f"{r['particle_steps']:.3g}", f"{r['cpu_hours']:.3g}",
                     duration(r["wall_seconds"]), _bytes(r["memory_bytes"]),
                     duration(r["start_seconds"]), duration(r["end_seconds"])])
    widths = [max([len(h)] + [len(row[i]) for row in rows]) for i, h in enumerate(header)]
    lines = [f"plan of {campaign.name}: {len(plan['runs'])} run(s) of engine "
             f"'{campaign.engine}' on {plan['layout_text']}",
             f"calibration: {plan['calibration']['description']}"
             + (f" ({plan['calibration']['source']})"
                if plan["calibration"]["source"] != "default" else "")]
    lines.append("  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip())
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
              for row in rows]
    cp = plan["critical_path"]
    lines.append(f"campaign: wall {duration(plan['wall_seconds'])}, CPU {plan['cpu_hours']:.4g} "
                 f"core-hours, peak memory per node {_bytes(plan['peak_memory_bytes'])}; "
                 f"critical path {duration(cp['wall_seconds'])} ({len(cp['runs'])} run(s): "
                 f"{' -> '.join(cp['runs'][:3])}{' -> ...' if len(cp['runs']) > 3 else ''})")
    if any(r["strain_min"] < r["strain"] for r in plan["runs"]):
        lines.append(f"  runs stopped by stop.rel_error at stop.min_strain (the earliest): "
                     f"wall {duration(plan['wall_seconds_min'])}, CPU "
                     f"{plan['cpu_hours_min']:.4g} core-hours, critical path "
                     f"{duration(plan['critical_path_min']['wall_seconds'])}")
    for m in plan["modelled"]:
        lines.append(f"  modelled, not measured: {m}")
    return "\n".join(lines)


def plan_command(path: str | Path, *, cores: int | None = None, jobs: int | None = None,
                 threads: int | None = None, nodes: int | None = None, only: str | None = None,
                 as_json: bool = False) -> dict[str, Any]:
    """``wetshear plan``: print the plan (table, or one JSON object)."""
    import click

    from wetshear.campaign.expand import load_campaign
    from wetshear.campaign.select import select_runs

    campaign = load_campaign(path)
    runs = select_runs(campaign.runs, only) if only else list(campaign.runs)
    layout = layout_for(campaign, len(runs), cores=cores, jobs=jobs, threads=threads,
                        nodes=nodes)
    plan = plan_runs(campaign, runs, layout, load_calibration())
    if as_json:
        from wetshear.atomic import dumps

        click.echo(dumps(plan))
    else:
        click.echo(plan_table(campaign, plan))
    return plan


def campaign_layout(campaign: Campaign, n_runs: int) -> Layout:
    """The layout ``wetshear run`` would use for ``campaign`` (for the ETAs of ``status``)."""
    try:
        return layout_for(campaign, n_runs)
    except InputError:
        return layout_for(campaign, n_runs, jobs=1, threads=1)
