"""Bond-orientational order Q6: fcc, hcp, isotropic bonds, a sheared fcc lattice across the
Lees–Edwards boundary, and random packings."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from wetshear.measure.configuration import Configuration
from wetshear.measure.order import bond_order, steinhardt_q

from .helpers import make_pairs, random_configuration


def fcc_shell():
    return np.array([p for p in itertools.product([-1, 0, 1], repeat=3)
                     if sum(abs(x) for x in p) == 2], float)


def hcp_shell():
    hexagon = [(np.cos(k * np.pi / 3), np.sin(k * np.pi / 3), 0.0) for k in range(6)]
    c = np.sqrt(2.0 / 3.0)
    up = [(np.cos(np.pi / 6 + k * 2 * np.pi / 3) / np.sqrt(3),
           np.sin(np.pi / 6 + k * 2 * np.pi / 3) / np.sqrt(3), c) for k in range(3)]
    return np.array(hexagon + up + [(x, y, -z) for x, y, z in up])


def test_reference_crystals():
    # Steinhardt et al. (1983) / Lechner & Dellago (2008): fcc 0.575, hcp 0.485
    assert steinhardt_q(fcc_shell()) == pytest.approx(0.57452, abs=1e-4)
    assert steinhardt_q(hcp_shell()) == pytest.approx(0.48476, abs=1e-4)
    # rotation invariant, and a bond's sense does not matter
    rot = np.linalg.qr(np.random.default_rng(1).standard_normal((3, 3)))[0]
    assert steinhardt_q(fcc_shell() @ rot.T) == pytest.approx(0.57452, abs=1e-4)
    flip = fcc_shell() * np.where(np.arange(12) % 2, 1.0, -1.0)[:, None]
    assert steinhardt_q(flip) == pytest.approx(0.57452, abs=1e-4)


@pytest.mark.parametrize("l", [4, 6])
def test_polynomial_harmonics_agree_with_scipy(l):
    from scipy.special import sph_harm_y

    from wetshear.measure.order import _ylm_factors

    n = np.random.default_rng(4).standard_normal((50, 3))
    n /= np.linalg.norm(n, axis=1)[:, None]
    theta, phi = np.arccos(n[:, 2]), np.arctan2(n[:, 1], n[:, 0])
    for m, c in enumerate(_ylm_factors(l)):
        mine = np.polyval(c, n[:, 2]) * (n[:, 0] + 1j * n[:, 1]) ** m
        assert np.allclose(mine, sph_harm_y(l, m, theta, phi), atol=1e-12)


def test_isotropic_bonds_give_the_finite_size_floor():
    # E[Q6^2] = 1/K for K independent isotropic directions
    rng = np.random.default_rng(2)
    K = 400
    q2 = [steinhardt_q(rng.standard_normal((K, 3))) ** 2 for _ in range(300)]
    assert np.mean(q2) * K == pytest.approx(1.0, rel=0.15)


def fcc_configuration(cells=4, spacing=1.05, shift=0.0, diameter=1.0):
    """An fcc lattice of spheres of ``diameter``, nearest neighbours ``spacing`` diameters
    apart, in a cubic periodic box of ``cells`` conventional cells."""
    a0 = spacing * diameter * np.sqrt(2.0)  # conventional cell edge
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    x = np.array([(np.array(c) + b) * a0 for c in itertools.product(range(cells), repeat=3)
                  for b in basis])
    N = len(x)
    box = np.full(3, cells * a0)
    empty = make_pairs(np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.ones(N))
    return Configuration(positions=x, velocities=np.zeros((N, 3)), diameters=np.full(N, diameter),
                         masses=np.ones(N), box=box, shear_rate=0.0, image_shift=shift,
                         strain=0.0, time=0.0, pairs=empty, parameters={})


def test_fcc_packing_is_ordered_and_the_shift_by_whole_cells_keeps_it():
    cfg = fcc_configuration()
    assert bond_order(cfg) == pytest.approx(0.57452, abs=1e-4)
    # Lees-Edwards images displaced by a whole number of lattice cells along 1: the same
    # crystal across the boundary
    a0 = 1.05 * np.sqrt(2.0)
    cfg.image_shift = 2 * a0
    assert bond_order(cfg) == pytest.approx(0.57452, abs=1e-4)


def test_the_reach_is_in_mean_diameters():
    # nearest neighbours 1.25 d apart: outside a 0.2 d reach, inside 0.3 d, for any d
    for d in (1.0, 2.5):
        cfg = fcc_configuration(spacing=1.25, diameter=d)
        assert bond_order(cfg, reach=0.3) == pytest.approx(0.57452, abs=1e-4)
        assert np.isnan(bond_order(cfg, reach=0.2))


def test_disordered_packing_is_near_the_floor():
    cfg = random_configuration(N=400, seed=3)
    q = bond_order(cfg)
    assert q < 0.12
