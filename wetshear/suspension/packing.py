"""Initial configurations of the suspension engine (SPEC §2.5).

A random dense packing at solid fraction ``Phi`` with every surface gap >= ``min_gap``:
random placement, then overlap removal of grains grown in stages from 60 % of their size,
with the diameters inflated by ``min_gap`` (geometric push-apart relaxation, a soft-sphere
energy minimisation with unit step). Near random close packing this is a dilated random
packing as the SPEC asks; pressure-controlled runs then find their own Phi(Vi).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from wetshear.errors import InputError
from wetshear.numba_cache import refresh_if_changed
from wetshear.space.lees_edwards import nearest_image_real as nearest_image
from wetshear.space.lees_edwards import wrap_positions
from wetshear.space.neighbours import find_pairs


def species_diameters(N: int, size_ratio: float, large_volume_fraction: float,
                      rng: np.random.Generator | None = None) -> np.ndarray:
    """Diameters (N,) of a bidisperse mixture: small = 1, large = size_ratio.

    The number of large grains is the integer closest to the requested volume share."""
    if size_ratio == 1.0 or large_volume_fraction == 0.0:
        return np.ones(N)
    r3 = size_ratio**3
    f = large_volume_fraction
    n_large = int(round(N * f / (f + (1 - f) * r3)))
    d = np.ones(N)
    d[N - n_large:] = size_ratio
    return d


@njit(cache=True)
def _push_apart(pos, diam, L1, L2, L3, pi, pj, scale, margin):
    m = pi.shape[0]
    disp = np.zeros_like(pos)
    worst = 0.0
    for p in range(m):
        i = pi[p]
        j = pj[p]
        dx, dy, dz = nearest_image(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1],
                                   pos[j, 2] - pos[i, 2], L1, L2, L3, 0.0)
        dist = np.sqrt(dx * dx + dy * dy + dz * dz)
        target = scale * 0.5 * (diam[i] + diam[j]) + margin
        h = target - dist
        if h > 0.0:
            if h > worst:
                worst = h
            if dist < 1e-12:
                dx, dy, dz, dist = 1.0, 0.0, 0.0, 1.0
            f = 0.5 * h / dist
            disp[i, 0] -= f * dx
            disp[i, 1] -= f * dy
            disp[i, 2] -= f * dz
            disp[j, 0] += f * dx
            disp[j, 1] += f * dy
            disp[j, 2] += f * dz
    for i in range(pos.shape[0]):
        for k in range(3):
            pos[i, k] += 0.5 * disp[i, k]
    return worst


def random_configuration(N: int, Phi: float, diameters: np.ndarray, seed: int,
                         aspect=(1.0, 1.0, 1.0), min_gap: float = 0.01,
                         max_iterations: int = 400000) -> tuple[np.ndarray, np.ndarray]:
    """Positions (N, 3) wrapped in a box (3,) at solid fraction Phi, all gaps >= min_gap.

    Raises InputError when Phi (with the gap margin) is too dense to relax."""
    rng = np.random.default_rng(seed)
    volume = np.pi * np.sum(diameters**3) / 6.0 / Phi
    a = np.asarray(aspect, dtype=float)
    box = a * (volume / np.prod(a)) ** (1.0 / 3.0)
    pos = rng.random((N, 3)) * box
    margin = min_gap * 1.001
    reach = 0.1 + 2.0 * min_gap
    stages = list(np.linspace(0.6, 1.0, 9))
    it = 0
    for scale in stages:
        final = scale == 1.0
        while True:
            pi, pj = find_pairs(pos, diameters * scale, box, 0.0, reach)
            for _ in range(10):
                worst = _push_apart(pos, diameters, box[0], box[1], box[2], pi, pj,
                                    scale, margin if final else 0.0)
                it += 1
            wrap_positions(pos, box[0], box[1], box[2], 0.0)
            if worst < (1e-9 if final else 1e-3):
                break
            if it > max_iterations:
                raise InputError("could not build a random packing with the requested gaps",
                                 key="Phi", value=Phi, allowed="Phi below about 0.62 (with min_gap 0.01)")
    return pos, box


def min_gap_of(pos: np.ndarray, diameters: np.ndarray, box: np.ndarray, shift: float = 0.0) -> float:
    """Smallest surface gap of a configuration (inf when no pair is near)."""
    from wetshear.suspension.resistance import pair_geometry

    pi, pj = find_pairs(pos, diameters, box, shift, 0.5)
    if pi.shape[0] == 0:
        return float("inf")
    _, gap = pair_geometry(pos, diameters, box[0], box[1], box[2], shift, pi, pj)
    return float(gap.min())


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
