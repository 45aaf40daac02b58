"""Liquid migration (SPEC §1.11, docs/migration.md): films per grain, a volume per bridge,
liquid conserved exactly.

Volumes are stored as int64 counts of a liquid *quantum* ``q = V_max / 2**QUANTUM_BITS``
(``film_volume`` (N,) per grain, ``bridge_volume`` (M,) per list pair, 0 = no bridge):
formation, rupture and redistribution move whole quanta, so the total (films + bridges) is
an integer that no operation changes, whatever the order, the thread count, the list
rebuilds or the periodic images: conservation is exact, not to round-off. A bridge's
volume in a^3 is ``count * q`` (exact in float64 for counts below 2**53); V_max is exactly
2**QUANTUM_BITS quanta, so a full bridge has exactly the volume V_max and, for V_max = V,
the constant-V engine's force constants to the bit (:func:`bridge_constants` evaluates
``capillary.law_constants`` and ``capillary.rupture_distance`` with the same expressions;
a full bridge takes the constants computed in Python, as the constant-V engine does;
``tests/dem/test_migration.py`` holds the limit to the same bits).

Rules (one njit function each; the step kernel calls them):

* :func:`formation_volume` — a contact without a bridge draws min(V_max, v_i + v_j) from
  the two films, from each in proportion to its film (MercuryDPM's LiquidMigrationWillet
  rule), nothing when that is below V_min;
* :func:`rupture_share` — at rupture each grain gets half the bridge; a fraction chi of its
  half goes at once, in equal shares, to the grain's other bridges, each capped at V_max
  (the excess and the remaining 1 - chi go to its film; all of it when it has no other
  bridge);
* :func:`bridge_constants` — the force-law constants and rupture distance of a bridge of
  its own volume, for every law (maugis, maugis_classic, soulie) and rupture rule
  (cube_root, lian, explicit).

The step kernel (``kernel._pair_share``) flags formations and ruptures per pair in the
parallel pair loop (a formation takes, as a guess, the volume that the films held at the
start of the step would give); :func:`liquid_phase` then applies the liquid bookkeeping
serially, in pair order: formations first (with the films as the earlier formations of
the step left them; where the outcome differs from the guess the capillary force of that
step is corrected), then ruptures.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from wetshear.dem.capillary import capillary_force
from wetshear.numba_cache import refresh_if_changed
from wetshear.space.lees_edwards import nearest_image_wrapped

# V_max = 2**QUANTUM_BITS quanta: a resolution of ~1e-9 V_max, and room for films of up to
# ~1e8 V_max per grain in int64 (the engine checks the total)
QUANTUM_BITS = 30
RUPTURES = {"cube_root": 0, "lian": 1, "explicit": 2}
# indices into the migration constant vector
(M_QUANTUM, M_VMAX, M_VMIN, M_CHI, M_THETA, M_RUPTURE, M_D0X, M_FULL_C1, M_FULL_C2, M_FULL_C3,
 M_FULL_D0) = range(11)
N_MCONSTS = 11
# event codes in the pair loop's event buffer: 2 p + code
EV_FORM, EV_RUPTURE = 0, 1


@nb.njit(cache=True)
def bridge_constants(law, V, theta, a, rupture, D0x):
    """(c1, c2, c3, D0) of a bridge of volume V (a^3): the constants of
    ``capillary.law_constants(law, V, theta, a)`` and the gap ``capillary.rupture_distance``
    (rupture code of :data:`RUPTURES`; ``D0x`` the explicit D0), with the same expressions.
    Compiled, they may differ from Python's in the last bit (numba fuses multiply-adds:
    Soulie's C = 0.0018 ln V* + 0.078 at V = 2e-4); a full bridge therefore takes the
    constants computed once in Python (:func:`set_bridge_constants`), as the constant-V
    engine does. Not inlined, without fastmath: the one definition every caller (step
    loop, list builds, snapshots) evaluates."""
    c1 = 0.0
    c2 = 0.0
    c3 = 0.0
    if law == 1:
        c1 = 2.0 * V / (math.pi * a)
    elif law == 2:
        c1 = 4.0 * V / (math.pi * a)
    elif law == 3:
        R = a / 2.0
        R3 = R * R * R
        lnv = math.log(V / R3)
        A = -1.1 * (V / R3) ** (-0.53)
        B = (-0.148 * lnv - 0.96) * theta ** 2 - 0.0082 * lnv + 0.48
        C = 0.0018 * lnv + 0.078
        cos_t = math.cos(theta)
        c1 = A / R
        c2 = B - math.log(cos_t)
        c3 = C / cos_t
    if rupture == 0:
        D0 = V ** (1.0 / 3.0)
    elif rupture == 1:
        D0 = (1.0 + theta / 2.0) * (V ** (1.0 / 3.0) + 0.1 * V ** (2.0 / 3.0))
    else:
        D0 = D0x
    return c1, c2, c3, D0


@nb.njit(cache=True)
def set_bridge_constants(p, vol, bc, law, mc, a):
    """bc[p] = :func:`bridge_constants` of pair p's volume (zeros without a bridge)."""
    if vol[p] <= 0:
        bc[p, 0] = 0.0
        bc[p, 1] = 0.0
        bc[p, 2] = 0.0
        bc[p, 3] = 0.0
        return
    if vol[p] == np.int64(mc[M_VMAX]):
        # a full bridge: the constants of V_max computed in Python (for V_max = V the
        # constant-V engine's, to the bit: the limit of SPEC §1.11)
        bc[p, 0] = mc[M_FULL_C1]
        bc[p, 1] = mc[M_FULL_C2]
        bc[p, 2] = mc[M_FULL_C3]
        bc[p, 3] = mc[M_FULL_D0]
        return
    c1, c2, c3, D0 = bridge_constants(law, vol[p] * mc[M_QUANTUM], mc[M_THETA], a,
                                      np.int64(mc[M_RUPTURE]), mc[M_D0X])
    bc[p, 0] = c1
    bc[p, 1] = c2
    bc[p, 2] = c3
    bc[p, 3] = D0


