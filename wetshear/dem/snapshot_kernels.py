"""Compiled, parallel parts of the engine's per-sample snapshot (issue 29 item 6).

``DEMSimulation.configuration(full=False)`` keeps the interacting pairs (contacts and
bridges) of the engine's list and derives their normals, total forces and ages, and puts the
grains' positions and velocities in grain-id order. These were numpy passes over all list
pairs and grains (one per array: 13 compactions, norms, broadcasts), serial; here each is
one numba pass over fixed blocks, in parallel. Every output element is computed by the same
floating-point operations, in the same order, as the numpy form it replaces (the norm as
``sqrt((x*x + y*y) + z*z)``, numpy's order along a row of 3): the same bits, whatever the
thread count; the compaction keeps the list order (per-block counts, then a serial prefix).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from wetshear.numba_cache import refresh_if_changed

#: list pairs per block of the compaction (fixed: the output does not depend on it at all)
BLOCK = 2048


@nb.njit(cache=True, parallel=True)
def interacting_pairs(pi, pj, branch, gap, Ne, Nv, Fcap, T, contact, bridge, cbirth, bbirth,
                      vol, gid, t, block):
    """The pairs with a contact or a bridge, in list order, with their derived arrays.

    pi, pj : (M,) list indices (storage order); branch, T : (M, 3); gap, Ne, Nv, Fcap,
    cbirth, bbirth : (M,) float64; contact, bridge : (M,) bool; vol : (M,) int64; gid : (N,)
    grain ids of the storage slots; t : the time.

    Returns (K = pairs kept) i, j (grain ids), branch, gap, normal (unit branch), force
    (``(Ne + Nv + Fcap) n + T``), Ne, Nv, Fcap, T, contact, bridge, contact_age,
    bridge_age (``t - birth``, 0 for a birth < 0, NaN without contact / bridge), vol."""
    M = pi.shape[0]
    nbk = max(1, (M + block - 1) // block)
    count = np.zeros(nbk + 1, np.int64)
    for b in nb.prange(nbk):
        c = 0
        for p in range(b * block, min(M, (b + 1) * block)):
            if contact[p] or bridge[p]:
                c += 1
        count[b + 1] = c
    for b in range(nbk):
        count[b + 1] += count[b]
    K = count[nbk]
    oi = np.empty(K, np.int64)
    oj = np.empty(K, np.int64)
    obranch = np.empty((K, 3))
    ogap = np.empty(K)
    onormal = np.empty((K, 3))
    oforce = np.empty((K, 3))
    oNe = np.empty(K)
    oNv = np.empty(K)
    oFcap = np.empty(K)
    oT = np.empty((K, 3))
    ocontact = np.empty(K, np.bool_)
    obridge = np.empty(K, np.bool_)
    ocage = np.empty(K)
    obage = np.empty(K)
    ovol = np.empty(K, np.int64)
    for b in nb.prange(nbk):
        q = count[b]
        for p in range(b * block, min(M, (b + 1) * block)):
            if not (contact[p] or bridge[p]):
                continue
            oi[q] = gid[pi[p]]
            oj[q] = gid[pj[p]]
            bx = branch[p, 0]
            by = branch[p, 1]
            bz = branch[p, 2]
            r = math.sqrt((bx * bx + by * by) + bz * bz)
            fn = (Ne[p] + Nv[p]) + Fcap[p]
            for x in range(3):
                obranch[q, x] = branch[p, x]
                onormal[q, x] = branch[p, x] / r
                oforce[q, x] = fn * onormal[q, x] + T[p, x]
                oT[q, x] = T[p, x]
            ogap[q] = gap[p]
            oNe[q] = Ne[p]
            oNv[q] = Nv[p]
            oFcap[q] = Fcap[p]
            ocontact[q] = contact[p]
            obridge[q] = bridge[p]
            ocage[q] = ((t - cbirth[p]) if cbirth[p] >= 0.0 else 0.0) if contact[p] else np.nan
            obage[q] = ((t - bbirth[p]) if bbirth[p] >= 0.0 else 0.0) if bridge[p] else np.nan
            ovol[q] = vol[p]
            q += 1
    return (oi, oj, obranch, ogap, onormal, oforce, oNe, oNv, oFcap, oT, ocontact, obridge,
            ocage, obage, ovol)


@nb.njit(cache=True, parallel=True)
def grains_in_id_order(s, s_dot, omega, gid, L1, L2, L3, L2d):
    """Positions ``L s``, velocities ``L ds/dt + dL2/dt s_2 e_2`` and angular velocities,
    each (N, 3), moved from the storage slots to grain-id order (``out[gid] = x``)."""
    N = s.shape[0]
    pos = np.empty((N, 3))
    vel = np.empty((N, 3))
    om = np.empty((N, 3))
    for k in nb.prange(N):
        g = gid[k]
        pos[g, 0] = s[k, 0] * L1
        pos[g, 1] = s[k, 1] * L2
        pos[g, 2] = s[k, 2] * L3
        vel[g, 0] = s_dot[k, 0] * L1
        vel[g, 1] = s_dot[k, 1] * L2 + L2d * s[k, 1]
        vel[g, 2] = s_dot[k, 2] * L3
        om[g, 0] = omega[k, 0]
        om[g, 1] = omega[k, 1]
        om[g, 2] = omega[k, 2]
    return pos, vel, om


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
