"""Measured coverage of the error bars (issue 27, item 1; docs/measurements.md "Coverage").

R replicas (seeds: fresh packings) of one state point are run by the normal campaign
machinery (``wetshear run`` on ``campaigns/coverage.yaml``); each run's stored time series
is truncated at total strains L (default 5, 10, 20: one long run per replica, not three)
and each truncation is analysed as a run of that length would be
(:func:`wetshear.statistics.steady.summarize`: its own transient, blocking bars, drift
test). For mu*, Phi and z_c and each L it reports

* ``coverage``: the share of the replicas whose mean lies within its own 1-sigma bar of
  the replica mean. If the bars are right (and the means normal) this is
  P(|Z| < 1/sqrt(1 - 1/R)), 0.69 for R = 24, 0.687 for R = 48 (the replica mean shares one
  R-th of each run); its own standard error is ~sqrt(0.68 0.32 / R) (0.095 at R = 24,
  0.067 at R = 48);
* ``spread/bar``: the replicas' standard deviation over their median bar (1 when the bars
  are right; known to ~1/sqrt(2 (R - 1)), 15 % at R = 24, 10 % at R = 48);
* the share of runs whose blocking curve reached a plateau for that variable and the
  share flagged drifting.

``--compare`` computes, on the same steady windows (the transient cut of ``summarize``),
the error of the mean sigma sqrt(g/n) from two other estimators of the integrated
autocorrelation: pymbar's ``timeseries.statistical_inefficiency`` (g) and emcee's
``autocorr.integrated_time`` (tau, g = tau; ``quiet=True``, its default window c = 5), and
reports their coverage and spread/bar next to the blocking ones. (Both are optional:
``pip install pymbar emcee``.)

Usage::

    python scripts/error_bar_coverage.py [CAMPAIGN] [--replicas R] [--lengths 5 10 20] [--run]
                               [--compare] [--json OUT.json] [--estimator extrapolated|highest]

In a chained campaign (``init: {chain: ...}``, e.g. ``campaigns/coverage_chained.yaml``) only
the final link of each chain is analysed (the run no other run starts from); its series starts
at the chained run's own strain 0, so the truncations are lengths of that link.

``--run`` first runs the missing replicas (``wetshear run CAMPAIGN --only 'seed<=R'``,
one run at a time: set ``NUMBA_NUM_THREADS=1`` and use ``nice`` on a shared machine).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import logging
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
VARIABLES = ("mu", "Phi", "z_c", "eta_r")  # eta_r: suspension runs only
LENGTHS = (5.0, 10.0, 20.0)


def final_links(runs) -> list:
    """The runs no other run starts from: every run of an unchained campaign, the last link
    of each chain of a chained one (``coverage_chained.yaml``: the I = 0.1 run that starts
    from the I = 0.316 one's final state); the earlier links only prepare its start."""
    starts = {r.after for r in runs if r.after is not None}
    return [r for r in runs if r.run_id not in starts]


def truncated(ts: dict[str, np.ndarray], strain: float) -> dict[str, np.ndarray]:
    """The time series as a run stopped at total strain ``strain`` would have it."""
    keep = np.asarray(ts["strain"], float) <= strain + 1e-9
    return {k: np.asarray(v)[keep] for k, v in ts.items()
            if np.ndim(v) == 1 and len(v) == len(keep)}


def other_estimators(x: np.ndarray) -> dict[str, float]:
    """Error of the mean of ``x`` from pymbar's statistical inefficiency and emcee's
    integrated autocorrelation time (NaN for an estimator that is not installed)."""
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    n, sd = x.size, float(np.std(x, ddof=1))
    out = {"pymbar": math.nan, "emcee": math.nan}
    try:
        # pymbar prints a banner at import and warns on every call; emcee logs a warning
        # when the series is shorter than 50 tau (quiet=True): the table says so instead
        with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()), \
                contextlib.redirect_stderr(io.StringIO()):
            warnings.simplefilter("ignore")
            from pymbar import timeseries

            g = float(timeseries.statistical_inefficiency(x))
        out["pymbar"] = sd * math.sqrt(g / n)
    except ImportError:
        pass
    try:
        from emcee import autocorr

        root = logging.getLogger()
        level, root.level = root.level, logging.ERROR
        try:
            tau = float(np.ravel(autocorr.integrated_time(x, quiet=True))[0])
        finally:
            root.setLevel(level)
        out["emcee"] = sd * math.sqrt(tau / n)
    except ImportError:
        pass
    return out


