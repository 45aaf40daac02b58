"""Isotropic-suspension viscosity eta_i(Phi) (SPEC §2.6, last paragraph).

1. a random packing at the target Phi (gaps >= min_gap, :mod:`packing`);
2. equilibration as a hard-sphere fluid by event-driven molecular dynamics (elastic
   collisions, masses ~ d^3) until the grains have had ``collisions_per_grain`` collisions
   on average (~50);
3. the instantaneous shear stress of the lubrication model under imposed shear at constant
   volume (rate control, no contacts present): ``eta_i / eta0 = -sigma_12 / (eta0 gamma_dot)``.

The EDMD works in a cubic periodic box without shear. Each grain keeps one predicted event
(earliest collision with any other grain, nearest image at prediction time); events are
invalidated lazily with per-grain collision counters. O(N) per event: fine for N <~ 4000.
Free flights in a dense fluid are far shorter than half the box, so predicting with the
nearest image at prediction time is exact in practice (documented limitation).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from wetshear.numba_cache import refresh_if_changed
from wetshear.space.lees_edwards import wrap_positions
from wetshear.suspension.packing import random_configuration, species_diameters


@njit(cache=True, inline="always")
def _pair_time(pos, vel, tstamp, diam, i, j, t, L1, L2, L3):
    """Earliest future contact time of i and j (inf if none), positions extrapolated to t."""
    dx = (pos[j, 0] + vel[j, 0] * (t - tstamp[j])) - (pos[i, 0] + vel[i, 0] * (t - tstamp[i]))
    dy = (pos[j, 1] + vel[j, 1] * (t - tstamp[j])) - (pos[i, 1] + vel[i, 1] * (t - tstamp[i]))
    dz = (pos[j, 2] + vel[j, 2] * (t - tstamp[j])) - (pos[i, 2] + vel[i, 2] * (t - tstamp[i]))
    dx -= np.floor(dx / L1 + 0.5) * L1
    dy -= np.floor(dy / L2 + 0.5) * L2
    dz -= np.floor(dz / L3 + 0.5) * L3
    ux = vel[j, 0] - vel[i, 0]
    uy = vel[j, 1] - vel[i, 1]
    uz = vel[j, 2] - vel[i, 2]
    b = dx * ux + dy * uy + dz * uz
    if b >= 0.0:
        return np.inf
    sig = 0.5 * (diam[i] + diam[j])
    uu = ux * ux + uy * uy + uz * uz
    c = dx * dx + dy * dy + dz * dz - sig * sig
    disc = b * b - uu * c
    if disc <= 0.0:
        return np.inf
    dt = c / (-b + np.sqrt(disc))  # stable root; c < 0 (tiny overlap) gives dt < 0 -> now
    return t + max(dt, 0.0)


@njit(cache=True)
def _predict(pos, vel, tstamp, diam, i, t, L1, L2, L3):
    best = np.inf
    partner = -1
    for j in range(pos.shape[0]):
        if j != i:
            tc = _pair_time(pos, vel, tstamp, diam, i, j, t, L1, L2, L3)
            if tc < best:
                best = tc
                partner = j
    return best, partner


@njit(cache=True)
def event_driven_md(pos, vel, diam, L1, L2, L3, n_collisions):
    """Elastic hard-sphere EDMD (in place) until ``n_collisions`` collisions happened.

    pos, vel (N, 3); diam (N,). Returns the simulated time."""
    n = pos.shape[0]
    mass = diam**3
    tstamp = np.zeros(n)
    t_next = np.empty(n)
    partner = np.empty(n, np.int64)
    partner_count = np.zeros(n, np.int64)
    count = np.zeros(n, np.int64)
    for i in range(n):
        t_next[i], partner[i] = _predict(pos, vel, tstamp, diam, i, 0.0, L1, L2, L3)
        if partner[i] >= 0:
            partner_count[i] = count[partner[i]]
    t = 0.0
    done = 0
    while done < n_collisions:
        i = np.argmin(t_next)
        j = partner[i]
        if j < 0 or t_next[i] == np.inf:
            break
        if partner_count[i] != count[j]:
            # j collided since this prediction: predict again
            t_next[i], partner[i] = _predict(pos, vel, tstamp, diam, i, t, L1, L2, L3)
            if partner[i] >= 0:
                partner_count[i] = count[partner[i]]
            continue
        t = t_next[i]
        for k in (i, j):
            for a in range(3):
                pos[k, a] += vel[k, a] * (t - tstamp[k])
            tstamp[k] = t
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        dz = pos[j, 2] - pos[i, 2]
        dx -= np.floor(dx / L1 + 0.5) * L1
        dy -= np.floor(dy / L2 + 0.5) * L2
        dz -= np.floor(dz / L3 + 0.5) * L3
        dist = np.sqrt(dx * dx + dy * dy + dz * dz)
        nx, ny, nz = dx / dist, dy / dist, dz / dist
        un = (vel[j, 0] - vel[i, 0]) * nx + (vel[j, 1] - vel[i, 1]) * ny + (vel[j, 2] - vel[i, 2]) * nz
        mi, mj = mass[i], mass[j]
        jimp = 2.0 * mi * mj / (mi + mj) * un  # elastic impulse along n
        vel[i, 0] += jimp / mi * nx
        vel[i, 1] += jimp / mi * ny
        vel[i, 2] += jimp / mi * nz
        vel[j, 0] -= jimp / mj * nx
        vel[j, 1] -= jimp / mj * ny
        vel[j, 2] -= jimp / mj * nz
        count[i] += 1
        count[j] += 1
        done += 1
        for k in (i, j):
            t_next[k], partner[k] = _predict(pos, vel, tstamp, diam, k, t, L1, L2, L3)
            if partner[k] >= 0:
                partner_count[k] = count[partner[k]]
    for k in range(n):
        for a in range(3):
            pos[k, a] += vel[k, a] * (t - tstamp[k])
    return t


def equilibrate_hard_spheres(positions: np.ndarray, diameters: np.ndarray, box: np.ndarray,
                             seed: int, collisions_per_grain: float = 50.0) -> np.ndarray:
    """A hard-sphere fluid configuration (N, 3) after ~collisions_per_grain collisions each."""
    rng = np.random.default_rng(seed)
    pos = np.array(positions, dtype=float)
    vel = rng.standard_normal(pos.shape) / np.sqrt(diameters**3)[:, None]
    vel -= np.average(vel, axis=0, weights=diameters**3)
    n_coll = int(round(0.5 * collisions_per_grain * pos.shape[0]))
    event_driven_md(pos, vel, diameters, float(box[0]), float(box[1]), float(box[2]), n_coll)
    wrap_positions(pos, float(box[0]), float(box[1]), float(box[2]), 0.0)
    return pos


def shear_viscosity(positions: np.ndarray, diameters: np.ndarray, box: np.ndarray,
                    params=None) -> float:
    """Instantaneous eta/eta0 = -sigma_12/(eta0 gamma_dot) at constant volume (rate control)."""
    from wetshear.suspension.engine import SuspensionSimulation, make_state
    from wetshear.suspension.params import SuspensionParams

    base = params.model_dump() if params is not None else {}
    base.update({"N": int(positions.shape[0]), "control": "rate"})
    p = SuspensionParams(**base)
    sim = SuspensionSimulation(p)
    sim.initialize(0, start=make_state(positions, diameters, box))
    return sim.sample()["eta_r"]


def isotropic_viscosity(N: int, Phi: float, seed: int, params=None,
                        collisions_per_grain: float = 50.0) -> float:
    """eta_i(Phi)/eta0 of one equilibrated hard-sphere configuration (SPEC §2.6)."""
    from wetshear.suspension.params import SuspensionParams

    p = params if params is not None else SuspensionParams(N=N, Phi=Phi, control="rate")
    d = species_diameters(N, p.polydispersity.size_ratio, p.polydispersity.large_volume_fraction)
    pos, box = random_configuration(N, Phi, d, seed, (1.0, 1.0, 1.0), p.min_gap)
    pos = equilibrate_hard_spheres(pos, d, box, seed, collisions_per_grain)
    return shear_viscosity(pos, d, box, p.model_copy(update={"N": N, "Phi": Phi}))


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
