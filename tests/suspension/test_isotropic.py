"""Isotropic-suspension viscosity (SPEC §2.6): hard-sphere EDMD and constant-volume stress."""

import numpy as np
import pytest

from wetshear.suspension.isotropic import event_driven_md, isotropic_viscosity, shear_viscosity
from wetshear.suspension.packing import min_gap_of, random_configuration
from wetshear.suspension.params import SuspensionParams


def test_isolated_pairs_viscosity_matches_the_pair_lubrication_sum(warm_kernels):
    # K well separated pairs: each pair with drag c per grain gives the series resistance
    # xi_eff = xi c / (c + 2 xi) and sigma_12 = -gamma_dot sum xi_eff |r|^2 n1^2 n2^2 / Omega
    rng = np.random.default_rng(2)
    K, spacing = 27, 3.2
    c = 3.0 * np.pi
    pos, expected = [], 0.0
    for a in range(3):
        for b in range(3):
            for k in range(3):
                centre = (np.array([a, b, k]) + 0.5) * spacing
                n = rng.standard_normal(3)
                n /= np.linalg.norm(n)
                g = 10 ** rng.uniform(-3, -1.1)
                r = (1.0 + g) * n
                pos += [centre - r / 2, centre + r / 2]
                xi = 3 * np.pi / (8 * g)
                expected += xi * c / (c + 2 * xi) * (r @ r) * n[0] ** 2 * n[1] ** 2
    box = np.full(3, 3 * spacing)
    expected /= box.prod()
    eta = shear_viscosity(np.array(pos), np.ones(2 * K), box, SuspensionParams(N=2 * K))
    assert eta == pytest.approx(expected, rel=1e-7)


def test_event_driven_md_conserves_energy_and_momentum_and_leaves_no_overlap(warm_kernels):
    N = 120
    d = np.where(np.arange(N) < N // 2, 1.0, 1.4)
    pos, box = random_configuration(N, 0.45, d, 3, (1, 1, 1), 0.0)
    rng = np.random.default_rng(0)
    vel = rng.standard_normal((N, 3))
    m = d**3
    e0, p0 = 0.5 * np.sum(m[:, None] * vel**2), np.sum(m[:, None] * vel, axis=0)
    event_driven_md(pos, vel, d, *box, 25 * N)
    assert 0.5 * np.sum(m[:, None] * vel**2) == pytest.approx(e0, rel=1e-9)
    np.testing.assert_allclose(np.sum(m[:, None] * vel, axis=0), p0, atol=1e-9 * np.sqrt(e0))
    assert min_gap_of(pos % box, d, box) > -1e-9


def test_isotropic_viscosity_is_positive_and_grows_with_Phi(warm_kernels):
    etas = [isotropic_viscosity(100, phi, seed=1, collisions_per_grain=20) for phi in (0.35, 0.5)]
    # (pair lubrication only: the solvent and one-body terms are not in sigma_12)
    assert 0.0 < etas[0] < etas[1]
