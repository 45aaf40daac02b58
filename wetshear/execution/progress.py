"""Progress of the active runs, read from the ``progress.json`` each worker writes.

Workers (pool processes or Dask tasks, possibly on other machines) write
``<run_dir>/progress.json`` about once a second; the parent polls these files, so progress
needs no channel back from the workers. On a TTY: one tqdm bar per active run (strain units)
and an overall bar (total strain of the selected runs); otherwise one plain log line per
active run every ``WETSHEAR_PROGRESS_SECONDS`` (default 30 s).
"""

from __future__ import annotations

import logging
import os
import sys
import time

from wetshear.campaign.spec import RunSpec
from wetshear.execution.runner import run_store

log = logging.getLogger("wetshear.run")


class Progress:
    """Display of a campaign's progress.

    Parameters
    ----------
    output : path
        Campaign output folder.
    runs : list of RunSpec
        The selected runs (their ``stop.strain`` makes the overall total).
    tty : bool, optional
        Bars (True) or log lines (False); default: whether stderr is a terminal.
    """

    def __init__(self, output, runs: list[RunSpec], tty: bool | None = None):
        self.output = output
        self.targets = {r.run_id: float(r.stop.strain) for r in runs}
        self.done_strain = {r.run_id: min(float(run_store(output, r.run_id).status()
                                                .get("strain", 0.0)), float(r.stop.strain))
                            for r in runs}
        self.tty = sys.stderr.isatty() if tty is None else tty
        self.every = float(os.environ.get("WETSHEAR_PROGRESS_SECONDS", 30))
        self._last_line = time.monotonic()
        self._rate: dict[str, tuple[float, float]] = {}
        self.bars: dict = {}
        self.total = None
        if self.tty:
            from tqdm import tqdm

            self._tqdm = tqdm
            self.total = tqdm(total=sum(self.targets.values()), unit="strain", desc="campaign",
                              position=0, dynamic_ncols=True,
                              bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.3g}/{total:.3g} "
                                         "strain [{elapsed}<{remaining}]")
            self.total.update(sum(self.done_strain.values()))

    def _strain_of(self, run_id: str) -> float | None:
        p = run_store(self.output, run_id).progress()
        return None if not p else float(p.get("strain", 0.0))

    def poll(self, active: list[str]) -> None:
        """Refresh the display for the runs now executing."""
        now = time.monotonic()
        for rid in active:
            s = self._strain_of(rid)
            if s is None:
                continue
            s = min(s, self.targets[rid])
            if self.tty:
                bar = self.bars.get(rid)
                if bar is None:
                    used = {b.pos_slot for b in self.bars.values()}
                    slot = next(i for i in range(1, len(used) + 2) if i not in used)
                    bar = self._tqdm(total=self.targets[rid], unit="strain", desc=rid[:12],
                                     position=slot, leave=False,
                                     dynamic_ncols=True, initial=0,
                                     bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.3g}/"
                                                "{total:.3g} [{rate_fmt}]")
                    bar.pos_slot = slot
                    self.bars[rid] = bar
                if s > bar.n:
                    bar.update(s - bar.n)
            self._account(rid, s)
        if not self.tty and now - self._last_line >= self.every:
            self._last_line = now
            for rid in active:
                s = self._strain_of(rid)
                if s is None:
                    continue
                prev = self._rate.get(rid)
                self._rate[rid] = (now, s)
                if prev and now > prev[0]:
                    rate = (s - prev[1]) / (now - prev[0])
                    log.info("run %s: strain %.4g/%.4g (%.3g strain/s)", rid, s,
                             self.targets[rid], rate)
                else:  # first line of this run: no rate yet
                    log.info("run %s: strain %.4g/%.4g", rid, s, self.targets[rid])

    def _account(self, rid: str, strain: float) -> None:
        gain = strain - self.done_strain.get(rid, 0.0)
        if gain > 0:
            self.done_strain[rid] = strain
            if self.total is not None:
                self.total.update(gain)

    def finished(self, rid: str, outcome: dict) -> None:
        """A run returned from its worker."""
        s = outcome.get("strain")
        if s is not None and outcome.get("outcome") in ("done", "skipped"):
            self._account(rid, min(float(s), self.targets.get(rid, float(s))))
        bar = self.bars.pop(rid, None)
        if bar is not None:
            bar.close()

    def write(self, message: str) -> None:
        if self.tty:
            self._tqdm.write(message, file=sys.stderr)
        else:
            print(message, file=sys.stderr, flush=True)

    def close(self) -> None:
        for bar in self.bars.values():
            bar.close()
        if self.total is not None:
            self.total.close()
