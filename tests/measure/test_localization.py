"""Localization index Delta (T2.9), band thickness (T2.10) and mass-shared profiles (T2.3)."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.measure.configuration import Configuration
from wetshear.measure.localization import (
    Localization,
    band_thickness,
    localization_index,
    slice_centres,
)

from .helpers import make_pairs

S = slice_centres(100)


def band_profile(h, centre=0.5):
    """Rigid blocks with a linear band of thickness h (fraction of L2) between them."""
    return np.clip((S - (centre - h / 2)) / h, 0.0, 1.0)


def test_linear_profile_gives_zero():
    assert localization_index(S) == pytest.approx(0.0, abs=1e-14)
    assert localization_index(S + 0.37) == pytest.approx(0.0, abs=1e-14)  # any offset


def test_two_sliding_blocks_give_one():
    slip = np.where(S < 0.5, 0.0, 1.0)
    assert localization_index(slip) == pytest.approx(1.0, abs=2e-4)  # midpoint rule: 1 - 1/n^2
    slip_elsewhere = np.where(S < 0.23, 0.0, 1.0)
    assert localization_index(slip_elsewhere) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("h", [0.2, 0.4, 0.6])
def test_band_of_thickness_h_gives_one_minus_h_squared(h):
    d = localization_index(band_profile(h))
    assert d == pytest.approx((1 - h) ** 2, abs=1e-3)
    assert band_thickness(d) == pytest.approx(h, abs=1e-3)
    assert localization_index(band_profile(h, centre=0.3)) == pytest.approx((1 - h) ** 2, abs=1e-3)


def lattice(velocity_of_x2, n=12, gd=0.2):
    """Simple-cubic lattice of unit grains (spacing 1.05) with v1 = velocity_of_x2(x2)."""
    sp = 1.05
    g = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = (g + 0.5) * sp
    box = np.full(3, n * sp)
    v = np.zeros_like(x)
    v[:, 0] = velocity_of_x2(x[:, 1], box[1], gd)
    N = len(x)
    empty = make_pairs(np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.ones(N))
    return Configuration(positions=x, velocities=v, diameters=np.ones(N),
                         masses=np.full(N, np.pi / 6), box=box, shear_rate=gd,
                         image_shift=0.0, strain=0.0, time=0.0, pairs=empty, parameters={})


def test_affine_lattice_flow_is_homogeneous_and_volume_is_shared_exactly():
    cfg = lattice(lambda y, L2, gd: gd * y)
    loc = Localization().compute(cfg)
    # Rigid grains in layers make a staircase profile: Delta ~ (layer spacing / L2)^2
    # = 1/144 here, not 0; random packings of a real flow smooth the steps.
    assert loc.delta < 1.0 / 12**2
    # each grain's volume is split between slices without loss (periodic images included)
    assert np.mean(loc.solid_fraction_profile) == pytest.approx(cfg.solid_fraction, rel=1e-12)


def test_lattice_with_a_slip_plane_is_localized():
    cfg = lattice(lambda y, L2, gd: np.where(y < L2 / 2, 0.0, gd * L2))
    loc = Localization().compute(cfg)
    # grains of size a/L2 ~ 0.08 smear the jump over ~a: Delta slightly below 1.
    assert 0.8 < loc.delta <= 1.0


def test_grains_across_the_boundary_carry_their_image_velocity():
    # Random gas with an affine velocity field: grains straddling x2 = 0 or L2 put part of
    # their mass in the opposite boundary slices with velocity v1 +- gamma_dot L2.
    rng = np.random.default_rng(0)
    N, gd = 3000, 0.3
    box = np.array([12.0, 12.0, 12.0])
    x = rng.random((N, 3)) * box
    v = np.zeros((N, 3))
    v[:, 0] = gd * x[:, 1]
    empty = make_pairs(np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.ones(N))
    cfg = Configuration(positions=x, velocities=v, diameters=np.ones(N),
                        masses=np.full(N, np.pi / 6), box=box, shear_rate=gd,
                        image_shift=0.0, strain=0.0, time=0.0, pairs=empty, parameters={})
    loc = Localization().compute(cfg)
    np.testing.assert_allclose(loc.velocity_profile, loc.s, atol=0.02)
    assert loc.delta < 1e-3
