"""Sums of the per-sample measurements over fixed blocks, run in parallel (issue 29 item 6).

A sum over pairs or grains is cut into consecutive blocks of :data:`BLOCK` items; numba's
``prange`` runs the blocks on any number of threads, each block adds its items in their
order into its own partial sum, and the partials are then added serially in block order.
The blocks are fixed by the item count only (:func:`n_blocks`), never by the threads, so
every sum has the same bits on 1, 2 or 64 threads (the pattern of the dem kernel,
docs/dem.md). The order differs from the serial numpy forms these replace (BLAS
``A.T @ B``, one running sum per slice): the values moved by rounding (~1e-16 relative)
once, when this module came in, and are thread-count independent since.

All functions are plain numba kernels over arrays (``cache=True``).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from wetshear.numba_cache import refresh_if_changed

#: items (pairs or grains) per block: 98 pair blocks and 63 grain blocks at N = 32000 (50 000
#: interacting pairs), enough to share among 16-64 threads; the partials are a few doubles.
BLOCK = 512


@nb.njit(cache=True)
def n_blocks(M, block):
    """Blocks of ``block`` consecutive items covering M items (at least 1)."""
    return max(1, (M + block - 1) // block)


@nb.njit(cache=True)
def _row_total(part):
    """sum over the first axis of (n_blocks, n) partials, in block order (n,)."""
    out = np.zeros(part.shape[1])
    for k in range(part.shape[0]):
        for x in range(part.shape[1]):
            out[x] += part[k, x]
    return out


@nb.njit(cache=True)
def _block_total(part):
    """sum over the first axis of the (n_blocks, 3, 3) partials, in block order."""
    return _row_total(part.reshape(part.shape[0], 9)).reshape(3, 3)


@nb.njit(cache=True, parallel=True)
def outer_sum(a, b, block):
    """sum_k a_k ⊗ b_k of (M, 3) arrays a, b: (3, 3), ``[x, y] = sum a_x b_y``."""
    M = a.shape[0]
    nbk = n_blocks(M, block)
    part = np.zeros((nbk, 3, 3))
    for k in nb.prange(nbk):
        for p in range(k * block, min(M, (k + 1) * block)):
            for x in range(3):
                for y in range(3):
                    part[k, x, y] += a[p, x] * b[p, y]
    return _block_total(part)


@nb.njit(cache=True, parallel=True)
def weighted_outer_sum(w, a, block):
    """sum_k (w_k a_k) ⊗ a_k of an (M, 3) array a with weights w (M,): (3, 3)."""
    M = a.shape[0]
    nbk = n_blocks(M, block)
    part = np.zeros((nbk, 3, 3))
    for k in nb.prange(nbk):
        for p in range(k * block, min(M, (k + 1) * block)):
            for x in range(3):
                wa = w[p] * a[p, x]
                for y in range(3):
                    part[k, x, y] += wa * a[p, y]
    return _block_total(part)


#: rows of :func:`pair_stress_sums`
PAIR_PARTS = ("contact", "distant", "capillary", "normal_elastic", "normal_viscous",
              "tangential", "other")


@nb.njit(cache=True, parallel=True)
def pair_stress_sums(branch, normal, force, Ne, Nv, Fcap, T, contact, block):
    """sum F ⊗ r of each part of :data:`PAIR_PARTS` in one pass over the pairs: (7, 3, 3).

    ``contact`` / ``distant``: the total force of the contacts / of the other pairs; the force
    kinds ``Fcap n``, ``Ne n``, ``Nv n``, ``T`` and ``other = F - Fcap n - Ne n - Nv n - T``
    (the same per-pair roundings as the numpy form of :class:`~wetshear.measure.stress.Stress`).
    branch, normal, force, T : (M, 3); Ne, Nv, Fcap : (M,); contact : (M,) bool."""
    M = branch.shape[0]
    nbk = n_blocks(M, block)
    part = np.zeros((nbk, 7, 3, 3))
    f = np.empty((nbk, 7, 3))
    for k in nb.prange(nbk):
        for p in range(k * block, min(M, (k + 1) * block)):
            kind = 0 if contact[p] else 1
            for x in range(3):
                fc = Fcap[p] * normal[p, x]
                fe = Ne[p] * normal[p, x]
                fv = Nv[p] * normal[p, x]
                ft = T[p, x]
                f[k, 0, x] = force[p, x] if kind == 0 else 0.0
                f[k, 1, x] = force[p, x] if kind == 1 else 0.0
                f[k, 2, x] = fc
                f[k, 3, x] = fe
                f[k, 4, x] = fv
                f[k, 5, x] = ft
                f[k, 6, x] = force[p, x] - fc - fe - fv - ft
            for q in range(7):
                if (q == 0 and kind != 0) or (q == 1 and kind != 1):
                    continue  # a pair adds to its own pair kind only
                for x in range(3):
                    for y in range(3):
                        part[k, q, x, y] += f[k, q, x] * branch[p, y]
    out = np.zeros((7, 3, 3))
    for k in range(nbk):
        for q in range(7):
            for x in range(3):
                for y in range(3):
                    out[q, x, y] += part[k, q, x, y]
    return out


@nb.njit(cache=True, parallel=True)
def fabric_sums(normal, contact, distant, block):
    """(sums (2, 3, 3), counts (2,)): sum n ⊗ n and the number of bonds over the contacts
    (row 0) and the distant bridges (row 1). normal : (M, 3); contact, distant : (M,) bool."""
    M = normal.shape[0]
    nbk = n_blocks(M, block)
    part = np.zeros((nbk, 2, 3, 3))
    cnt = np.zeros((nbk, 2), np.int64)
    for k in nb.prange(nbk):
        for p in range(k * block, min(M, (k + 1) * block)):
            q = 0 if contact[p] else (1 if distant[p] else -1)
            if q < 0:
                continue
            cnt[k, q] += 1
            for x in range(3):
                for y in range(3):
                    part[k, q, x, y] += normal[p, x] * normal[p, y]
    out = np.zeros((2, 3, 3))
    counts = np.zeros(2, np.int64)
    for k in range(nbk):
        for q in range(2):
            counts[q] += cnt[k, q]
            for x in range(3):
                for y in range(3):
                    out[q, x, y] += part[k, q, x, y]
    return out, counts


@nb.njit(cache=True, parallel=True)
def peculiar(positions, velocities, masses, shear_rate, dilation_rate, block):
    """(N, 3) velocities relative to the mean flow ``gamma_dot x2 e1 + dilation_rate x2 e2``,
    less their mass-weighted mean (T1.15): the elementwise operations of the numpy form
    (Configuration.peculiar_velocities), the mean from sums over fixed blocks of grains."""
    N = positions.shape[0]
    dv = np.empty((N, 3))
    nbk = n_blocks(N, block)
    part = np.zeros((nbk, 4))
    for k in nb.prange(nbk):
        for i in range(k * block, min(N, (k + 1) * block)):
            x2 = positions[i, 1]
            dv[i, 0] = velocities[i, 0] - shear_rate * x2
            dv[i, 1] = velocities[i, 1] - dilation_rate * x2
            dv[i, 2] = velocities[i, 2]
            for x in range(3):
                part[k, x] += masses[i] * dv[i, x]
            part[k, 3] += masses[i]
    if N == 0:
        return dv
    tot = _row_total(part)
    m0 = tot[0] / tot[3]
    m1 = tot[1] / tot[3]
    m2 = tot[2] / tot[3]
    for i in nb.prange(N):
        dv[i, 0] -= m0
        dv[i, 1] -= m1
        dv[i, 2] -= m2
    return dv


@nb.njit(cache=True, parallel=True)
def mass_weighted_drift(masses, v1, x2, shear_rate, block):
    """sum m (v1 - gamma_dot x2) / sum m over fixed blocks of grains (N,) (0 if N = 0)."""
    N = masses.shape[0]
    nbk = n_blocks(N, block)
    part = np.zeros((nbk, 2))
    for k in nb.prange(nbk):
        for i in range(k * block, min(N, (k + 1) * block)):
            part[k, 0] += masses[i] * (v1[i] - shear_rate * x2[i])
            part[k, 1] += masses[i]
    tot = _row_total(part)
    return tot[0] / tot[1] if N else 0.0


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
