"""Coordination numbers, rattlers, the z(h) curve and the saturation (SPEC §1.8, T2.2).

Definitions (N grains; a "bond" is a pair carrying a force: a contact or a bridge)
* ``z_c = 2 N_contacts / N``, contacts = pairs with gap < 0 (``PairData.contact``);
* ``z_d = 2 N_distant / N``, distant bridges = bridges that are not contacts;
* ``z_plus`` / ``z_minus`` (as the study defines them, SPEC §1.8): ``z_plus`` counts the
  contacts in which the repulsive elastic force exceeds the capillary attraction
  (N_e > |F_cap|), ``z_minus`` all distant bridges and the contacts in which the capillary
  force dominates (N_e <= |F_cap|), per grain, so that z = z_plus + z_minus; the viscous
  normal force does not enter the classification (dry: z_plus = z_c, z_minus = 0);
* ``rattlers``: fraction of grains carrying no force, i.e. with neither a contact nor a
  bridge (a grain held only by distant bridges is not a rattler);
* ``z(h)``: mean number of neighbours whose surface gap is below h, computed from the
  positions (not from the engine's pair list, whose reach is limited), so
  ``z(0) = z_c``; ``z_d / (z(D0) - z_c)`` is the fraction of the non-contacting
  neighbours within D0 that are bridged;
* ``S_w = 3 z Phi V / (pi (1 - Phi) a^3)`` (T2.2) with z = z_c + z_d, a the mean diameter
  and V the meniscus volume ``parameters["V"]`` (NaN when not given).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from wetshear.measure.compute import Compute
from wetshear.numba_cache import refresh_if_changed
from wetshear.space.lees_edwards import nearest_image_real
from wetshear.space.neighbours import find_pairs

#: gaps h/a of the z(h) curve: 0 ... 0.3 a (beyond D0 = V^(1/3) for V <= 1e-2 a^3).
Z_OF_H_GRID = np.linspace(0.0, 0.3, 121)


def bond_normal_force(pairs) -> np.ndarray:
    """(M,) net normal force F_ij . n_ij (> 0 repulsive)."""
    if len(pairs.i) == 0:
        return np.zeros(0)
    return np.einsum("ka,ka->k", pairs.force, pairs.normal)


def coordination(config) -> dict[str, float]:
    """z_c, z_d, z, z_plus, z_minus, rattlers of one configuration (module docstring)."""
    p = config.pairs
    N = len(config.diameters)
    contact = np.asarray(p.contact, bool)
    distant = np.asarray(p.bridge, bool) & ~contact
    bond = contact | distant
    ne = np.asarray(p.force_normal_elastic, float)
    cap = np.asarray(p.force_capillary, float)
    plus = contact & (ne > np.abs(cap))
    loaded = np.zeros(N, bool)
    loaded[np.asarray(p.i)[bond]] = True
    loaded[np.asarray(p.j)[bond]] = True
    z_c = 2.0 * contact.sum() / N
    z_d = 2.0 * distant.sum() / N
    return {"z_c": z_c, "z_d": z_d, "z": z_c + z_d,
            "z_plus": 2.0 * np.sum(plus) / N,
            "z_minus": 2.0 * np.sum(bond & ~plus) / N,
            "rattlers": float(np.mean(~loaded))}


def neighbour_gaps(config, reach: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All pairs (i < j) whose surface gap is below ``reach``, with Lees–Edwards images
    (the cell list of :func:`wetshear.space.neighbours.find_pairs`).

    Returns
    -------
    i, j : (K,) int64 sorted by (i, j); gap : (K,) float64 (length units).
    """
    i, j, _, gap = neighbour_branches(config, reach)
    return i, j, gap