def analyse_run(ts: dict[str, np.ndarray], lengths, compare: bool) -> dict:
    """{L: {var: {mean, err, plateau, drifting, pymbar, emcee}}} of one run's series."""
    from wetshear.statistics.steady import summarize

    out = {}
    for L in lengths:
        sub = truncated(ts, L)
        if sub["strain"][-1] < L - 0.05:
            continue  # the run is shorter than L
        res = summarize(sub)
        t0 = res["steady"]["transient_strain"]
        window = np.asarray(sub["strain"], float) >= (t0 if t0 is not None else 0.0)
        row = {}
        for var in VARIABLES:
            v = res["values"].get(var)
            if v is None or v["mean"] is None:
                continue
            entry = {"mean": v["mean"], "err": v["err"], "plateau": bool(v["plateau"]),
                     "drifting": bool(res["drifting"]), "transient": t0,
                     "n": int(window.sum())}
            if compare:
                entry.update(other_estimators(np.asarray(sub[var], float)[window]))
            row[var] = entry
        out[L] = row
    return out


def coverage_stats(means, errs) -> dict:
    """Coverage of the replica mean by each run's own bar, spread over median bar."""
    m, e = np.asarray(means, float), np.asarray(errs, float)
    ok = np.isfinite(m) & np.isfinite(e)
    m, e = m[ok], e[ok]
    R = m.size
    if R < 3:
        return {"R": R, "coverage": math.nan, "spread_over_bar": math.nan}
    centre = m.mean()
    return {"R": R, "coverage": float(np.mean(np.abs(m - centre) < e)),
            "spread_over_bar": float(np.std(m, ddof=1) / np.median(e)),
            "spread": float(np.std(m, ddof=1)), "median_bar": float(np.median(e))}


def expected_coverage(R: int) -> float:
    """P(|Z| < 1/sqrt(1 - 1/R)): right bars, normal means, distance to the replica mean."""
    return math.erf(1.0 / math.sqrt(1.0 - 1.0 / R) / math.sqrt(2.0)) if R > 1 else math.nan


