"""Dense random isotropic packings of spheres generated from a seed (SPEC §1.6).

Algorithm (jamming of a frictionless soft-sphere "granular gas", O'Hern et al., PRE 68,
011306 (2003)):

1. ``N`` centres are drawn uniformly in a cubic box of side ``L`` (numpy ``PCG64`` from
   ``seed``): an infinitely hot gas, hence isotropic. The grains get a common scale factor
   ``s`` on their diameters ``s * d_i`` so that the solid fraction starts at
   :data:`PHI_START` (grains overlap heavily).
2. The energy of frictionless harmonic repulsion
   ``U = sum_{i<j} (1/2) (1 - r_ij / sigma_ij)^2`` for ``r_ij < sigma_ij = s (d_i + d_j)/2``
   is minimised with FIRE (Bitzek et al., PRL 97, 170201 (2006)) — a damped molecular
   dynamics of frictionless grains, i.e. the relaxation of the granular gas.
3. The packing is compressed (``s`` grows) in steps of :data:`DPHI_START` in Phi, with an
   energy minimisation after each step, until a minimum keeps a non-vanishing energy
   (U/N > :data:`ENERGY_JAMMED`): the packing is *jammed* (first at Phi = 0.65, with
   overlaps ~1e-2).
4. Descent along the jammed branch to the jamming point Phi_J: near Phi_J the mean contact
   overlap of a harmonic packing grows linearly, <h> = A (Phi - Phi_J). The secant through
   the last two jammed minima (first guess: affine shrink, A = 1/(3 Phi)) estimates Phi_J;
   the jammed state is shrunk to the Phi where <h> = :data:`MEAN_OVERLAP_TARGET` and
   re-minimised. A minimum that unjams brackets Phi_J from below and the next try is the
   midpoint. Stops when the largest overlap is below :data:`OVERLAP_TARGET` (2-4 jumps).
5. The jammed state is rescaled to the requested diameters (``s = 1``): positions and box
   are divided by ``s``, so overlaps become ``h_ij / a`` relative to the true diameters.

The grains are processed in cell order (better memory locality) and returned in the order
they were drawn, so ``diameters[i]`` is grain ``i``'s.

Result (N = 1000 and 4000, seeds 0-1): Phi = 0.637-0.642 (random close packing of
monodisperse spheres; O'Hern et al. find Phi_J = 0.639 for large N), largest overlap
~1e-4 a, mean contact overlap 2e-5 a, z = 5.93-5.98 contacts per grain (isostatic 6 on the
non-rattlers), contact fabric isotropic within its statistical error; 18-31 thousand FIRE
iterations in 5-7 minimisations. Timing on the shared 2-core machine (load average ~3):
N = 4000, seed 0 in 22 s wall / 16 s CPU (31k iterations, Phi = 0.6391); N = 1000 in
5-10 s; numba compilation (~10 s, more under load) excluded and cached afterwards.
With the standard stiffness (kappa = 8400, SPEC §1.1) a 1e-4 a overlap carries a Hertz force of ~0.26 P a^2:
a mechanically stable, nearly stress-free RCP state that the engine then loads to P.

Determinism: the kernels are serial numba functions (no ``prange``, no reductions whose
order depends on threads), so the same seed gives the same bits whatever the numba thread
count.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from wetshear.numba_cache import refresh_if_changed
from wetshear.space.neighbours import bin_grains, grid_shape, neighbour_cells

PHI_START = 0.60
"""Solid fraction of the first minimisation (random centres, heavily overlapping)."""

DPHI_START = 0.025
"""First compression increment of the solid fraction."""

OVERLAP_TARGET = 2.0e-4
"""Stop when the jammed candidate's largest overlap / diameter is below this."""

MEAN_OVERLAP_TARGET = 2.0e-5
"""Mean contact overlap aimed at when jumping down the jammed branch (max/mean ~ 5 ... 8)."""

FORCE_TOLERANCE = 1e-3
"""A jammed minimum is converged when the largest force component is below this fraction of
the typical contact force."""

DPHI_MIN = 1.0e-6
"""Stop the bisection when the compression increment is below this."""

ENERGY_JAMMED = 1.0e-14
"""Energy per grain (units of the harmonic stiffness) above which a minimum is jammed.

An unjammed minimum has U = 0 exactly (the minimiser stops at U/N < 1e-20); a jammed one
near the jamming point has U/N ~ (overlap)^2 ~ 1e-12 ... 1e-10 for overlaps 1e-6 ... 1e-5."""

