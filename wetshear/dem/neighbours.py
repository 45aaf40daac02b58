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

The list is built by :func:`wetshear.space.neighbours.pairs_within_unit` (the cell list
across the sheared boundary shared with the other searches; every candidate is tested with
:func:`wetshear.space.lees_edwards.nearest_image`).

Per-pair history (tangential spring, bridge flag, contact/bridge birth times, previous
overlap) is carried from the old list to the new one by :func:`transfer_history`.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _take_history(q, p, flip, spring, bridge, cbirth, bbirth, hprev, sp, br, cb, bb, hp):
    """Pair p's history into slot q of the new arrays (sp, br, cb, bb, hp); ``flip``: the
    members swapped roles, so the tangential spring (the force exerted by i on j) changes
    sign."""
    if flip:
        sp[q, 0] = -spring[p, 0]
        sp[q, 1] = -spring[p, 1]
        sp[q, 2] = -spring[p, 2]
    else:
        sp[q, 0] = spring[p, 0]
        sp[q, 1] = spring[p, 1]
        sp[q, 2] = spring[p, 2]
    br[q] = bridge[p]
    cb[q] = cbirth[p]
    bb[q] = bbirth[p]
    hp[q] = hprev[p]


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
                _take_history(q, p, False, spring, bridge, cbirth, bbirth, hprev, sp, br, cb, bb,
                              hp)
                break
    return sp, br, cb, bb, hp


@nb.njit(cache=True)
def renumber_pairs(pi, pj, new_index, spring, bridge, cbirth, bbirth, hprev):
    """The (i, j)-sorted pair list and its history after the grains are renumbered
    (grain g becomes ``new_index[g]``): each pair's members renumbered and swapped so that
    i < j (its tangential spring, the force exerted by i on j, then changes sign), the list
    sorted again by (i, j) (a counting sort by i, then each grain's few partners by j).
    Returns (pi, pj, spring, bridge, cbirth, bbirth, hprev) of the renumbered list.

    One O(M) pass in place of numpy's lexsort and fancy indexing: the spatial sort of every
    list build from 2.4 to 1.1 ms at N = 4000 (the whole rebuild 5.8 -> 4.5 ms)."""
    N = new_index.shape[0]
    M = pi.shape[0]
    start = np.zeros(N + 1, np.int64)
    for p in range(M):
        start[min(new_index[pi[p]], new_index[pj[p]]) + 1] += 1
    for g in range(N):
        start[g + 1] += start[g]
    fill = start[:N].copy()
    order = np.empty(M, np.int64)  # old pair of each new slot
    ni = np.empty(M, np.int64)
    nj = np.empty(M, np.int64)
    for p in range(M):
        a = new_index[pi[p]]
        b = new_index[pj[p]]
        i = min(a, b)
        q = fill[i]
        fill[i] += 1
        ni[q] = i
        nj[q] = max(a, b)
        order[q] = p
    for g in range(N):  # insertion sort of each grain's partners by j
        for q in range(start[g] + 1, start[g + 1]):
            j = nj[q]
            o = order[q]
            r = q
            while r > start[g] and nj[r - 1] > j:
                nj[r] = nj[r - 1]
                order[r] = order[r - 1]
                r -= 1
            nj[r] = j
            order[r] = o
    sp = np.empty((M, 3))
    br = np.empty(M, np.bool_)
    cb = np.empty(M)
    bb = np.empty(M)
    hp = np.empty(M)
    for q in range(M):
        p = order[q]
        _take_history(q, p, new_index[pi[p]] > new_index[pj[p]], spring, bridge, cbirth, bbirth,
                      hprev, sp, br, cb, bb, hp)
    return ni, nj, sp, br, cb, bb, hp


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
