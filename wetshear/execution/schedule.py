"""The parent's loop: submit runs as they become ready, collect outcomes, show progress.

Rules (the same for every executor):

* a run that is done (and whose ``stop.strain`` did not grow) is skipped without submitting;
* a chained run (``RunSpec.after``) is submitted only once its predecessor is done, by this
  process or by another one; if the predecessor failed, the run is marked failed;
* the lock of every run is judged by :func:`wetshear.execution.lock.inspect_lock`, the
  rule ``RunLock.acquire`` and ``wetshear status`` use too: a run ``held`` by another live
  process (a second ``wetshear run``, possibly on another machine) is left to it and
  re-checked every ``BUSY_POLL_SECONDS``: it counts as done here once the other process
  finishes it, or it is taken back once its lock turns stale (dead holder, no heartbeat for
  ``stale_seconds``, an unreadable record past its grace), so the loop always ends; a
  ``blocked`` lock (a directory, an unreadable file) is reported with its reason and the
  run is left alone;
* a write that hits a full disk (ENOSPC / EDQUOT) stops that run at its last checkpoint
  (resumable, nothing lost) and no further run is started; the summary says so;
* SIGINT/SIGTERM: no new submissions; the stop file ``<output>/.stop-<host>-<pid>`` makes
  every active run checkpoint after its current chunk and return; exit status 128 + signal.
* a run that failed in an earlier invocation is retried (from its last checkpoint); one
  that another process saw fail during this invocation is not;
* exit status 1 when any run failed (or could not start), else 0.
"""

from __future__ import annotations

import logging
import os
import signal
import socket
import time
from pathlib import Path

from wetshear.campaign.spec import Campaign, RunSpec
from wetshear.execution.atomic import write_bytes, write_json
from wetshear.execution.lock import inspect_lock, lock_state
from wetshear.execution.runner import plan, run_store

POLL_SECONDS = 0.2
BUSY_POLL_SECONDS = 1.0

log = logging.getLogger("wetshear.run")


class _ProgressHandler(logging.Handler):
    def __init__(self, progress):
        super().__init__(logging.INFO)
        self.progress = progress
        self.setFormatter(logging.Formatter("wetshear: %(message)s"))

    def emit(self, record):
        self.progress.write(self.format(record))


def write_campaign_files(campaign: Campaign) -> None:
    """Copy of the campaign file and ``manifest.json`` (run ids, axes, chaining) in the
    output folder."""
    from wetshear.provenance import provenance

    out = Path(campaign.output)
    out.mkdir(parents=True, exist_ok=True)
    if campaign.path and Path(campaign.path).is_file():
        write_bytes(out / "campaign.yaml", Path(campaign.path).read_bytes())
    write_json(out / "manifest.json", {
        "name": campaign.name, "engine": campaign.engine, "campaign": str(campaign.path),
        "axes": campaign.axes,
        "runs": [{"run_id": r.run_id, "axes": r.axes, "seed": r.seed, "after": r.after}
                 for r in campaign.runs],
        "provenance": provenance()})


def dry_run(campaign: Campaign, runs: list[RunSpec]) -> list[tuple[RunSpec, str]]:
    """``(run, action)`` for every selected run, actions as :func:`runner.plan` (nothing
    is written)."""
    return [(r, plan(campaign.output, r)) for r in runs]


