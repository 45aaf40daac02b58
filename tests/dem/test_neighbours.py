"""The spatial sort of every list build: the cell order of the grains and the pair history
carried to the new list with the grains renumbered."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from wetshear.dem.neighbours import carry_history, cell_order, orient_pairs, take_rows


def _reference(old_i, old_j, new_index, new_i, new_j, spring, bridge, cbirth, bbirth, hprev):
    """The plain form: renumber the old list, look each new pair up in it as an unordered
    pair, the spring reversed where the new list stores it the other way round; pairs that
    are not there start fresh."""
    a, b = new_index[old_i], new_index[old_j]
    where = {frozenset((int(x), int(y))): p for p, (x, y) in enumerate(zip(a, b, strict=True))}
    M = new_i.shape[0]
    out = (np.zeros((M, 3)), np.zeros(M, np.bool_), -np.ones(M), -np.ones(M), np.zeros(M))
    for q, (i, j) in enumerate(zip(new_i.tolist(), new_j.tolist(), strict=True)):
        p = where.get(frozenset((i, j)))
        if p is not None:
            flip = a[p] != i
            for dst, src in zip(out, (spring, bridge, cbirth, bbirth, hprev), strict=True):
                dst[q] = src[p]
            if flip:
                out[0][q] = -spring[p]
    return out


def _pair_list(rng, N, M):
    pairs = set()
    while len(pairs) < M:
        i, j = sorted(rng.choice(N, 2, replace=False))
        pairs.add((int(i), int(j)))
    return (np.array(x, np.int64) for x in zip(*sorted(pairs), strict=True))


@pytest.mark.parametrize("threads", [1, 2])
def test_carried_history_equals_the_renumber_and_lookup_form_bit_for_bit(threads):
    rng = np.random.default_rng(3)
    N = 300
    old_i, old_j = _pair_list(rng, N, 2000)
    M = old_i.shape[0]
    spring = rng.normal(size=(M, 3))
    spring[::7] = 0.0  # zero springs flip to -0.0, as in the numpy form
    bridge = rng.random(M) < 0.4
    cbirth, bbirth, hprev = rng.random(M), rng.random(M), rng.random(M)
    new_index = rng.permutation(N).astype(np.int64)
    # the new list: most of the renumbered old pairs (some gone) and some new ones, in
    # either orientation (the old list too: some pairs stored as (j, i))
    a, b = new_index[old_i], new_index[old_j]
    kept = {(int(min(x, y)), int(max(x, y))) for x, y in zip(a, b, strict=True) if rng.random() < 0.8}
    new = sorted({(j, i) if rng.random() < 0.2 else (i, j)
                  for i, j in kept | set(zip(*_pair_list(rng, N, 300), strict=True))})
    new_i, new_j = (np.array(x, np.int64) for x in zip(*new, strict=True))
    swap = rng.random(M) < 0.2
    old_i, old_j = np.where(swap, old_j, old_i), np.where(swap, old_i, old_j)
    order = np.lexsort((old_j, old_i))
    old_i, old_j = old_i[order], old_j[order]
    assert (new_i > new_j).any() and (old_i > old_j).any()
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        got = carry_history(old_i, old_j, new_index, new_i, new_j, spring, bridge, cbirth, bbirth,
                            hprev)
    finally:
        numba.set_num_threads(before)
    ref = _reference(old_i, old_j, new_index, new_i, new_j, spring, bridge, cbirth, bbirth, hprev)
    assert 0 < np.count_nonzero(got[1]) < new_i.shape[0]
    for g, r in zip(got, ref, strict=True):
        assert g.dtype == r.dtype
        np.testing.assert_array_equal(g, r)
        if g.dtype.kind == "f":  # the same bits, signed zeros included
            assert (np.signbit(g) == np.signbit(r)).all()
    # the identity keeps the history of the pairs that stay
    same = carry_history(old_i, old_j, np.arange(N), old_i, old_j, spring, bridge, cbirth, bbirth,
                         hprev)
    np.testing.assert_array_equal(same[0], spring)
    np.testing.assert_array_equal(same[3], bbirth)


def test_cell_order_is_the_stable_argsort_of_the_cell_key():
    rng = np.random.default_rng(5)
    N = 5000
    s = rng.random((N, 3))
    s[:50] = np.floor(s[:50] * 4) / 4  # grains on cell faces
    s[50:60] = np.nextafter(1.0, 0.0)  # and at the upper edge
    s[60:70, 1] = 0.0
    ncell = np.array([7, 5, 6])
    c = np.minimum((s * ncell).astype(np.int64), ncell - 1)
    key = (c[:, 1] * ncell[2] + c[:, 2]) * ncell[0] + c[:, 0]
    order, new_index = cell_order(s, *ncell)
    np.testing.assert_array_equal(order, np.argsort(key, kind="stable"))
    np.testing.assert_array_equal(new_index[order], np.arange(N))
    np.testing.assert_array_equal(take_rows(s, order), s[order])


def test_pairs_across_the_periodic_boundary_are_stored_from_their_upper_grain():
    rng = np.random.default_rng(11)
    N = 400
    s = rng.random((N, 3))
    pi, pj = _pair_list(rng, N, 3000)
    oi, oj = orient_pairs(pi, pj, s)
    # the same unordered pairs, each once, sorted by (first, second)
    assert {frozenset(p) for p in zip(oi.tolist(), oj.tolist(), strict=True)} == \
        {frozenset(p) for p in zip(pi.tolist(), pj.tolist(), strict=True)}
    assert len(oi) == len(pi)
    np.testing.assert_array_equal(np.lexsort((oj, oi)), np.arange(len(oi)))
    dy = s[oj, 1] - s[oi, 1]
    across = np.abs(dy) > 0.5
    assert 0 < across.sum() < len(oi)
    assert (dy[across] < 0).all()  # from the upper grain
    assert (oi[~across] < oj[~across]).all()
