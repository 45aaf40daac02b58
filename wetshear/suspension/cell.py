"""Lees–Edwards cell of the suspension engine (SPEC §2.2): the only place that knows images.

The cell is ``[0, L1) x [0, L2) x [0, L3)``; the image above (x2 + L2) is shifted by
``shift`` = Delta along 1. L2 varies in time (pressure control), L1 and L3 are fixed.
Exports exactly: nearest-image separation, wrapping a position, the affine velocity, and a
pair search built on the nearest-image separation.

Units: lengths in the reference grain diameter a.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from wetshear.pairs import ensure_pair_capacity


@njit(cache=True, inline="always")
def nearest_image(dx, dy, dz, L1, L2, L3, shift):
    """Nearest-image separation (dx, dy, dz) = r_j - r_i in the sheared cell.

    Crossing the 2-boundary k times moves the image by k*shift along 1 (Lees–Edwards)."""
    k = np.floor(dy / L2 + 0.5)
    dy -= k * L2
    dx -= k * shift
    dx -= np.floor(dx / L1 + 0.5) * L1
    dz -= np.floor(dz / L3 + 0.5) * L3
    return dx, dy, dz


@njit(cache=True)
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


def affine_velocity(x2: np.ndarray, gamma_dot: float, epsdot: float) -> np.ndarray:
    """Affine velocity (N, 3) at heights x2 (N,): gamma_dot x2 e1 - epsdot x2 e2 (SPEC §2.2)."""
    v = np.zeros((x2.shape[0], 3))
    v[:, 0] = gamma_dot * x2
    v[:, 1] = -epsdot * x2
    return v


@njit(cache=True)
def _pairs_all(pos, diam, L1, L2, L3, shift, reach):
    n = pos.shape[0]
    cap = 16 * n + 16
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    m = 0
    for i in range(n):
        for j in range(i + 1, n):
            dx, dy, dz = nearest_image(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1],
                                       pos[j, 2] - pos[i, 2], L1, L2, L3, shift)
            lim = 0.5 * (diam[i] + diam[j]) * (1.0 + reach)
            if dx * dx + dy * dy + dz * dz < lim * lim:
                pi, pj = ensure_pair_capacity(pi, pj, m, m + 1)
                pi[m] = i
                pj[m] = j
                m += 1
    return pi[:m].copy(), pj[:m].copy()


@njit(cache=True)
def _pairs_cells(pos, diam, L1, L2, L3, shift, reach, rc):
    """Cell-list search; cells of edge >= rc along each axis (>= 3 cells per axis)."""
    n = pos.shape[0]
    n1 = int(L1 // rc)
    n2 = int(L2 // rc)
    n3 = int(L3 // rc)
    c1 = L1 / n1
    c2 = L2 / n2
    c3 = L3 / n3
    ncell = n1 * n2 * n3
    head = -np.ones(ncell, np.int64)
    nxt = -np.ones(n, np.int64)
    for i in range(n - 1, -1, -1):
        a = min(int(pos[i, 0] / c1), n1 - 1)
        b = min(int(pos[i, 1] / c2), n2 - 1)
        c = min(int(pos[i, 2] / c3), n3 - 1)
        cell = (a * n2 + b) * n3 + c
        nxt[i] = head[cell]
        head[cell] = i
    seen = -np.ones(ncell, np.int64)
    cap = 16 * n + 16
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    m = 0
    for i in range(n):
        b0 = min(int(pos[i, 1] / c2), n2 - 1)
        cc0 = min(int(pos[i, 2] / c3), n3 - 1)
        for db in range(-1, 2):
            b = b0 + db
            # images across the 2-boundary are displaced by -/+ shift along 1
            s = 0.0
            if b < 0:
                b += n2
                s = shift
            elif b >= n2:
                b -= n2
                s = -shift
            xlo = int(np.floor((pos[i, 0] + s - rc) / c1))
            xhi = int(np.floor((pos[i, 0] + s + rc) / c1))
            for aa in range(xlo, xhi + 1):
                a = aa % n1
                for dc in range(-1, 2):
                    c = (cc0 + dc) % n3
                    cell = (a * n2 + b) * n3 + c
                    if seen[cell] == i:
                        continue
                    seen[cell] = i
                    j = head[cell]
                    while j >= 0:
                        if j > i:
                            dx, dy, dz = nearest_image(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1],
                                                       pos[j, 2] - pos[i, 2], L1, L2, L3, shift)
                            lim = 0.5 * (diam[i] + diam[j]) * (1.0 + reach)
                            if dx * dx + dy * dy + dz * dz < lim * lim:
                                pi, pj = ensure_pair_capacity(pi, pj, m, m + 1)
                                pi[m] = i
                                pj[m] = j
                                m += 1
                        j = nxt[j]
    return pi[:m].copy(), pj[:m].copy()


def find_pairs(pos: np.ndarray, diam: np.ndarray, box: np.ndarray, shift: float,
               reach: float) -> tuple[np.ndarray, np.ndarray]:
    """All pairs i < j with centre distance < (d_i + d_j)/2 * (1 + reach), sorted by (i, j).

    Parameters
    ----------
    pos : (N, 3) float64, wrapped into the cell.
    diam : (N,) float64 diameters.
    box : (3,) float64 (L1, L2, L3).
    shift : float, Lees–Edwards shift Delta.
    reach : float, gap cutoff in units of the pair mean diameter (cutoff + skin).

    Returns
    -------
    pi, pj : (M,) int64
    """
    L1, L2, L3 = (float(v) for v in box)
    rc = float(np.max(diam)) * (1.0 + reach)
    if min(L1, L2, L3) < 2.0 * rc:
        raise ValueError("cell smaller than twice the pair-search radius")
    if min(L1 // rc, L2 // rc, L3 // rc) >= 4:
        pi, pj = _pairs_cells(pos, diam, L1, L2, L3, float(shift), float(reach), rc)
    else:
        pi, pj = _pairs_all(pos, diam, L1, L2, L3, float(shift), float(reach))
    order = np.lexsort((pj, pi))
    return pi[order], pj[order]
