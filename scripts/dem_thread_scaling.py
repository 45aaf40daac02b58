"""Thread-scaling model of the dem step for large N (issue 15: no thread cap), for both
schedules of the pair loop (``blocks`` and ``tiles``, docs/dem.md), from the work of each
tile on a real sheared state.

A sheared N = 4000 state (made here, or ``--state`` a pickled ``DEMSimulation.state()``) is
tiled k x k x k into a cell k times larger (N = 4000 k^3, with the Lees–Edwards shift; the
tiled state is only used for its geometry and list). For each schedule
(:func:`wetshear.dem.kernel.block_grid`, :func:`~wetshear.dem.kernel.tile_grid`) the script
counts, per tile, the pairs within interaction range (pair-loop work) and models the time
of one step on P threads as

    T(P) = sum over the sweeps of the largest thread share of pair work (the split of
           kernel.thread_plan) + the largest thread share of the corrector's grains,

with per-pair and per-grain costs of 0.30 and 0.12 us (the 1-thread N = 4000 costs of
docs/benchmarks.md; ``--measure`` also times the tiled state on one thread). It prints the
model speed-up T(1)/T(P) of each schedule against its own 1-thread time for P = 1 ... 64
(the 1-thread cost of ``tiles`` is ~0.88 of ``blocks``' at N = 32000: docs/benchmarks.md).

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


def schedule(sim: DEMSimulation, grid: tuple[int, int, int]):
    """Tiles (bounds), sweeps and far mask of the pair loop for ``grid`` (as the engine
    builds them at a list build, :meth:`DEMSimulation._set_tiles`)."""
    a = sim._a
    n_rows, n_cols, R = grid
    bounds = sim._tile_bounds(grid)
    sweeps, tiles = K.tile_schedule(n_rows, n_cols, R)
    far = K.far_pairs(a["pair_i"], a["pair_j"], bounds, n_cols, R)
    return bounds, sweeps, tiles, far


def tile_pairs_in_range(sim: DEMSimulation, bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs within interaction range per tile (pair-loop work), and the in-range mask."""
    a = sim._a
    s = a["s"]
    L1, L2, L3 = a["cell"][K.K_L1], a["cell"][K.K_L2], a["cell"][K.K_L3]
    pi, pj = a["pair_i"], a["pair_j"]
    d = s[pj] - s[pi]
    # nearest Lees-Edwards image: across the boundary along 2 the image is shifted by Delta
    d[:, 0] -= np.round(d[:, 1]) * (a["cell"][K.K_DELTA] / L1)
    d -= np.round(d)
    in_range = np.linalg.norm(d * np.array([L1, L2, L3]), axis=1) < 1.0 + sim.reach
    tile_of = np.searchsorted(bounds, pi, side="right") - 1
    return np.bincount(tile_of[in_range], minlength=len(bounds) - 1).astype(float), in_range


def model_time(sim, grid, P: int, c_pair: float, c_grain: float) -> tuple[float, float]:
    """Modelled step time on P threads (and the far fraction of the pairs in range): per
    sweep the largest share (:func:`kernel.sweep_shares`, balanced on the list work) of
    pairs in range, plus the corrector's largest thread share of grains (both as the engine
    splits them, :func:`kernel.thread_plan`)."""
    bounds, sweeps, tiles, far = schedule(sim, grid)
    work, in_range = tile_pairs_in_range(sim, bounds)
    # the engine's plan (kernel.thread_plan): rotated sweeps, their shares, the corrector's
    run_tiles, shares, cshares = K.thread_plan(sweeps, tiles, K.tile_work(bounds, sim._a["pair_i"]),
                                               bounds, P)
    t = 0.0
    for c in range(len(sweeps) - 1):
        t += c_pair * max(work[run_tiles[shares[c, k]:shares[c, k + 1]]].sum() for k in range(P))
    ntiles = len(bounds) - 1
    N = int(bounds[-1])
    grains = np.diff(np.arange(ntiles + 1) * N // ntiles)
    t += c_grain * max(grains[np.arange(cshares[k], cshares[k + 1]) % ntiles].sum()
                       for k in range(P))
    return t, float(far[in_range].mean())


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
    ncell = sim._cell_counts()
    grids = {"blocks": K.block_grid(N, ncell), "tiles": K.tile_grid(N, ncell)}
    t1 = {}
    for name, grid in grids.items():
        t1[name], far = model_time(sim, grid, 1, c_pair, c_grain)
        sweeps = K.tile_schedule(*grid)[0]
        print(f"{name}: grid {grid}, {len(sweeps) - 1} sweeps of up to {np.diff(sweeps).max()} "
              f"tiles, far pairs in range {100 * far:.1f} %")
    print(f"N = {N}, L2 = {k * box[1]:.1f} a; model speed-up T(1)/T(P), each schedule against "
          "its own 1 thread")
    print(f"{'P':>3} " + " ".join(f"{name:>8}" for name in grids))
    for P in (1, 2, 4, 8, 16, 24, 32, 48, 64):
        row = [t1[name] / model_time(sim, grid, P, c_pair, c_grain)[0] for name, grid in grids.items()]
        print(f"{P:>3} " + " ".join(f"{x:>8.2f}" for x in row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