_SKIN = 0.3  # Verlet skin in units of the (scaled) largest diameter


# --------------------------------------------------------------------------------------
# numba kernels (serial, deterministic)
# --------------------------------------------------------------------------------------
@nb.njit(cache=True)
def _neighbour_pairs(pos, radius, L, cutoff_extra):
    """Half Verlet list in a periodic cube (the cell list of :mod:`wetshear.space.neighbours`,
    one cell, i.e. all pairs, for tiny boxes).

    pos : (N, 3) positions in [0, L); radius : (N,) scaled radii; a pair (i, j) is listed
    when r_ij < radius_i + radius_j + cutoff_extra. Returns (M, 2) int64, i < j, in the
    order of the search (grain i, then its 27 cells, then increasing j in each cell): the
    force sums of :func:`_harmonic_forces` follow it, so it is part of the packing's bits.
    """
    n = pos.shape[0]
    rmax = 0.0
    for i in range(n):
        if radius[i] > rmax:
            rmax = radius[i]
    rc = 2.0 * rmax + cutoff_extra
    n1, n2, n3 = grid_shape(L, L, L, rc)
    cell, start, members = bin_grains(pos, L, L, L, n1, n2, n3)
    all_pairs = n1 == 1
    inv_L = 1.0 / L
    half = 0.5 * L
    cap = 16 * n + 16
    pairs = np.empty((cap, 2), np.int64)
    m = 0
    cells = np.empty(27, np.int64)
    for i in range(n):
        ncand = neighbour_cells(pos[i, 0], cell[i, 0], cell[i, 1], cell[i, 2], L, n1, n2, n3,
                                0.0, cells)
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        ri = radius[i] + cutoff_extra
        for q in range(ncand):
            for e in range(start[cells[q]], start[cells[q] + 1]):
                j = members[e]
                if j <= i:
                    continue
                dx = pos[j, 0] - xi
                dy = pos[j, 1] - yi
                dz = pos[j, 2] - zi
                if all_pairs:
                    # a box of fewer than 3 cells: a pair may be any distance apart
                    dx -= L * np.floor(dx * inv_L + 0.5)
                    dy -= L * np.floor(dy * inv_L + 0.5)
                    dz -= L * np.floor(dz * inv_L + 0.5)
                    cut = radius[i] + radius[j] + cutoff_extra
                else:
                    # positions are wrapped into [0, L) before each build and candidates
                    # are within 2 cells: one image correction per component is exact
                    dx = _fold(dx, L, half)
                    dy = _fold(dy, L, half)
                    dz = _fold(dz, L, half)
                    cut = ri + radius[j]
                if dx * dx + dy * dy + dz * dz < cut * cut:
                    if m == cap:
                        cap *= 2
                        new = np.empty((cap, 2), np.int64)
                        new[:m] = pairs[:m]
                        pairs = new
                    pairs[m, 0] = i
                    pairs[m, 1] = j
                    m += 1
    return pairs[:m].copy()


@nb.njit(cache=True, inline="always")
def _fold(d, L, half):
    """One periodic image correction of a separation component (exact when |d| < 3L/2)."""
    if d > half:
        return d - L
    if d < -half:
        return d + L
    return d


@nb.njit(cache=True)
def _harmonic_forces(pos, radius, L, pairs, force):
    """Harmonic repulsion U = 1/2 (1 - r/sigma)^2: fills force (N, 3); returns (U, max overlap/sigma)."""
    force[:] = 0.0
    half = 0.5 * L
    energy = 0.0
    hmax = 0.0
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        dx = pos[j, 0] - pos[i, 0]
        dy = pos[j, 1] - pos[i, 1]
        dz = pos[j, 2] - pos[i, 2]
        # positions drift by less than the skin from [0, L) between rebuilds: one image
        # correction per component is exact and cheaper than a rounding division
        dx = _fold(dx, L, half)
        dy = _fold(dy, L, half)
        dz = _fold(dz, L, half)
        sig = radius[i] + radius[j]
        r2 = dx * dx + dy * dy + dz * dz
        if r2 < sig * sig:
            r = math.sqrt(r2)
            delta = 1.0 - r / sig
            energy += 0.5 * delta * delta
            if delta > hmax:
                hmax = delta
            # dU/dr = -delta/sig; force on j along +r_ij
            f = delta / (sig * r)
            force[j, 0] += f * dx
            force[j, 1] += f * dy
            force[j, 2] += f * dz
            force[i, 0] -= f * dx
            force[i, 1] -= f * dy
            force[i, 2] -= f * dz
    return energy, hmax


