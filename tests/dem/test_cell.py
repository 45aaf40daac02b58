"""Lees–Edwards cell (SPEC §1.4): straddling pairs see what an unfolded copy sees."""

from __future__ import annotations

import numba as nb
import numpy as np

from wetshear.dem.cell import nearest_image, nearest_image_wrapped
from wetshear.dem.params import DEMParams


def test_nearest_image_across_sheared_boundary():
    L1, L2, L3, delta = 7.0, 9.0, 8.0, 2.3
    # j sits just above the top boundary, folded to the bottom and shifted back by Delta
    ri = np.array([1.0, 8.8, 4.0])
    rj_unfolded = np.array([1.4, 9.3, 4.2])
    rj = np.array([(rj_unfolded[0] - delta) % L1, rj_unfolded[1] - L2, rj_unfolded[2]])
    L = np.array([L1, L2, L3])
    dx, dy, dz, ny = nearest_image(*(ri / L), *(rj / L), L1, L2, L3, delta)
    np.testing.assert_allclose([dx, dy, dz], rj_unfolded - ri, atol=1e-12)
    assert ny == 1
    # and the reverse direction
    dx, dy, dz, ny = nearest_image(*(rj / L), *(ri / L), L1, L2, L3, delta)
    np.testing.assert_allclose([dx, dy, dz], ri - rj_unfolded, atol=1e-12)
    assert ny == -1


@nb.njit(cache=True)
def _both_images(si, sj, L1, L2, L3, delta):
    out = np.empty((si.shape[0], 2, 4))
    for k in range(si.shape[0]):
        a = nearest_image(si[k, 0], si[k, 1], si[k, 2], sj[k, 0], sj[k, 1], sj[k, 2], L1, L2, L3, delta)
        b = nearest_image_wrapped(si[k, 0], si[k, 1], si[k, 2], sj[k, 0], sj[k, 1], sj[k, 2],
                                  L1, L2, L3, delta / L1)
        out[k, 0, 0], out[k, 0, 1], out[k, 0, 2], out[k, 0, 3] = a
        out[k, 1, 0], out[k, 1, 1], out[k, 1, 2], out[k, 1, 3] = b
    return out


def test_hot_loop_nearest_image_equals_the_general_one():
    """The comparison form used by the pair loop picks the same image as the rounding form
    for grains up to one step outside the unit cube and any image shift."""
    rng = np.random.default_rng(5)
    si = rng.uniform(-0.01, 1.01, (20000, 3))
    sj = rng.uniform(-0.01, 1.01, (20000, 3))
    for delta in (0.0, 2.3, -5.1, 1234.567):
        out = _both_images(si, sj, 7.0, 9.0, 8.0, delta)
        np.testing.assert_array_equal(out[:, 0], out[:, 1])
        assert (out[:, 0, 3] != 0).sum() > 1000  # both image rows exercised


def test_pair_straddling_the_sheared_boundary_matches_unfolded_copy(pair_probe):
    p = DEMParams(N=2, I=0.5, mu=0.3, Pstar=1.0, control="volume")
    L, delta = 10.0, 3.7
    gd = p.I
    folded = pair_probe(p, box=(L, L, L), delta=delta)
    unfolded = pair_probe(p, box=(L, 3 * L, L), delta=0.0)
    ri = np.array([2.0, 9.7, 5.0])
    d = np.array([0.3, 0.95, 0.05])
    d *= 0.9995 / np.linalg.norm(d)
    vi = np.array([0.01, -0.02, 0.03])
    vj = np.array([0.5, 0.0, -0.01])  # the upper grain moves with the flow
    wi, wj = np.array([0.1, 0.2, -0.3]), np.array([0.0, -0.1, 0.2])
    for k in range(20):
        shift = 1e-4 * k * np.array([1.0, -1.0, 0.5])  # grains keep moving relative to each other
        rj_unf = ri + d + shift
        rj_fold = np.array([(rj_unf[0] - delta) % L, rj_unf[1] - L, rj_unf[2]])
        vj_fold = vj - np.array([gd * L, 0, 0])
        f_fold, sp_fold = folded.step(ri, rj_fold, vi, vj_fold, wi, wj)
        f_unf, sp_unf = unfolded.step(ri + [0, L, 0], rj_unf + [0, L, 0], vi, vj, wi, wj)
        np.testing.assert_allclose(f_fold, f_unf, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(sp_fold, sp_unf, rtol=1e-9, atol=1e-12)
    assert np.linalg.norm(f_unf) > 0
