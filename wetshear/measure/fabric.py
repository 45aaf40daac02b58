"""Fabric, force-anisotropy and branch-length-anisotropy tensors (SPEC §1.8, T1.19,
Appendix A).

Fabric: ``F_ab = <n_a n_b>`` over a set of bonds (contacts, or distant bridges), i.e. the
second moment of the direction density E(n) normalized to ``∫ E dOmega = 1``.

Force anisotropy: ``<F^N>_n = <F^N> 𝓕(n)`` is the mean normal force of the bonds
oriented along n; ``𝓕_ab = (1/4pi) ∫ 𝓕(n) n_a n_b dOmega``. Likewise for the branch
length l: ``𝓛_ab`` from ``<l>_n = <l> 𝓛(n)``. Isotropy gives ``δ_ab / 3``.

Estimator (documented choice, ``method="binned"``, the default): each bond contributes
its direction n and -n (the functions are even). The sphere is cut into equal-area bins
(``n_u`` bands of equal width in n_3 times ``n_phi`` sectors in azimuth); in each
non-empty bin b of solid angle ΔΩ the bin mean of ``w n_a n_b`` (w = F^N or l) over its
bonds is taken, and ``𝓦_ab = Σ_b (ΔΩ / 4pi) <w n_a n_b>_b / <w>``. Using each bond's own
direction inside the bin (rather than the bin centre) removes the discretization error of
a pure histogram; bins without bonds contribute nothing (𝓕 is undefined where E = 0).
``method="moment"`` is the first-order weighted-moment estimator
``𝓦_ab = <w n_a n_b>/<w> - F_ab + δ_ab/3``, equal to the binned one to first order in the
anisotropies.

Appendix A expansion of an even function to second order: with
``f_0 = (1/4pi)∫ f`` and deviator ``d_ab = f_ab - f_0 δ_ab / 3``,
``f(n) ≈ f_0 + (15/2) d_ab n_a n_b``, written out in components in :func:`expansion`.
Note: SPEC Appendix A prints the coefficient of ``(3 f_33 - f_0)(3 n_3^2 - 1)`` as 5/8;
the exact second-order projection gives 5/4 (check: f = 1 + c(3 n_3^2 - 1) has
f_33 = 1/3 + 4c/15, so 3 f_33 - f_0 = 4c/5, and the coefficient must be 5/4). We use 5/4;
a test integrates it numerically.
"""

from __future__ import annotations

import numpy as np

from wetshear.measure.blocksum import BLOCK, outer_sum
from wetshear.measure.compute import Compute

N_U = 10
N_PHI = 20


def fabric_tensor(normals: np.ndarray) -> np.ndarray:
    """F_ab = <n_a n_b> (T1.19).

    Parameters
    ----------
    normals : (M, 3) unit vectors

    Returns
    -------
    (3, 3) float64 (NaN if M = 0).
    """
    n = np.asarray(normals, float).reshape(-1, 3)
    if len(n) == 0:
        return np.full((3, 3), np.nan)
    return outer_sum(np.ascontiguousarray(n), np.ascontiguousarray(n), BLOCK) / len(n)


def sphere_bins(normals: np.ndarray, n_u: int = N_U, n_phi: int = N_PHI) -> np.ndarray:
    """(M,) equal-area bin index of each direction (n_3 band * n_phi + azimuth sector)."""
    n = np.asarray(normals, float).reshape(-1, 3)
    iu = np.clip(((n[:, 2] + 1.0) * 0.5 * n_u).astype(np.int64), 0, n_u - 1)
    phi = np.mod(np.arctan2(n[:, 1], n[:, 0]), 2 * np.pi)
    ip = np.clip((phi / (2 * np.pi) * n_phi).astype(np.int64), 0, n_phi - 1)
    return iu * n_phi + ip


def anisotropy_tensor(normals: np.ndarray, weights: np.ndarray, *, method: str = "binned",
                      n_u: int = N_U, n_phi: int = N_PHI) -> np.ndarray:
    """𝓦_ab for the weight w (mean normal force -> 𝓕, mean branch length -> 𝓛).

    Parameters
    ----------
    normals : (M, 3) unit bond directions
    weights : (M,) per-bond quantity (force or length units; only ratios matter)
    method : "binned" (default) or "moment" (module docstring)

    Returns
    -------
    (3, 3) float64, dimensionless, ``δ_ab/3`` for isotropy; NaN if no bond or <w> = 0.
    """
    n = np.asarray(normals, float).reshape(-1, 3)
    w = np.asarray(weights, float).ravel()
    if len(n) == 0 or np.mean(w) == 0:
        return np.full((3, 3), np.nan)
    wm = np.mean(w)
    if method == "moment":
        return (w[:, None] * n).T @ n / len(n) / wm - fabric_tensor(n) + np.eye(3) / 3.0
    if method != "binned":
        raise ValueError(f"unknown anisotropy estimator {method!r}")
    nn = np.concatenate([n, -n])
    ww = np.concatenate([w, w])
    b = sphere_bins(nn, n_u, n_phi)
    nb = n_u * n_phi
    count = np.bincount(b, minlength=nb).astype(float)
    out = np.zeros((3, 3))
    for a in range(3):
        for c in range(a, 3):
            s = np.bincount(b, weights=ww * nn[:, a] * nn[:, c], minlength=nb)
            with np.errstate(invalid="ignore", divide="ignore"):
                m = np.where(count > 0, s / count, 0.0)
            out[a, c] = out[c, a] = m.sum() / nb / wm
    return out


