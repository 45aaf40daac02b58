"""The per-sample path in parallel (issue 29 item 6): every column of ``sample()`` has the
same bits on 1, 2, 3, 4, 7 and 8 threads, dry, wet and under liquid migration; the parallel
snapshot gives the bits of its numpy form; the sums run over fixed blocks in the
documented order."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from wetshear.dem import snapshot_kernels as SK
from wetshear.measure import blocksum as BS

SCRIPT = textwrap.dedent("""
    import json, sys
    import numba
    from wetshear.dem.engine import DEMSimulation
    from wetshear.dem.params import DEMParams

    out = {}
    for case in ("dry", "wet", "migration"):
        extra = {"capillary": {"migration": {"chi": 0.8, "film": 3.0e-3}}} if case == "migration" else {}
        params = DEMParams(N=1500, I=0.1, Pstar=float("inf") if case == "dry" else 1.0, **extra)
        base = DEMSimulation(params, threads=2)
        base.initialize(1)
        base.advance_to(0.05)
        start = base.state()
        for threads in (1, 2, 3, 4, 7, 8):
            sim = DEMSimulation(params, threads=threads)
            sim.load_state(start)
            row = sim.sample()
            out[f"{case} {threads}"] = [numba.get_num_threads(),
                                        {k: float(v).hex() for k, v in row.items()}]
    print(json.dumps(out))