def neighbour_branches(config, reach: float):
    """:func:`neighbour_gaps` with the nearest-image branch vectors r_ij = x_j - x_i.

    Returns
    -------
    i, j : (K,) int64; r : (K, 3) float64 (length units); gap : (K,) float64.
    """
    x = np.ascontiguousarray(config.positions, np.float64)
    d = np.ascontiguousarray(config.diameters, np.float64)
    box = np.asarray(config.box, np.float64)
    shift = float(config.image_shift)
    # the search's cutoff (d_i + d_j)/2 (1 + rel) is at least (d_i + d_j)/2 + reach for
    # every pair; the exact gap test follows
    rel = float(reach) / float(d.min()) * (1.0 + 1e-9) + 1e-12
    i, j = find_pairs(x, d, box, shift, rel)
    r = np.empty((len(i), 3))
    _separations(x, float(box[0]), float(box[1]), float(box[2]), shift, i, j, r)
    gap = np.sqrt(np.sum(r * r, axis=1)) - 0.5 * (d[i] + d[j])
    sel = gap < reach
    return i[sel], j[sel], r[sel], gap[sel]


@nb.njit(cache=True)
def _separations(x, L1, L2, L3, shift, pi, pj, out):
    """Nearest-image branch vectors (M, 3) of the pairs (pi, pj) into ``out``."""
    for p in range(pi.shape[0]):
        i = pi[p]
        j = pj[p]
        out[p, 0], out[p, 1], out[p, 2] = nearest_image_real(
            x[j, 0] - x[i, 0], x[j, 1] - x[i, 1], x[j, 2] - x[i, 2], L1, L2, L3, shift)


def z_of_h(config, grid: np.ndarray = Z_OF_H_GRID) -> np.ndarray:
    """Cumulative coordination z(h): neighbours per grain with gap g < h a (with a the
    mean diameter) for each h of ``grid`` (gaps in units of a); (len(grid),) float64."""
    a = float(np.mean(config.diameters))
    _, _, gap = neighbour_gaps(config, float(grid[-1]) * a + 1e-12)
    g = np.sort(gap / a)
    return 2.0 * np.searchsorted(g, grid, side="left") / len(config.diameters)


def saturation(z: float, Phi: float, V: float | None, a: float = 1.0) -> float:
    """S_w = 3 z Phi V / (pi (1 - Phi) a^3) (T2.2); NaN if V is None."""
    if V is None:
        return float("nan")
    return float(3.0 * z * Phi * V / (np.pi * (1.0 - Phi) * a**3))


class Coordination(Compute):
    """Coordination of one configuration (freud style): parameters at construction,
    :meth:`compute` returns self; results ``z_c``, ``z_d``, ``z``, ``z_plus``,
    ``z_minus``, ``rattlers``, ``z_of_h`` ((len(grid),)), ``bridged_fraction``
    (z_d/(z(D0) - z_c)), ``S_w``.

    Parameters
    ----------
    grid : (K,) gaps h/a of the z(h) curve.
    """

    def __init__(self, grid: np.ndarray = Z_OF_H_GRID):
        self.grid = np.asarray(grid, float)
        self._r: dict | None = None

    def compute(self, config) -> "Coordination":
        r = coordination(config)
        a = float(np.mean(config.diameters))
        N = len(config.diameters)
        D0 = config.parameters.get("D0")
        D0 = None if D0 is None else float(D0)
        reach = max(float(self.grid[-1]), D0 or 0.0) * a + 1e-12
        _, _, gap = neighbour_gaps(config, reach)
        g = np.sort(gap / a)
        r["z_of_h"] = 2.0 * np.searchsorted(g, self.grid, side="left") / N
        r["bridged_fraction"] = float("nan")
        if D0 is not None and D0 > 0:
            # neighbours with gap <= D0 (the rupture rule keeps a bridge up to g = D0)
            zD0 = 2.0 * np.searchsorted(g, D0 / a, side="right") / N
            denom = zD0 - r["z_c"]
            r["bridged_fraction"] = r["z_d"] / denom if denom > 0 else float("nan")
        V = config.parameters.get("V")
        r["S_w"] = saturation(r["z"], config.solid_fraction, None if V is None else float(V), a)
        self._r = r
        return self


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
