#!/usr/bin/env python3
"""``make bench`` (suspension part): issue 11's table for the ``suspension`` engine.

1. Steady state, pressure control, N = 1372 (the study's size), chained as a campaign
   chains: a fresh packing sheared at Vi = 0.1 (and, separately, at 0.01, then 1e-3, then
   5e-4), each Vi timed over a strain window after a settling strain: steps per unit
   strain, CPU minutes per unit strain, time split per step, limiter shares.
2. The cost per step against N (500, 1372, 4000; rate control at Phi = 0.55) and its
   exponent.
3. Frictional grains (issue 26, SPEC §2.7: mu = 0.5, tangential lubrication, 6 unknowns
   per grain) against the frictionless engine, each chained from its own fresh packing
   (Vi = 0.01, then 1e-3), N = 500 and 1372: CPU minutes per unit strain and their ratio
   (target <= 3).

One core (the engine has no threaded part: cvxopt's bundled OpenBLAS is single-threaded).
Settling strains are short at the low Vi (0.2 and 0.1), so those windows still carry some
compaction; docs/benchmarks.md gives the campaign's steady-window figures next to them.

    python scripts/bench_suspension.py [--quick] [--only friction] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from wetshear.suspension.bench import scaling, steady_chain


def _print(rows) -> None:
    print("(ms/step: CPU time; build, factor, solve: wall-clock ms per step)")
    print(f"{'N':>5} {'Vi':>7} {'window':>13} {'steps/strain':>13} {'ms/step':>8} {'build':>6} "
          f"{'factor':>6} {'solve':>6} {'CG it':>6} {'cpu min/strain':>15} {'Phi':>6} {'mu*':>6}")
    for r in rows:
        sp = r["split_seconds_per_step"]
        w = r["strain_window"]
        print(f"{r['N']:>5} {r['Vi']:>7g} {w[0]:6.2f}-{w[1]:<6.2f} {r['steps_per_unit_strain']:>13.0f} "
              f"{1e3 * r['cpu_seconds_per_step']:>8.2f} {1e3 * sp['build']:>6.2f} "
              f"{1e3 * sp['factorize']:>6.2f} {1e3 * sp['solve']:>6.2f} "
              f"{r['cg_iterations_per_solve']:>6.1f} {r['cpu_minutes_per_unit_strain']:>15.2f} "
              f"{r['Phi']:>6.3f} {r['mu']:>6.3f}", flush=True)


FRICTION = {"mu": 0.5, "tangential_lubrication": True}


def friction_rows(Ns, f: float, **kw) -> list[tuple[dict, dict]]:
    """(frictionless, frictional) records of the same chain Vi = 0.01 -> 1e-3 per N."""
    sched = [(0.01, 1.0 * f, 0.2 * f), (1e-3, 0.2 * f, 0.1 * f)]
    out = []
    for N in Ns:
        plain = steady_chain(N, sched, **kw)
        fric = steady_chain(N, sched, **FRICTION, **kw)
        out += list(zip(plain, fric, strict=True))
    return out


def _print_friction(pairs) -> None:
    print("\nfrictional (mu = 0.5, xi_T on) against frictionless, same chain (CPU time):")
    print(f"{'N':>5} {'Vi':>7} {'steps/strain':>21} {'ms/step':>15} {'cpu min/strain':>17} {'ratio':>6}")
    for a, b in pairs:
        r = b["cpu_minutes_per_unit_strain"] / a["cpu_minutes_per_unit_strain"]
        print(f"{a['N']:>5} {a['Vi']:>7g} {a['steps_per_unit_strain']:>10.0f} {b['steps_per_unit_strain']:>10.0f} "
              f"{1e3 * a['cpu_seconds_per_step']:>7.2f} {1e3 * b['cpu_seconds_per_step']:>7.2f} "
              f"{a['cpu_minutes_per_unit_strain']:>8.2f} {b['cpu_minutes_per_unit_strain']:>8.2f} {r:>6.2f}",
              flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="N = 500, short windows (noisy)")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--dt-rule", choices=("rate", "error"), default="error",
                    help="adaptive-dt rule (SuspensionParams.dt_rule; default: the engine's)")
    ap.add_argument("--only", choices=("friction",), help="only the frictional comparison")
    args = ap.parse_args(argv)
    N = 500 if args.quick else 1372
    f = 0.5 if args.quick else 1.0
    kw = {"dt_rule": args.dt_rule}
    if args.only == "friction":
        pairs = friction_rows((500,) if args.quick else (500, 1372), f, **kw)
        _print_friction(pairs)
        if args.json:
            args.json.write_text(json.dumps({"friction": pairs}, indent=1))
        return 0
    rows = steady_chain(N, [(0.1, 1.0 * f, 0.3 * f)], **kw)
    rows += steady_chain(N, [(0.01, 1.5 * f, 0.3 * f), (1e-3, 0.2 * f, 0.2 * f),
                             (5e-4, 0.1 * f, 0.1 * f)], **kw)
    print("steady state, pressure control, chained (CPU time):")
    _print(rows)
    Ns = (500, 1372) if args.quick else (500, 1372, 4000)
    sc = scaling(Ns, control="rate", Phi=0.55, Vi=0.01, **kw)
    print("\ncost per step against N (rate control, Phi = 0.55):")
    for r in sc:
        print(f"  N = {r['N']:>5}: {1e3 * r['seconds_per_step']:8.2f} ms/step")
    print(f"  seconds per step ~ N^{sc[0]['cost_exponent']:.2f}")
    pairs = friction_rows((500,) if args.quick else (500, 1372), f, **kw)
    _print_friction(pairs)
    if args.json:
        args.json.write_text(json.dumps({"steady": rows, "scaling": sc, "friction": pairs}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