""")


@pytest.fixture(scope="module")
def rows():
    env = dict(os.environ, NUMBA_NUM_THREADS="8")
    res = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                         text=True, timeout=900, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("case", ["dry", "wet", "migration"])
def test_every_sample_column_is_bitwise_identical_on_1_2_3_4_7_and_8_threads(rows, case):
    ref = rows[f"{case} 1"][1]
    assert len(ref) > 40
    if case == "migration":
        assert "w_spread" in ref  # the liquid columns are there
    for threads in (2, 3, 4, 7, 8):
        used, row = rows[f"{case} {threads}"]
        assert used == threads  # the threads were really used
        assert row.keys() == ref.keys()
        diff = sorted(k for k in ref if row[k] != ref[k])
        assert not diff, (threads, diff)


def _pairs(M, seed=0):
    rng = np.random.default_rng(seed)
    branch = rng.normal(size=(M, 3))
    gap = rng.normal(0.0, 0.01, M)
    contact = gap < 0.0
    bridge = rng.random(M) < 0.5
    Ne = np.where(contact, rng.random(M), 0.0)
    Nv = np.where(contact, rng.normal(0.0, 0.1, M), 0.0)
    Fcap = np.where(bridge, -rng.random(M) * 0.1, 0.0)
    T = np.where(contact[:, None], rng.normal(0.0, 0.1, (M, 3)), 0.0)
    cbirth = np.where(rng.random(M) < 0.1, -1.0, rng.random(M))
    bbirth = np.where(rng.random(M) < 0.1, -1.0, rng.random(M))
    vol = rng.integers(0, 100, M)
    return branch, gap, Ne, Nv, Fcap, T, contact, bridge, cbirth, bbirth, vol


@pytest.mark.parametrize("block", [5000, 1250, 715, 64, 1])
def test_compaction_gives_the_numpy_bits_for_any_block_partition(block):
    """One block, 4, 7, many: the kept pairs, in list order, with the bits of the numpy
    form that the engine used before (branch / norm, (Ne + Nv + Fcap) n + T, ages)."""
    M, N = 5000, 1200
    rng = np.random.default_rng(1)
    pi = rng.integers(0, N, M)
    pj = rng.integers(0, N, M)
    gid = rng.permutation(N)
    branch, gap, Ne, Nv, Fcap, T, contact, bridge, cbirth, bbirth, vol = _pairs(M)
    t = 1.7
    out = SK.interacting_pairs(pi, pj, branch, gap, Ne, Nv, Fcap, T, contact, bridge, cbirth,
                               bbirth, vol, gid, t, block)
    keep = np.flatnonzero(contact | bridge)
    b = branch[keep]
    n = b / np.linalg.norm(b, axis=1)[:, None]
    force = (Ne[keep] + Nv[keep] + Fcap[keep])[:, None] * n + T[keep]
    cage = np.where(contact, np.where(cbirth >= 0.0, t - cbirth, 0.0), np.nan)[keep]
    bage = np.where(bridge, np.where(bbirth >= 0.0, t - bbirth, 0.0), np.nan)[keep]
    ref = (gid[pi[keep]], gid[pj[keep]], b, gap[keep], n, force, Ne[keep], Nv[keep],
           Fcap[keep], T[keep], contact[keep], bridge[keep], cage, bage, vol[keep])
    assert len(out) == len(ref)
    for k, (x, y) in enumerate(zip(out, ref, strict=True)):
        assert x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True), k


def test_grains_in_id_order_give_the_numpy_bits():
    rng = np.random.default_rng(2)
    N = 3000
    s, sd, om = rng.random((N, 3)), rng.normal(size=(N, 3)), rng.normal(size=(N, 3))
    gid = rng.permutation(N)
    L1, L2, L3, L2d = 13.1, 12.7, 14.3, -3e-4
    pos, vel, w = SK.grains_in_id_order(s, sd, om, gid, L1, L2, L3, L2d)
    ref_v = sd * np.array([L1, L2, L3])
    ref_v[:, 1] += L2d * s[:, 1]
    for x, y in ((pos, s * np.array([L1, L2, L3])), (vel, ref_v), (w, om)):
        ref = np.empty_like(y)
        ref[gid] = y
        assert np.array_equal(x, ref)


def _sequential(x):
    """Sum in index order (np.cumsum adds one after the other)."""
    return np.cumsum(x)[-1] if len(x) else 0.0


def _block_reference(terms, block):
    """Partial sums of consecutive blocks in item order, then the partials in block order."""
    parts = [_sequential(terms[k:k + block]) for k in range(0, len(terms), block)]
    return _sequential(np.array(parts))


def test_stress_sums_are_partials_of_fixed_blocks_added_in_block_order():
    """The documented summation order (measure/blocksum.py), which the BLAS product it
    replaced did not follow: pins the bits that any thread count must give."""
    M = 5 * BS.BLOCK + 37
    branch, gap, Ne, Nv, Fcap, T, contact, bridge, *_ = _pairs(M, seed=3)
    normal = branch / np.linalg.norm(branch, axis=1)[:, None]
    force = (Ne + Nv + Fcap)[:, None] * normal + T
    got = BS.pair_stress_sums(branch, normal, force, Ne, Nv, Fcap, T, contact, BS.BLOCK)
    other = force - Fcap[:, None] * normal - Ne[:, None] * normal - Nv[:, None] * normal - T
    kinds = {"contact": np.where(contact[:, None], force, 0.0),
             "distant": np.where(contact[:, None], 0.0, force),
             "capillary": Fcap[:, None] * normal, "normal_elastic": Ne[:, None] * normal,
             "normal_viscous": Nv[:, None] * normal, "tangential": T, "other": other}
    for q, name in enumerate(BS.PAIR_PARTS):
        f = kinds[name]
        for x in range(3):
            for y in range(3):
                terms = f[:, x] * branch[:, y]
                if name in ("contact", "distant"):
                    # a pair adds to its own kind only (no +0.0 terms from the other kind)
                    sel = contact if name == "contact" else ~contact
                    ref = sum_in_blocks_of_selected(terms, sel, BS.BLOCK)
                else:
                    ref = _block_reference(terms, BS.BLOCK)
                assert got[q, x, y] == ref, (name, x, y)


def sum_in_blocks_of_selected(terms, sel, block):
    parts = [_sequential(terms[k:k + block][sel[k:k + block]]) for k in range(0, len(terms), block)]
    return _sequential(np.array(parts))


def test_block_sums_differ_from_one_running_sum_only_by_rounding():
    """Guards the blocks against a wrong bound (a lost or doubled item would not be a
    rounding)."""
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(10007, 3)), rng.normal(size=(10007, 3))
    got = BS.outer_sum(a, b, 512)
    assert np.allclose(got, a.T @ b, rtol=1e-12, atol=1e-10)
    assert math.isclose(BS.weighted_outer_sum(np.ones(10007), a, 512)[0, 1], (a.T @ a)[0, 1],
                        rel_tol=1e-12, abs_tol=1e-10)


def test_peculiar_velocities_remove_a_block_summed_mass_weighted_mean():
    rng = np.random.default_rng(5)
    N = 3 * BS.BLOCK + 11
    x, v, m = rng.random((N, 3)) * 10.0, rng.normal(size=(N, 3)), rng.random(N) + 0.5
    gd, dil = 0.3, -1e-3
    got = BS.peculiar(x, v, m, gd, dil, BS.BLOCK)
    dv = v.copy()
    dv[:, 0] -= gd * x[:, 1]
    dv[:, 1] -= dil * x[:, 1]
    msum = _block_reference(m, BS.BLOCK)
    mean = np.array([_block_reference(m * dv[:, a], BS.BLOCK) for a in range(3)]) / msum
    assert np.array_equal(got, dv - mean)
    assert np.allclose((m[:, None] * got).sum(axis=0), 0.0, atol=1e-11)
