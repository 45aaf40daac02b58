"""Thread-scaling model of the dem step for large N (issue 15: no thread cap), from the
work of each block of the deterministic schedule on a real sheared state.

A sheared N = 4000 state (made here, or ``--state`` a pickled ``DEMSimulation.state()``) is
tiled k x k x k into a cell k times larger (N = 4000 k^3; the tiled state is only used for
its geometry and list). For the schedule of :func:`wetshear.dem.kernel.block_count`
(blocks fixed by N and the cell) the script counts, per block, the pairs within interaction
range (pair-loop work) and the grains (predictor/corrector work), then models the time of
one step on P threads as

    T(P) = sum over the PHASES sweeps of max over threads of the pair work of its blocks
           + max over threads of the grain work of its blocks,

with numba's static schedule (each thread gets a contiguous share of a parallel loop) and
the per-pair and per-grain costs measured here on one thread (``--measure``; otherwise
0.30 and 0.12 us, the 1-thread N = 4000 costs of docs/benchmarks.md). It prints the model
speed-up T(1)/T(P) for P = 1 ... 64, and the cap of the previous fixed 32-block schedule.

Usage::

    python scripts/dem_thread_scaling.py [--tile 2] [--state state.pkl] [--measure]
"""

from __future__ import annotations

import argparse
import pickle
import time

import numpy as np

from wetshear.dem import kernel as K
from wetshear.dem.engine import DEMSimulation
from wetshear.dem.params import DEMParams


def static_chunks(n: int, P: int) -> list[range]:
    """Contiguous shares of range(n) for P threads (static schedule)."""
    return [range(t * n // P, (t + 1) * n // P) for t in range(P)]


def model_time(pair_work: np.ndarray, grain_work: np.ndarray, P: int, c_pair: float,
               c_grain: float) -> float:
    nblocks = len(pair_work)
    t = 0.0
    for c in range(K.PHASES):
        blocks = np.arange(c, nblocks, K.PHASES)
        t += max(c_pair * pair_work[blocks[list(ch)]].sum() for ch in static_chunks(len(blocks), P))
    t += max(c_grain * grain_work[list(ch)].sum() for ch in static_chunks(nblocks, P))
    return t


def block_work(sim: DEMSimulation, nblocks: int,
               balanced: bool = True) -> tuple[np.ndarray, np.ndarray, float]:
    """Pairs in range per pair-loop block (blocks of :func:`kernel.pair_blocks`, or equal
    grain counts with ``balanced=False``), grains per corrector block, far fraction."""
    a = sim._a
    s = a["s"]
    L1, L2, L3 = a["cell"][K.K_L1], a["cell"][K.K_L2], a["cell"][K.K_L3]
    pi, pj = a["pair_i"], a["pair_j"]
    d = s[pj] - s[pi]
    d -= np.round(d)  # plain periodic image: enough for counting pairs in range
    r = np.linalg.norm(d * np.array([L1, L2, L3]), axis=1)
    in_range = r < 1.0 + sim.reach
    N = s.shape[0]
    edges = np.arange(nblocks + 1) * N // nblocks
    bounds = K.pair_blocks(pi, N, nblocks) if balanced else edges
    block_of = np.searchsorted(bounds, pi, side="right") - 1
    pair_work = np.bincount(block_of[in_range], minlength=nblocks).astype(float)
    grain_work = np.diff(edges).astype(float)
    far = K.far_pairs(pi, pj, bounds)
    return pair_work, grain_work, float(far[in_range].mean())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tile", type=int, default=2)
    ap.add_argument("--state", help="pickled DEMSimulation.state() of an N = 4000 run")
    ap.add_argument("--measure", action="store_true", help="measure per-pair/per-grain costs on 1 thread")
    args = ap.parse_args(argv)
    base_p = DEMParams(N=4000, I=0.1)
    if args.state:
        with open(args.state, "rb") as fh:
            st = pickle.load(fh)
    else:
        sim = DEMSimulation(base_p)
        sim.initialize(1)
        sim.advance_to(1.0)
        st = sim.state()
    k = args.tile
    box = np.array([st["cell"][K.K_L1], st["cell"][K.K_L2], st["cell"][K.K_L3]])
    pos = st["s"] * box
    shifts = np.array([[i, j, m] for i in range(k) for j in range(k) for m in range(k)], float)
    delta = float(st["cell"][K.K_DELTA]) % box[0]
    tiled = pos[None, :, :] + shifts[:, None, :] * box
    # tile j along 2 is the j-th Lees-Edwards image: shifted by j Delta along 1; the tiled
    # cell's own image shift is then k Delta
    tiled[:, :, 0] += shifts[:, None, 1] * delta
    tiled = tiled.reshape(-1, 3)
    tiled[:, 0] %= k * box[0]
    N = tiled.shape[0]
    sim = DEMSimulation(base_p.model_copy(update={"N": N}))
    sim.set_configuration(tiled, k * box)
    sim._a["cell"][K.K_DELTA] = k * delta
    sim._rebuild()
    c_pair, c_grain = 0.30e-6, 0.12e-6
    if args.measure:
        sim.advance_steps(20)
        t0 = time.perf_counter()
        sim.advance_steps(100)
        per_step = (time.perf_counter() - t0) / 100
        print(f"measured 1 thread: {N / per_step:.3e} particle-steps/s at N = {N}")
    nblocks = sim._nblocks
    pw, gw, far = block_work(sim, nblocks)
    t1 = model_time(pw, gw, 1, c_pair, c_grain)
    print(f"N = {N}, L2 = {k * box[1]:.1f} a, blocks = {nblocks} ({nblocks // K.PHASES} per sweep), "
          f"far pairs in range {100 * far:.1f} %, pair work per block min/max "
          f"{pw.min():.0f}/{pw.max():.0f}")
    old_pw, old_gw, old_far = block_work(sim, 32, balanced=False)
    old_t1 = model_time(old_pw, old_gw, 1, c_pair, c_grain)
    print(f"{'P':>3} {'speed-up (block_count, balanced)':>34} {'speed-up (32 equal blocks)':>28}")
    for P in (1, 2, 4, 8, 16, 24, 32, 64):
        s_new = t1 / model_time(pw, gw, P, c_pair, c_grain)
        s_old = old_t1 / model_time(old_pw, old_gw, P, c_pair, c_grain)
        print(f"{P:>3} {s_new:>34.2f} {s_old:>28.2f}")
    print(f"(32 equal blocks: far pairs in range {100 * old_far:.1f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
