"""Small numba building blocks shared by the engines: pair-list storage, and the objective
rotation of a tangential contact spring (dem contacts, frictional suspension contacts)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import njit


@njit(cache=True)
def ensure_pair_capacity(pi, pj, used, needed):
    """Return (pi, pj) with room for ``needed`` entries, keeping the first ``used``.

    Pair lists are built into preallocated int64 arrays (M,) that double when full, so a
    search never needs a second pass to count pairs."""
    cap = pi.shape[0]
    if needed <= cap:
        return pi, pj
    while cap < needed:
        cap *= 2
    pi2 = np.empty(cap, np.int64)
    pj2 = np.empty(cap, np.int64)
    pi2[:used] = pi[:used]
    pj2[:used] = pj[:used]
    return pi2, pj2


@nb.njit(cache=True, inline="always")
def _norm_series(x):
    """|T| / |T - (T.n) n| = 1/sqrt(1 - x), x = (T.n)^2/|T|^2, to 2nd order: exact to double
    precision below x = 1e-6."""
    return 1.0 + x * (0.5 + 0.375 * x)


@nb.njit(cache=True, inline="always")
def _spin_series(angle):
    """(cos, sin) of a spin angle to 4th order: exact to double precision below
    angle^2 = 1e-6, with no transcendental call."""
    th2 = angle * angle
    return 1.0 - 0.5 * th2 * (1.0 - th2 / 12.0), angle * (1.0 - th2 / 6.0 * (1.0 - th2 / 20.0))


@nb.njit(cache=True, inline="always")
def _spin_about(px, py, pz, nx, ny, nz, c, s):
    """Rotate p (perpendicular to n) about n by the angle of (cos, sin) = (c, s)."""
    qx = ny * pz - nz * py
    qy = nz * px - nx * pz
    qz = nx * py - ny * px
    return c * px + s * qx, c * py + s * qy, c * pz + s * qz


@nb.njit(cache=True, inline="always")
def objective_rotation(tx, ty, tz, nx, ny, nz, spin_angle):
    """Carry the tangential spring T from the previous contact frame to the current one.

    Removes the component of T along the new normal n while keeping |T| (rotation with the
    normal), then rotates it about n by ``spin_angle`` = dt * n.(omega_i + omega_j)/2
    (Rodrigues formula for a vector perpendicular to n). Returns the new (tx, ty, tz).
    Both angles are tiny in practice (normal rotation per step ~ sqrt(x), x = (T.n)^2/|T|^2;
    |omega| dt << 1e-3): series replace the square root and the cos/sin below 1e-3 rad.
    """
    t2 = tx * tx + ty * ty + tz * tz
    if t2 == 0.0:
        return 0.0, 0.0, 0.0
    tn = tx * nx + ty * ny + tz * nz
    px = tx - tn * nx
    py = ty - tn * ny
    pz = tz - tn * nz
    p2 = px * px + py * py + pz * pz
    if p2 == 0.0:
        return 0.0, 0.0, 0.0
    x = tn * tn / t2
    scale = _norm_series(x) if x < 1e-6 else math.sqrt(t2 / p2)
    if spin_angle * spin_angle < 1e-6:
        c, s = _spin_series(spin_angle)
    else:
        c = math.cos(spin_angle)
        s = math.sin(spin_angle)
    return _spin_about(px * scale, py * scale, pz * scale, nx, ny, nz, c, s)


@nb.njit(cache=True, inline="always")
def objective_rotation_series(tx, ty, tz, nx, ny, nz, spin_angle):
    """Branch-free :func:`objective_rotation` for the SIMD batches of the pair loop: its
    series path only, so its result is that of :func:`objective_rotation` wherever the
    returned flag is False; where it is True (an angle of 1e-3 rad or more, or T exactly
    along n) the caller must use :func:`objective_rotation`. T = 0 gives 0, as there.
    Returns (tx, ty, tz, needs_exact)."""
    t2 = tx * tx + ty * ty + tz * tz
    tn = tx * nx + ty * ny + tz * nz
    x = tn * tn / t2 if t2 > 0.0 else 0.0
    scale = _norm_series(x)
    c, s = _spin_series(spin_angle)
    rx, ry, rz = _spin_about((tx - tn * nx) * scale, (ty - tn * ny) * scale,
                             (tz - tn * nz) * scale, nx, ny, nz, c, s)
    return rx, ry, rz, (x >= 1e-6) | (spin_angle * spin_angle >= 1e-6)
