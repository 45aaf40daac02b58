#!/usr/bin/env python3
"""``make bench`` (suspension part): issue 6's table for the ``suspension`` engine.

N = 1372 at Vi = 0.01 and 0.001 (pressure control, fresh packing): time per step split
into matrix build, factorization and solve, steps per unit strain and wall time per unit
strain; then the cost per step against N (500, 1372, 4000, rate control at Phi = 0.55)
and its exponent. Numbers from a fresh packing are transient-phase numbers; see
docs/benchmarks.md for the steady-window ones.

    python scripts/bench_suspension.py [--quick] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from wetshear.suspension.bench import measure, scaling
from wetshear.suspension.params import SuspensionParams


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer steps, N <= 1372 (noisy)")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--dt-rule", choices=("rate", "error"), default="rate",
                    help="adaptive-dt rule (SuspensionParams.dt_rule)")
    args = ap.parse_args(argv)
    steps = args.steps or (30 if args.quick else 100)
    rows = [measure(SuspensionParams(N=1372, Vi=vi, dt_rule=args.dt_rule), steps=steps)
            for vi in (0.01, 0.001)]
    print(f"{'N':>5} {'Vi':>7} {'ms/step':>8} {'build':>6} {'factor':>6} {'solve':>6} "
          f"{'CG it':>6} {'steps/strain':>13} {'s/strain':>9}")
    for r in rows:
        print(f"{r['N']:>5} {r['Vi']:>7g} {1e3 * r['seconds_per_step']:>8.2f} "
              f"{1e3 * r['build_seconds_per_step']:>6.2f} {1e3 * r['factorize_seconds_per_step']:>6.2f} "
              f"{1e3 * r['solve_seconds_per_step']:>6.2f} {r['cg_iterations_per_solve']:>6.1f} "
              f"{r['steps_per_unit_strain']:>13.0f} {r['seconds_per_unit_strain']:>9.1f}")
    Ns = (500, 1372) if args.quick else (500, 1372, 4000)
    sc = scaling(Ns, control="rate", Phi=0.55, Vi=0.01)
    print("\ncost per step against N (rate control, Phi = 0.55):")
    for r in sc:
        print(f"  N = {r['N']:>5}: {1e3 * r['seconds_per_step']:8.2f} ms/step")
    print(f"  seconds per step ~ N^{sc[0]['cost_exponent']:.2f}")
    if args.json:
        args.json.write_text(json.dumps({"pressure": rows, "scaling": sc}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
