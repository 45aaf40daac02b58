"""Coordination numbers, z(h) across Lees–Edwards images, saturation."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.measure.configuration import Configuration
from wetshear.measure.coordination import Coordination, coordination, neighbour_gaps, saturation

from .helpers import make_pairs, random_configuration


def test_z_of_h_at_zero_gap_is_z_c():
    cfg = random_configuration(N=400, seed=1)
    c = Coordination().compute(cfg)
    assert c.z_of_h[0] == pytest.approx(c.z_c)
    assert np.all(np.diff(c.z_of_h) >= 0)
    # in the helper every pair with gap <= D0 is bridged: z(D0) - z_c = z_d
    assert c.bridged_fraction == pytest.approx(1.0)


def test_neighbours_across_the_sheared_boundary_use_the_shifted_image():
    # B sits near the top; its lower image is displaced by -shift along 1 and lands
    # 0.9 a below A: a contact with gap -0.1 exists only through the Lees–Edwards image.
    box = np.array([10.0, 10.0, 10.0])
    shift = 3.0
    x = np.array([[1.0, 0.2, 5.0], [1.0 + shift, 9.3, 5.0]])
    empty = make_pairs(np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.ones(2))
    cfg = Configuration(positions=x, velocities=np.zeros((2, 3)), diameters=np.ones(2),
                        masses=np.ones(2), box=box, shear_rate=0.1, image_shift=shift,
                        strain=0.0, time=0.0, pairs=empty, parameters={})
    i, j, gap = neighbour_gaps(cfg, 0.5)
    assert list(zip(i, j, strict=True)) == [(0, 1)]
    assert gap[0] == pytest.approx(-0.1)
    cfg.image_shift = 0.0
    assert len(neighbour_gaps(cfg, 0.5)[0]) == 0


def test_coordination_counts_bond_signs_and_rattlers():
    # 5 grains: contact 0-1 (elastic beats capillary: z+), contact 1-2 (capillary beats
    # elastic: z-, although the viscous force makes its net normal force repulsive),
    # distant bridge 2-3 (z-); grain 3 is held by the bridge alone (not a rattler), grain 4
    # carries no force (the only rattler). SPEC 1.8, the study's definitions.
    d = np.ones(5)
    i = np.array([0, 1, 2])
    j = np.array([1, 2, 3])
    br = np.array([[0.99, 0, 0], [0, 0.999, 0], [0, 0, 1.05]])
    p = make_pairs(i, j, br, d, F0=1.0, D0=0.1)
    p.force_normal_viscous[:] = [0.0, 0.8, 0.0]
    p.force_tangential[:] = 0.0
    p.force_capillary[:] = [-1.0, -1.0, -0.5]
    p.force_normal_elastic[:] = [3.0, 0.5, 0.0]
    p.force = (p.force_normal_elastic + p.force_normal_viscous + p.force_capillary)[:, None] * p.normal
    cfg = Configuration(positions=np.zeros((5, 3)), velocities=np.zeros((5, 3)), diameters=d,
                        masses=np.ones(5), box=np.full(3, 10.0), shear_rate=0.0,
                        image_shift=0.0, strain=0.0, time=0.0, pairs=p, parameters={})
    z = coordination(cfg)
    assert z["z_c"] == pytest.approx(2 * 2 / 5)
    assert z["z_d"] == pytest.approx(2 * 1 / 5)
    assert z["z_plus"] == pytest.approx(2 * 1 / 5)
    assert z["z_minus"] == pytest.approx(2 * 2 / 5)
    assert z["z_plus"] + z["z_minus"] == pytest.approx(z["z"])
    assert z["rattlers"] == pytest.approx(1 / 5)


def test_saturation_formula():
    # T2.2: S_w = 3 z Phi V / (pi (1 - Phi) a^3)
    assert saturation(6.0, 0.6, 1e-3) == pytest.approx(3 * 6 * 0.6 * 1e-3 / (np.pi * 0.4))
    assert np.isnan(saturation(6.0, 0.6, None))