def run_campaign(campaign: Campaign, runs: list[RunSpec], *, executor, tty: bool | None = None,
                 install_signals: bool = True) -> int:
    """Execute ``runs`` of ``campaign`` with ``executor`` (see :mod:`executors`); returns
    the exit status."""
    from wetshear.execution.progress import Progress

    output = Path(campaign.output)
    write_campaign_files(campaign)
    progress = Progress(output, runs, tty=tty)
    handler = _ProgressHandler(progress)
    log.addHandler(handler)
    saved = (log.level, log.propagate)
    log.setLevel(logging.INFO)
    log.propagate = False  # the handler above prints; restored at the end
    stop_file = output / f".stop-{socket.gethostname()}-{os.getpid()}"
    caught: list[int] = []

    def on_signal(signum, _frame):
        if not caught:
            log.info("%s: checkpointing the active runs, then stopping",
                     signal.Signals(signum).name)
            stop_file.touch()
        caught.append(signum)

    previous = {}
    if install_signals:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, on_signal)

    todo: dict[str, RunSpec] = {r.run_id: r for r in runs}
    selected = set(todo)
    active: dict[str, object] = {}
    retry_at: dict[str, float] = {}
    counts = {"done": 0, "skipped": 0, "failed": 0, "interrupted": 0, "elsewhere": 0,
              "blocked": 0, "disk_full": 0}
    told_held: set[str] = set()
    disk_full: list[str] = []
    started = time.time()
    log.info("%d run(s) selected; %s", len(runs), executor.describe())
    try:
        from wetshear.execution.orphans import orphan_report

        for line in orphan_report(campaign, limit=10):
            log.info("%s", line)
    except Exception as exc:  # never let the listing stop a campaign
        log.info("could not list runs the campaign no longer names: %s", exc)
    try:
        while todo or active:
            now = time.monotonic()
            if not caught and not disk_full:
                for rid in list(todo):
                    if len(active) >= executor.capacity:
                        break
                    if retry_at.get(rid, 0.0) > now:
                        continue
                    run = todo[rid]
                    store = run_store(output, rid)
                    action = plan(output, run)
                    if action == "done":
                        counts["elsewhere" if rid in retry_at else "skipped"] += 1
                        del todo[rid]
                        continue
                    if action == "retry" and store.status().get("updated", 0.0) >= started:
                        # failed during this invocation in another `wetshear run`: do not
                        # repeat it now (the next invocation retries failed runs)
                        log.info("run %s failed in another process: %s", rid,
                                 store.status().get("reason"))
                        counts["failed"] += 1
                        del todo[rid]
                        continue
                    if run.after:
                        pred = run_store(output, run.after).status().get("state")
                        if pred == "failed" and run.after not in todo and run.after not in active:
                            _best_effort(store.write_status, "failed",
                                         strain=store.status().get("strain", 0.0),
                                         target=run.stop.strain,
                                         reason=f"predecessor run {run.after} failed")
                            log.info("run %s failed: predecessor %s failed", rid, run.after)
                            counts["failed"] += 1
                            del todo[rid]
                            continue
                        if pred != "done":
                            if (run.after not in selected
                                    and lock_state(run_store(output, run.after).lock_path) != "held"):
                                log.info("run %s cannot start: its predecessor %s is neither "
                                         "done nor selected", rid, run.after)
                                counts["blocked"] += 1
                                del todo[rid]
                            continue
                    verdict = inspect_lock(store.lock_path)
                    if verdict.state == "blocked":
                        log.info("run %s blocked: %s", rid, verdict.reason)
                        counts["blocked"] += 1
                        del todo[rid]
                        continue
                    if verdict.state == "held":
                        if rid not in told_held:
                            log.info("run %s: lock %s; waiting for it", rid, verdict.reason)
                            told_held.add(rid)
                        retry_at[rid] = now + BUSY_POLL_SECONDS
                        continue
                    active[rid] = executor.submit(output, run, stop_file)
                    del todo[rid]
            elif not active:
                break
            if disk_full and not active:
                break
            for rid, fut in list(active.items()):
                if not fut.done():
                    continue
                del active[rid]
                run = next(r for r in runs if r.run_id == rid)
                try:
                    outcome = fut.result()
                except Exception as exc:  # the worker itself died (killed, out of memory)
                    outcome = {"run_id": rid, "outcome": "failed", "warnings": [],
                               "reason": f"worker died: {type(exc).__name__}: {exc}"}
                    store = run_store(output, rid)
                    if store.status().get("state") != "done":
                        _best_effort(store.write_status, "failed",
                                     strain=store.status().get("strain", 0.0),
                                     target=run.stop.strain, reason=outcome["reason"])
                for w in outcome.get("warnings", []):
                    log.warning("%s", w)
                progress.finished(rid, outcome)
                kind = outcome["outcome"]
                if kind in ("busy", "waiting", "lost"):
                    if kind == "lost":
                        log.info("run %s stopped: %s", rid, outcome.get("reason"))
                    todo[rid] = run  # another process holds it: look again later
                    retry_at[rid] = time.monotonic() + BUSY_POLL_SECONDS
                elif kind == "failed":
                    counts["failed"] += 1
                    log.info("run %s failed: %s", rid, outcome.get("reason"))
                elif kind == "blocked":
                    counts["blocked"] += 1
                    log.info("run %s blocked: %s", rid, outcome.get("reason"))
                elif kind == "disk_full":
                    counts["disk_full"] += 1
                    if not disk_full and todo:
                        log.info("run %s %s; starting no further run", rid,
                                 outcome.get("reason"))
                    else:
                        log.info("run %s %s", rid, outcome.get("reason"))
                    disk_full.append(rid)
                elif kind == "interrupted":
                    counts["interrupted"] += 1
                    log.info("run %s interrupted at strain %.4g (checkpointed)", rid,
                             outcome.get("strain") or 0.0)
                else:
                    counts["done" if kind == "done" else "skipped"] += 1
                    if kind == "done":
                        log.info("run %s done at strain %.4g", rid, outcome.get("strain"))
            progress.poll(list(active))
            if todo or active:
                time.sleep(POLL_SECONDS)
    finally:
        progress.close()
        executor.close()
        for sig, handler_ in previous.items():
            signal.signal(sig, handler_)
        try:
            stop_file.unlink()
        except FileNotFoundError:
            pass
        log.removeHandler(handler)
    log.addHandler(handler)
    log.info("%d done, %d already done, %d done by another process, %d failed, %d blocked, "
             "%d interrupted", counts["done"], counts["skipped"], counts["elsewhere"],
             counts["failed"], counts["blocked"], counts["interrupted"])
    if disk_full:
        log.info("the disk is full: %d run(s) stopped at their last checkpoint and %d not "
                 "started; nothing was lost: free space under %s, then rerun `wetshear run` "
                 "to resume", counts["disk_full"], len(todo), output)
    log.removeHandler(handler)
    log.setLevel(saved[0])
    log.propagate = saved[1]
    if caught:
        return 128 + caught[0]
    return 1 if counts["failed"] or counts["blocked"] or disk_full else 0


def _best_effort(write, *args, **kw) -> None:
    try:
        write(*args, **kw)
    except OSError:  # the disk is full: the outcome is still logged and counted
        pass
