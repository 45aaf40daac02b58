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

from wetshear.atomic import write_bytes, write_json
from wetshear.campaign.spec import Campaign, RunSpec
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
    loop = _Loop(output, runs, executor, progress)
    previous = loop.install_signal_handlers() if install_signals else {}
    log.info("%d run(s) selected; %s", len(runs), executor.describe())
    _report_orphans(campaign)
    try:
        loop.run()
    finally:
        progress.close()
        executor.close()
        for sig, handler_ in previous.items():
            signal.signal(sig, handler_)
        try:
            loop.stop_file.unlink()
        except FileNotFoundError:
            pass
        log.removeHandler(handler)
    log.addHandler(handler)
    loop.log_summary()
    log.removeHandler(handler)
    log.setLevel(saved[0])
    log.propagate = saved[1]
    return loop.exit_status()


def _report_orphans(campaign: Campaign) -> None:
    """List the finished run folders the campaign no longer names (never fatal)."""
    try:
        from wetshear.execution.orphans import orphan_report

        for line in orphan_report(campaign, limit=10):
            log.info("%s", line)
    except Exception as exc:  # never let the listing stop a campaign
        log.info("could not list runs the campaign no longer names: %s", exc)


class _Loop:
    """The scheduling loop of :func:`run_campaign`: submit the runs that are ready, collect
    the outcomes of those that finished, until nothing is left to do."""

    def __init__(self, output: Path, runs: list[RunSpec], executor, progress):
        self.output, self.runs, self.executor, self.progress = output, runs, executor, progress
        self.stop_file = output / f".stop-{socket.gethostname()}-{os.getpid()}"
        self.caught: list[int] = []
        self.todo: dict[str, RunSpec] = {r.run_id: r for r in runs}
        self.selected = set(self.todo)
        self.active: dict[str, object] = {}
        self.retry_at: dict[str, float] = {}
        self.counts = {"done": 0, "skipped": 0, "failed": 0, "interrupted": 0, "elsewhere": 0,
                       "blocked": 0, "disk_full": 0}
        self.told_held: set[str] = set()
        self.disk_full: list[str] = []
        self.started = time.time()

    def install_signal_handlers(self) -> dict:
        """SIGINT / SIGTERM: no new submissions, the stop file asks the active runs to
        checkpoint and return. Returns the previous handlers."""
        def on_signal(signum, _frame):
            if not self.caught:
                log.info("%s: checkpointing the active runs, then stopping",
                         signal.Signals(signum).name)
                self.stop_file.touch()
            self.caught.append(signum)

        return {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}

    def run(self) -> None:
        while self.todo or self.active:
            if not self.caught and not self.disk_full:
                self._submit_ready(time.monotonic())
            elif not self.active:
                break
            if self.disk_full and not self.active:
                break
            self._collect_finished()
            self.progress.poll(list(self.active))
            if self.todo or self.active:
                time.sleep(POLL_SECONDS)

    # -- submitting -------------------------------------------------------------------------
    def _submit_ready(self, now: float) -> None:
        for rid in list(self.todo):
            if len(self.active) >= self.executor.capacity:
                break
            if self.retry_at.get(rid, 0.0) > now:
                continue
            run = self.todo[rid]
            if self._settled_without_submitting(rid, run):
                del self.todo[rid]
                continue
            if run.after and not self._predecessor_done(rid, run):
                continue
            if self._lock_in_the_way(rid, now):
                continue
            self.active[rid] = self.executor.submit(self.output, run, self.stop_file)
            del self.todo[rid]

    def _settled_without_submitting(self, rid: str, run: RunSpec) -> bool:
        """Done already, or failed in another process during this invocation (the next
        invocation retries failed runs)."""
        action = plan(self.output, run)
        if action == "done":
            self.counts["elsewhere" if rid in self.retry_at else "skipped"] += 1
            return True
        store = run_store(self.output, rid)
        if action == "retry" and store.status().get("updated", 0.0) >= self.started:
            log.info("run %s failed in another process: %s", rid, store.status().get("reason"))
            self.counts["failed"] += 1
            return True
        return False

    def _predecessor_done(self, rid: str, run: RunSpec) -> bool:
        """Whether a chained run may start; a failed predecessor fails it, one that is
        neither done nor selected (nor run elsewhere) blocks it (both leave ``todo``)."""
        pred = run_store(self.output, run.after).status().get("state")
        if pred == "failed" and run.after not in self.todo and run.after not in self.active:
            store = run_store(self.output, rid)
            _best_effort(store.write_status, "failed", strain=store.status().get("strain", 0.0),
                         target=run.stop.strain, reason=f"predecessor run {run.after} failed")
            log.info("run %s failed: predecessor %s failed", rid, run.after)
            self.counts["failed"] += 1
            del self.todo[rid]
            return False
        if pred != "done":
            if (run.after not in self.selected
                    and lock_state(run_store(self.output, run.after).lock_path) != "held"):
                log.info("run %s cannot start: its predecessor %s is neither done nor selected",
                         rid, run.after)
                self.counts["blocked"] += 1
                del self.todo[rid]
            return False
        return True

    def _lock_in_the_way(self, rid: str, now: float) -> bool:
        """A blocked lock leaves the run alone (out of ``todo``); a held one is looked at
        again after ``BUSY_POLL_SECONDS``."""
        verdict = inspect_lock(run_store(self.output, rid).lock_path)
        if verdict.state == "blocked":
            log.info("run %s blocked: %s", rid, verdict.reason)
            self.counts["blocked"] += 1
            del self.todo[rid]
            return True
        if verdict.state == "held":
            if rid not in self.told_held:
                log.info("run %s: lock %s; waiting for it", rid, verdict.reason)
                self.told_held.add(rid)
            self.retry_at[rid] = now + BUSY_POLL_SECONDS
            return True
        return False

    # -- collecting -------------------------------------------------------------------------
    def _collect_finished(self) -> None:
        for rid, fut in list(self.active.items()):
            if not fut.done():
                continue
            del self.active[rid]
            run = next(r for r in self.runs if r.run_id == rid)
            outcome = self._outcome(rid, run, fut)
            for w in outcome.get("warnings", []):
                log.warning("%s", w)
            self.progress.finished(rid, outcome)
            self._count(rid, run, outcome)

    def _outcome(self, rid: str, run: RunSpec, fut) -> dict:
        try:
            return fut.result()
        except Exception as exc:  # the worker itself died (killed, out of memory)
            outcome = {"run_id": rid, "outcome": "failed", "warnings": [],
                       "reason": f"worker died: {type(exc).__name__}: {exc}"}
            store = run_store(self.output, rid)
            if store.status().get("state") != "done":
                _best_effort(store.write_status, "failed",
                             strain=store.status().get("strain", 0.0),
                             target=run.stop.strain, reason=outcome["reason"])
            return outcome

    def _count(self, rid: str, run: RunSpec, outcome: dict) -> None:
        kind = outcome["outcome"]
        if kind in ("busy", "waiting", "lost"):
            if kind == "lost":
                log.info("run %s stopped: %s", rid, outcome.get("reason"))
            self.todo[rid] = run  # another process holds it: look again later
            self.retry_at[rid] = time.monotonic() + BUSY_POLL_SECONDS
        elif kind == "failed":
            self.counts["failed"] += 1
            log.info("run %s failed: %s", rid, outcome.get("reason"))
        elif kind == "blocked":
            self.counts["blocked"] += 1
            log.info("run %s blocked: %s", rid, outcome.get("reason"))
        elif kind == "disk_full":
            self.counts["disk_full"] += 1
            if not self.disk_full and self.todo:
                log.info("run %s %s; starting no further run", rid, outcome.get("reason"))
            else:
                log.info("run %s %s", rid, outcome.get("reason"))
            self.disk_full.append(rid)
        elif kind == "interrupted":
            self.counts["interrupted"] += 1
            log.info("run %s interrupted at strain %.4g (checkpointed)", rid,
                     outcome.get("strain") or 0.0)
        else:
            self.counts["done" if kind == "done" else "skipped"] += 1
            if kind == "done":
                log.info("run %s done at strain %.4g", rid, outcome.get("strain"))

    # -- the end ----------------------------------------------------------------------------
    def log_summary(self) -> None:
        c = self.counts
        log.info("%d done, %d already done, %d done by another process, %d failed, %d blocked, "
                 "%d interrupted", c["done"], c["skipped"], c["elsewhere"], c["failed"],
                 c["blocked"], c["interrupted"])
        if self.disk_full:
            log.info("the disk is full: %d run(s) stopped at their last checkpoint and %d not "
                     "started; nothing was lost: free space under %s, then rerun `wetshear run` "
                     "to resume", c["disk_full"], len(self.todo), self.output)

    def exit_status(self) -> int:
        if self.caught:
            return 128 + self.caught[0]
        return 1 if self.counts["failed"] or self.counts["blocked"] or self.disk_full else 0


def _best_effort(write, *args, **kw) -> None:
    try:
        write(*args, **kw)
    except OSError:  # the disk is full: the outcome is still logged and counted
        pass