@nb.njit(cache=True)
def all_bridge_constants(vol, law, mc, a):
    """(M, 4) constants (c1, c2, c3, D0) of every pair's bridge (:func:`set_bridge_constants`):
    derived from the volumes after a list build or a state load."""
    M = vol.shape[0]
    bc = np.zeros((M, 4))
    for p in range(M):
        if vol[p] > 0:
            set_bridge_constants(p, vol, bc, law, mc, a)
    return bc


@nb.njit(cache=True, inline="always")
def formation_volume(fi, fj, vmax, vmin):
    """Bridge formed at contact from films fi, fj (quanta): (volume, taken from i, taken
    from j). The volume is min(V_max, fi + fj), drawn from each film in proportion to it;
    (0, 0, 0) below V_min."""
    tot = fi + fj
    v = min(tot, vmax)
    if v < vmin or v <= 0:
        return np.int64(0), np.int64(0), np.int64(0)
    if v == tot:
        return v, fi, fj
    ti = np.int64(v * (fi / tot))
    ti = min(max(ti, v - fj), fi)
    return v, ti, v - ti


@nb.njit(cache=True, inline="always")
def rupture_share(amount, nother, chi):
    """Of a grain's ``amount`` quanta of a ruptured bridge: the equal share each of its
    ``nother`` other bridges is offered (chi amount / nother, floored; 0 without other
    bridges). What the bridges do not take (the 1 - chi part, the rounding remainder, the
    excess over V_max) goes to the film."""
    if nother <= 0:
        return np.int64(0)
    return np.int64(chi * amount) // nother


@nb.njit(cache=True, inline="always")
def _correct_force(p, dfc, ps, pi, pj, L1, L2, L3, shift, far, own, pfw, vir22):
    """Add a change ``dfc`` of pair p's capillary force (along the centre line, signed as
    the pair loop's) to the force sums of the step: the action on j (own[j] or, far pair,
    pfw[p]), the reaction on i, and the virial."""
    i = pi[p]
    j = pj[p]
    dx, dy, dz, _ = nearest_image_wrapped(ps[i, 0], ps[i, 1], ps[i, 2], ps[j, 0], ps[j, 1],
                                          ps[j, 2], L1, L2, L3, shift)
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    fx = dfc * (dx / r)
    fy = dfc * (dy / r)
    fz = dfc * (dz / r)
    if far[p]:
        pfw[p, 0] += fx
        pfw[p, 1] += fy
        pfw[p, 2] += fz
    else:
        own[j, 0] += fx
        own[j, 1] += fy
        own[j, 2] += fz
    own[i, 0] -= fx
    own[i, 1] -= fy
    own[i, 2] -= fz
    vir22[0] += fy * dy


@nb.njit(cache=True, inline="always")
def _give(g, amount, skip, film, vol, bc, bridge, istart, pj, joff, jent, law, mc, a):
    """Grain g's ``amount`` quanta of a ruptured bridge (pair ``skip``): chi of it in equal
    shares to g's other bridges (capped at V_max), the rest to its film."""
    vmax = np.int64(mc[M_VMAX])
    n = 0
    for q in range(istart[g], istart[g + 1]):
        if q != skip and bridge[q]:
            n += 1
    for e in range(joff[g], joff[g + 1]):
        q = jent[e]
        if q != skip and bridge[q]:
            n += 1
    each = rupture_share(amount, n, mc[M_CHI])
    rest = amount
    if each > 0:
        for pass_ in range(2):
            lo = istart[g] if pass_ == 0 else joff[g]
            hi = istart[g + 1] if pass_ == 0 else joff[g + 1]
            for e in range(lo, hi):
                q = e if pass_ == 0 else jent[e]
                if q != skip and bridge[q]:
                    add = min(each, vmax - vol[q])
                    if add > 0:
                        vol[q] += add
                        rest -= add
                        set_bridge_constants(q, vol, bc, law, mc, a)
    film[g] += rest


