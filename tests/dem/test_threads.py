"""Bitwise identity of the dem engine whatever the thread count, also oversubscribed and
with either schedule of the pair loop (issue 15: no thread cap; the decomposition is fixed by
N and the cell, never by the threads), and the race freedom of the schedules."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from wetshear.dem import kernel as K

SCRIPT = textwrap.dedent("""
    import hashlib, json, sys
    import numba, numpy as np
    from wetshear.dem.engine import DEMSimulation
    from wetshear.dem.params import DEMParams

    params = DEMParams(N=1000, I=0.1, Pstar=1.0, schedule=sys.argv[1])
    base = DEMSimulation(params, threads=2)
    base.initialize(1)  # dense random packing, sheared into a flowing state
    base.advance_to(0.3)
    start = base.state()
    out = {}
    for threads in (1, 2, 3, 8):
        sim = DEMSimulation(params, threads=threads)
        sim.load_state(start)
        sim.advance_steps(1000)
        st = sim.state()
        h = hashlib.sha256()
        for k in sorted(st):
            h.update(np.ascontiguousarray(st[k]).tobytes())
        out[threads] = [h.hexdigest(), st["tile_grid"].tolist(), numba.get_num_threads(),
                        sim.rebuilds]
    print(json.dumps(out))
""")


SHORT_TEAM = textwrap.dedent("""
    import hashlib, json
    import numba, numpy as np
    from wetshear.dem.engine import DEMSimulation
    from wetshear.dem.params import DEMParams

    params = DEMParams(N=1000, I=0.1, Pstar=1.0)
    base = DEMSimulation(params, threads=2)
    base.initialize(1)
    base.advance_to(0.1)
    start = base.state()
    real = numba.get_num_threads

    def run(threads, shares):
        sim = DEMSimulation(params, threads=threads)
        sim.load_state(start)
        if shares:  # the engine plans this many shares, numba runs `threads` threads
            numba.get_num_threads = lambda: shares
        try:
            sim.advance_steps(700)  # through a list rebuild: a call that stops early
        finally:
            numba.get_num_threads = real
        assert sim.rebuilds >= 1
        st = sim.state()
        h = hashlib.sha256()
        for k in sorted(st):
            h.update(np.ascontiguousarray(st[k]).tobytes())
        return h.hexdigest()

    print(json.dumps({"1 thread": run(1, 0), "4 shares on 1 thread": run(1, 4),
                      "3 shares on 2 threads": run(2, 3), "8 shares on 3 threads": run(3, 8)}))
