"""The Lees–Edwards periodic cell (SPEC §1.4, §2.2, T1.41–1.44, T3.3): the ONLY code that
knows about image shifts.

Geometry. The cell is ``[0, L1) x [0, L2) x [0, L3)``, periodic in all three directions;
the images above (below) along 2 are displaced by ``+Delta`` (``-Delta``) along 1 and move
with velocity ``+gamma_dot L2`` (``-gamma_dot L2``) along 1, where ``dDelta/dt = gamma_dot
L2``. The mean (streaming) flow is ``gamma_dot x2 e1`` (plus ``(dL2/dt / L2) x2 e2`` while
L2 changes), zero at the bottom of the cell. L2 may vary in time (pressure control), L1 and
L3 are fixed.

Two coordinate forms of the same cell, each with the same small vocabulary:

Unit-cube form (the ``dem`` engine). Positions ``s`` in [0, 1)^3 after wrapping, real
positions ``r = L . s`` with ``L = diag(L1, L2, L3)``; velocities stored as ``ds/dt``
*including* the streaming part, so that the real velocity is ``v = L . ds/dt + dL/dt . s``.

* :func:`nearest_image` — branch vector and image row of the nearest image of j seen from
  i (:func:`nearest_image_wrapped`: the same for wrapped grains, the hot-loop form);
* :func:`wrap` — put a grain back into the unit cube, shifting its 1-coordinate by
  ``-/+Delta`` and its 1-velocity by ``-/+gamma_dot L2`` when it crosses a 2-boundary;
* :func:`streaming_rate` — ds1/dt of the streaming flow at s2.

Real form (the ``suspension`` engine, the measurements). Positions in length units.

* :func:`nearest_image_real` — nearest-image separation of a raw difference r_j - r_i;
* :func:`wrap_positions` — wrap (N, 3) positions into the cell in place;
* :func:`affine_velocities` — the (N, 3) affine velocity field at heights x2.

Both forms:

* :func:`affine_velocity` — streaming velocity gamma_dot x2 along 1 at height x2;
* :func:`image_velocity_x` — extra 1-velocity of an image ``ny`` cells up along 2.

The cell as a triclinic box (the trajectory formats, HOOMD's convention):

* :func:`triclinic_tilt` — the tilt ``xy = Delta / L2`` of the box ``(L1, L2, L3, xy, 0, 0)``;
* :func:`to_triclinic` / :func:`from_triclinic` — positions into the centred triclinic box
  and back into the cell.

Every function is a numba ``njit`` function (``cache=True``): called from a compiled kernel
it is inlined there (``inline="always"`` for the scalar ones, so the caller's fastmath
flags apply as if the expression were written in place); called from Python it works on
scalars and, where noted, on numpy arrays with the same arithmetic as numpy.
Units: lengths in the (reference) grain diameter a.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np


# ---------------------------------------------------------------------------------------
# unit-cube form
# ---------------------------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def nearest_image(sxi, syi, szi, sxj, syj, szj, L1, L2, L3, delta):
    """Nearest Lees–Edwards image of grain j seen from grain i (unit-cube coordinates).

    Parameters
    ----------
    sxi..szj : float
        Unit-cube coordinates of i and j (need not be wrapped exactly).
    L1, L2, L3 : float
        Cell edges (length units, a = 1).
    delta : float
        Image shift Delta of the upper image along 1 (length units, any value; only
        Delta mod L1 matters).

    Returns
    -------
    (dx, dy, dz, ny) : (float, float, float, float)
        Branch vector r_ij = r_j(image) - r_i in length units, and the number ``ny`` of
        cells the image of j is displaced upwards along 2 (-1, 0 or +1 for a wrapped
        cell). The image's 1-velocity differs from j's by ``ny * gamma_dot * L2``
        (:func:`image_velocity_x`).
    """
    dsy = syj - syi
    ny = -math.floor(dsy + 0.5)
    dsy += ny
    dsx = sxj - sxi + ny * (delta / L1)
    dsx -= math.floor(dsx + 0.5)
    dsz = szj - szi
    dsz -= math.floor(dsz + 0.5)
    return dsx * L1, dsy * L2, dsz * L3, ny


@nb.njit(cache=True, inline="always")
def nearest_image_wrapped(sxi, syi, szi, sxj, syj, szj, L1, L2, L3, shift):
    """:func:`nearest_image` for grains wrapped into the unit cube up to one step of motion
    (``|s_j - s_i| < 1.5`` along 2 and 3, as at the predictor step), the hot-loop form.

    ``shift = Delta / L1`` (any value). Along 2 and 3 the image is chosen by comparisons
    instead of a rounding (the same result wherever ``|s_j - s_i| < 1.5`` and the pair is
    not exactly half a cell apart, which no pair within interaction range is); along 1 the
    shifted difference is rounded. Measured 1.14x faster on the whole step than
    :func:`nearest_image` (N = 4000, I = 0.1). A pair less than half a cell apart along
    every edge (90 % of a neighbour list) takes one branch and no rounding, with the same
    bits as the general path there (n = 0): the step 1.03-1.07x (dry, 1 thread).
    """
    dsx = sxj - sxi
    dsy = syj - syi
    dsz = szj - szi
    if (abs(dsx) < 0.5) & (abs(dsy) < 0.5) & (abs(dsz) < 0.5):
        return dsx * L1, dsy * L2, dsz * L3, 0.0
    ny = 0.0
    if dsy > 0.5:
        ny = -1.0
    elif dsy < -0.5:
        ny = 1.0
    dsy += ny
    dsx = sxj - sxi + ny * shift
    dsx -= np.floor(dsx + 0.5)
    dsz = szj - szi
    if dsz > 0.5:
        dsz -= 1.0
    elif dsz < -0.5:
        dsz += 1.0
    return dsx * L1, dsy * L2, dsz * L3, ny


@nb.njit(cache=True, inline="always")
def floor_small(x):
    """floor(x) for |x| < 2^63 by truncation: the same value as math.floor, which is a libm
    call that keeps a loop scalar, where truncation is one SIMD instruction."""
    t = np.float64(np.int64(x))
    return t - 1.0 if t > x else t


@nb.njit(cache=True, inline="always")
def wrap_unit(x0, x1, x2, v0, shift, vshift):
    """Unit-cube coordinates (x0, x1, x2) and 1-rate v0 wrapped into the cell (SPEC §1.4),
    branch-free (n = 0 inside the cell), for SIMD loops: crossing the 2-boundary n times
    shifts the 1-coordinate by -n shift (``shift = Delta / L1``) and the 1-rate by
    -n vshift (``vshift = gamma_dot L2 / L1``). Returns the wrapped (x0, x1, x2, v0)."""
    n = floor_small(x1)
    x1 = x1 - n
    x0 = x0 - n * shift
    v0 = v0 - n * vshift
    x0 = x0 - floor_small(x0)
    x2 = x2 - floor_small(x2)
    # floor(x) for x = -1e-17 gives x - floor(x) = 1.0 exactly in floating point
    return (0.0 if x0 >= 1.0 else x0, 0.0 if x1 >= 1.0 else x1, 0.0 if x2 >= 1.0 else x2, v0)


@nb.njit(cache=True, inline="always")
def wrap(s, sdot, i, L1, L2, delta, gamma_dot):
    """Wrap grain ``i`` into the unit cube in place (SPEC §1.4; :func:`wrap_unit`).

    ``s`` (N, 3) unit-cube positions and ``sdot`` (N, 3) their time derivatives (streaming
    part included). Crossing the upper 2-boundary moves the grain to the lower image:
    its 1-coordinate shifts by -Delta and its 1-velocity by -gamma_dot L2 (and the reverse
    through the lower boundary). Higher Gear derivatives are left unchanged (the streaming
    velocity of an image is constant up to gamma_dot dL2/dt, neglected).
    """
    s[i, 0], s[i, 1], s[i, 2], sdot[i, 0] = wrap_unit(s[i, 0], s[i, 1], s[i, 2], sdot[i, 0],
                                                      delta / L1, gamma_dot * L2 / L1)


@nb.njit(cache=True, inline="always")
def streaming_rate(s2, gamma_dot, L1, L2):
    """ds1/dt of the streaming flow at unit-cube height s2: gamma_dot L2 s2 / L1 (scalars
    or an array of s2)."""
    return gamma_dot * L2 * s2 / L1


# ---------------------------------------------------------------------------------------
# both forms
# ---------------------------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def image_velocity_x(ny, gamma_dot, L2):
    """Extra 1-velocity of an image displaced by ``ny`` cells along 2 (length/time);
    ``ny`` a scalar or an array."""
    return ny * gamma_dot * L2


@nb.njit(cache=True, inline="always")
def affine_velocity(x2, gamma_dot):
    """Streaming velocity gamma_dot x2 along 1 at height x2 (length/time); x2 a scalar or
    an array."""
    return gamma_dot * x2


# ---------------------------------------------------------------------------------------
# real form
# ---------------------------------------------------------------------------------------
@nb.njit(cache=True, inline="always")
def nearest_image_real(dx, dy, dz, L1, L2, L3, shift):
    """Nearest-image separation (dx, dy, dz) of a raw difference r_j - r_i (length units)
    in the sheared cell; ``shift`` = Delta.

    Crossing the 2-boundary k times moves the image by k*shift along 1 (Lees–Edwards)."""
    k = np.floor(dy / L2 + 0.5)
    dy -= k * L2
    dx -= k * shift
    dx -= np.floor(dx / L1 + 0.5) * L1
    dz -= np.floor(dz / L3 + 0.5) * L3
    return dx, dy, dz


@nb.njit(cache=True)
def wrap_positions(pos, L1, L2, L3, shift):
    """Wrap positions (N, 3) into the cell in place (crossing 2 moves x1 by -/+ shift)."""
    for i in range(pos.shape[0]):
        k = np.floor(pos[i, 1] / L2)
        pos[i, 1] -= k * L2
        pos[i, 0] -= k * shift
        pos[i, 0] -= np.floor(pos[i, 0] / L1) * L1
        pos[i, 2] -= np.floor(pos[i, 2] / L3) * L3
        # floor() of a value a hair below 0 can land exactly on L; keep the half-open cell.
        if pos[i, 0] >= L1:
            pos[i, 0] -= L1
        if pos[i, 1] >= L2:
            pos[i, 1] -= L2
        if pos[i, 2] >= L3:
            pos[i, 2] -= L3


@nb.njit(cache=True)
def affine_velocities(x2, gamma_dot, epsdot):
    """Affine velocity (N, 3) at heights x2 (N,): gamma_dot x2 e1 - epsdot x2 e2 (SPEC §2.2;
    ``-epsdot = dL2/dt / L2``)."""
    v = np.zeros((x2.shape[0], 3))
    for i in range(x2.shape[0]):
        v[i, 0] = gamma_dot * x2[i]
        v[i, 1] = -epsdot * x2[i]
    return v


# ---------------------------------------------------------------------------------------
# the cell as the triclinic box of the standard trajectory formats (HOOMD / GSD, extended XYZ)
# ---------------------------------------------------------------------------------------
@nb.njit(cache=True)
def triclinic_tilt(L1, L2, shift):
    """The Lees–Edwards cell as a triclinic lattice: the tilt factor ``xy`` of HOOMD's box
    ``(Lx, Ly, Lz, xy, xz, yz) = (L1, L2, L3, xy, 0, 0)``.

    HOOMD's lattice vectors are ``a1 = (Lx, 0, 0)``, ``a2 = (xy Ly, Ly, 0)``, ``a3 = (xz Lz,
    yz Lz, Lz)``. The image of the cell one row up along 2 is displaced by ``+Delta`` along 1,
    so ``a2 = (Delta, L2, 0)`` and ``xy = Delta / L2``. Delta is only defined modulo L1
    (``a2 - a1`` is a lattice vector too): the smallest tilt, Delta in [-L1/2, L1/2), is
    returned, the box viewers draw least sheared.
    """
    d = shift - np.floor(shift / L1 + 0.5) * L1
    return d / L2


@nb.njit(cache=True)
def to_triclinic(pos, L1, L2, L3, shift):
    """(N, 3) positions of the cell ``[0, L1) x [0, L2) x [0, L3)`` as positions inside the
    centred triclinic box of :func:`triclinic_tilt` (HOOMD's convention: fractional
    coordinates in [-1/2, 1/2) along each lattice vector). The cell is translated by
    -(L1, L2, L3)/2 and each grain moved by a multiple of ``a1`` (a lattice translation:
    the periodic configuration is the same); its 2 and 3 coordinates stay as they are."""
    xy = triclinic_tilt(L1, L2, shift)
    out = np.empty_like(pos)
    for i in range(pos.shape[0]):
        y = pos[i, 1] - 0.5 * L2
        x = pos[i, 0] - 0.5 * L1
        x -= np.floor((x - xy * y) / L1 + 0.5) * L1
        out[i, 0] = x
        out[i, 1] = y
        out[i, 2] = pos[i, 2] - 0.5 * L3
    return out


@nb.njit(cache=True)
def from_triclinic(pos, L1, L2, L3, shift):
    """Inverse of :func:`to_triclinic`: positions in the centred triclinic box (any
    precision) back into the cell ``[0, L1) x [0, L2) x [0, L3)`` (:func:`wrap_positions`)."""
    out = np.empty((pos.shape[0], 3))
    for i in range(pos.shape[0]):
        out[i, 0] = pos[i, 0] + 0.5 * L1
        out[i, 1] = pos[i, 1] + 0.5 * L2
        out[i, 2] = pos[i, 2] + 0.5 * L3
    wrap_positions(out, L1, L2, L3, shift)
    return out
