#!/usr/bin/env python3
"""``make bench``: the throughput table of issue 3 for the ``dem`` engine.

Rows (each in a fresh subprocess, so that the numba thread count is clean):
N = 4000 dry and wet (P* = 1, V = 1e-3 a^3) on 1 and 2 threads, plus dry 1 thread at
N = 1000 and 16000 for the scaling of the cost per particle-step with N
(Gear-3, normal-stress control, I = 0.1, dt = 5e-4, skin 0.2 a; start states: see
:mod:`wetshear.dem.bench`). Prints the table, the ratios the issue asks for
(2 threads / 1 thread, wet / dry) and the cost-growth exponent b of seconds per step ~ N^b
(b = 1: cost per particle-step flat in N).

    python scripts/bench.py [--quick] [--json out.json]

``--quick``: short segments, N = 4000 plus one N = 16000 row for the exponent (a smoke
test; numbers are noisy).
Timings on a shared machine: only ratios from the same run mean anything.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np


def run_case(**kw) -> dict:
    code = ("import json, sys; from wetshear.dem.bench import run_benchmark; "
            "print('RESULT ' + json.dumps(run_benchmark(**json.loads(sys.argv[1]))))")
    env = dict(os.environ)
    env.setdefault("NUMBA_THREADING_LAYER", "omp")
    out = subprocess.run([sys.executable, "-c", code, json.dumps(kw)], env=env,
                         capture_output=True, text=True, timeout=3600,
                         cwd=Path(__file__).resolve().parents[1])
    if out.returncode != 0:
        raise RuntimeError(f"benchmark {kw} failed:\n{out.stderr[-3000:]}")
    line = [x for x in out.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT "):])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="dem engine throughput table (issue 3)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    if args.quick:
        cases = [dict(N=4000, threads=t, Pstar=p, steps=500, warmup=200)
                 for p in (math.inf, 1.0) for t in (1, 2)]
        cases += [dict(N=16000, threads=1, Pstar=math.inf, steps=200, warmup=200)]
    else:
        cases = [dict(N=4000, threads=t, Pstar=p, repeats=3) for p in (math.inf, 1.0) for t in (1, 2)]
        cases += [dict(N=n, threads=1, Pstar=math.inf, repeats=3) for n in (1000, 16000)]
    rows = []
    print(f"{'N':>6} {'case':>5} {'thr':>3} {'start':>8} {'steps':>6} {'part-steps/s':>13} "
          f"{'us/part-step':>12} {'compile s':>9} {'steps/rebuild':>13} {'Phi':>7} {'mu':>6}")
    for kw in cases:
        r = run_case(**kw)
        rows.append(r)
        case = "dry" if r["Pstar"] == "inf" else "wet"
        print(f"{r['N']:>6} {case:>5} {r['threads']:>3} {r['start']:>8} {r['steps']:>6} "
              f"{r['particle_steps_per_s']:>13.4g} {1e6 / r['particle_steps_per_s']:>12.4f} "
              f"{r['compile_seconds']:>9.2f} {r['steps_per_rebuild'] or 0:>13.0f} "
              f"{r['Phi']:>7.4f} {r['mu']:>6.3f}", flush=True)

    def rate(N, Pstar, threads):
        for r in rows:
            if r["N"] == N and r["threads"] == threads and (r["Pstar"] == "inf") == math.isinf(Pstar):
                return r["particle_steps_per_s"]
        return None

    d1, d2, w1, w2 = (rate(4000, math.inf, 1), rate(4000, math.inf, 2),
                      rate(4000, 1.0, 1), rate(4000, 1.0, 2))
    if d1 and d2:
        print(f"2 threads / 1 thread, dry: {d2 / d1:.2f} (target >= 1.6)")
    if w1 and w2:
        print(f"2 threads / 1 thread, wet: {w2 / w1:.2f}")
    if d1 and w1:
        print(f"wet / dry, 1 thread: {w1 / d1:.2f} (target >= 0.5)")
    scale = [(r["N"], r["seconds"] / r["steps"]) for r in rows
             if r["threads"] == 1 and r["Pstar"] == "inf"]
    Ns = sorted({n for n, _ in scale})
    if len(Ns) >= 2:
        per_n = {n: np.median([t for m, t in scale if m == n]) for n in Ns}
        b = np.polyfit(np.log(Ns), np.log([per_n[n] for n in Ns]), 1)[0]
        print(f"cost-growth exponent (seconds per step ~ N^b), dry 1 thread: b = {b:.3f}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
