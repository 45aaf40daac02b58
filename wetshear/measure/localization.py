"""Velocity and solid-fraction profiles across the gap and the localization index
(SPEC §1.8: T2.3, T2.9, T2.10).

Profiles are binned in slices of thickness ``L2 / n_slices`` (default 100, i.e. 0.01 L2)
along direction 2. Each grain's mass (volume) is shared between the slices it overlaps in
proportion to the volume of the sphere inside each slice (T2.3); grains crossing the
2-boundary contribute through their Lees–Edwards image, whose 1-velocity differs by
+-gamma_dot L2.

Reduced profile: ``u(s) = v1 / (gamma_dot L2)`` against ``s = x2 / L2`` (both
dimensionless), in the centre-of-mass frame of the grains (T1.15: the mass-weighted mean
of v1 - gamma_dot x2 is removed, see :meth:`Configuration.peculiar_velocities`), so that
an affine flow is ``u = s`` whatever the drift of the grains' mean velocity.

Localization index (T2.9): ``Delta = 12/(L2^3 gamma_dot^2) ∫_0^L2 (v1 - gamma_dot x2 - c)^2 dx2
= 12 ∫_0^1 (u - s - c)^2 ds``, where the constant ``c`` is the mean of ``u - s``. The
written T2.9 has no ``c``; we subtract it because the velocity of the cell as a whole and
the origin of x2 are arbitrary in a Lees–Edwards cell (with ``c`` the index is invariant
under both): 0 for a linear profile, 1 for a slip plane anywhere, ``(1 - H/L2)^2`` for a
linear band of thickness H between two rigid blocks (T2.10).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from wetshear.measure.blocksum import BLOCK, mass_weighted_drift, n_blocks
from wetshear.numba_cache import refresh_if_changed
from wetshear.space.lees_edwards import image_velocity_x

N_SLICES = 100


def slice_centres(n_slices: int = N_SLICES) -> np.ndarray:
    """(n_slices,) slice centres s = x2/L2."""
    return (np.arange(n_slices) + 0.5) / n_slices


@nb.njit(cache=True, inline="always")
def _below(t, r):
    """Volume of a sphere of radius r below height t (measured from its centre)."""
    t = min(max(t, -r), r)
    return np.pi * (r * r * (t + r) - (t * t * t + r * r * r) / 3.0)


@nb.njit(cache=True, parallel=True)
def slice_sums(x2, radius, density, v1, shear_rate, L2, n_slices, block=BLOCK):
    """Mass, 1-momentum and solid volume per slice (each (n_slices,)), each grain shared
    between the slices it overlaps by the volume of the sphere inside each, periodic along
    2 (T2.3).

    Each grain is cut by the slices of a window of ``K`` consecutive slice indices k around
    it (K covers its diameter): its volume in slice k is the difference of its volumes below
    the edges (k + 1) dz and k dz; an index outside [0, n_slices) is the slice k mod
    n_slices of the periodic image displaced by -floor(k / n_slices) L2, whose 1-velocity
    is v1 - floor(k / n_slices) gamma_dot L2 (Lees–Edwards).

    Sums: per fixed block of ``block`` consecutive grains (in parallel, grain order, then
    slice order within a block), the blocks' partial slices then added in block order
    (wetshear.measure.blocksum): the same bits on any number of threads (since issue 29
    item 6; before, one running sum per slice in grain order).

    x2 : (N,) positions along 2 in [0, L2); radius, density (mass per volume), v1 (N,)."""
    N = x2.shape[0]
    if N == 0:
        return np.zeros(n_slices), np.zeros(n_slices), np.zeros(n_slices)
    dz = L2 / n_slices
    K = int(np.ceil(2.0 * radius.max() / dz)) + 2
    nbk = n_blocks(N, block)
    part = np.zeros((nbk, 3, n_slices))
    for b in nb.prange(nbk):
        for i in range(b * block, min(N, (b + 1) * block)):
            r = radius[i]
            k0 = np.int64(np.floor((x2[i] - r) / dz))
            below = _below(k0 * dz - x2[i], r)
            for m in range(K):
                k = k0 + m
                above = _below((k + 1) * dz - x2[i], r)
                vol = above - below
                below = above
                image = -(k // n_slices)
                sl = k % n_slices
                w = density[i] * vol
                part[b, 0, sl] += w
                part[b, 1, sl] += w * (v1[i] + image_velocity_x(image, shear_rate, L2))
                part[b, 2, sl] += vol
    mass = np.zeros(n_slices)
    momentum = np.zeros(n_slices)
    solid = np.zeros(n_slices)
    for b in range(nbk):
        for sl in range(n_slices):
            mass[sl] += part[b, 0, sl]
            momentum[sl] += part[b, 1, sl]
            solid[sl] += part[b, 2, sl]
    return mass, momentum, solid


def profiles(positions: np.ndarray, velocities: np.ndarray, diameters: np.ndarray,
             masses: np.ndarray, box: np.ndarray, shear_rate: float,
             n_slices: int = N_SLICES) -> dict[str, np.ndarray]:
    """Velocity and solid-fraction profiles over slices along 2 (T2.3).

    Parameters
    ----------
    positions, velocities : (N, 3); diameters, masses : (N,); box : (3,)

    Returns
    -------
    dict with, each (n_slices,):
        ``velocity_profile``: u = <v1>_mass / (gamma_dot L2) (NaN where empty or
        gamma_dot = 0), ``solid_fraction_profile``: solid volume / slice volume,
        ``s``: slice centres x2/L2.
    """
    L1, L2, L3 = (float(b) for b in box)
    radius = 0.5 * np.asarray(diameters, float)
    density = np.asarray(masses, float) / (4.0 / 3.0 * np.pi * radius**3)
    x2 = np.ascontiguousarray(np.asarray(positions, float)[:, 1])
    v1 = np.array(velocities, float)[:, 0]
    m = np.asarray(masses, float)
    if len(m):
        # centre-of-mass frame (T1.15): mean of v1 - gamma_dot x2 removed (sums over fixed
        # blocks of grains, measure/blocksum.py)
        v1 -= mass_weighted_drift(np.ascontiguousarray(m), v1, x2, float(shear_rate), BLOCK)
    mass, momentum, solid = slice_sums(x2, radius, density, v1, float(shear_rate), L2,
                                       int(n_slices))
    with np.errstate(invalid="ignore", divide="ignore"):
        u = momentum / mass / (shear_rate * L2) if shear_rate != 0 else np.full(n_slices, np.nan)
    return {"velocity_profile": u,
            "solid_fraction_profile": solid / (L1 * L3 * L2 / n_slices),
            "s": slice_centres(n_slices)}


def localization_index(u: np.ndarray, s: np.ndarray | None = None) -> float:
    """Delta of T2.9 from a reduced velocity profile (module docstring).

    Parameters
    ----------
    u : (n_slices,) or (n_samples, n_slices)
        v1 / (gamma_dot L2) at equally spaced slice centres ``s`` (default (k + 1/2)/n).

    Returns
    -------
    float or (n_samples,) array; NaN where the profile has NaNs.
    """
    u = np.asarray(u, float)
    if s is None:
        s = slice_centres(u.shape[-1])
    f = u - s
    f = f - f.mean(axis=-1, keepdims=True)
    out = 12.0 * np.mean(f**2, axis=-1)
    return float(out) if np.ndim(out) == 0 else out


def band_thickness(delta: float | np.ndarray) -> float | np.ndarray:
    """Equivalent band thickness H/L2 from Delta = (1 - H/L2)^2 (T2.10); clipped to [0, 1]."""
    d = np.clip(np.asarray(delta, float), 0.0, 1.0)
    h = 1.0 - np.sqrt(d)
    return float(h) if np.ndim(h) == 0 else h


class Localization:
    """Profiles and Delta of one configuration (freud style).

    Parameters
    ----------
    n_slices : int
        Slices along 2 (default 100: thickness 0.01 L2, T2.3).

    After :meth:`compute`: ``velocity_profile``, ``solid_fraction_profile``, ``s``
    (each (n_slices,)), ``delta`` (float), ``band_thickness`` (H/L2).
    """

    def __init__(self, n_slices: int = N_SLICES):
        self.n_slices = int(n_slices)
        self._r = None

    def compute(self, config) -> "Localization":
        self._r = profiles(config.positions, config.velocities, config.diameters,
                           config.masses, config.box, config.shear_rate, self.n_slices)
        self._r["delta"] = localization_index(self._r["velocity_profile"], self._r["s"])
        return self

    @property
    def velocity_profile(self) -> np.ndarray:
        return self._r["velocity_profile"]

    @property
    def solid_fraction_profile(self) -> np.ndarray:
        return self._r["solid_fraction_profile"]

    @property
    def s(self) -> np.ndarray:
        return self._r["s"]

    @property
    def delta(self) -> float:
        return self._r["delta"]

    @property
    def band_thickness(self) -> float:
        return band_thickness(self._r["delta"])


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