""")


def test_the_step_loop_never_waits_for_a_share_that_no_thread_runs(warm_kernels):
    """The steps of a run_steps call run in one parallel region, phase after phase
    (kernel._step_region, kernel.step_sync): a thread that would wait for an unfinished
    phase runs the unclaimed shares of it itself. With more shares than threads (a
    threading layer that gives fewer threads than asked) the region's iterations run one
    after another on a thread; a plain barrier would then wait forever. The run must
    finish, with the same bits."""
    env = dict(os.environ, NUMBA_NUM_THREADS="8")
    res = subprocess.run([sys.executable, "-c", SHORT_TEAM], env=env, capture_output=True,
                         text=True, timeout=240, check=True)
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert len(set(out.values())) == 1, out


def _hashes(schedule: str) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS="8")
    res = subprocess.run([sys.executable, "-c", SCRIPT, schedule], env=env,
                         capture_output=True, text=True, timeout=600, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_state_is_bitwise_identical_on_1_2_3_and_8_threads(warm_kernels):
    digests = {}
    for schedule in ("blocks", "tiles"):
        out = _hashes(schedule)
        digests[schedule] = {v[0] for v in out.values()}
        assert len(digests[schedule]) == 1, out
        assert [v[2] for v in out.values()] == [1, 2, 3, 8]  # the threads were really used
        grids = {tuple(v[1]) for v in out.values()}
        assert len(grids) == 1
        assert (grids.pop()[1] > 1) == (schedule == "tiles")  # 2-D tiles have columns
        assert all(v[3] >= 1 for v in out.values())  # through list rebuilds
    # the schedule (not the threads) fixes the summation order: another schedule gives
    # other rounding, so the test would see an order that depended on the threads
    assert digests["blocks"] != digests["tiles"]


def _ncell(N, phi=0.58, r_list=1.2):
    n = int((N * math.pi / 6 / phi) ** (1 / 3) / r_list)
    return np.array([n, n, n])


def test_grids_are_fixed_by_the_state_and_tiles_are_wider():
    for N in (1000, 4000, 32000):
        n_blocks, n_cols, R = K.block_grid(N, _ncell(N))
        assert (n_cols, R) == (1, K.BLOCK_PHASES)
        assert n_blocks % (K.BLOCK_PHASES * K.SWEEP_MULTIPLE) == 0
        assert n_blocks >= K.BLOCK_PHASES * K.MIN_BLOCKS_PER_SWEEP
    # wider cells give wider sweeps (no fixed thread cap), tiles more than blocks
    width = {}
    for N in (4000, 32000):
        for name, grid in (("blocks", K.block_grid(N, _ncell(N))),
                           ("tiles", K.tile_grid(N, _ncell(N)))):
            width[name, N] = np.diff(K.tile_schedule(*grid)[0]).max()
    assert width["blocks", 32000] > width["blocks", 4000]
    assert width["tiles", 32000] >= 3 * width["blocks", 32000]
    n_rows, n_cols, R = K.tile_grid(32000, _ncell(32000))
    assert R == 2 and n_cols % 3 == 0 and 32000 / (n_rows * n_cols) >= K.MIN_TILE_GRAINS
    # too few cell columns along 3 for 2-D tiles: blocks
    assert K.tile_grid(500, np.array([6, 6, 2]))[1] == 1


GRIDS = [(1, 1, 2), (1, 2, 2), (2, 3, 2), (3, 1, 2), (5, 6, 2), (4, 9, 2), (7, 3, 2),
         (8, 1, 4), (13, 1, 4), (3, 1, 4), (6, 12, 2)]


@pytest.mark.parametrize("grid", GRIDS)
def test_a_sweep_never_writes_a_grain_from_two_tiles(grid):
    """Race freedom of the schedule, for any grid: every tile is in exactly one sweep, and
    the target sets (tiles_near) of the tiles of one sweep are disjoint."""
    n_rows, n_cols, R = grid
    ntiles = n_rows * n_cols
    offsets, tiles = K.tile_schedule(n_rows, n_cols, R)
    assert sorted(tiles.tolist()) == list(range(ntiles))
    near = np.array([[K.tiles_near(a, b, n_rows, n_cols, R) for b in range(ntiles)]
                     for a in range(ntiles)])
    assert near.diagonal().all()  # a tile writes its own grains
    for c in range(len(offsets) - 1):
        sweep = tiles[offsets[c]:offsets[c + 1]]
        written = near[sweep].sum(axis=0)
        assert written.max() <= 1, (c, sweep)


def test_sweep_shares_split_each_sweep_by_work_whatever_the_thread_count():
    rng = np.random.default_rng(5)
    offsets, tiles = K.tile_schedule(13, 6, 2)
    work = rng.uniform(50, 150, 13 * 6)
    work[:6] *= 1.5  # the first row also holds the pairs across the boundary along 2
    for P in (1, 2, 3, 8, 64):
        shares = K.sweep_shares(offsets, tiles, work, P)
        for c in range(len(offsets) - 1):
            sh = shares[c]
            assert sh[0] == offsets[c] and sh[-1] == offsets[c + 1] and np.all(np.diff(sh) >= 0)
            loads = np.array([work[tiles[sh[t]:sh[t + 1]]].sum() for t in range(P)])
            # within one tile of the equal share
            assert loads.max() <= loads.sum() / P + work.max()


def test_thread_plan_runs_every_tile_once_per_sweep_and_every_corrector_block_once():
    """The rotated sweeps hold each sweep's own tiles (a cyclic rotation of them), the
    shares cover them, and the corrector's shares cover every block exactly once, for any
    thread count; the first thread no longer starts at the periodic boundary."""
    rng = np.random.default_rng(7)
    for n_rows, n_cols, R in ((32, 1, 4), (64, 1, 4), (13, 6, 2)):
        ntiles = n_rows * n_cols
        offsets, tiles = K.tile_schedule(n_rows, n_cols, R)
        work = rng.uniform(50, 150, ntiles)
        bounds = np.concatenate([[0], np.cumsum(rng.integers(60, 140, ntiles))])
        for P in (1, 2, 3, 8):
            run, shares, cshares = K.thread_plan(offsets, tiles, work, bounds, P)
            for c in range(len(offsets) - 1):
                mine, got = tiles[offsets[c]:offsets[c + 1]], run[offsets[c]:offsets[c + 1]]
                k = int(np.flatnonzero(mine == got[0])[0])
                np.testing.assert_array_equal(got, np.roll(mine, -k))  # cyclic rotation
                if P == 1:
                    assert k == 0
                assert shares[c, 0] == offsets[c] and shares[c, -1] == offsets[c + 1]
                loads = [work[run[shares[c, t]:shares[c, t + 1]]].sum() for t in range(P)]
                assert max(loads) <= sum(loads) / P + work.max()
            assert len(cshares) == P + 1 and np.all(np.diff(cshares) >= 0)
            blocks = np.concatenate([np.arange(cshares[t], cshares[t + 1]) % ntiles
                                     for t in range(P)])
            np.testing.assert_array_equal(np.sort(blocks), np.arange(ntiles))


def test_pair_blocks_balance_the_list_work_and_far_pairs_follow_the_bounds():
    """Block rows: consecutive grains covering 0..N, each with (1 + list pairs) per grain
    within one grain's cost of the equal share, however the pairs are spread; a pair is far
    exactly when j lies BLOCK_PHASES or more blocks after i's block."""
    rng = np.random.default_rng(3)
    N, nblocks = 500, 32
    per_grain = rng.integers(0, 12, N)
    per_grain[:60] += 20  # a crowded first slab, as with the periodic wrap along 2
    pi = np.repeat(np.arange(N), per_grain)
    pj = np.minimum(N - 1, pi + 1 + rng.integers(0, 200, pi.size))
    bounds = K.pair_blocks(pi, N, nblocks)
    assert bounds[0] == 0 and bounds[-1] == N and np.all(np.diff(bounds) >= 0)
    cost = 1 + per_grain
    work = np.array([cost[bounds[b]:bounds[b + 1]].sum() for b in range(nblocks)])
    share = cost.sum() / nblocks
    assert np.all(np.abs(work - share) <= 2 * cost.max())
    np.testing.assert_array_equal(K.tile_work(bounds, pi), work)
    far = K.far_pairs(pi, pj, bounds, 1, K.BLOCK_PHASES)
    block = np.searchsorted(bounds, np.arange(N), side="right") - 1
    expect = pj >= bounds[np.minimum(block[pi] + K.BLOCK_PHASES, nblocks)]
    np.testing.assert_array_equal(far, expect)
    assert 0 < far.sum() < far.size


