"""Renumbering the pair list with the grains (the spatial sort of every list build)."""

from __future__ import annotations

import numpy as np

from wetshear.dem.neighbours import renumber_pairs


def _reference(pi, pj, new_index, spring, *rest):
    """The numpy form: renumber, swap to i < j (spring sign flips), lexsort by (i, j)."""
    a, b = new_index[pi], new_index[pj]
    swap = a > b
    i, j = np.where(swap, b, a), np.where(swap, a, b)
    sp = np.where(swap[:, None], -spring, spring)
    order = np.lexsort((j, i))
    return (i[order], j[order], sp[order], *(x[order] for x in rest))


def test_renumbered_list_equals_the_lexsort_form_bit_for_bit():
    rng = np.random.default_rng(3)
    N = 300
    pairs = set()
    while len(pairs) < 2000:
        i, j = sorted(rng.choice(N, 2, replace=False))
        pairs.add((int(i), int(j)))
    pi, pj = (np.array(x, np.int64) for x in zip(*sorted(pairs), strict=True))
    M = pi.shape[0]
    spring = rng.normal(size=(M, 3))
    spring[::7] = 0.0  # zero springs flip to -0.0, as in the numpy form
    bridge = rng.random(M) < 0.4
    cbirth, bbirth, hprev = rng.random(M), rng.random(M), rng.random(M)
    new_index = rng.permutation(N).astype(np.int64)
    got = renumber_pairs(pi, pj, new_index, spring, bridge, cbirth, bbirth, hprev)
    ref = _reference(pi, pj, new_index, spring, bridge, cbirth, bbirth, hprev)
    assert (got[0] < got[1]).all()
    for g, r in zip(got, ref, strict=True):
        assert g.dtype == r.dtype
        np.testing.assert_array_equal(g, r)
        if g.dtype.kind == "f":  # the same bits, signed zeros included
            assert (np.signbit(g) == np.signbit(r)).all()
    # the identity keeps the list as it is
    same = renumber_pairs(pi, pj, np.arange(N), spring, bridge, cbirth, bbirth, hprev)
    np.testing.assert_array_equal(same[0], pi)
    np.testing.assert_array_equal(same[2], spring)
