"""Half Verlet neighbour list with a skin, correct across the Lees–Edwards boundary.

The list holds every unordered pair (i < j) whose nearest-image centre distance is below
``r_list = a + reach + skin`` at build time, where ``reach = max(0, D0)`` is the largest
gap at which pairs interact (capillary rupture distance; 0 when dry). Pairs are sorted by
(i, j) so that the build, and therefore the trajectory, is deterministic.

Rebuild criterion (checked by the step kernel): the list stays complete while
``2 max_i |d_i| + (|gamma - gamma_ref| + |L2/L2_ref - 1|) r_list < skin``, with d_i the
**non-affine** displacement of grain i since the build (streaming motion removed): the
affine shear and the dilation of the cell move pairs apart by at most
(strain increment + relative L2 change) x branch length. Removing the streaming velocity
lets the list live ~4x longer than a criterion on total displacement.

Candidates are found with a cell list in unit-cube coordinates (>= 3 cells per direction,
otherwise all pairs are tested); for the rows that wrap along 2 the cell search along 1 is
centred on the grain's position shifted by the image offset Delta, so only 27 cells are
visited per grain. Every candidate is then tested with :func:`cell.nearest_image`.

Per-pair history (tangential spring, bridge flag, contact/bridge birth times, previous
overlap) is carried from the old list to the new one by :func:`transfer_history`.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from wetshear.dem.cell import nearest_image
from wetshear.pairs import ensure_pair_capacity


@nb.njit(cache=True)
def build_pairs(s, L1, L2, L3, delta, r_list):
    """All pairs i < j closer than ``r_list`` (nearest image), sorted by (i, j).

    s : (N, 3) unit-cube positions. Returns (pi, pj) : (M,) int64 arrays.
    """
    N = s.shape[0]
    r2max = r_list * r_list
    nx = int(L1 / r_list)
    ny = int(L2 / r_list)
    nz = int(L3 / r_list)
    # capacity estimate, grown on demand
    cap = max(16, N * 16)
    pi = np.empty(cap, np.int64)
    pj = np.empty(cap, np.int64)
    M = 0
    if nx < 3 or ny < 3 or nz < 3:
        for i in range(N):
            for j in range(i + 1, N):
                dx, dy, dz, _ = nearest_image(s[i, 0], s[i, 1], s[i, 2], s[j, 0], s[j, 1], s[j, 2],
                                              L1, L2, L3, delta)
                if dx * dx + dy * dy + dz * dz < r2max:
                    pi, pj = ensure_pair_capacity(pi, pj, M, M + 1)
                    pi[M] = i
                    pj[M] = j
                    M += 1
        return pi[:M].copy(), pj[:M].copy()

    ncell = nx * ny * nz
    head = -np.ones(ncell, np.int64)
    nxt = -np.ones(N, np.int64)
    cx = np.empty(N, np.int64)
    cy = np.empty(N, np.int64)
    cz = np.empty(N, np.int64)
    for i in range(N):
        a = int(math.floor(s[i, 0] * nx)) % nx
        b = int(math.floor(s[i, 1] * ny)) % ny
        c = int(math.floor(s[i, 2] * nz)) % nz
        cx[i] = a
        cy[i] = b
        cz[i] = c
        k = (a * ny + b) * nz + c
        nxt[i] = head[k]
        head[k] = i
    shift = delta / L1
    seg = np.empty(1024, np.int64)
    for i in range(N):
        nseg = 0
        for oy in range(-1, 2):
            b = cy[i] + oy
            wrapy = 0
            if b < 0:
                b += ny
                wrapy = -1
            elif b >= ny:
                b -= ny
                wrapy = 1
            # a neighbour in the row above (wrapy=+1) is, as an image, displaced by +Delta:
            # look for j near x_i - Delta in the folded cell
            xs = s[i, 0] - wrapy * shift
            xs -= math.floor(xs)
            a0 = int(math.floor(xs * nx)) % nx
            for ox in range(-1, 2):
                a = (a0 + ox) % nx
                for oz in range(-1, 2):
                    c = (cz[i] + oz) % nz
                    j = head[(a * ny + b) * nz + c]
                    while j >= 0:
                        if j > i:
                            dx, dy, dz, _ = nearest_image(s[i, 0], s[i, 1], s[i, 2],
                                                          s[j, 0], s[j, 1], s[j, 2],
                                                          L1, L2, L3, delta)
                            if dx * dx + dy * dy + dz * dz < r2max:
                                if nseg == seg.shape[0]:
                                    seg2 = np.empty(2 * nseg, np.int64)
                                    seg2[:nseg] = seg[:nseg]
                                    seg = seg2
                                seg[nseg] = j
                                nseg += 1
                        j = nxt[j]
        # sort this grain's partners (insertion sort, segments are short)
        for u in range(1, nseg):
            v = seg[u]
            w = u - 1
            while w >= 0 and seg[w] > v:
                seg[w + 1] = seg[w]
                w -= 1
            seg[w + 1] = v
        pi, pj = ensure_pair_capacity(pi, pj, M, M + nseg)
        for u in range(nseg):
            pi[M] = i
            pj[M] = seg[u]
            M += 1
    return pi[:M].copy(), pj[:M].copy()


@nb.njit(cache=True)
def transfer_history(old_i, old_j, new_i, new_j, N, spring, bridge, cbirth, bbirth, hprev):
    """Carry per-pair history from the old (i, j)-sorted list to the new one.

    spring (M_old, 3), bridge (M_old,) bool, cbirth/bbirth (M_old,) birth times (-1 = none),
    hprev (M_old,) sqrt of the previous overlap (Elata–Berryman). Pairs absent from the old list start fresh.
    Returns the arrays for the new list.
    """
    M = new_i.shape[0]
    sp = np.zeros((M, 3))
    br = np.zeros(M, np.bool_)
    cb = -np.ones(M)
    bb = -np.ones(M)
    hp = np.zeros(M)
    # start offset of each grain's segment in the old list
    start = np.zeros(N + 1, np.int64)
    for p in range(old_i.shape[0]):
        start[old_i[p] + 1] += 1
    for k in range(N):
        start[k + 1] += start[k]
    for q in range(M):
        i = new_i[q]
        j = new_j[q]
        for p in range(start[i], start[i + 1]):
            if old_j[p] == j:
                sp[q, 0] = spring[p, 0]
                sp[q, 1] = spring[p, 1]
                sp[q, 2] = spring[p, 2]
                br[q] = bridge[p]
                cb[q] = cbirth[p]
                bb[q] = bbirth[p]
                hp[q] = hprev[p]
                break
    return sp, br, cb, bb, hp


@nb.njit(cache=True)
def grain_pair_csr(pi, pj, N, include):
    """Index structures of the (i, j)-sorted list for the deterministic force sums.

    Returns (istart (N+1,), joffsets (N+1,), jentries): pairs of grain i as first member are
    ``istart[i]:istart[i+1]``; the pairs p with ``include[p]`` where grain g is the second
    member are ``jentries[joffsets[g]:joffsets[g+1]]`` in increasing pair order."""
    M = pi.shape[0]
    istart = np.zeros(N + 1, np.int64)
    count = np.zeros(N + 1, np.int64)
    for p in range(M):
        istart[pi[p] + 1] += 1
        if include[p]:
            count[pj[p] + 1] += 1
    for k in range(N):
        istart[k + 1] += istart[k]
        count[k + 1] += count[k]
    fill = count[:N].copy()
    jentries = np.empty(count[N], np.int64)
    for p in range(M):
        if include[p]:
            j = pj[p]
            jentries[fill[j]] = p
            fill[j] += 1
    return istart, count, jentries
