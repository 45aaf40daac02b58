"""Resistance matrix, solve and Lees–Edwards geometry (SPEC §2.2, §2.3)."""

import numpy as np
import pytest
import scipy.sparse as sp

from tests.suspension.helpers import assert_hessian_of, branch_vector
from wetshear.space.lees_edwards import wrap_positions
from wetshear.suspension.engine import SuspensionSimulation, make_state
from wetshear.suspension.packing import random_configuration, species_diameters
from wetshear.suspension.params import SuspensionParams


def _dense_sim(seed, N=40, control="pressure", size_ratio=1.4, Phi=0.55, **kw):
    p = SuspensionParams(N=N, Vi=0.05, Phi=Phi, control=control,
                         polydispersity={"size_ratio": size_ratio}, **kw)
    sim = SuspensionSimulation(p)
    d = species_diameters(N, size_ratio, 0.5)
    pos, box = random_configuration(N, Phi, d, seed, (1.0, 1.0, 1.0), 0.0)
    # push a few pairs into contact and into the regularised range
    rng = np.random.default_rng(seed)
    pos += 0.004 * rng.standard_normal(pos.shape)
    box = np.array(box)
    wrap_positions(pos, *box, 0.37 * box[0])
    sim.initialize(0, start=make_state(pos, d, box, shift=0.37 * box[0]))
    return sim


def _full(sim, sysm):
    s = sim._solver
    L = sp.csc_matrix((sysm["data"], s.indices, s.indptr), shape=(s.n, s.n))
    return (L + L.T - sp.diags(L.diagonal())).toarray()


def _dissipation_potential(sim, u):
    """Phi(u) = W - power of (P, contacts, external) written out independently (numpy)."""
    N = sim.params.N
    pos, d, box, sh = sim._pos, sim._diam, sim._box, sim._shift
    vt = u[:3 * N].reshape(N, 3)
    eps = u[3 * N] if sim.pressure else 0.0
    total = 0.5 * np.sum(sim._drag[:, None] * vt**2) - (box.prod() * eps if sim.pressure else 0.0)
    for i in range(N):
        for j in range(i + 1, N):
            r = branch_vector(pos, i, j, box, sh)
            dm = 0.5 * (d[i] + d[j])
            g = np.linalg.norm(r) - dm
            if g > sim.params.g_max * dm:
                continue
            n = r / np.linalg.norm(r)
            a = (d[i] * d[j] / (2 * (d[i] + d[j])))
            gm = sim.params.g_min * dm
            xi = 6 * np.pi * a**2 / g if g > gm else 6 * np.pi * a**2 * (2 / gm - g / gm**2)
            dv = vt[i] - vt[j] + np.array([-sim.gamma_dot * r[1], eps * r[1], 0.0])
            w = n @ dv
            total += 0.5 * xi * w**2 + (sim.kn * (-g) if g < 0 else 0.0) * w
    return total


@pytest.mark.parametrize("control", ["pressure", "rate"])
def test_resistance_matrix_is_the_hessian_of_the_dissipation_function(warm_kernels, control):
    sim = _dense_sim(11, N=30, control=control)
    sysm = sim._system(sim._pos, sim._box, sim._shift)
    assert_hessian_of(lambda x: _dissipation_potential(sim, x), _full(sim, sysm), sysm["b"],
                      np.random.default_rng(0))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_resistance_matrix_is_symmetric_positive_definite_on_dense_random_configurations(warm_kernels, seed):
    sim = _dense_sim(seed)
    sysm = sim._system(sim._pos, sim._box, sim._shift)
    assert np.any(sysm["gap"] < 0) and np.any((sysm["gap"] > 0) & (sysm["gap"] < 1e-3))
    # (symmetry is the Hessian property above; here: definiteness thanks to the drag)
    assert np.linalg.eigvalsh(_full(sim, sysm)).min() > 0.0


def test_solution_balances_every_force_and_sets_sigma22_to_P(warm_kernels):
    sim = _dense_sim(5, N=60)
    m = sim._measure()
    N = sim.params.N
    net = -sim._drag[:, None] * m["vt"]
    F = m["fh"] + m["fc"]  # force on j by i
    np.add.at(net, sim._pj, F)
    np.add.at(net, sim._pi, -F)
    scale = np.abs(F).max()
    assert np.abs(net).max() < 1e-6 * scale
    assert sim.sample()["sigma22_over_P"] == pytest.approx(1.0, abs=1e-6)
    assert N == net.shape[0]


def test_lees_edwards_image_pair_matches_unfolded_copy(warm_kernels):
    # one pair straddling the sheared 2-boundary, and the same pair moved up by 1 (unfolded)
    L, shift = 4.0, 1.3
    dr = np.array([0.6, -0.8, 0.1])
    dr *= 1.03 / np.linalg.norm(dr)
    p = SuspensionParams(N=2, Vi=0.1, Phi=0.1)
    results = []
    for lift in (0.0, 1.0):
        r0 = np.array([1.0, 0.3 + lift, 2.0])
        pos = np.array([r0, r0 + dr])
        wrap_positions(pos, L, L, L, shift)
        sim = SuspensionSimulation(p)
        sim.initialize(0, start=make_state(pos, np.ones(2), (L, L, L), shift))
        m = sim._measure()
        results.append((m["vt"].copy(), m["eps"], sim.stress()["total"].copy(), sim._pos[:, 1].copy()))
    (vt_a, e_a, s_a, y_a), (vt_b, e_b, s_b, y_b) = results
    assert abs(y_a[1] - y_a[0]) > L / 2 > abs(y_b[1] - y_b[0])  # really straddling / not
    np.testing.assert_allclose(vt_a, vt_b, rtol=1e-9, atol=1e-12)
    assert e_a == pytest.approx(e_b, rel=1e-9)
    np.testing.assert_allclose(s_a, s_b, rtol=1e-9, atol=1e-12)
