#!/usr/bin/env python3
"""CPU cost of the parts of one suspension step, frictionless against the general case
(issue 26, docs/benchmarks.md): one CHOLMOD factorization, one preconditioner application,
one mat-vec and one geometry + assembly, on the same kind of state (fresh packing after a
few steps), and the unknowns and nonzeros of each matrix.

    python scripts/bench_suspension_parts.py [--N 500] [--Phi 0.56] [--mu 0.5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from wetshear.suspension.engine import SuspensionSimulation
from wetshear.suspension.params import SuspensionParams
from wetshear.suspension.resistance import sym_matvec


def _cpu(f, n):
    t = time.process_time()
    for _ in range(n):
        f()
    return (time.process_time() - t) / n


def parts(params: SuspensionParams, seed: int = 1) -> dict:
    sim = SuspensionSimulation(params)
    sim.initialize(seed)
    sim.advance_steps(5)
    sysm = sim._system(sim._pos, sim._box, sim._shift)
    sv = sim._solver
    sv.factorize(sysm["data"])
    b = sysm["b"]
    out = np.empty_like(b)
    return {"unknowns": sv.n, "nonzeros": int(sv.indices.size),
            "factorize_ms": 1e3 * _cpu(lambda: sv.factorize(sysm["data"]), 10),
            "solve_ms": 1e3 * _cpu(lambda: sv.factor(b), 200),
            "matvec_ms": 1e3 * _cpu(lambda: sym_matvec(sv.indptr, sv.indices, sysm["data"], b, out), 200),
            "build_ms": 1e3 * _cpu(lambda: sim._system(sim._pos, sim._box, sim._shift), 20)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, default=500)
    ap.add_argument("--Phi", type=float, default=0.56)
    ap.add_argument("--mu", type=float, default=0.5)
    a = ap.parse_args(argv)
    base = dict(N=a.N, Vi=0.01, Phi=a.Phi)
    plain = parts(SuspensionParams(**base))
    fric = parts(SuspensionParams(**base, mu=a.mu, tangential_lubrication=True))
    print(f"{'':14} {'frictionless':>13} {'mu = %g, xi_T' % a.mu:>14} {'ratio':>6}")
    for k in plain:
        print(f"{k:14} {plain[k]:>13.4g} {fric[k]:>14.4g} {fric[k] / plain[k]:>6.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
