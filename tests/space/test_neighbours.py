"""The cell list of the sheared cell finds exactly the pairs of an all-pairs search, in
both coordinate forms, whatever the image shift and however few cells fit."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.space.neighbours import (
    bin_grains,
    find_pairs,
    grid_shape,
    neighbour_cells,
    pairs_within_unit,
    pairs_within_unit_serial,
)


def _le_separation(xi, xj, box, shift):
    d = xj - xi
    k = np.round(d[..., 1] / box[1])
    d[..., 0] -= k * shift
    d[..., 1] -= k * box[1]
    d[..., 0] -= box[0] * np.round(d[..., 0] / box[0])
    d[..., 2] -= box[2] * np.round(d[..., 2] / box[2])
    return d


def _brute_force(pos, box, shift, cutoff):
    """Pairs i < j with |r_ij| < cutoff[i, j] (numpy, all pairs)."""
    i, j = np.triu_indices(len(pos), 1)
    r = np.linalg.norm(_le_separation(pos[i], pos[j], box, shift), axis=1)
    keep = r < cutoff[i, j]
    return set(zip(i[keep].tolist(), j[keep].tolist(), strict=True))


@pytest.mark.parametrize("box", [(9.0, 7.5, 8.0), (3.5, 4.2, 3.9), (16.0, 6.0, 5.0)])
@pytest.mark.parametrize("shift", [0.0, 2.7, 8.9, -3.3])
def test_unit_cube_search_equals_all_pairs(box, shift):
    rng = np.random.default_rng(4)
    box = np.array(box)
    N = int(0.5 * np.prod(box))
    pos = rng.random((N, 3)) * box
    s = pos / box
    s[s >= 1.0] = 0.0
    r_cut = 1.25
    pi, pj = pairs_within_unit(s, *box, shift, r_cut)
    got = list(zip(pi.tolist(), pj.tolist(), strict=True))
    assert got == sorted(got)  # sorted by (i, j)
    assert set(got) == _brute_force(s * box, box, shift, np.full((N, N), r_cut))
    assert len(got) > 0
    si, sj = pairs_within_unit_serial(s, *box, shift, r_cut)
    np.testing.assert_array_equal(pi, si)
    np.testing.assert_array_equal(pj, sj)


def test_parallel_list_build_is_the_serial_one_on_any_thread_count_and_past_its_cap():
    """The parallel build gives the serial build's list, in its order, on 1 and 2 threads,
    and a search radius with more than PARTNER_CAP partners per grain falls back to it."""
    import numba

    from wetshear.space.neighbours import PARTNER_CAP

    rng = np.random.default_rng(5)
    box = np.array([9.0, 8.0, 7.0])
    s = rng.random((int(0.7 * np.prod(box)), 3))
    ref = pairs_within_unit_serial(s, *box, 1.7, 1.3)
    before = numba.get_num_threads()
    try:
        for t in (1, min(2, numba.config.NUMBA_NUM_THREADS)):
            numba.set_num_threads(t)
            for a, b in zip(pairs_within_unit(s, *box, 1.7, 1.3), ref, strict=True):
                np.testing.assert_array_equal(a, b)
    finally:
        numba.set_num_threads(before)
    big = 3.0  # ~0.7 x 4/3 pi 3^3 = 79 neighbours: the first grains have more j > i than the cap
    pi, pj = pairs_within_unit(s, *box, 1.7, big)
    assert np.bincount(pi).max() > PARTNER_CAP
    for a, b in zip((pi, pj), pairs_within_unit_serial(s, *box, 1.7, big), strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("shift", [0.0, 2.7, 8.9])
def test_real_search_equals_all_pairs_with_a_cutoff_per_pair(shift):
    rng = np.random.default_rng(4)
    N = 600
    box = np.array([9.0, 7.5, 8.0])
    pos = rng.random((N, 3)) * box
    d = np.where(rng.random(N) < 0.5, 1.0, 1.4)
    pi, pj = find_pairs(pos, d, box, shift, 0.2)
    got = list(zip(pi.tolist(), pj.tolist(), strict=True))
    assert got == sorted(got)
    assert set(got) == _brute_force(pos, box, shift, 0.5 * (d[:, None] + d[None, :]) * 1.2)


def test_real_search_refuses_a_cell_thinner_than_two_search_radii():
    with pytest.raises(ValueError):
        find_pairs(np.zeros((2, 3)), np.ones(2), np.array([2.0, 2.0, 2.0]), 0.0, 0.2)


def test_cells_are_visited_in_a_fixed_order_without_repeats():
    n1, n2, n3 = grid_shape(10.0, 10.0, 10.0, 1.5)
    assert (n1, n2, n3) == (6, 6, 6)
    assert grid_shape(10.0, 2.0, 10.0, 1.0) == (1, 1, 1)
    x = np.array([[0.3, 0.05, 0.5], [0.99, 0.97, 0.01]])
    cell, start, members = bin_grains(x, 1.0, 1.0, 1.0, n1, n2, n3)
    assert list(start[-1:]) == [2] and sorted(members) == [0, 1]
    out = np.empty(27, np.int64)
    for i in range(2):
        k = neighbour_cells(x[i, 0], cell[i, 0], cell[i, 1], cell[i, 2], 1.0, n1, n2, n3, 0.37, out)
        assert k == 27 and len(set(out.tolist())) == 27