@nb.njit(cache=True, error_model="numpy")
def liquid_phase(ps, cellp, pi, pj, istart, joff, jent, bridge, bbirth, far, own, pfw, vir22,
                 film, vol, bc, evbuf, nev, tiles, scratch, mc, law, F0, a):
    """The liquid bookkeeping of one step, serial, after the pair loop (see the module
    docstring): the events the tiles flagged (``evbuf`` segments from ``istart[tiles[b]]``,
    ``nev[b]`` each, zeroed here) in pair order, formations first, then ruptures. ``ps``
    the predicted positions of the step and ``cellp`` = (L1, L2, L3, delta) its cell (for
    the force corrections), ``scratch`` (M,) int64 work space. Returns the number of
    events."""
    L1, L2, L3, delta = cellp
    shift = delta / L1
    ntiles = tiles.shape[0] - 1
    n = 0
    for b in range(ntiles):
        base = istart[tiles[b]]
        for e in range(nev[b]):
            scratch[n] = evbuf[base + e]
            n += 1
        nev[b] = 0
    if n == 0:
        return 0
    ev = np.sort(scratch[:n])  # pair order (2 p + code: a pair has one event per step)
    vmax = np.int64(mc[M_VMAX])
    vmin = np.int64(mc[M_VMIN])
    for e in range(n):  # formations, in pair order, with the films as they now are
        if ev[e] % 2 != EV_FORM:
            continue
        p = ev[e] // 2
        i = pi[p]
        j = pj[p]
        guess = vol[p]
        v, ti, tj = formation_volume(film[i], film[j], vmax, vmin)
        if v == guess:
            film[i] -= ti
            film[j] -= tj
            continue
        f_old = capillary_force(law, 0.0, F0, bc[p, 0], bc[p, 1], bc[p, 2])
        if v == 0:
            bridge[p] = False
            bbirth[p] = -1.0
            vol[p] = 0
            set_bridge_constants(p, vol, bc, law, mc, a)
            f_new = 0.0
        else:
            film[i] -= ti
            film[j] -= tj
            vol[p] = v
            set_bridge_constants(p, vol, bc, law, mc, a)
            f_new = capillary_force(law, 0.0, F0, bc[p, 0], bc[p, 1], bc[p, 2])
        if f_new != f_old:
            _correct_force(p, f_new - f_old, ps, pi, pj, L1, L2, L3, shift, far, own, pfw, vir22)
    for e in range(n):  # ruptures, in pair order
        if ev[e] % 2 != EV_RUPTURE:
            continue
        p = ev[e] // 2
        vb = vol[p]
        vol[p] = 0
        set_bridge_constants(p, vol, bc, law, mc, a)
        half = vb // 2
        _give(pi[p], half, p, film, vol, bc, bridge, istart, pj, joff, jent, law, mc, a)
        _give(pj[p], vb - half, p, film, vol, bc, bridge, istart, pj, joff, jent, law, mc, a)
    return n


@nb.njit(cache=True)
def carry_pair_values(old_i, old_j, new_index, new_i, new_j, values):
    """Per-pair int64 values (M_old,) of the old list carried to the new one (both sorted by
    first member; grains renumbered by ``new_index``; a pair stored the other way round
    keeps its value); 0 for new pairs. Returns (new values (M_new,), the sum of the old
    values that found no place: nonzero only if a pair holding liquid left the list)."""
    N = new_index.shape[0]
    M = new_i.shape[0]
    out = np.zeros(M, np.int64)
    start = np.zeros(N + 1, np.int64)
    for q in range(M):
        start[new_i[q] + 1] += 1
    for g in range(N):
        start[g + 1] += start[g]
    lost = 0
    for p in range(old_i.shape[0]):
        if values[p] == 0:
            continue
        a = new_index[old_i[p]]
        b = new_index[old_j[p]]
        found = False
        for q in range(start[a], start[a + 1]):
            if new_j[q] == b:
                out[q] = values[p]
                found = True
                break
        if not found:
            for q in range(start[b], start[b + 1]):
                if new_j[q] == a:
                    out[q] = values[p]
                    found = True
                    break
        if not found:
            lost += values[p]
    return out, lost


def even_films(total: int, grain_id: np.ndarray) -> np.ndarray:
    """``total`` quanta spread over the grains as films: total // N each, one more for the
    grains of the smallest ids up to the remainder (storage order given by ``grain_id``)."""
    N = grain_id.shape[0]
    base, rem = divmod(int(total), N)
    return (base + (grain_id < rem)).astype(np.int64)


# numba caches this module's compiled code keyed on this file only (see wetshear.numba_cache)
refresh_if_changed(globals())
