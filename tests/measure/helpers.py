"""Hand-made configurations for the measurement tests (no engine needed)."""

from __future__ import annotations

import numpy as np

from wetshear.measure.configuration import Configuration, PairData


def le_separation(xi, xj, box, shift):
    """Nearest Lees–Edwards image branch vectors r_j - r_i; (M, 3)."""
    d = np.asarray(xj, float) - np.asarray(xi, float)
    k = np.round(d[:, 1] / box[1])
    d[:, 0] -= k * shift
    d[:, 1] -= k * box[1]
    d[:, 0] -= box[0] * np.round(d[:, 0] / box[0])
    d[:, 2] -= box[2] * np.round(d[:, 2] / box[2])
    return d


def make_pairs(i, j, branch, diameters, *, F0=0.0, D0=0.0, rng=None, bridge_all=True):
    """PairData for given pairs with Hertz-like, capillary, viscous and tangential forces."""
    rng = np.random.default_rng(0) if rng is None else rng
    i = np.asarray(i, np.int64)
    j = np.asarray(j, np.int64)
    branch = np.asarray(branch, float).reshape(-1, 3)
    M = len(i)
    dist = np.linalg.norm(branch, axis=1)
    n = branch / dist[:, None]
    gap = dist - 0.5 * (diameters[i] + diameters[j])
    contact = gap < 0
    bridge = contact | ((gap <= D0) & bridge_all) if F0 > 0 else np.zeros(M, bool)
    ne = np.where(contact, 100.0 * np.abs(gap) ** 1.5 * 1e3, 0.0)
    nv = np.where(contact, 0.1 * rng.standard_normal(M), 0.0)
    cap = np.where(bridge, -F0 * np.where(contact, 1.0, 1.0 - gap / (D0 + 1e-300) * 0.5), 0.0)
    t = rng.standard_normal((M, 3))
    t -= np.einsum("ka,ka->k", t, n)[:, None] * n
    t *= np.where(contact, 0.2 * ne, 0.0)[:, None]
    force = (ne + nv + cap)[:, None] * n + t
    return PairData(i=i, j=j, branch=branch, gap=gap, force=force, force_normal_elastic=ne,
                    force_normal_viscous=nv, force_capillary=cap, force_tangential=t,
                    contact=contact, bridge=bridge,
                    contact_age=np.where(contact, rng.exponential(2.0, M), np.nan),
                    bridge_age=np.where(bridge, rng.exponential(3.0, M), np.nan))


def random_configuration(N=400, Phi=0.5, seed=0, shift_fraction=0.3, F0=0.5, D0=0.1,
                         shear_rate=0.1):
    """A random (overlapping) gas of unit spheres in a Lees–Edwards cell with all pairs
    within D0 listed; forces are made up but consistent with the PairData conventions."""
    rng = np.random.default_rng(seed)
    L = (N * np.pi / 6 / Phi) ** (1 / 3)
    box = np.array([L, L * 1.1, L / 1.1])
    x = rng.random((N, 3)) * box
    d = np.ones(N)
    shift = shift_fraction * box[0]
    ii, jj = np.triu_indices(N, 1)
    br = le_separation(x[ii], x[jj], box, shift)
    gap = np.linalg.norm(br, axis=1) - 1.0
    sel = gap <= D0 + 0.05
    pairs = make_pairs(ii[sel], jj[sel], br[sel], d, F0=F0, D0=D0, rng=rng)
    v = rng.standard_normal((N, 3)) * 0.01
    v[:, 0] += shear_rate * x[:, 1]
    return Configuration(positions=x, velocities=v, diameters=d, masses=np.full(N, np.pi / 6),
                         box=box, shear_rate=shear_rate, image_shift=shift, strain=1.0,
                         time=10.0, pairs=pairs,
                         parameters={"F0": F0, "D0": D0, "V": 1e-3, "P": 1.0})