@nb.njit(cache=True)
def _fire_minimise(pos, radius, L, max_iter, f_tol):
    """FIRE energy minimisation of the harmonic packing, in place.

    pos : (N, 3) positions (wrapped into [0, L) on output); radius : (N,) scaled radii.
    Stops when U/N < 1e-20 (unjammed), when the largest force component is below
    ``f_tol`` times the mean contact force (jammed, mechanically balanced), or after
    ``max_iter`` iterations. Returns (U/N, max overlap / sigma, iterations).
    """
    n = pos.shape[0]
    rmax = 0.0
    for i in range(n):
        if radius[i] > rmax:
            rmax = radius[i]
    skin = _SKIN * 2.0 * rmax
    # Harmonic stiffness 1/sigma^2, unit masses: omega ~ 1/sigma per contact, ~3.5/sigma for
    # the stiffest collective mode; dt_max * omega_max ~ 1.75 < 2 keeps the MD stable.
    dt_max = 0.5 * 2.0 * rmax
    dt = 0.1 * 2.0 * rmax
    alpha0 = 0.1
    alpha = alpha0
    n_pos = 0
    vel = np.zeros((n, 3))
    force = np.zeros((n, 3))
    ref = pos.copy()
    pairs = _neighbour_pairs(pos, radius, L, skin)
    energy, hmax = _harmonic_forces(pos, radius, L, pairs, force)
    it = 0
    while it < max_iter:
        if energy / n < 1e-18:
            break
        # convergence of a jammed state: residual force small against the typical force
        fmax = 0.0
        for i in range(n):
            for d in range(3):
                a = abs(force[i, d])
                if a > fmax:
                    fmax = a
        typical = math.sqrt(2.0 * energy / n)  # ~ typical overlap ~ typical force * sigma
        if fmax < f_tol * typical / (2.0 * rmax):
            break
        # FIRE mixing step
        power = 0.0
        vnorm = 0.0
        fnorm = 0.0
        for i in range(n):
            for d in range(3):
                power += force[i, d] * vel[i, d]
                vnorm += vel[i, d] * vel[i, d]
                fnorm += force[i, d] * force[i, d]
        if power > 0.0:
            vnorm = math.sqrt(vnorm)
            fnorm = math.sqrt(fnorm)
            mix = alpha * vnorm / fnorm if fnorm > 0.0 else 0.0
            for i in range(n):
                for d in range(3):
                    vel[i, d] = (1.0 - alpha) * vel[i, d] + mix * force[i, d]
            n_pos += 1
            if n_pos > 5:
                dt = min(dt * 1.1, dt_max)
                alpha *= 0.99
        else:
            # FIRE 2.0 (Guenole et al., Comput. Mater. Sci. 175, 109584 (2020)): step half
            # back up the hill before stopping, so larger time steps stay robust.
            for i in range(n):
                for d in range(3):
                    pos[i, d] -= 0.5 * dt * vel[i, d]
            n_pos = 0
            dt *= 0.5
            alpha = alpha0
            vel[:] = 0.0
        # semi-implicit Euler (unit masses)
        disp_max2 = 0.0
        for i in range(n):
            for d in range(3):
                vel[i, d] += dt * force[i, d]
                pos[i, d] += dt * vel[i, d]
            dx = pos[i, 0] - ref[i, 0]
            dy = pos[i, 1] - ref[i, 1]
            dz = pos[i, 2] - ref[i, 2]
            d2 = dx * dx + dy * dy + dz * dz
            if d2 > disp_max2:
                disp_max2 = d2
        if 2.0 * math.sqrt(disp_max2) > skin:
            for i in range(n):
                for d in range(3):
                    pos[i, d] = pos[i, d] % L
            ref[:] = pos
            pairs = _neighbour_pairs(pos, radius, L, skin)
        energy, hmax = _harmonic_forces(pos, radius, L, pairs, force)
        it += 1
    for i in range(n):
        for d in range(3):
            pos[i, d] = pos[i, d] % L
            if pos[i, d] >= L:  # x % L can round to L for tiny negative x
                pos[i, d] = 0.0
    return energy / n, hmax, it