def binned_density(normals: np.ndarray, n_u: int = N_U, n_phi: int = N_PHI):
    """Direction density E(n) (∫E dOmega = 1) histogrammed on the equal-area bins.

    Returns
    -------
    E : (n_u, n_phi) float64 (per steradian)
    centres : (n_u, n_phi, 3) unit vectors at the bin centres.
    """
    n = np.asarray(normals, float).reshape(-1, 3)
    nn = np.concatenate([n, -n])
    b = sphere_bins(nn, n_u, n_phi)
    count = np.bincount(b, minlength=n_u * n_phi).astype(float)
    dOmega = 4 * np.pi / (n_u * n_phi)
    E = (count / len(nn) / dOmega).reshape(n_u, n_phi)
    u = -1.0 + (np.arange(n_u) + 0.5) * 2.0 / n_u
    phi = (np.arange(n_phi) + 0.5) * 2 * np.pi / n_phi
    U, P = np.meshgrid(u, phi, indexing="ij")
    st = np.sqrt(1 - U**2)
    centres = np.stack([st * np.cos(P), st * np.sin(P), U], axis=-1)
    return E, centres


def expansion(f0: float, f: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Second-order Appendix A expansion of an even function on the sphere.

    Parameters
    ----------
    f0 : (1/4pi) ∫ f dOmega
    f : (3, 3) moments f_ab = (1/4pi) ∫ f n_a n_b dOmega
    n : (..., 3) unit vectors

    Returns
    -------
    (...) values ``f0 + (5/4)(3 f33 - f0)(3 n3^2 - 1) + 15 (f13 n1 n3 + f23 n2 n3)
    + (15/4)[(f11 - f22)(n1^2 - n2^2) + 4 f12 n1 n2]`` (= f0 + (15/2) d_ab n_a n_b).
    """
    n = np.asarray(n, float)
    n1, n2, n3 = n[..., 0], n[..., 1], n[..., 2]
    return (f0 + 1.25 * (3 * f[2, 2] - f0) * (3 * n3**2 - 1)
            + 15.0 * (f[0, 2] * n1 * n3 + f[1, 2] * n2 * n3)
            + 3.75 * ((f[0, 0] - f[1, 1]) * (n1**2 - n2**2) + 4 * f[0, 1] * n1 * n2))


class Fabric(Compute):
    """Fabric and anisotropy tensors of contacts (suffix ``_c``) and distant bridges
    (``_d``) of one configuration (freud style).

    Parameters
    ----------
    method : anisotropy estimator, "binned" or "moment".

    After :meth:`compute`: ``fabric_c``, ``fabric_d``, ``force_c``, ``force_d``,
    ``length_c``, ``length_d`` (each (3, 3), dimensionless), ``mean_force_c``,
    ``mean_force_d`` (<F^N>, force units, signed: > 0 repulsive), ``mean_length_c``,
    ``mean_length_d`` (length units).
    """

    def __init__(self, method: str = "binned"):
        self.method = method
        self._r: dict | None = None

    def compute(self, config) -> "Fabric":
        from wetshear.measure.coordination import bond_normal_force

        p = config.pairs
        contact = np.asarray(p.contact, bool)
        distant = np.asarray(p.bridge, bool) & ~contact
        n = p.normal if len(p.i) else np.zeros((0, 3))
        fn = bond_normal_force(p)
        length = np.linalg.norm(p.branch, axis=1) if len(p.i) else np.zeros(0)
        r = {}
        for suffix, sel in (("c", contact), ("d", distant)):
            r["fabric_" + suffix] = fabric_tensor(n[sel])
            r["force_" + suffix] = anisotropy_tensor(n[sel], fn[sel], method=self.method)
            r["length_" + suffix] = anisotropy_tensor(n[sel], length[sel], method=self.method)
            r["mean_force_" + suffix] = float(np.mean(fn[sel])) if sel.any() else float("nan")
            r["mean_length_" + suffix] = float(np.mean(length[sel])) if sel.any() else float("nan")
        self._r = r
        return self

