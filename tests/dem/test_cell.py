"""Lees–Edwards cell (SPEC §1.4) seen by the dem pair forces: a pair straddling the sheared
boundary feels what an unfolded copy feels. (The cell functions themselves:
tests/space/test_lees_edwards.py.)"""

from __future__ import annotations

import numpy as np

from wetshear.dem.params import DEMParams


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