# --------------------------------------------------------------------------------------
# public API
# --------------------------------------------------------------------------------------
def _phi(diameters: np.ndarray, scale: float, L: float) -> float:
    return float(np.pi / 6.0 * np.sum((scale * diameters) ** 3) / L**3)


def _minimise_at(pos, d, base, L, phi, max_iter):
    """Scale the diameters to solid fraction phi and minimise in place.

    Returns (U/N, max overlap / sigma, mean contact overlap / sigma, iterations)."""
    s = (phi / base) ** (1.0 / 3.0)
    radius = 0.5 * s * d
    e, hmax, it = _fire_minimise(pos, radius, L, max_iter, FORCE_TOLERANCE)
    if e > ENERGY_JAMMED:
        pairs = _neighbour_pairs(pos, radius, L, 0.0)
        r = pos[pairs[:, 1]] - pos[pairs[:, 0]]
        r -= L * np.rint(r / L)
        sig = radius[pairs[:, 0]] + radius[pairs[:, 1]]
        h = 1.0 - np.linalg.norm(r, axis=1) / sig
        hmean = float(h[h > 0].mean())
    else:
        hmean = 0.0
    return e, hmax, hmean, it


def random_packing(N: int, seed: int, *, diameters: np.ndarray | None = None,
                   max_iter: int = 200_000, return_info: bool = False, progress=None):
    """A random, isotropic, dense (jammed, ~RCP) packing of spheres in a periodic cube.

    Parameters
    ----------
    N : int
        Number of grains (>= 2).
    seed : int
        Seed of the numpy ``PCG64`` generator that draws the initial gas; the result is a
        pure function of (N, seed, diameters).
    diameters : (N,) float64, optional
        Grain diameters in units of a; default all 1 (monodisperse, SPEC §1.1).
    max_iter : int
        Iteration cap of each FIRE minimisation.
    return_info : bool
        Also return a dict with ``Phi``, ``max_overlap`` (largest h_ij / a_ij),
        ``mean_overlap`` (over contacts), ``contacts``, ``minimisations``, ``iterations``.
    progress : callable, optional
        Called after every minimisation as ``progress(stage=..., minimisations=...,
        iterations=..., Phi=...)`` (``stage``: ``compressing`` up to the first jammed
        minimum, then ``descending`` to the jamming point; typically 5-7 minimisations in
        all), for progress displays; it does not change the result.

    Returns
    -------
    positions : (N, 3) float64
        Centres, wrapped into [0, L)^3, length unit a.
    box : (3,) float64
        Box edges (L, L, L); the solid fraction is sum(pi d^3/6) / L^3 (~0.64).
    info : dict
        Only when ``return_info``.
    """
    N = int(N)
    if N < 2:
        raise ValueError("random_packing needs N >= 2 grains")
    d = np.ones(N) if diameters is None else np.asarray(diameters, dtype=np.float64).copy()
    if d.shape != (N,) or not np.all(d > 0):
        raise ValueError("diameters must be an (N,) array of positive numbers")
    rng = np.random.Generator(np.random.PCG64(seed))
    L = 1.0  # box fixed; the diameters' common scale s grows (compression)
    pos = rng.random((N, 3)) * L
    base = np.pi / 6.0 * np.sum(d**3) / L**3  # Phi at s = 1
    # work in cell order (neighbours close in memory: ~30% faster pair loops for N = 4000);
    # the grains are put back in their drawn order at the end, so d[i] stays grain i's
    cells = max(1, int(L / (1.3 * (PHI_START / base) ** (1.0 / 3.0) * d.max())))
    c = np.minimum((pos * (cells / L)).astype(np.int64), cells - 1)
    perm = np.argsort((c[:, 0] * cells + c[:, 1]) * cells + c[:, 2], kind="stable")
    pos = pos[perm]
    d_drawn = d
    d = d[perm]

    # (1) compress the relaxed gas in steps DPHI_START until the first jammed minimum
    phi = PHI_START
    n_min = 0
    n_iter = 0
    phi_unjammed = 0.0
    def report(stage: str, at: float) -> None:
        if progress is not None:
            progress(stage=stage, minimisations=n_min, iterations=n_iter, Phi=float(at))

    while True:
        work = pos.copy()
        e, hmax, hmean, it = _minimise_at(work, d, base, L, phi, max_iter)
        n_min += 1
        n_iter += it
        report("compressing", phi)
        if e > ENERGY_JAMMED:
            break
        phi_unjammed = phi
        pos = work
        phi += DPHI_START
    jammed = [(phi, hmean, hmax, work)]
    # (2) walk down the jammed branch to the jamming point. Near Phi_J the mean overlap of a
    # harmonic packing grows linearly, <h> = A (Phi - Phi_J): estimate Phi_J by the secant
    # through the last two jammed minima (first guess: affine shrink, A = 1/(3 Phi)) and jump
    # to the Phi where <h> is MEAN_OVERLAP_TARGET. A minimum that unjams brackets Phi_J from
    # below; the next try is then the midpoint.
    while jammed[-1][2] > OVERLAP_TARGET and n_min < 60:
        phi_a, h_a, _, pos_a = jammed[-1]
        if len(jammed) >= 2 and jammed[-2][1] > h_a:
            phi_b, h_b = jammed[-2][0], jammed[-2][1]
            slope = (h_b - h_a) / (phi_b - phi_a)
        else:
            slope = 1.0 / (3.0 * phi_a)
        phi_j_est = phi_a - h_a / slope
        phi_try = phi_j_est + MEAN_OVERLAP_TARGET / slope
        lo = phi_unjammed
        if not (lo < phi_try < phi_a):
            phi_try = 0.5 * (lo + phi_a)
        if phi_a - phi_try < DPHI_MIN:
            break
        work = pos_a.copy()
        e, hmax, hmean, it = _minimise_at(work, d, base, L, phi_try, max_iter)
        n_min += 1
        n_iter += it
        report("descending", phi_try)
        if e > ENERGY_JAMMED:
            jammed.append((phi_try, hmean, hmax, work))
        else:
            phi_unjammed = phi_try
            # bisect next time: pretend the secant slope is unknown
            jammed.append(jammed[-1])
            jammed[-2] = jammed[-1]
    phi_j, _, hmax, work = jammed[-1]
    s = (phi_j / base) ** (1.0 / 3.0)
    positions = np.empty_like(work)
    positions[perm] = work / s
    d = d_drawn
    Lf = L / s
    positions %= Lf
    positions[positions >= Lf] = 0.0
    box = np.full(3, Lf)
    if not return_info:
        return positions, box
    info = packing_info(positions, box, d)
    info.update(minimisations=n_min, iterations=n_iter)
    return positions, box, info


