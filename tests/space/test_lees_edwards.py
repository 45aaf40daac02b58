"""The Lees–Edwards cell (SPEC §1.4, §2.2) in both coordinate forms: a pair straddling the
sheared boundary sees what an unfolded copy sees, and the two forms agree."""

from __future__ import annotations

import numba as nb
import numpy as np

from wetshear.space.lees_edwards import (
    affine_velocities,
    affine_velocity,
    image_velocity_x,
    nearest_image,
    nearest_image_real,
    nearest_image_wrapped,
    streaming_rate,
    wrap,
    wrap_positions,
)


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
    # the real-coordinate form finds the same image
    np.testing.assert_allclose(nearest_image_real(*(rj - ri), L1, L2, L3, delta),
                               rj_unfolded - ri, atol=1e-12)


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


@nb.njit(cache=True)
def _unit_and_real(si, sj, L1, L2, L3, delta):
    out = np.empty((si.shape[0], 2, 3))
    for k in range(si.shape[0]):
        dx, dy, dz, _ = nearest_image(si[k, 0], si[k, 1], si[k, 2], sj[k, 0], sj[k, 1], sj[k, 2],
                                      L1, L2, L3, delta)
        out[k, 0, 0], out[k, 0, 1], out[k, 0, 2] = dx, dy, dz
        out[k, 1, 0], out[k, 1, 1], out[k, 1, 2] = nearest_image_real(
            (sj[k, 0] - si[k, 0]) * L1, (sj[k, 1] - si[k, 1]) * L2, (sj[k, 2] - si[k, 2]) * L3,
            L1, L2, L3, delta)
    return out


def test_unit_cube_and_real_forms_pick_the_same_image():
    rng = np.random.default_rng(2)
    si = rng.random((5000, 3))
    sj = rng.random((5000, 3))
    for delta in (0.0, 2.3, 6.9):
        out = _unit_and_real(si, sj, 7.0, 9.0, 8.0, delta)
        np.testing.assert_allclose(out[:, 0], out[:, 1], atol=1e-12)


def test_wrap_positions_moves_a_grain_to_its_own_image():
    """A wrapped grain is an image of the unwrapped one: zero nearest-image separation,
    and crossing the upper 2-boundary shifts it by -Delta along 1."""
    L1, L2, L3, shift = 7.0, 9.0, 8.0, 2.3
    rng = np.random.default_rng(1)
    pos = rng.uniform(-1.0, 10.0, (2000, 3))
    wrapped = pos.copy()
    wrap_positions(wrapped, L1, L2, L3, shift)
    assert np.all((wrapped >= 0) & (wrapped < [L1, L2, L3]))
    for a, b in zip(pos, wrapped, strict=True):
        np.testing.assert_allclose(nearest_image_real(*(b - a), L1, L2, L3, shift), 0.0, atol=1e-12)
    up = np.array([[1.0, L2 + 0.5, 4.0]])
    wrap_positions(up, L1, L2, L3, shift)
    np.testing.assert_allclose(up[0], [(1.0 - shift) % L1, 0.5, 4.0])


@nb.njit(cache=True)
def _wrap_all(s, sd, L1, L2, delta, gd):
    for i in range(s.shape[0]):
        wrap(s, sd, i, L1, L2, delta, gd)


def test_wrap_keeps_the_velocity_relative_to_the_local_flow():
    """Through the 2-boundary a grain changes its 1-velocity by -/+gamma_dot L2, so that its
    velocity relative to the streaming flow at its (new) height is unchanged."""
    L1, L2, delta, gd = 7.0, 9.0, 2.3, 0.1
    rng = np.random.default_rng(3)
    s = rng.uniform(-0.05, 1.05, (3000, 3))
    sd = rng.standard_normal((3000, 3)) * 0.01
    sd[:, 0] += streaming_rate(s[:, 1], gd, L1, L2)
    peculiar = L1 * sd[:, 0] - affine_velocity(L2 * s[:, 1], gd)
    s2, sd2 = s.copy(), sd.copy()
    _wrap_all(s2, sd2, L1, L2, delta, gd)
    assert np.all((s2 >= 0) & (s2 < 1))
    np.testing.assert_allclose(L1 * sd2[:, 0] - affine_velocity(L2 * s2[:, 1], gd), peculiar,
                               atol=1e-12)
    crossed = np.floor(s[:, 1]) != 0
    assert crossed.sum() > 100


def test_affine_and_image_velocities():
    x2 = np.array([0.0, 1.0, 2.5])
    v = affine_velocities(x2, 0.2, 0.01)
    np.testing.assert_array_equal(v[:, 0], 0.2 * x2)
    np.testing.assert_array_equal(v[:, 1], -0.01 * x2)
    np.testing.assert_array_equal(v[:, 2], 0.0)
    # the image one cell up moves like a grain L2 higher in the streaming flow
    assert image_velocity_x(1.0, 0.2, 9.0) == affine_velocity(9.0 + 1.0, 0.2) - affine_velocity(1.0, 0.2)
    np.testing.assert_array_equal(image_velocity_x(np.array([-1, 0, 1]), 0.5, 4.0), [-2.0, 0.0, 2.0])