def summary_table(per_run: list[dict], lengths, compare: bool) -> tuple[list[dict], str]:
    """Rows per (variable, L) and two markdown tables: the blocking bars (all runs, and the
    runs the drift test passes, as the fits use them), and with ``compare`` the other
    estimators on the same windows."""
    rows = []
    estimators = ("blocking", "pymbar", "emcee") if compare else ("blocking",)
    for var in VARIABLES:
        for L in lengths:
            entries = [r[L][var] for r in per_run if L in r and var in r[L]]
            if not entries:
                continue
            means = np.array([e["mean"] for e in entries], float)
            steady = [e for e in entries if not e["drifting"]]
            row = {"variable": var, "strain": L, "R": len(entries),
                   "replica_mean": float(means.mean()),
                   "replica_mean_err": float(means.std(ddof=1) / math.sqrt(means.size)),
                   "plateau_share": float(np.mean([e["plateau"] for e in entries])),
                   "drifting_share": float(np.mean([e["drifting"] for e in entries])),
                   "transient_median": float(np.median([e["transient"] for e in entries
                                                        if e["transient"] is not None] or [np.nan])),
                   "not_drifting": coverage_stats([e["mean"] for e in steady], [e["err"] for e in steady])}
            block = np.array([e["err"] for e in entries], float)
            for est in estimators:
                key = "err" if est == "blocking" else est
                errs = np.array([e.get(key, math.nan) for e in entries], float)
                row[est] = coverage_stats(means, errs)
                with np.errstate(invalid="ignore", divide="ignore"):
                    ratio = errs / block
                row[est]["median_ratio_to_blocking"] = float(np.nanmedian(ratio)) \
                    if np.isfinite(ratio).any() else math.nan
            rows.append(row)
    lines = ["| variable | strain | R | transient (median) | plateau | drifting | replica mean | "
             "median bar | spread | coverage | spread/bar | not drifting: R, coverage, spread/bar |",
             "|" + "---|" * 12]
    for r in rows:
        b, nd = r["blocking"], r["not_drifting"]
        digits = 4 if r["variable"] == "Phi" else 3
        lines.append(
            f"| {r['variable']} | {r['strain']:g} | {r['R']} | {r['transient_median']:.2f} | "
            f"{r['plateau_share']:.2f} | {r['drifting_share']:.2f} | "
            f"{r['replica_mean']:.{digits}f} ± {r['replica_mean_err']:.{digits}f} | "
            f"{b.get('median_bar', math.nan):.2g} | {b.get('spread', math.nan):.2g} | "
            f"{b['coverage']:.2f} | {b['spread_over_bar']:.2f} | "
            f"{nd['R']}, {nd['coverage']:.2f}, {nd['spread_over_bar']:.2f} |")
    if compare:
        lines += ["", "| variable | strain | blocking coverage, spread/bar | pymbar coverage, spread/bar, "
                  "median err ratio to blocking | emcee coverage, spread/bar, median ratio |",
                  "|---|---|---|---|---|"]
        for r in rows:
            cells = []
            for est in estimators:
                e = r[est]
                text = f"{e['coverage']:.2f}, {e['spread_over_bar']:.2f}"
                if est != "blocking":
                    text += f", {e['median_ratio_to_blocking']:.2f}"
                cells.append(text)
            lines.append(f"| {r['variable']} | {r['strain']:g} | " + " | ".join(cells) + " |")
    return rows, "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("campaign", nargs="?", default=str(ROOT / "campaigns" / "coverage.yaml"))
    ap.add_argument("--replicas", type=int, default=None, help="use the seeds <= R (default: all)")
    ap.add_argument("--lengths", type=float, nargs="+", default=list(LENGTHS))
    ap.add_argument("--run", action="store_true", help="run the missing replicas first")
    ap.add_argument("--compare", action="store_true", help="also pymbar and emcee estimates")
    ap.add_argument("--json", type=Path, default=None, help="write the per-run numbers and the table")
    ap.add_argument("--estimator", choices=("extrapolated", "highest"), default="extrapolated",
                    help="no-plateau bars: the curve's exponential extrapolation (default, since "
                         "session 15) or its highest level only (the estimator before: the "
                         "'before' columns of docs/measurements.md)")
    args = ap.parse_args(argv)
    if args.estimator == "highest":
        from wetshear.statistics import blocking as _blocking

        _blocking.exponential_extrapolation = lambda levels, n: (math.nan, math.nan)

    from wetshear.campaign.expand import load_campaign
    from wetshear.execution.store import RunStore

    campaign = load_campaign(Path(args.campaign))
    runs = [r for r in final_links(campaign.runs) if args.replicas is None or r.seed <= args.replicas]
    if args.run:
        cmd = [sys.executable, "-m", "wetshear.cli", "run", str(args.campaign)]
        if args.replicas is not None:
            cmd += ["--only", f"seed<={args.replicas}"]
        rc = subprocess.call(cmd)
        if rc != 0:
            print(f"wetshear run exited with {rc}; analysing the finished replicas", file=sys.stderr)
    per_run, used = [], []
    for run in runs:
        store = RunStore(campaign.run_dir(run))
        status = store.status() or {}
        if status.get("state") != "done":
            continue
        ts = store.timeseries()
        if not ts:
            continue
        per_run.append(analyse_run(ts, args.lengths, args.compare))
        used.append(run.seed)
    if len(per_run) < 3:
        print(f"{len(per_run)} finished replica(s) in {campaign.output}: need at least 3 "
              f"(run with --run)", file=sys.stderr)
        return 2
    rows, table = summary_table(per_run, args.lengths, args.compare)
    R = len(per_run)
    print(f"{campaign.name}: {R} replicas (seeds {min(used)}-{max(used)}); coverage expected "
          f"with right bars {expected_coverage(R):.3f} (its SE ~{math.sqrt(0.68 * 0.32 / R):.2f}), "
          f"spread/bar 1 (SE ~{1 / math.sqrt(2 * (R - 1)):.2f})")
    print(table)
    if args.json:
        args.json.write_text(json.dumps({"campaign": str(args.campaign), "seeds": used,
                                         "per_run": [{str(k): v for k, v in r.items()} for r in per_run],
                                         "table": rows}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
