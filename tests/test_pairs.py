import numpy as np

from wetshear.pairs import ensure_pair_capacity


def test_pair_arrays_grow_and_keep_their_entries():
    pi = np.arange(4, dtype=np.int64)
    pj = pi + 10
    same = ensure_pair_capacity(pi, pj, 4, 4)
    assert same[0] is pi and same[1] is pj
    gi, gj = ensure_pair_capacity(pi, pj, 3, 9)
    assert gi.shape[0] >= 9 and gj.shape[0] >= 9
    assert np.array_equal(gi[:3], [0, 1, 2]) and np.array_equal(gj[:3], [10, 11, 12])
