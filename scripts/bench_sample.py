"""What one ``DEMSimulation.sample()`` costs on 1 and 2 threads (issue 29 item 6).

The benchmark state (wetshear.bench.dem.make_simulation) sheared for ``--warmup`` steps,
then ``--repeats`` samples per thread count, interleaved (1, 2, 1, 2, ... for --threads 1 2) so that a
neighbour's load hits both alike; prints the median and the fastest sample (ms), one
step's time on 1 thread, the load average and a compute-bound control loop's time per
thread count (what more threads can gain on the machine at that moment). ``--parts`` adds the split of one sample on
1 thread (snapshot, stress, per-sample scalars) and the time in the compiled kernels.

    OMP_WAIT_POLICY=PASSIVE python scripts/bench_sample.py --N 4000 32000 --case dry wet
    NUMBA_NUM_THREADS=16 python scripts/bench_sample.py --N 32000 --threads 1 2 4 8 16
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numba
import numpy as np


def _median_min(ts):
    return 1e3 * float(np.median(ts)), 1e3 * float(np.min(ts))


def _KERNELS():
    """(module, name) of the compiled kernels of a sample (none before issue 29 item 6)."""
    try:
        from wetshear.dem import kernel as K
        from wetshear.dem import snapshot_kernels as SK
        from wetshear.measure import blocksum, localization, sampling, stress
    except ImportError:
        return []
    out = [(K, "pair_snapshot"), (SK, "interacting_pairs"), (SK, "grains_in_id_order"),
           (stress, "pair_stress_sums"), (stress, "weighted_outer_sum"),
           (sampling, "fabric_sums"), (localization, "slice_sums")]
    # called through the module (peculiar) or imported by name (the drift)
    out += [(m, n) for m, n in ((blocksum, "peculiar"), (localization, "mass_weighted_drift"))
            if hasattr(m, n)]
    return out


def _control(n: int = 200_000):
    """A compute-bound parallel loop (no memory traffic): how much a second thread can
    gain on the machine at the moment, beside the samples' timings."""

    @numba.njit(parallel=True)
    def work(x):
        out = np.empty_like(x)
        for i in numba.prange(x.shape[0]):
            s = 0.0
            for k in range(200):
                s += np.sin(x[i] + k)
            out[i] = s
        return out

    x = np.random.default_rng(0).random(n)
    work(x)
    return work, x


def measure(N: int, case: str, repeats: int, warmup: int, parts: bool,
            thread_counts=(1, 2)) -> dict:
    from wetshear.bench.dem import make_simulation

    mig = {"chi": 0.8, "film": 3.0e-3} if case == "mig" else None
    sim, origin = make_simulation(N, 1, math.inf if case == "dry" else 1.0, migration=mig)
    sim.advance_steps(warmup)
    t0 = time.perf_counter()
    sim.advance_steps(50)
    step = (time.perf_counter() - t0) / 50
    threads = [t for t in thread_counts if t <= numba.config.NUMBA_NUM_THREADS]
    times = {t: [] for t in threads}
    control, cx = _control()
    ctimes = {t: [] for t in threads}
    for t in threads:
        sim.threads = t
        numba.set_num_threads(t)
        sim.sample()
    for _ in range(repeats):
        for t in threads:
            sim.threads = t
            numba.set_num_threads(t)  # also for a tree whose sample() sets none
            t0 = time.perf_counter()
            sim.sample()
            times[t].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            control(cx)
            ctimes[t].append(time.perf_counter() - t0)
    out = {"N": N, "case": case, "origin": origin, "step_ms_1thread": 1e3 * step,
           "pairs": int(len(sim.configuration(full=False).pairs.i)),
           "load_avg": os.getloadavg()}
    for t in threads:
        med, fast = _median_min(times[t])
        out[f"sample_ms_{t}thr_median"] = med
        out[f"sample_ms_{t}thr_fastest"] = fast
        out[f"control_ms_{t}thr_median"] = _median_min(ctimes[t])[0]
    if parts and _KERNELS():
        # the compiled (parallel) kernels' share of a 1-thread sample: each wrapped with a
        # timer; the rest of sample() is serial numpy and Python
        sim.threads = 1
        spent = {}
        undo = []
        for mod, name in _KERNELS():
            f = getattr(mod, name)

            def timed(*a, _f=f, _n=name):
                t0 = time.perf_counter()
                r = _f(*a)
                spent[_n] = spent.get(_n, 0.0) + time.perf_counter() - t0
                return r

            setattr(mod, name, timed)
            undo.append((mod, name, f))
        totals = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            sim.sample()
            totals.append(time.perf_counter() - t0)
        for mod, name, f in undo:
            setattr(mod, name, f)
        out["kernel_ms_1thr_mean"] = {k: 1e3 * v / repeats for k, v in spent.items()}
        out["compiled_ms_1thr_mean"] = 1e3 * sum(spent.values()) / repeats
        out["sample_ms_1thr_mean_timed"] = 1e3 * float(np.mean(totals))
    if parts:
        from wetshear.measure.sampling import scalar_measures
        from wetshear.measure.stress import Stress

        sim.threads = 1
        numba.set_num_threads(1)
        cfg = sim.configuration(full=False)
        st = Stress().compute(cfg)
        for name, f in (("configuration", lambda: sim.configuration(full=False)),
                        ("stress", lambda: Stress().compute(cfg)),
                        ("scalars", lambda: scalar_measures(cfg, st))):
            ts = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                f()
                ts.append(time.perf_counter() - t0)
            out[f"part_ms_{name}_median"], out[f"part_ms_{name}_fastest"] = _median_min(ts)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--N", type=int, nargs="+", default=[4000, 32000])
    ap.add_argument("--case", nargs="+", default=["dry", "wet"], choices=["dry", "wet", "mig"])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--parts", action="store_true")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2],
                    help="thread counts (at most NUMBA_NUM_THREADS)")
    args = ap.parse_args(argv)
    for N in args.N:
        for case in args.case:
            print(json.dumps(measure(N, case, args.repeats, args.warmup, args.parts,
                                     args.threads)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
