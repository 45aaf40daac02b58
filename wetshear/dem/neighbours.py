"""Half Verlet neighbour list with a skin, correct across the Lees–Edwards boundary.

The list holds every unordered pair once whose nearest-image centre distance is below
``r_list = a + reach + skin`` at build time, where ``reach = max(0, D0)`` is the largest
gap at which pairs interact (capillary rupture distance; 0 when dry): as (i, j > i), or
from the upper grain across the periodic boundary along 2 (:func:`orient_pairs`), sorted
by (first, second) member so that the build, and therefore the trajectory, is
deterministic.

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
overlap) is carried from the old list to the new one by :func:`carry_history`.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def fresh_history(p, spring, bridge, cbirth, bbirth, hprev):
    """Pair p's history as for a pair that has never interacted."""
    spring[p, 0] = 0.0
    spring[p, 1] = 0.0
    spring[p, 2] = 0.0
    bridge[p] = False
    cbirth[p] = -1.0
    bbirth[p] = -1.0
    hprev[p] = 0.0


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
def cell_order(s, n1, n2, n3):
    """Spatial cell order of the grains at ``s`` (N, 3) unit positions: (order, new_index),
    ``order[m]`` the grain stored m-th, ``new_index[g]`` grain g's new place. Cells
    ``min(int(s n), n - 1)`` per direction (n1, n2, n3), key (c2 n3 + c3) n1 + c1 (slabs
    along 2 major, then 3, then 1), grains of one cell in their current order: a stable
    counting sort, the permutation ``numpy.argsort(key, kind="stable")`` gives
    (tests/dem/test_neighbours.py) in O(N). Measured at N = 4000: 0.05 ms against 0.22 ms
    for numpy's cells and stable argsort."""
    N = s.shape[0]
    key = np.empty(N, np.int64)
    count = np.zeros(n1 * n2 * n3 + 1, np.int64)
    for g in range(N):
        c1 = min(np.int64(s[g, 0] * n1), n1 - 1)
        c2 = min(np.int64(s[g, 1] * n2), n2 - 1)
        c3 = min(np.int64(s[g, 2] * n3), n3 - 1)
        key[g] = (c2 * n3 + c3) * n1 + c1
        count[key[g] + 1] += 1
    for c in range(n1 * n2 * n3):
        count[c + 1] += count[c]
    order = np.empty(N, np.int64)
    new_index = np.empty(N, np.int64)
    for g in range(N):
        m = count[key[g]]
        count[key[g]] += 1
        order[m] = g
        new_index[g] = m
    return order, new_index


@nb.njit(cache=True, parallel=True)
def take_rows(x, order):
    """``x[order]`` (rows of a 2-D array in a new order), parallel over rows."""
    out = np.empty_like(x)
    for m in nb.prange(order.shape[0]):
        for c in range(x.shape[1]):
            out[m, c] = x[order[m], c]
    return out


