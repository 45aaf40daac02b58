"""The neighbour search of the sheared periodic cell: one cell list for the engines, the
packings and the measurements.

A cell list bins the grains into ``n1 x n2 x n3`` cells of edge at least the search radius
``rc`` (:func:`grid_shape`; one cell, i.e. all pairs, when an edge holds fewer than 3) by a
counting sort (:func:`bin_grains`: the members of a cell are contiguous and in increasing
grain index). The candidates of grain i are the grains of the 27 cells around it
(:func:`neighbour_cells`), in a fixed order (along 1 outer, then 2, then 3); for the rows
that wrap along 2 the cells along 1 are centred on the grain's position shifted by the
image offset -/+Delta (Lees–Edwards), so 27 cells are still enough. Coordinates are either
unit-cube (period 1 along every axis) or real (period L_k); the caller tests every
candidate with its own nearest-image form of :mod:`wetshear.space.lees_edwards`.

Searches built on it:

* :func:`pairs_within_unit` — the ``dem`` neighbour list (unit cube, one cutoff);
* :func:`find_pairs` — real coordinates, a cutoff per pair scaled with the mean diameter
  (``suspension`` pair list, the packing of the suspension, the measurements' neighbour
  gaps);
* ``wetshear.dem.packing`` walks the cells itself (its minimiser sums forces in the order
  the search emits pairs, which is part of its results).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from wetshear.numba_cache import refresh_if_changed
from wetshear.pairs import ensure_pair_capacity
from wetshear.space.lees_edwards import nearest_image, nearest_image_real


@nb.njit(cache=True)
def grid_shape(L1, L2, L3, rc):
    """Cells per axis ``int(L_k / rc)`` (edges >= rc); (1, 1, 1) when any axis would get
    fewer than 3 (then every pair is a candidate)."""
    n1 = int(L1 / rc)
    n2 = int(L2 / rc)
    n3 = int(L3 / rc)
    if n1 < 3 or n2 < 3 or n3 < 3:
        return 1, 1, 1
    return n1, n2, n3


@nb.njit(cache=True, inline="always")
def _cell_index(x, width, n):
    """Cell of coordinate x (wrapped into the period) along an axis of n cells."""
    return min(max(int(math.floor(x / width)), 0), n - 1)


@nb.njit(cache=True)
def bin_grains(x, P1, P2, P3, n1, n2, n3):
    """Counting sort of the grains into cells.

    x : (N, 3) coordinates wrapped into [0, P1) x [0, P2) x [0, P3) (P = 1 for unit-cube
    coordinates, P = L for real ones). Cell (a, b, c) has index ``(a n2 + b) n3 + c`` and
    edges P_k / n_k. Returns ``cell`` (N, 3) int64 (a, b, c) of each grain, ``start``
    (ncell + 1,) and ``members`` (N,): the grains of cell q are
    ``members[start[q]:start[q + 1]]`` in increasing index."""
    N = x.shape[0]
    c1 = P1 / n1
    c2 = P2 / n2
    c3 = P3 / n3
    ncell = n1 * n2 * n3
    cell = np.empty((N, 3), np.int64)
    start = np.zeros(ncell + 1, np.int64)
    for i in range(N):
        a = _cell_index(x[i, 0], c1, n1)
        b = _cell_index(x[i, 1], c2, n2)
        c = _cell_index(x[i, 2], c3, n3)
        cell[i, 0] = a
        cell[i, 1] = b
        cell[i, 2] = c
        start[(a * n2 + b) * n3 + c + 1] += 1
    for q in range(ncell):
        start[q + 1] += start[q]
    fill = start[:ncell].copy()
    members = np.empty(N, np.int64)
    for i in range(N):
        q = (cell[i, 0] * n2 + cell[i, 1]) * n3 + cell[i, 2]
        members[fill[q]] = i
        fill[q] += 1
    return cell, start, members


@nb.njit(cache=True, inline="always")
def neighbour_cells(x1, a, b, c, P1, n1, n2, n3, shift, out):
    """The cells whose grains are candidates of a grain at 1-coordinate ``x1`` in cell
    (a, b, c); writes their indices into ``out`` (27,) and returns how many (27, or 1 for
    a single-cell grid), in the order: along 1 outer, then 2, then 3.

    ``shift`` is the image offset Delta in the units of x (Delta / L1 for unit-cube
    coordinates). A neighbour in the row above (across the upper 2-boundary) is, as an
    image, displaced by +Delta along 1: it is looked for near x1 - Delta (and near
    x1 + Delta in the row below)."""
    if n1 == 1:
        out[0] = 0
        return 1
    c1 = P1 / n1
    # the cell along 1 to centre on, in the rows below (b - 1), at (b) and above (b + 1)
    a_lo = a
    a_hi = a
    if shift != 0.0:
        if b == 0:
            xs = x1 + shift
            xs -= math.floor(xs / P1) * P1
            a_lo = _cell_index(xs, c1, n1)
        if b == n2 - 1:
            xs = x1 - shift
            xs -= math.floor(xs / P1) * P1
            a_hi = _cell_index(xs, c1, n1)
    k = 0
    for ox in range(-1, 2):
        for oy in range(-1, 2):
            a0 = a_lo if oy < 0 else (a_hi if oy > 0 else a)
            aa = (a0 + ox) % n1
            bb = (b + oy) % n2
            for oz in range(-1, 2):
                cc = (c + oz) % n3
                out[k] = (aa * n2 + bb) * n3 + cc
                k += 1
    return k


@nb.njit(cache=True, inline="always")
def _unit_partners(i, s, cell, start, members, L1, L2, L3, delta, shift, r2max, n1, n2, n3,
                   cells, buf):
    """Partners j > i of grain i closer than sqrt(r2max), in increasing order, into ``buf``
    (up to its length); returns their number (may exceed the length: then call again
    with a longer buffer)."""
    ncand = neighbour_cells(s[i, 0], cell[i, 0], cell[i, 1], cell[i, 2], 1.0, n1, n2, n3,
                            shift, cells)
    cap = buf.shape[0]
    n = 0
    for q in range(ncand):
        for e in range(start[cells[q]], start[cells[q] + 1]):
            j = members[e]
            if j > i:
                dx, dy, dz, _ = nearest_image(s[i, 0], s[i, 1], s[i, 2],
                                              s[j, 0], s[j, 1], s[j, 2], L1, L2, L3, delta)
                if dx * dx + dy * dy + dz * dz < r2max:
                    if n < cap:
                        buf[n] = j
                    n += 1
    # in increasing order (insertion sort, segments are short)
    m = min(n, cap)
    for u in range(1, m):
        v = buf[u]
        w = u - 1
        while w >= 0 and buf[w] > v:
            buf[w + 1] = buf[w]
            w -= 1
        buf[w + 1] = v
    return n


# partners j > i per grain held by the parallel list build (a dense packing has ~5 within
# 1.3 a; more sends the build to the serial path)
PARTNER_CAP = 48


@nb.njit(cache=True, parallel=True)
def pairs_within_unit(s, L1, L2, L3, delta, r_cut):
    """All pairs i < j closer than ``r_cut`` (nearest Lees–Edwards image), sorted by (i, j).

    s : (N, 3) unit-cube positions in [0, 1)^3; L1, L2, L3 cell edges; delta the image
    shift Delta (length units). Returns (pi, pj) : (M,) int64 arrays.

    Parallel over grains (each grain's partners into a scratch row, then one prefix sum and
    a parallel copy): the same list, in the same order, on any number of threads; a grain
    with more than PARTNER_CAP partners sends the whole build to the serial path
    (:func:`pairs_within_unit_serial`)."""
    N = s.shape[0]
    r2max = r_cut * r_cut
    n1, n2, n3 = grid_shape(L1, L2, L3, r_cut)
    cell, start, members = bin_grains(s, 1.0, 1.0, 1.0, n1, n2, n3)
    shift = delta / L1
    cand = np.empty((N, PARTNER_CAP), np.int64)
    cnt = np.empty(N, np.int64)
    nchunks = min(N, 256)
    for c in nb.prange(nchunks):
        cells = np.empty(27, np.int64)
        for i in range(c * N // nchunks, (c + 1) * N // nchunks):
            cnt[i] = _unit_partners(i, s, cell, start, members, L1, L2, L3, delta, shift, r2max,
                                    n1, n2, n3, cells, cand[i])
    offset = np.empty(N + 1, np.int64)
    offset[0] = 0
    for i in range(N):
        if cnt[i] > PARTNER_CAP:
            return pairs_within_unit_serial(s, L1, L2, L3, delta, r_cut)
        offset[i + 1] = offset[i] + cnt[i]
    M = offset[N]
    pi = np.empty(M, np.int64)
    pj = np.empty(M, np.int64)
    for c in nb.prange(nchunks):
        for i in range(c * N // nchunks, (c + 1) * N // nchunks):
            for u in range(cnt[i]):
                pi[offset[i] + u] = i
                pj[offset[i] + u] = cand[i, u]
    return pi, pj


@nb.njit(cache=True)
def pairs_within_unit_serial(s, L1, L2, L3, delta, r_cut):
    """:func:`pairs_within_unit` on one thread, without a cap on the partners per grain."""
    N = s.shape[0]
    r2max = r_cut * r_cut
    n1, n2, n3 = grid_shape(L1, L2, L3, r_cut)
    cell, start, members = bin_grains(s, 1.0, 1.0, 1.0, n1, n2, n3)
    shift = delta / L1
    cap = max(16, N * 16)
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    M = 0
    cells = np.empty(27, np.int64)
    seg = np.empty(64, np.int64)
    for i in range(N):
        nseg = _unit_partners(i, s, cell, start, members, L1, L2, L3, delta, shift, r2max,
                              n1, n2, n3, cells, seg)
        if nseg > seg.shape[0]:
            seg = np.empty(2 * nseg, np.int64)
            nseg = _unit_partners(i, s, cell, start, members, L1, L2, L3, delta, shift, r2max,
                                  n1, n2, n3, cells, seg)
        pi, pj = ensure_pair_capacity(pi, pj, M, M + nseg)
        for u in range(nseg):
            pi[M] = i
            pj[M] = seg[u]
            M += 1
    return pi[:M].copy(), pj[:M].copy()


@nb.njit(cache=True)
def _pairs_real(pos, diam, L1, L2, L3, shift, reach, rc):
    n = pos.shape[0]
    n1, n2, n3 = grid_shape(L1, L2, L3, rc)
    cell, start, members = bin_grains(pos, L1, L2, L3, n1, n2, n3)
    cap = 16 * n + 16
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    m = 0
    cells = np.empty(27, np.int64)
    for i in range(n):
        ncand = neighbour_cells(pos[i, 0], cell[i, 0], cell[i, 1], cell[i, 2], L1, n1, n2, n3,
                                shift, cells)
        for q in range(ncand):
            for e in range(start[cells[q]], start[cells[q] + 1]):
                j = members[e]
                if j > i:
                    dx, dy, dz = nearest_image_real(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1],
                                                    pos[j, 2] - pos[i, 2], L1, L2, L3, shift)
                    lim = 0.5 * (diam[i] + diam[j]) * (1.0 + reach)
                    if dx * dx + dy * dy + dz * dz < lim * lim:
                        pi, pj = ensure_pair_capacity(pi, pj, m, m + 1)
                        pi[m] = i
                        pj[m] = j
                        m += 1
    return pi[:m].copy(), pj[:m].copy()


def find_pairs(pos: np.ndarray, diam: np.ndarray, box: np.ndarray, shift: float,
               reach: float) -> tuple[np.ndarray, np.ndarray]:
    """All pairs i < j with centre distance < (d_i + d_j)/2 * (1 + reach), sorted by (i, j)
    (real coordinates).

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

    Raises ValueError when a cell edge is below twice the search radius (a pair could then
    be in range through two images; the nearest image alone would miss one).
    """
    L1, L2, L3 = (float(v) for v in box)
    rc = float(np.max(diam)) * (1.0 + reach)
    if min(L1, L2, L3) < 2.0 * rc:
        raise ValueError("cell smaller than twice the pair-search radius")
    pi, pj = _pairs_real(np.ascontiguousarray(pos, np.float64),
                         np.ascontiguousarray(diam, np.float64), L1, L2, L3, float(shift),
                         float(reach), rc)
    order = np.lexsort((pj, pi))
    return pi[order], pj[order]


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
