"""Bitwise identity of the dem engine whatever the thread count, also oversubscribed and
with a schedule of many blocks (issue 15: no thread cap; the block decomposition is fixed by
N and the cell, never by the threads)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np

from wetshear.dem import kernel as K

SCRIPT = textwrap.dedent("""
    import hashlib, json, sys
    import numba, numpy as np
    from wetshear.dem import kernel as K
    from wetshear.dem.engine import DEMSimulation
    from wetshear.dem.params import DEMParams

    forced = int(sys.argv[1])
    params = DEMParams(N=1000, I=0.1, Pstar=1.0)
    base = DEMSimulation(params, threads=2)
    base.initialize(1)  # dense random packing, sheared into a flowing state
    base.advance_to(0.3)
    start = base.state()
    if forced:
        K.block_count = lambda N, L2, r_list: forced  # a schedule of many blocks
    out = {}
    for threads in (1, 2, 3, 8):
        sim = DEMSimulation(params, threads=threads)
        sim.load_state(start)
        sim.advance_steps(1000)
        st = sim.state()
        h = hashlib.sha256()
        for k in sorted(st):
            h.update(np.ascontiguousarray(st[k]).tobytes())
        out[threads] = [h.hexdigest(), sim._nblocks, numba.get_num_threads(), sim.rebuilds]
    print(json.dumps(out))
""")


def _hashes(forced_blocks: int) -> dict:
    env = dict(os.environ, NUMBA_NUM_THREADS="8")
    res = subprocess.run([sys.executable, "-c", SCRIPT, str(forced_blocks)], env=env,
                         capture_output=True, text=True, timeout=600, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_state_is_bitwise_identical_on_1_2_3_and_8_threads(warm_kernels):
    digests = {}
    for forced in (0, 16 * K.PHASES):
        out = _hashes(forced)
        digests[forced] = {v[0] for v in out.values()}
        assert len(digests[forced]) == 1, out
        assert [v[2] for v in out.values()] == [1, 2, 3, 8]  # the threads were really used
        if forced:
            assert all(v[1] == forced for v in out.values())
        assert all(v[3] >= 1 for v in out.values())  # through list rebuilds
    # the schedule (not the threads) fixes the summation order: another block count gives
    # other rounding, so the test would see an order that depended on the threads
    assert digests[0] != digests[16 * K.PHASES]


def test_block_count_is_fixed_by_the_state_and_splits_sweeps_evenly():
    for N, L2 in ((1000, 10.4), (4000, 16.6), (32000, 33.0)):
        n = K.block_count(N, L2, 1.2)
        assert n % (K.PHASES * K.SWEEP_MULTIPLE) == 0
        assert n >= K.PHASES * K.MIN_BLOCKS_PER_SWEEP
    # wider cells give wider sweeps (no fixed thread cap)
    assert K.block_count(32000, 33.0, 1.2) > K.block_count(4000, 16.6, 1.2)


def test_pair_blocks_balance_the_list_work_and_far_pairs_follow_the_bounds():
    """Pair-loop blocks: consecutive grains covering 0..N, each with (1 + list pairs) per
    grain within one grain's cost of the equal share, however the pairs are spread; a pair
    is far exactly when j lies PHASES or more blocks after i's block."""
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
    far = K.far_pairs(pi, pj, bounds)
    block = np.searchsorted(bounds, np.arange(N), side="right") - 1
    expect = pj >= bounds[np.minimum(block[pi] + K.PHASES, nblocks)]
    np.testing.assert_array_equal(far, expect)
    assert 0 < far.sum() < far.size