@nb.njit(cache=True)
def orient_pairs(pi, pj, s):
    """The list in the order of the step loop: a pair across the periodic boundary along 2
    (|s_j,2 - s_i,2| > 1/2 in unit coordinates) is stored from its upper grain (the one at
    the larger s_2), every other pair as (i, j > i); then sorted by (first, second) (a
    counting sort by the first member, then each grain's few partners by the second).
    Returns (pi, pj).

    Why: the grains are stored by slabs along 2 and the pair loop adds the action on the
    second member during the first member's tile (:func:`kernel.tiles_near`, whose rows are
    periodic): stored from the lower grain, a pair across the boundary joins the first and
    the last slabs, which no tile's targets span, and was gathered per pair by the
    corrector (717 of 18 000 list pairs at N = 4000, all in one thread's share on 2
    threads: that thread's corrector ran 3-5 us per step longer than the other's); from the
    upper grain it is an ordinary near pair of the last tiles (117 far pairs left)."""
    N = s.shape[0]
    M = pi.shape[0]
    fi = np.empty(M, np.int64)
    fj = np.empty(M, np.int64)
    start = np.zeros(N + 1, np.int64)
    for p in range(M):
        i = pi[p]
        j = pj[p]
        lo = min(i, j)
        hi = max(i, j)
        if s[hi, 1] - s[lo, 1] > 0.5:  # across the boundary with hi the upper grain
            lo, hi = hi, lo
        # (across it with lo the upper grain: (lo, hi) as it is)
        fi[p] = lo
        fj[p] = hi
        start[lo + 1] += 1
    for g in range(N):
        start[g + 1] += start[g]
    fill = start[:N].copy()
    oi = np.empty(M, np.int64)
    oj = np.empty(M, np.int64)
    for p in range(M):
        q = fill[fi[p]]
        fill[fi[p]] += 1
        oi[q] = fi[p]
        oj[q] = fj[p]
    for g in range(N):  # insertion sort of each grain's partners
        for q in range(start[g] + 1, start[g + 1]):
            j = oj[q]
            r = q
            while r > start[g] and oj[r - 1] > j:
                oj[r] = oj[r - 1]
                r -= 1
            oj[r] = j
    return oi, oj


@nb.njit(cache=True, parallel=True)
def carry_history(old_i, old_j, new_index, new_i, new_j, spring, bridge, cbirth, bbirth, hprev):
    """Per-pair history of the old list carried to the new one, with the grains renumbered
    (grain g of the old list is ``new_index[g]`` of the new one; the identity where they
    were not). Both lists sorted by (first, second) member, in any orientation (pairs i < j,
    or oriented by :func:`orient_pairs`). A pair stored the other way round in the new list
    has its tangential spring (the force exerted by the first member on the second)
    reversed. Pairs of the new list absent from the old one start fresh.

    spring (M_old, 3), bridge (M_old,) bool, cbirth/bbirth (M_old,) birth times (-1 = none),
    hprev (M_old,) sqrt of the previous overlap (Elata–Berryman). Returns the arrays for the
    new list (spring, bridge, cbirth, bbirth, hprev).

    One pass over the old pairs, each looking up its few partners in the new list (parallel:
    every new slot receives at most one old pair, so any thread count gives the same
    arrays). It replaces a renumbering of the old list (counting sort by i, insertion sort
    by j) followed by a search of it for each new pair: measured at N = 4000, 0.66 -> 0.24
    ms of every list build on 2 threads (0.43 ms on 1)."""
    N = new_index.shape[0]
    M = new_i.shape[0]
    sp = np.empty((M, 3))
    br = np.empty(M, np.bool_)
    cb = np.empty(M)
    bb = np.empty(M)
    hp = np.empty(M)
    # start offset of each grain's segment in the new list
    start = np.zeros(N + 1, np.int64)
    for q in range(M):
        start[new_i[q] + 1] += 1
    for g in range(N):
        start[g + 1] += start[g]
    nchunks = min(M, 256)
    for c in nb.prange(nchunks):
        for q in range(c * M // nchunks, (c + 1) * M // nchunks):
            fresh_history(q, sp, br, cb, bb, hp)
    Mold = old_i.shape[0]
    nchunks = min(Mold, 256)
    for c in nb.prange(nchunks):
        for p in range(c * Mold // nchunks, (c + 1) * Mold // nchunks):
            a = new_index[old_i[p]]
            b = new_index[old_j[p]]
            found = False
            for q in range(start[a], start[a + 1]):
                if new_j[q] == b:
                    _take_history(q, p, False, spring, bridge, cbirth, bbirth, hprev, sp, br,
                                  cb, bb, hp)
                    found = True
                    break
            if not found:
                for q in range(start[b], start[b + 1]):
                    if new_j[q] == a:
                        _take_history(q, p, True, spring, bridge, cbirth, bbirth, hprev, sp, br,
                                      cb, bb, hp)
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
