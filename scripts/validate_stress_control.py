"""Normal-stress control at large I (SPEC §1.4; issue 10 §1): fresh packings sheared at
I = 0.562 and 0.4, dry and wet, for several N, and a dt-halving check at I = 0.562.

For each run: fresh dense packing (seed 1), shear to ``--strain``, discard the first
``--transient`` strain units, sample every 0.01 strain, and report
* <sigma_22/P> with its blocking error (criterion: within 1 % of 1);
* mu*, Phi with blocking errors;
* the L2 fluctuation std(L2)/<L2>, its correlation strain (first zero of the
  autocorrelation) and a revival index: the largest autocorrelation of L2 at lags from
  twice its first zero to a quarter of the series (a sustained oscillation of the cell
  brings it back near 1 after each period; a relaxing, noisy cell gives values of the
  order of the statistical noise of the estimate, ~ sqrt(tau/T), 0.2-0.3 here);
* or the RunFailure that ended the run.

Usage::

    python scripts/validate_stress_control.py [--N 300 500 4000] [--I 0.562 0.4]
        [--Pstar inf 0.436 1] [--strain 12] [--transient 4] [--dt-halving] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from wetshear.dem.engine import DEMSimulation
from wetshear.dem.params import DEMParams
from wetshear.errors import RunFailure
from wetshear.statistics.blocking import blocking


def oscillation_index(x: np.ndarray) -> tuple[float, float]:
    """(first zero of the autocorrelation in samples, max autocorrelation from twice that
    lag to n/4) of series x (module docstring)."""
    x = np.asarray(x, float) - np.mean(x)
    n = len(x)
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    acf = acf / acf[0] / (1.0 - np.arange(n) / n)  # unbiased normalisation
    quarter = acf[: n // 4]
    zero = np.nonzero(quarter <= 0.0)[0]
    if not len(zero):
        return float(n // 4), float("nan")  # not decorrelated within the series
    t0 = int(zero[0])
    tail = quarter[2 * t0:]
    return float(t0), float(np.max(tail)) if len(tail) else float("nan")


def run_one(N: int, I: float, Pstar: float, strain: float, transient: float, dt_factor: float = 1.0,
            start=None, threads: int = 1, cell_mass: float | None = None) -> dict:
    extra = {} if cell_mass is None else {"cell_mass": cell_mass}
    params = DEMParams(N=N, I=I, Pstar=Pstar, **extra)
    if dt_factor != 1.0:
        params = params.model_copy(update={"dt": DEMSimulation(params).dt * dt_factor})
    sim = DEMSimulation(params, threads=threads)
    sim.initialize(1, start=start)
    t0 = time.perf_counter()
    rows = []
    out = {"N": N, "I": I, "Pstar": Pstar, "dt": sim.dt, "strain": strain}
    try:
        while sim.strain < strain - 1e-9:
            sim.advance_to(sim.strain + 0.01)
            if sim.strain > transient:
                rows.append(sim.sample())
    except RunFailure as exc:
        out.update(failed=str(exc), failed_at=sim.strain)
        return out
    out["wall_s"] = time.perf_counter() - t0
    ts = {k: np.array([r[k] for r in rows]) for k in ("sigma22_over_P", "mu", "Phi", "L2")}
    for k in ("sigma22_over_P", "mu", "Phi"):
        b = blocking(ts[k])
        out[k] = b.mean
        out[k + "_err"] = b.err
    out["L2_rel_std"] = float(np.std(ts["L2"]) / np.mean(ts["L2"]))
    tau, osc = oscillation_index(ts["L2"])
    out["L2_corr_strain"] = tau * 0.01
    out["L2_oscillation_index"] = osc
    out["state"] = sim.state()
    return out


def _fmt(r: dict) -> str:
    head = f"N={r['N']:5d} I={r['I']:<6g} P*={r['Pstar']:<6g} dt={r['dt']:.3g}"
    if "failed" in r:
        return f"{head}  FAILED at strain {r['failed_at']:.3g}: {r['failed']}"
    return (f"{head}  s22/P={r['sigma22_over_P']:.4f}+-{r['sigma22_over_P_err']:.4f}  "
            f"mu*={r['mu']:.4f}+-{r['mu_err']:.4f}  Phi={r['Phi']:.4f}+-{r['Phi_err']:.4f}  "
            f"std(L2)/L2={r['L2_rel_std']:.4f}  L2_zero={r['L2_corr_strain']:.3g}  "
            f"revival={r['L2_oscillation_index']:.2f}  wall={r['wall_s']:.0f}s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, nargs="+", default=[300, 500, 4000])
    ap.add_argument("--I", type=float, nargs="+", default=[0.562, 0.4])
    ap.add_argument("--Pstar", type=float, nargs="+", default=[math.inf, 0.436, 1.0])
    ap.add_argument("--strain", type=float, default=12.0)
    ap.add_argument("--transient", type=float, default=4.0)
    ap.add_argument("--dt-halving", action="store_true",
                    help="also rerun I = 0.562 (dry and the first wet P*) at dt/2 from the steady state, at the first N")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--cell-mass", type=float, default=None, help="cell mass / (N m) (default: the engine's)")
    ap.add_argument("--json", help="write the table as JSON")
    args = ap.parse_args(argv)
    results = []
    ok = True
    for N in args.N:
        for I in args.I:
            for Pstar in args.Pstar:
                r = run_one(N, I, Pstar, args.strain, args.transient, threads=args.threads,
                            cell_mass=args.cell_mass)
                print(_fmt(r), flush=True)
                ok &= "failed" not in r and abs(r["sigma22_over_P"] - 1.0) < 0.01
                results.append(r)
    if args.dt_halving:
        for Pstar in args.Pstar[:2]:
            base = next(r for r in results if r["I"] == max(args.I) and r["Pstar"] == Pstar
                        and r["N"] == args.N[0] and "state" in r)
            pair = []
            for factor in (1.0, 0.5):
                r = run_one(base["N"], base["I"], Pstar, args.strain, 0.0, dt_factor=factor,
                            start=base["state"], threads=args.threads, cell_mass=args.cell_mass)
                print("dt x", factor, _fmt(r), flush=True)
                pair.append(r)
            a, b = pair
            for k in ("mu", "Phi"):
                d = abs(a[k] - b[k])
                e = math.hypot(a[k + "_err"], b[k + "_err"])
                print(f"  dt halving P*={Pstar:g}: |d{k}| = {d:.4f}, combined error {e:.4f} -> "
                      f"{'within' if d < 2 * e else 'OUTSIDE'} 2 sigma", flush=True)
                results.append({"dt_halving": k, "Pstar": Pstar, "diff": d, "err": e})
    if args.json:
        with open(args.json, "w") as fh:
            json.dump([{k: v for k, v in r.items() if k != "state"} for r in results], fh,
                      indent=1, default=str)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
