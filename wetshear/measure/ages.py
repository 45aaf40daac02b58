"""Contact and bridge ages in strain units (SPEC §1.8).

A sample records the *current* ages of the contacts and bridges present (a census):
``age * gamma_dot`` histogrammed on fixed bins (:data:`AGE_EDGES`) and their means.
For lifetimes with an exponential tail the census of ages decays with the same constant,
so the decay strain is fitted at analysis time on the histograms accumulated over the
steady state (:func:`fit_exponential_tail`, ages > 0.5 strain units), never per sample.

Bond age (used by the clusters): a bridged pair has been joined since its bridge formed,
so its age is ``bridge_age`` when it has a bridge, else ``contact_age``.
"""

from __future__ import annotations

import numpy as np

#: strain bins of the age histograms: 0 ... 10 by 0.1.
AGE_EDGES = np.linspace(0.0, 10.0, 101)
FIT_MIN_AGE = 0.5


def bond_age(pairs) -> np.ndarray:
    """(M,) time since each pair has been joined (NaN when neither contact nor bridge)."""
    ca = np.where(np.asarray(pairs.contact, bool), np.asarray(pairs.contact_age, float), np.nan)
    ba = np.where(np.asarray(pairs.bridge, bool), np.asarray(pairs.bridge_age, float), np.nan)
    return np.where(np.isfinite(ba), ba, ca)


def age_histograms(config, edges: np.ndarray = AGE_EDGES) -> dict[str, np.ndarray | float]:
    """Census of ages in strain units.

    Returns
    -------
    ``contact_age_hist``, ``bridge_age_hist`` : (len(edges) - 1,) counts per grain
    (counts / N, so that samples of equal N add up), ``contact_age_mean``,
    ``bridge_age_mean`` : float (strain units; NaN if none or gamma_dot = 0).
    """
    p = config.pairs
    gd = float(config.shear_rate)
    N = len(config.diameters)
    out = {}
    for name, sel, age in (("contact", p.contact, p.contact_age),
                           ("bridge", p.bridge, p.bridge_age)):
        x = np.asarray(age, float)[np.asarray(sel, bool)] * gd
        x = x[np.isfinite(x)]
        counts, _ = np.histogram(x, bins=edges)
        out[f"{name}_age_hist"] = counts / N
        out[f"{name}_age_mean"] = float(np.mean(x)) if len(x) and gd != 0 else float("nan")
    return out


def fit_exponential_tail(counts: np.ndarray, edges: np.ndarray = AGE_EDGES,
                         min_age: float = FIT_MIN_AGE) -> dict[str, float]:
    """Fit ``counts ∝ exp(-age / tau)`` for bins with centres > ``min_age``.

    Weighted linear least squares on log(counts) over the non-empty bins, weights
    proportional to counts (Poisson: var(log c) = 1/c). The standard error is scaled by the
    reduced chi^2 of the fit, so it does not depend on how the counts are normalized
    (histograms averaged per grain and per sample work as well as raw counts).

    Returns
    -------
    {"tau": decay strain, "tau_err": its standard error, "n_bins": bins used}; NaNs if
    fewer than 3 bins.
    """
    c = np.asarray(counts, float)
    x = 0.5 * (edges[1:] + edges[:-1])
    sel = (x > min_age) & (c > 0)
    if sel.sum() < 3:
        return {"tau": float("nan"), "tau_err": float("nan"), "n_bins": int(sel.sum())}
    X, y, w = x[sel], np.log(c[sel]), c[sel]
    A = np.stack([np.ones_like(X), X], axis=1)
    Aw = A * w[:, None]
    cov = np.linalg.inv(A.T @ Aw)
    coef = cov @ (Aw.T @ y)
    resid = y - A @ coef
    dof = len(X) - 2
    chi2_red = float(np.sum(w * resid**2) / dof) if dof > 0 else 1.0
    slope, slope_err = coef[1], np.sqrt(cov[1, 1] * chi2_red)
    if slope >= 0:
        return {"tau": float("inf"), "tau_err": float("nan"), "n_bins": int(sel.sum())}
    return {"tau": float(-1.0 / slope), "tau_err": float(slope_err / slope**2),
            "n_bins": int(sel.sum())}
