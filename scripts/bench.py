#!/usr/bin/env python3
"""``make bench``: the throughput table of the ``dem`` engine (issues 3 and 15).

All rows run in one fresh subprocess with their timed segments interleaved round by round
(this VM's speed drifts by +-30 % from minute to minute; ratios are medians of per-round
ratios): N = 4000 dry and wet (P* = 1, V = 1e-3 a^3) on 1 and 2 threads, plus dry 1 thread at
N = 1000, 16000 and 32000 for the scaling of the cost per particle-step with N, and dry
2 threads at N = 16000 (the 2-thread speed-up against N)
(Gear-3, normal-stress control, I = 0.1, dt = 5e-4, skin 0.2 a; start states: see
:mod:`wetshear.bench.dem`). Prints the table, the ratios the issue asks for
(2 threads / 1 thread, wet / dry: the median of per-round ratios, and beside it the ratio
of the two cases' fastest segments, an estimate of it on an undisturbed machine) and the
cost-growth exponent b of seconds per step ~ N^b (b = 1: cost per particle-step flat in N).

    python scripts/bench.py [--quick] [--rounds R] [--json out.json]

``--quick``: 3 rounds, N = 4000 plus N = 16000 rows (1 thread for the exponent, and
2 threads) (a smoke test).
Then the control of the 2-thread speed-up, dry and wet
(:func:`wetshear.bench.dem.run_concurrency_control`): two independent 1-thread processes at
once against one alone, the machine's own two-core throughput on this problem, and 2 threads
against it (10 rounds, quick 2; dry also at N = 16000 unless quick); last, what one sample
(``sample()``) costs in steps, dry and wet, N = 4000, 1 thread
(:func:`wetshear.bench.dem.run_sample_cost`).
Same-run ratios against LAMMPS: ``scripts/bench_dem_vs_lammps.py``.
Timings on a shared machine: only ratios from the same run mean anything.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from wetshear.bench.dem import (  # noqa: E402
    run_concurrency_control,
    run_interleaved_subprocess,
    run_sample_cost,
)

#: the migration block of the benchmark's migration case (films of 3 V: 6 bridges' worth)
MIGRATION_BENCH = {"chi": 0.8, "film": 3.0e-3}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="dem engine throughput table (issue 3)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--rounds", type=int, default=None, help="interleaved rounds (default 20, quick 3)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    cases = [dict(N=4000, threads=t, Pstar=p) for p in (math.inf, 1.0) for t in (1, 2)]
    cases += [dict(N=n, threads=1, Pstar=math.inf)
              for n in ((16000,) if args.quick else (1000, 16000, 32000))]
    # the 2-thread speed-up against N: the thread-boundary traffic is a surface effect
    # (one slab of grains on each side of each of the two boundaries between the threads'
    # regions), a smaller share of the step as N grows
    cases += [dict(N=16000, threads=2, Pstar=math.inf)]
    # liquid migration (issue 30): the wet case with films of 3 V per grain (the liquid of
    # 6 bridges of V per grain), against the constant-V wet case of the same rounds
    cases += [dict(N=4000, threads=1, Pstar=1.0, migration=MIGRATION_BENCH)]
    rounds = args.rounds or (3 if args.quick else 20)
    print(f"dem benchmark: {len(cases)} cases in one process, {rounds} interleaved rounds "
          f"(ratios are medians of per-round ratios)", flush=True)
    rows = run_interleaved_subprocess(cases, rounds, echo=True)
    print(f"{'N':>6} {'case':>5} {'thr':>3} {'start':>8} {'steps':>6} {'part-steps/s':>13} "
          f"{'us/part-step':>12} {'compile s':>9} {'steps/rebuild':>13} {'Phi':>7} {'mu':>6}")
    for r in rows:
        case = "dry" if r["Pstar"] == "inf" else ("mig" if r.get("migration") else "wet")
        print(f"{r['N']:>6} {case:>5} {r['threads']:>3} {r['start']:>8} {r['steps']:>6} "
              f"{r['particle_steps_per_s']:>13.4g} {1e6 / r['particle_steps_per_s']:>12.4f} "
              f"{r['compile_seconds']:>9.2f} {r['steps_per_rebuild'] or 0:>13.0f} "
              f"{r['Phi']:>7.4f} {r['mu']:>6.3f}")

    def row(N, Pstar, threads, migration=False):
        for r in rows:
            if r["N"] == N and r["threads"] == threads and (r["Pstar"] == "inf") == math.isinf(Pstar) \
                    and r.get("migration", False) == migration:
                return r
        return None

    def ratio(a, b):
        """speed a / speed b: the median over rounds of (cost per particle-step of b) / (that
        of a), its range, and the ratio of the two cases' fastest segments (what each case
        runs at when the machine leaves it alone: interference only ever adds time)"""
        ta = np.array(a["round_seconds"]) / a["N"]
        tb = np.array(b["round_seconds"]) / b["N"]
        q = tb / ta
        return float(np.median(q)), float(q.min()), float(q.max()), float(tb.min() / ta.min())

    d1, d2, w1, w2 = (row(4000, math.inf, 1), row(4000, math.inf, 2),
                      row(4000, 1.0, 1), row(4000, 1.0, 2))
    summary = {}
    # targets of issue 15
    for name, a, b, target in (("2 threads / 1 thread, dry", d2, d1, ">= 1.85"),
                               ("2 threads / 1 thread, wet", w2, w1, ">= 1.85"),
                               ("wet / dry, 1 thread", w1, d1, ">= 0.7"),
                               ("2 threads / 1 thread, dry, N = 16000", row(16000, math.inf, 2),
                                row(16000, math.inf, 1), ">= 1.85"),
                               ("wet with migration / wet constant V, 1 thread",
                                row(4000, 1.0, 1, migration=True), w1, ">= 0.8")):
        if a and b:
            m, lo, hi, best = ratio(a, b)
            summary[name] = {"median": m, "min": lo, "max": hi, "best_segments": best}
            print(f"{name}: {m:.2f} (rounds {lo:.2f}-{hi:.2f}; fastest segments {best:.2f}; "
                  f"target {target})")
    scale = [(r["N"], np.array(r["round_seconds"])) for r in rows
             if r["threads"] == 1 and r["Pstar"] == "inf" and not r.get("migration")]
    if len(scale) >= 2:
        Ns = np.array([n for n, _ in scale], float)
        per_round = np.array([t for _, t in scale])  # (cases, rounds)
        bs = [np.polyfit(np.log(Ns), np.log(per_round[:, k]), 1)[0] for k in range(per_round.shape[1])]
        summary["cost_growth_exponent"] = float(np.median(bs))
        print(f"cost-growth exponent (seconds per step ~ N^b), dry 1 thread: b = {np.median(bs):.3f} "
              f"(rounds {min(bs):.3f}-{max(bs):.3f}; N = {', '.join(str(int(n)) for n in Ns)})")
    # the machine's own two-core throughput on the same problem, the ceiling of the
    # 2-thread speed-up (see run_concurrency_control)
    crounds = 2 if args.quick else 10
    controls = [("dry", math.inf, 4000), ("wet", 1.0, 4000)]
    if not args.quick:
        controls.append(("dry", math.inf, 16000))
    for name, Pstar, N in controls:
        print(f"control, {name}: two independent 1-thread processes at once against one alone, "
              f"and 2 threads, N = {N}, {crounds} rounds", flush=True)
        ctl = run_concurrency_control(N, Pstar, crounds, particle_steps=1e7,
                                      progress=lambda m: None)
        key = f"control, {name}" + ("" if N == 4000 else f", N = {N}")
        summary[key] = {k: {kk: v for kk, v in ctl[k].items() if kk != "rounds"}
                        for k in ("processes", "threads", "efficiency")}
        for k, what in (("processes", "two 1-thread processes / one (the machine's ceiling)"),
                        ("threads", "2 threads / 1 thread"),
                        ("efficiency", "2 threads / two processes")):
            q = ctl[k]
            print(f"  {what}: {q['median']:.2f} (rounds {q['min']:.2f}-{q['max']:.2f})")
    # what a sample costs against a step (1 thread): the runner samples every
    # sample.every_strain, i.e. every ~36 steps at I = 0.562 with every_strain = 0.01
    for name, Pstar in (("dry", math.inf), ("wet", 1.0)):
        sc = run_sample_cost(4000, Pstar, repeats=5 if args.quick else 20)
        summary[f"sample cost, {name}"] = sc
        print(f"sample(), {name}, N = 4000, 1 thread: {1e3 * sc['sample_seconds']:.2f} ms, "
              f"the time of {sc['steps_per_sample']:.1f} steps", flush=True)
    if args.json:
        args.json.write_text(json.dumps({"cases": rows, "summary": summary}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