def contact_pairs(positions: np.ndarray, box: np.ndarray, diameters: np.ndarray | None = None):
    """Overlapping pairs of a packing in a periodic cube.

    Returns (i, j, normal, overlap): (M,) int64, (M,) int64, (M, 3) unit vectors from i to j
    (nearest image), (M,) overlap h_ij = (d_i + d_j)/2 - r_ij > 0 in units of a.
    """
    N = positions.shape[0]
    d = np.ones(N) if diameters is None else np.asarray(diameters, np.float64)
    L = float(box[0])
    pairs = _neighbour_pairs(np.ascontiguousarray(positions, np.float64), 0.5 * d, L, 0.0)
    i, j = pairs[:, 0], pairs[:, 1]
    r = positions[j] - positions[i]
    r -= L * np.rint(r / L)
    dist = np.linalg.norm(r, axis=1)
    overlap = 0.5 * (d[i] + d[j]) - dist
    keep = overlap > 0.0
    return i[keep], j[keep], r[keep] / dist[keep, None], overlap[keep]


def packing_info(positions: np.ndarray, box: np.ndarray, diameters: np.ndarray | None = None) -> dict:
    """Solid fraction, overlaps, contact number and contact fabric of a periodic packing.

    Returns a dict: ``Phi``; ``max_overlap`` and ``mean_overlap`` (units of a); ``contacts``
    (number of overlapping pairs); ``z`` (2 contacts / N); ``fabric`` (3, 3) = <n n> over
    contacts (T1.19)."""
    N = positions.shape[0]
    d = np.ones(N) if diameters is None else np.asarray(diameters, np.float64)
    i, j, n, h = contact_pairs(positions, box, d)
    fabric = (n[:, :, None] * n[:, None, :]).mean(axis=0) if len(h) else np.full((3, 3), np.nan)
    return {
        "Phi": float(np.pi / 6.0 * np.sum(d**3) / np.prod(box)),
        "max_overlap": float(h.max()) if len(h) else 0.0,
        "mean_overlap": float(h.mean()) if len(h) else 0.0,
        "contacts": int(len(h)),
        "z": 2.0 * len(h) / N,
        "fabric": fabric,
    }


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