def test_tile_bounds_are_a_contiguous_partition_even_out_of_order():
    np.testing.assert_array_equal(K.tile_bounds(np.array([0, 0, 1, 3, 3]), 4), [0, 2, 3, 3, 5])
    # grains moved since the sort (or an old state): the running maximum keeps it contiguous
    np.testing.assert_array_equal(K.tile_bounds(np.array([1, 0, 2, 1]), 3), [0, 0, 2, 4])


FRESH_OR_CACHED = textwrap.dedent("""
    import hashlib, json
    import numpy as np
    from wetshear.dem import kernel as K
    from wetshear.dem.engine import DEMSimulation
    from wetshear.dem.params import DEMParams

    sim = DEMSimulation(DEMParams(N=500, I=0.1, Pstar=1.0), threads=2)
    sim.initialize(1)
    sim.advance_steps(400)
    st = sim.state()
    h = hashlib.sha256()
    for k in sorted(st):
        h.update(np.ascontiguousarray(st[k]).tobytes())
    stats = K.run_steps.stats
    print(json.dumps([h.hexdigest(), sum(stats.cache_hits.values()),
                      sum(stats.cache_misses.values())]))
""")


def test_a_fresh_compile_and_a_cache_load_give_the_same_bits(tmp_path):
    """The code a process compiles itself and the code a later process loads from numba's
    cache advance a state to the same bits (with fastmath "reassoc" they did not: a run
    resumed by the other kind of process was not bitwise identical to an uninterrupted
    one)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = []
    for _ in range(2):
        res = subprocess.run([sys.executable, "-c", FRESH_OR_CACHED], env=env,
                             capture_output=True, text=True, timeout=900, check=True)
        out.append(json.loads(res.stdout.strip().splitlines()[-1]))
    (fresh, hits0, misses0), (cached, hits1, misses1) = out
    assert hits0 == 0 and misses0 >= 1  # compiled
    assert hits1 >= 1 and misses1 == 0  # loaded
    assert fresh == cached
