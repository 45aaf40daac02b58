"""Constitutive fits on a merged dataset (SPEC §1.10, §2.6).

Every law is fitted by weighted least squares (``scipy.optimize.curve_fit`` with
``sigma`` = the blocking error bars and ``absolute_sigma=True``), so the raw standard errors
(``value_err_raw``) are those the error bars imply, and ``chi2_red`` says whether the law
(and the bars) describe the data: ~1 when they do. Points from several seeds are
independent points.

Fit quality, per point and per law (issue 27, item 5):

* ``pull`` = (y - law(x)) / y_err of every fitted point, at its abscissa ``pull_x`` (the
  rate I or Vi, P* (inf for the dry point), or Phi for the viscosity divergence; for the
  1/Phi laws y is 1/Phi with its propagated error). With honest bars and the right law the
  pulls scatter like standard normal residuals of a fit, sum of squares = chi^2 ~ n - p, so
  their rms is ~sqrt((n - p)/n); a pull of 3 names the point that does not fit.
* ``value_err`` = ``value_err_raw`` x ``err_scale``, ``err_scale = sqrt(chi2_red)`` when
  chi2_red > 1 and 1 otherwise (the Birge ratio, the Particle Data Group's scale factor):
  when the points scatter more than their bars say (the blocking bars of a slow variable
  are too small, or the law is not quite right), the errors the scatter implies are
  reported rather than those of the too-small bars; ``cov`` is scaled by ``err_scale^2``
  likewise (it feeds the yield locus). Never scaled down: with chi2_red < 1 a few points
  may just scatter little. With correct bars the scaled errors are slightly conservative
  (tests/analysis/test_fits.py measures the coverage of both).

Laws (``law`` name: parameters):

* ``mu_I``: mu*(I) = mu0 + c I^alpha (T2.12), per P* (and any other axis);
* ``Phi_I``: 1/Phi(I) = 1/Phi0 + e I^nu (T2.12), fitted on 1/Phi with the propagated error
  Phi_err/Phi^2, in the parameter 1/Phi0 (>= 1), reported as Phi0 with the transformed
  covariance;
* ``mu_Pstar``: mu* = mu_inf + B P*^-beta and ``Phi_Pstar``: Phi = Phi_inf - C P*^-lambda
  (T2.13) on the points at the smallest I available for each P* (recorded as ``I_used``);
  the dry runs (P* = inf) are the asymptote points (P*^-beta = 0);
* yield locus (T2.29), stress unit F0/a^2 (so sigma = P* for a run at P*):
  tau(sigma) = mu_inf sigma + B sigma^(1-beta); apparent Coulomb cohesion from the secant
  through sigma and 2 sigma: c(sigma) = 2 tau(sigma) - tau(2 sigma) = B sigma^(1-beta)
  (2 - 2^(1-beta)) and secant friction (tau(2 sigma) - tau(sigma))/sigma, errors propagated
  from the fit covariance;
* suspensions (rate axis ``Vi``): ``mu_Vi``: mu*(Vi) = mu0 + c Vi^alpha, ``Phi_Vi``:
  1/Phi = 1/Phi0 + e Vi^nu, and the viscosity divergence ``eta_Phi``:
  eta/eta0 = A (1 - Phi/Phi_star)^-alpha_eta (T1.56), fitted on ln(eta/eta0) with the
  effective variance (eta_err/eta)^2 + (alpha_eta Phi_err/(Phi_star - Phi))^2 so the error
  of Phi counts too (one refinement pass).

Exponents are bounded to (0, 10) (the laws are written with positive exponents); a fit with
fewer points than parameters, or one that does not converge, gives NaN and a ``message``
instead of raising. Localized runs (``localized == 1``) are excluded unless asked, and so
are runs whose steady window still drifts (``drifting == 1``: the drift test of
:mod:`wetshear.statistics.steady`; ``include_drifting`` / ``analyse --include-drifting``
uses them), and runs whose packing ordered (``ordered == 1``, Q6 above
:data:`wetshear.measure.order.ORDERED_Q6`; ``include_ordered`` / ``--include-ordered``); with ``include_no_plateau=False`` (``analyse --exclude-no-plateau``) also,
per variable, the values whose blocking curve reached no plateau (``<var>_plateau == 0``:
the bar is extrapolated, not converged; fitted by default, see
:mod:`wetshear.statistics.selection` for the measurement behind that default).
Results older than a flag (NaN) are fitted. With
several seeds per grid point the fits use the replica-combined points of
:mod:`wetshear.analysis.replicas` (mean; error = max(propagated, between-replica)), one
point per grid point, after those masks.

Result layout (PRODUCT.md): each fit group is an ``xarray.Dataset`` with a ``param``
dimension and the variables ``value``, ``value_err``, ``value_err_raw``, ``err_scale``,
``chi2_red``, ``n_points`` (per parameter, repeated for the parameters of one law), ``cov``
(param x param_j, block diagonal per law, scaled), the coordinate ``law(param)`` and
``message``; ``pull`` and ``pull_x`` over (``fit_law``, ``point``), NaN-padded, points in
increasing ``pull_x``; its other dimensions are the campaign axes the law is fitted at
(e.g. ``Pstar``).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import xarray as xr
from scipy.optimize import curve_fit

from wetshear.analysis.merge import (
    apply_cf,
    auxiliary_to_labels,
    labels_to_auxiliary,
    netcdf_encoding,
)
from wetshear.analysis.replicas import combined_for_fits
from wetshear.atomic import atomic_path, dumps, jsonable, write_bytes
from wetshear.statistics.selection import INCLUDE_NO_PLATEAU, excluded

log = logging.getLogger(__name__)

EXPONENT_BOUNDS = (1e-3, 10.0)
#: the variables the laws are fitted to (masked per run by :func:`_usable`)
FITTED = ("mu", "Phi", "eta_r")


# -- one weighted fit -----------------------------------------------------------------------
@dataclass
class FitResult:
    """One fitted law: values, standard errors, covariance, reduced chi^2, points used."""

    law: str
    params: tuple[str, ...]
    value: np.ndarray
    err: np.ndarray  # err_raw x err_scale (module docstring)
    cov: np.ndarray  # scaled by err_scale^2
    chi2_red: float
    n_points: int
    message: str = ""  # why the fit gave NaN, or which parameter sits at its bound
    x: np.ndarray = field(default_factory=lambda: np.empty(0))  # abscissa of the points used
    y: np.ndarray = field(default_factory=lambda: np.empty(0))
    y_err: np.ndarray = field(default_factory=lambda: np.empty(0))
    pull: np.ndarray = field(default_factory=lambda: np.empty(0))  # (y - law(x)) / y_err
    err_scale: float = 1.0  # sqrt(chi2_red) when chi2_red > 1, else 1

    @classmethod
    def failed(cls, law: str, params: Sequence[str], n_points: int, message: str) -> "FitResult":
        p = len(params)
        return cls(law, tuple(params), np.full(p, np.nan), np.full(p, np.nan),
                   np.full((p, p), np.nan), math.nan, int(n_points), message,
                   err_scale=math.nan)

    @property
    def err_raw(self) -> np.ndarray:
        """Standard errors the error bars alone imply (before the chi2_red scaling)."""
        return self.err / self.err_scale

    @property
    def ok(self) -> bool:
        return not self.message and bool(np.isfinite(self.value).all())

    def as_dict(self) -> dict[str, float]:
        return dict(zip(self.params, self.value.tolist(), strict=False))


def _select(x, y, err) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x, y, err = (np.asarray(a, dtype=float).ravel() for a in (x, y, err))
    keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(err) & (err > 0)
    return x[keep], y[keep], err[keep]


def weighted_fit(law: str, model: Callable, x, y, err, p0: Sequence[float],
                 params: Sequence[str], bounds=(-np.inf, np.inf)) -> FitResult:
    """Weighted least-squares fit of ``model(x, *p)`` to ``y`` ± ``err``.

    Parameters
    ----------
    x, y, err : array_like, shape (n,)
        Abscissa, data and their standard errors; points with a non-finite entry or a
        non-positive error are dropped (a point without an error bar cannot be weighted).
    p0 : initial parameters; params : their names; bounds : as for ``curve_fit``.

    Returns
    -------
    FitResult
        ``err_raw`` = sqrt(diag(pcov)) with ``absolute_sigma=True``; ``chi2_red`` =
        chi^2/(n - p) (NaN when n = p); ``err`` = ``err_raw`` x ``err_scale`` and ``cov`` =
        pcov x ``err_scale``^2 with ``err_scale = sqrt(max(chi2_red, 1))`` (1 when chi2_red
        is NaN); ``pull`` = (y - model(x))/err per point; NaN values and a message when
        n < p or the fit fails.
    """
    x, y, err = _select(x, y, err)
    n, p = x.size, len(params)
    if n < p:
        return FitResult.failed(law, params, n, f"{n} usable point(s) for {p} parameters")
    try:
        popt, pcov = curve_fit(model, x, y, p0=p0, sigma=err, absolute_sigma=True,
                               bounds=bounds, maxfev=20000)
    except (RuntimeError, ValueError) as exc:
        return FitResult.failed(law, params, n, f"fit did not converge ({exc})")
    resid = (y - model(x, *popt)) / err
    chi2_red = float(resid @ resid / (n - p)) if n > p else math.nan
    # the Birge ratio: errors of the scatter when the points scatter more than their bars
    scale = math.sqrt(chi2_red) if np.isfinite(chi2_red) and chi2_red > 1.0 else 1.0
    pcov = np.asarray(pcov, float) * scale**2
    perr = np.sqrt(np.clip(np.diag(pcov), 0.0, np.inf))
    # a parameter stuck at a bound is ill-determined by the data: keep it, but say so
    lo, hi = (np.broadcast_to(np.asarray(b, float), popt.shape) for b in bounds)
    at = [f"{name} at its bound {b:g}" for name, v, l, h in zip(params, popt, lo, hi, strict=False)
          for b in (l, h) if np.isfinite(b) and abs(v - b) <= 1e-6 * max(1.0, abs(b))]
    return FitResult(law, tuple(params), np.asarray(popt, float), perr, pcov,
                     chi2_red, n, "; ".join(at), x, y, err, resid, scale)


def _offset_power_guess(x, y, err, sign: float = 1.0) -> tuple[float, float, float]:
    """Start values (a, b, p) of y = a + b x^p: for each exponent on a grid, (a, b) by linear
    weighted least squares; the exponent with the smallest chi^2 wins."""
    best = (float(np.median(y)), 0.0, 1.0, np.inf)
    w = 1.0 / err**2
    for p in np.linspace(0.1, 3.0, 30):
        X = np.column_stack([np.ones_like(x), x**p])
        A = X.T @ (X * w[:, None])
        if np.linalg.cond(A) > 1e14:
            continue
        a, b = np.linalg.solve(A, X.T @ (w * y))
        chi2 = float(w @ (y - a - b * x**p) ** 2)
        if chi2 < best[3]:
            best = (a, b, p, chi2)
    return best[0], best[1], best[2]


# -- the laws ------------------------------------------------------------------------------
def _mu_rate(x, mu0, c, alpha):
    return mu0 + c * x**alpha


def _mu_pstar(s, mu_inf, B, beta):
    # s = 1/P* (0 for dry runs): mu_inf + B P*^-beta
    return mu_inf + B * s**beta


def _phi_pstar(s, Phi_inf, C, lam):
    return Phi_inf - C * s**lam


def fit_mu_rate(rate, mu, mu_err, law: str = "mu_I") -> FitResult:
    """mu*(I) = mu0 + c I^alpha (T2.12); ``rate`` = I (or Vi for suspensions), shape (n,)."""
    x, y, e = _select(rate, mu, mu_err)
    if x.size < 3:
        return FitResult.failed(law, ("mu0", "c", "alpha"), x.size, f"{x.size} usable point(s) for 3 parameters")
    a, b, p = _offset_power_guess(x, y, e)
    return weighted_fit(law, _mu_rate, x, y, e, (a, b, np.clip(p, *EXPONENT_BOUNDS)), ("mu0", "c", "alpha"),
                        bounds=([-np.inf, -np.inf, EXPONENT_BOUNDS[0]], [np.inf, np.inf, EXPONENT_BOUNDS[1]]))


def fit_phi_rate(rate, Phi, Phi_err, law: str = "Phi_I") -> FitResult:
    """1/Phi(I) = 1/Phi0 + e I^nu (T2.12), fitted on 1/Phi ± Phi_err/Phi^2."""
    Phi, Phi_err = np.asarray(Phi, float).ravel(), np.asarray(Phi_err, float).ravel()
    y, ye = 1.0 / Phi, Phi_err / Phi**2
    x, y, ye = _select(rate, y, ye)
    if x.size < 3:
        return FitResult.failed(law, ("Phi0", "e", "nu"), x.size, f"{x.size} usable point(s) for 3 parameters")
    a, b, p = _offset_power_guess(x, y, ye)
    a = a if a > 1.0 else float(np.min(y))
    # fitted in 1/Phi0 (linear in the model, so its error is well defined even when the
    # data barely constrain it), then Phi0 = 1/(1/Phi0) with the covariance transformed by
    # the Jacobian diag(-Phi0^2, 1, 1); the bound 1/Phi0 >= 1 is Phi0 <= 1.
    r = weighted_fit(law, _mu_rate, x, y, ye, (max(a, 1.0 + 1e-6), b, np.clip(p, *EXPONENT_BOUNDS)),
                     ("inv_Phi0", "e", "nu"),
                     bounds=([1.0, -np.inf, EXPONENT_BOUNDS[0]], [np.inf, np.inf, EXPONENT_BOUNDS[1]]))
    if not np.isfinite(r.value).all():
        return FitResult.failed(law, ("Phi0", "e", "nu"), r.n_points, r.message)
    J = np.diag([-1.0 / r.value[0] ** 2, 1.0, 1.0])
    cov = J @ r.cov @ J.T
    value = np.array([1.0 / r.value[0], r.value[1], r.value[2]])
    return FitResult(law, ("Phi0", "e", "nu"), value, np.sqrt(np.clip(np.diag(cov), 0, np.inf)), cov,
                     r.chi2_red, r.n_points, r.message.replace("inv_Phi0 at its bound 1", "Phi0 at its bound 1"),
                     r.x, r.y, r.y_err, r.pull, r.err_scale)


def _on_pstar(r: FitResult) -> FitResult:
    """A P* law's points at their P* (fitted on s = 1/P*; s = 0, the dry point, is inf)."""
    with np.errstate(divide="ignore"):
        r.x = np.where(r.x == 0, np.inf, 1.0 / r.x) if r.x.size else r.x
    return r


def fit_mu_pstar(Pstar, mu, mu_err) -> FitResult:
    """mu* = mu_inf + B P*^-beta (T2.13); P* = inf allowed (the dry asymptote point)."""
    s = 1.0 / np.asarray(Pstar, float).ravel()
    x, y, e = _select(s, mu, mu_err)
    if x.size < 3:
        return FitResult.failed("mu_Pstar", ("mu_inf", "B", "beta"), x.size,
                                f"{x.size} usable point(s) for 3 parameters")
    a, b, p = _offset_power_guess(x, y, e)
    return _on_pstar(weighted_fit("mu_Pstar", _mu_pstar, x, y, e, (a, b, np.clip(p, *EXPONENT_BOUNDS)),
                                  ("mu_inf", "B", "beta"),
                                  bounds=([-np.inf, -np.inf, EXPONENT_BOUNDS[0]],
                                          [np.inf, np.inf, EXPONENT_BOUNDS[1]])))


def fit_phi_pstar(Pstar, Phi, Phi_err) -> FitResult:
    """Phi = Phi_inf - C P*^-lambda (T2.13); P* = inf allowed."""
    s = 1.0 / np.asarray(Pstar, float).ravel()
    x, y, e = _select(s, Phi, Phi_err)
    if x.size < 3:
        return FitResult.failed("Phi_Pstar", ("Phi_inf", "C", "lambda"), x.size,
                                f"{x.size} usable point(s) for 3 parameters")
    a, b, p = _offset_power_guess(x, y, e)
    return _on_pstar(weighted_fit("Phi_Pstar", _phi_pstar, x, y, e, (a, -b, np.clip(p, *EXPONENT_BOUNDS)),
                                  ("Phi_inf", "C", "lambda"),
                                  bounds=([-np.inf, -np.inf, EXPONENT_BOUNDS[0]],
                                          [np.inf, np.inf, EXPONENT_BOUNDS[1]])))


def _ln_eta_divergence(Phi, A, Phi_star, alpha_eta):
    return np.log(A) - alpha_eta * np.log1p(-Phi / Phi_star)


def fit_viscosity_divergence(Phi, Phi_err, eta_r, eta_r_err) -> FitResult:
    """eta/eta0 = A (1 - Phi/Phi_star)^-alpha_eta (T1.56), fitted on ln(eta/eta0).

    The error of Phi enters through the effective variance
    sigma^2 = (eta_err/eta)^2 + (d ln eta/d Phi)^2 Phi_err^2 (one refinement pass)."""
    Phi, Phi_err, eta_r, eta_r_err = (np.asarray(a, float).ravel() for a in (Phi, Phi_err, eta_r, eta_r_err))
    keep = np.isfinite(Phi) & np.isfinite(eta_r) & (eta_r > 0) & np.isfinite(eta_r_err) & (eta_r_err > 0)
    Phi, Phi_err, eta_r, eta_r_err = Phi[keep], np.nan_to_num(Phi_err[keep]), eta_r[keep], eta_r_err[keep]
    names = ("A", "Phi_star", "alpha_eta")
    if Phi.size < 3:
        return FitResult.failed("eta_Phi", names, Phi.size, f"{Phi.size} usable point(s) for 3 parameters")
    y, ye = np.log(eta_r), eta_r_err / eta_r
    # start: Phi_star on a grid above max(Phi), (ln A, alpha) linear
    best = (1.0, Phi.max() + 0.02, 2.0, np.inf)
    w = 1.0 / ye**2
    for ps in Phi.max() + np.geomspace(1e-3, 0.3, 40):
        X = np.column_stack([np.ones_like(Phi), -np.log1p(-Phi / ps)])
        lnA, alpha = np.linalg.solve(X.T @ (X * w[:, None]), X.T @ (w * y))
        chi2 = float(w @ (y - X @ [lnA, alpha]) ** 2)
        if chi2 < best[3] and alpha > 0:
            best = (math.exp(lnA), ps, alpha, chi2)
    bounds = ([1e-12, Phi.max() * (1 + 1e-9), EXPONENT_BOUNDS[0]], [np.inf, 1.0, EXPONENT_BOUNDS[1]])
    p0 = [best[0], min(best[1], 0.999), np.clip(best[2], *EXPONENT_BOUNDS)]
    sigma = ye
    res = None
    for _ in range(2):
        res = weighted_fit("eta_Phi", _ln_eta_divergence, Phi, y, sigma, p0, names, bounds=bounds)
        if not res.ok:
            return res
        _, ps, alpha = res.value
        sigma = np.sqrt(ye**2 + (alpha * Phi_err / (ps - Phi)) ** 2)
        p0 = res.value
    return res


# -- on datasets -----------------------------------------------------------------------------
def _usable(ds: xr.Dataset, include_localized: bool, include_drifting: bool = False,
            include_no_plateau: bool = INCLUDE_NO_PLATEAU, include_ordered: bool = False
            ) -> xr.Dataset:
    """``ds`` with the values (and errors) of the fitted variables masked (NaN) in the runs
    :func:`wetshear.statistics.selection.exclusions` leaves out: localized unless
    ``include_localized``, drifting unless ``include_drifting``, ordered unless
    ``include_ordered``, without a blocking plateau
    of that variable when ``include_no_plateau`` is False."""
    out = ds.copy()
    for name in FITTED:
        if name not in out:
            continue
        drop = excluded(ds, name, include_localized=include_localized,
                        include_drifting=include_drifting, include_ordered=include_ordered,
                        include_no_plateau=include_no_plateau)
        if bool(drop.any()):
            for var in (name, f"{name}_err"):
                if var in out:
                    out[var] = out[var].where(~drop)
    return out


def _group_dims(da: xr.DataArray, exclude: Sequence[str]) -> list[str]:
    return [d for d in da.dims if d not in exclude and d != "seed"]


def _iter_groups(da: xr.DataArray, dims: Sequence[str]):
    """Yield (coords dict, selection) over the cartesian product of ``dims``."""
    import itertools

    values = [da[d].values for d in dims]
    for combo in itertools.product(*values):
        sel = dict(zip(dims, combo, strict=False))
        yield sel


def _results_to_dataset(results: list[tuple[dict, list[FitResult]]], group_dims: Sequence[str],
                        coords: dict[str, np.ndarray], attrs: dict | None = None) -> xr.Dataset:
    """Stack fit results (one list of laws per group point) into the PRODUCT.md layout."""
    if not results:
        return xr.Dataset(attrs=attrs or {})
    laws = results[0][1]
    param = [p for r in laws for p in r.params]
    law_of = [r.law for r in laws for _ in r.params]
    shape = tuple(len(coords[d]) for d in group_dims)
    P = len(param)
    value = np.full(shape + (P,), np.nan)
    err = np.full(shape + (P,), np.nan)
    scale = np.full(shape + (P,), np.nan)
    chi2 = np.full(shape + (P,), np.nan)
    npts = np.zeros(shape + (P,), dtype=int)
    cov = np.full(shape + (P, P), np.nan)
    msg = np.full(shape + (P,), "", dtype=object)
    law_names = [r.law for r in laws]
    n_max = max([1] + [r.pull.size for _, fits in results for r in fits])
    pull = np.full(shape + (len(laws), n_max), np.nan)
    pull_x = np.full(shape + (len(laws), n_max), np.nan)
    for sel, fits in results:
        idx = tuple(int(np.flatnonzero(_same(coords[d], sel[d]))[0]) for d in group_dims)
        k = 0
        for j, r in enumerate(fits):
            n = len(r.params)
            value[idx + (slice(k, k + n),)] = r.value
            err[idx + (slice(k, k + n),)] = r.err
            scale[idx + (slice(k, k + n),)] = r.err_scale
            chi2[idx + (slice(k, k + n),)] = r.chi2_red
            npts[idx + (slice(k, k + n),)] = r.n_points
            cov[idx + (slice(k, k + n), slice(k, k + n))] = r.cov
            msg[idx + (slice(k, k + n),)] = r.message
            if r.pull.size:
                order = np.argsort(r.x, kind="stable")
                pull[idx + (j, slice(0, r.pull.size))] = r.pull[order]
                pull_x[idx + (j, slice(0, r.pull.size))] = r.x[order]
            k += n
    dims = tuple(group_dims) + ("param",)
    pdims = tuple(group_dims) + ("fit_law", "point")
    with np.errstate(invalid="ignore"):
        err_raw = err / scale
    ds = xr.Dataset(
        {"value": (dims, value, {"long_name": "fitted parameter value", "units": "1",
                                 "ancillary_variables": "value_err value_err_raw err_scale chi2_red n_points message"}),
         "value_err": (dims, err, {"long_name": "standard error: value_err_raw x err_scale (scaled by "
                                                "sqrt(chi2_red) when chi2_red > 1)", "units": "1"}),
         "value_err_raw": (dims, err_raw, {"long_name": "standard error the error bars imply (absolute_sigma, "
                                                        "not scaled by chi2_red)", "units": "1"}),
         "err_scale": (dims, scale, {"long_name": "error scale factor sqrt(max(chi2_red, 1)) of the law "
                                                  "(1 when chi2_red is NaN)", "units": "1"}),
         "chi2_red": (dims, chi2, {"long_name": "reduced chi^2 of the law the parameter belongs to (NaN: no degree of freedom)",
                                  "units": "1"}),
         "n_points": (dims, npts, {"long_name": "points used by the fit", "units": "1"}),
         "cov": (dims + ("param_j",), cov, {"long_name": "covariance of the parameters (block diagonal per law, "
                                                        "scaled by err_scale^2)", "units": "1"}),
         "message": (dims, msg.astype(str), {"long_name": "why a fit gave NaN, or a parameter at its bound (empty when fine)"}),
         "pull": (pdims, pull, {"long_name": "pull (y - law(x))/y_err of each fitted point (NaN: padding)",
                                "units": "1", "ancillary_variables": "pull_x"}),
         "pull_x": (pdims, pull_x, {"long_name": "abscissa of each fitted point (I or Vi; P*, inf = dry; Phi "
                                                 "for eta_Phi), increasing", "units": "1"})},
        coords={**{d: coords[d] for d in group_dims},
                "param": ("param", param, {"long_name": "fitted parameter (all dimensionless)"}),
                "param_j": ("param_j", param, {"long_name": "fitted parameter (second index of cov)"}),
                "law": ("param", law_of, {"long_name": "law the parameter belongs to"}),
                "fit_law": ("fit_law", law_names, {"long_name": "law the pulls belong to"})},
        attrs=attrs or {})
    return ds


def _same(coord: np.ndarray, v) -> np.ndarray:
    if np.asarray(coord).dtype.kind == "f":
        return (coord == v) | (np.isclose(coord, v, rtol=1e-12) & np.isfinite(coord))
    return coord == v


def fit_rate_laws(ds: xr.Dataset, rate: str = "I", include_localized: bool = False, *,
                  include_drifting: bool = False, include_no_plateau: bool = INCLUDE_NO_PLATEAU,
                  include_ordered: bool = False) -> xr.Dataset:
    """mu*(rate) and 1/Phi(rate) laws at each point of the other axes (e.g. per P*).

    Parameters
    ----------
    ds : merged dataset with ``mu``, ``mu_err``, ``Phi``, ``Phi_err`` over ``rate``.
    rate : ``I`` (dem, laws ``mu_I``/``Phi_I``) or ``Vi`` (suspension, ``mu_Vi``/``Phi_Vi``).

    Returns
    -------
    xarray.Dataset with dims (other axes..., param), param = mu0, c, alpha, Phi0, e, nu.
    """
    if rate not in ds.dims or "mu" not in ds:
        return xr.Dataset(attrs={"message": f"no '{rate}' axis or no mu in the dataset"})
    ds = combined_for_fits(_usable(ds, include_localized, include_drifting, include_no_plateau,
                                     include_ordered))
    gdims = _group_dims(ds["mu"], [rate])
    results = []
    for sel in _iter_groups(ds["mu"], gdims):
        sub = ds.sel(sel)
        x = xr.broadcast(sub[rate], sub["mu"])[0].values
        mu = fit_mu_rate(x, sub["mu"].values, sub["mu_err"].values, law=f"mu_{rate}")
        phi = fit_phi_rate(x, sub["Phi"].values, sub["Phi_err"].values, law=f"Phi_{rate}") \
            if "Phi" in sub else FitResult.failed(f"Phi_{rate}", ("Phi0", "e", "nu"), 0, "no Phi")
        for r in (mu, phi):
            if r.message:
                log.info("fit %s at %s: %s", r.law, sel, r.message)
        results.append((sel, [mu, phi]))
    coords = {d: ds[d].values for d in gdims}
    return _results_to_dataset(results, gdims, coords, {
        "laws": f"mu*({rate}) = mu0 + c {rate}^alpha; 1/Phi({rate}) = 1/Phi0 + e {rate}^nu (SPEC 1.10, T2.12)",
        "rate_axis": rate, "include_localized": int(include_localized),
        "include_drifting": int(include_drifting),
        "include_ordered": int(include_ordered),
        "include_no_plateau": int(include_no_plateau)})


def fit_quasistatic(ds: xr.Dataset, include_localized: bool = False, *,
                    include_drifting: bool = False, include_no_plateau: bool = INCLUDE_NO_PLATEAU,
                    include_ordered: bool = False) -> xr.Dataset:
    """mu* = mu_inf + B P*^-beta and Phi = Phi_inf - C P*^-lambda (T2.13) at the smallest
    I available for each P* (``I_used``, recorded), at each point of the other axes."""
    if "Pstar" not in ds.dims or "I" not in ds.dims or "mu" not in ds:
        return xr.Dataset(attrs={"message": "needs I and Pstar axes"})
    ds = combined_for_fits(_usable(ds, include_localized, include_drifting, include_no_plateau,
                                     include_ordered))
    gdims = _group_dims(ds["mu"], ["I", "Pstar"])
    results = []
    i_used = np.full(tuple(ds.sizes[d] for d in gdims) + (ds.sizes["Pstar"],), np.nan)
    for gi, sel in enumerate(_iter_groups(ds["mu"], gdims)):
        sub = ds.sel(sel)
        ps, mu, mue, phi, phie = [], [], [], [], []
        for k, p in enumerate(sub["Pstar"].values):
            s = sub.sel(Pstar=p)
            good = np.isfinite(s["mu"]) & np.isfinite(s["mu_err"]) & np.isfinite(s["Phi"])
            good_I = good.any([d for d in good.dims if d != "I"]) if good.ndim > 1 else good
            if not bool(good_I.any()):
                continue
            i_min = float(s["I"].values[np.flatnonzero(good_I.values)[0]])
            at = s.sel(I=i_min)
            n = int(np.size(at["mu"].values))
            ps += [p] * n
            mu += list(np.ravel(at["mu"].values))
            mue += list(np.ravel(at["mu_err"].values))
            phi += list(np.ravel(at["Phi"].values))
            phie += list(np.ravel(at["Phi_err"].values))
            i_used[np.unravel_index(gi, i_used.shape[:-1]) + (k,)] = i_min
        r1, r2 = fit_mu_pstar(ps, mu, mue), fit_phi_pstar(ps, phi, phie)
        for r in (r1, r2):
            if r.message:
                log.info("fit %s at %s: %s", r.law, sel, r.message)
        results.append((sel, [r1, r2]))
    coords = {d: ds[d].values for d in gdims}
    out = _results_to_dataset(results, gdims, coords, {
        "laws": "mu* = mu_inf + B Pstar^-beta; Phi = Phi_inf - C Pstar^-lambda at the smallest I (SPEC 1.10, T2.13)",
        "include_localized": int(include_localized),
        "include_drifting": int(include_drifting),
        "include_ordered": int(include_ordered),
        "include_no_plateau": int(include_no_plateau)})
    out["I_used"] = xr.DataArray(i_used, dims=tuple(gdims) + ("Pstar",),
                                 coords={"Pstar": ds["Pstar"].values},
                                 attrs={"long_name": "inertial number of the point used per P*", "units": "1"})
    return out


def yield_locus(quasistatic: xr.Dataset, sigma=None) -> xr.Dataset:
    """Yield locus tau(sigma) = mu_inf sigma + B sigma^(1-beta) (T2.29), stress unit F0/a^2,
    and the apparent Coulomb cohesion / friction of the secant through sigma and 2 sigma.

    Parameters
    ----------
    quasistatic : output of :func:`fit_quasistatic`.
    sigma : array_like, optional
        Normal stresses (F0/a^2); default 0.1 ... 100 (log spaced, 31 values).

    Returns
    -------
    xarray.Dataset over (other axes..., sigma): ``tau``, ``cohesion``, ``friction_secant``
    each with ``_err`` (linear propagation of the fit covariance).
    """
    sigma = np.geomspace(0.1, 100.0, 31) if sigma is None else np.asarray(sigma, float)
    if "value" not in quasistatic or "mu_inf" not in quasistatic["param"].values:
        return xr.Dataset(attrs={"message": "no quasi-static fit"})
    q = quasistatic.sel(param=["mu_inf", "B", "beta"], param_j=["mu_inf", "B", "beta"])
    gdims = [d for d in q["value"].dims if d != "param"]
    shape = tuple(q.sizes[d] for d in gdims)
    out = {k: np.full(shape + (sigma.size,), np.nan) for k in
           ("tau", "tau_err", "cohesion", "cohesion_err", "friction_secant", "friction_secant_err")}
    for idx in np.ndindex(*shape) if shape else [()]:
        isel = dict(zip(gdims, idx, strict=False))
        p = q["value"].isel(isel).values
        C = q["cov"].isel(isel).values
        if not np.isfinite(p).all():
            continue
        mu_inf, B, beta = p
        s = sigma
        tau = mu_inf * s + B * s ** (1 - beta)
        # d/d(mu_inf, B, beta)
        J_tau = np.stack([s, s ** (1 - beta), -B * s ** (1 - beta) * np.log(s)], axis=-1)
        k = 2.0 - 2.0 ** (1 - beta)
        coh = B * s ** (1 - beta) * k
        J_coh = np.stack([np.zeros_like(s), s ** (1 - beta) * k,
                          B * s ** (1 - beta) * (-np.log(s) * k + 2.0 ** (1 - beta) * math.log(2.0))], axis=-1)
        fr = mu_inf + B * s ** (-beta) * (2.0 ** (1 - beta) - 1.0)
        J_fr = np.stack([np.ones_like(s), s ** (-beta) * (2.0 ** (1 - beta) - 1.0),
                         B * s ** (-beta) * (-np.log(s) * (2.0 ** (1 - beta) - 1.0) - 2.0 ** (1 - beta) * math.log(2.0))],
                        axis=-1)
        for name, val, J in (("tau", tau, J_tau), ("cohesion", coh, J_coh), ("friction_secant", fr, J_fr)):
            out[name][idx] = val
            out[f"{name}_err"][idx] = np.sqrt(np.clip(np.einsum("si,ij,sj->s", J, C, J), 0, np.inf))
    dims = tuple(gdims) + ("sigma",)
    long = {"tau": "shear stress on the yield locus (T2.29)",
            "cohesion": "apparent Coulomb cohesion, secant through sigma and 2 sigma",
            "friction_secant": "apparent Coulomb friction, secant through sigma and 2 sigma"}
    units = {"tau": "F0/a^2", "cohesion": "F0/a^2", "friction_secant": "1"}
    data = {}
    for name, arr in out.items():
        base = name.removesuffix("_err")
        data[name] = (dims, arr, {"long_name": long[base] + (" (standard error)" if name.endswith("_err") else ""),
                                  "units": units[base]})
    return xr.Dataset(data, coords={**{d: q[d].values for d in gdims},
                                    "sigma": ("sigma", sigma, {"long_name": "normal stress", "units": "F0/a^2"})},
                      attrs={"law": "tau = mu_inf sigma + B sigma^(1-beta) (SPEC 1.10, T2.29)"})


def fit_divergence(ds: xr.Dataset, include_localized: bool = False, *,
                   include_drifting: bool = False, include_no_plateau: bool = INCLUDE_NO_PLATEAU,
                   include_ordered: bool = False) -> xr.Dataset:
    """eta/eta0 = A (1 - Phi/Phi_star)^-alpha_eta over all Vi (at each point of other axes)."""
    if "eta_r" not in ds or "Phi" not in ds or "Vi" not in ds.dims:
        return xr.Dataset(attrs={"message": "needs eta_r, Phi and a Vi axis"})
    ds = combined_for_fits(_usable(ds, include_localized, include_drifting, include_no_plateau,
                                     include_ordered))
    gdims = _group_dims(ds["eta_r"], ["Vi"])
    results = []
    for sel in _iter_groups(ds["eta_r"], gdims):
        sub = ds.sel(sel)
        r = fit_viscosity_divergence(sub["Phi"].values, sub["Phi_err"].values,
                                     sub["eta_r"].values, sub["eta_r_err"].values)
        if r.message:
            log.info("fit %s at %s: %s", r.law, sel, r.message)
        results.append((sel, [r]))
    return _results_to_dataset(results, gdims, {d: ds[d].values for d in gdims}, {
        "law": "eta/eta0 = A (1 - Phi/Phi_star)^-alpha_eta (SPEC 2.6, T1.56), fitted on ln(eta/eta0)",
        "include_localized": int(include_localized), "include_drifting": int(include_drifting),
        "include_ordered": int(include_ordered),
        "include_no_plateau": int(include_no_plateau)})


def fit_campaign(ds: xr.Dataset, include_localized: bool = False, *,
                 include_drifting: bool = False, include_no_plateau: bool = INCLUDE_NO_PLATEAU,
                 include_ordered: bool = False) -> dict[str, xr.Dataset]:
    """All fits that the dataset supports: ``rate`` (per P*: mu_I, Phi_I; or mu_Vi, Phi_Vi),
    ``quasistatic`` and ``yield_locus`` (dem with a P* axis), ``divergence`` (suspension)."""
    fits: dict[str, xr.Dataset] = {}
    rate = "Vi" if "Vi" in ds.dims else "I"
    if rate in ds.dims and ds.sizes[rate] > 1:
        fits["rate"] = fit_rate_laws(ds, rate, include_localized,
                                     include_drifting=include_drifting,
                                     include_no_plateau=include_no_plateau,
                                     include_ordered=include_ordered)
    if "Pstar" in ds.dims and "I" in ds.dims and ds.sizes["Pstar"] > 1:
        qs = fit_quasistatic(ds, include_localized, include_drifting=include_drifting,
                             include_no_plateau=include_no_plateau,
                             include_ordered=include_ordered)
        fits["quasistatic"] = qs
        finite = ds["Pstar"].values[np.isfinite(ds["Pstar"].values)]
        sigma = np.unique(np.concatenate([finite, np.geomspace(0.1, 100.0, 31)]))
        fits["yield_locus"] = yield_locus(qs, sigma)
    if rate == "Vi":
        fits["divergence"] = fit_divergence(ds, include_localized,
                                            include_drifting=include_drifting,
                                            include_no_plateau=include_no_plateau,
                                            include_ordered=include_ordered)
    return fits


# -- output ----------------------------------------------------------------------------------
def _jsonable(v):
    return jsonable(v)


def _pulls_of(sub: xr.Dataset, law: str) -> tuple[np.ndarray, np.ndarray]:
    """(x, pull) of the fitted points of ``law`` in one group point (padding dropped)."""
    if "pull" not in sub or law not in sub["fit_law"].values:
        return np.empty(0), np.empty(0)
    pull = np.asarray(sub["pull"].sel(fit_law=law).values, float)
    x = np.asarray(sub["pull_x"].sel(fit_law=law).values, float)
    keep = np.isfinite(pull)
    return x[keep], pull[keep]


def fits_to_json(fits: dict[str, xr.Dataset]) -> dict:
    """{group: [{coords, law, params: {name: {value, err, err_raw}}, chi2_red, err_scale,
    n_points, pulls: {x, pull}, message}]} (standard JSON as every JSON file of wetshear:
    ``inf`` as the string "inf", NaN as null)."""
    out: dict = {}
    for group, fds in fits.items():
        if "value" not in fds:
            if group == "yield_locus" and "tau" in fds:
                out[group] = {k: _jsonable(fds[k].values) for k in fds.data_vars} | {
                    "sigma": _jsonable(fds["sigma"].values), "dims": list(fds["tau"].dims)}
            continue
        gdims = [d for d in fds["value"].dims if d != "param"]
        rows = []
        shape = tuple(fds.sizes[d] for d in gdims)
        for idx in np.ndindex(*shape) if shape else [()]:
            sub = fds.isel(dict(zip(gdims, idx, strict=False)))
            for law in dict.fromkeys(sub["law"].values.tolist()):
                s = sub.sel(param=sub["param"].values[sub["law"].values == law])
                raw = s["value_err_raw"] if "value_err_raw" in s else s["value_err"]
                px, pull = _pulls_of(sub, law)
                rows.append({
                    "coords": {d: _jsonable(sub[d].values.item()) for d in gdims},
                    "law": law,
                    "params": {p: {"value": _jsonable(s["value"].sel(param=p).item()),
                                   "err": _jsonable(s["value_err"].sel(param=p).item()),
                                   "err_raw": _jsonable(raw.sel(param=p).item())}
                               for p in s["param"].values.tolist()},
                    "chi2_red": _jsonable(s["chi2_red"].values[0]),
                    "err_scale": _jsonable(s["err_scale"].values[0]) if "err_scale" in s else 1.0,
                    "n_points": int(s["n_points"].values[0]),
                    "pulls": {"x": _jsonable(px), "pull": _jsonable(pull)},
                    "message": str(s["message"].values[0]),
                })
        entry = {"fits": rows, "attrs": {k: _jsonable(v) for k, v in fds.attrs.items()}}
        if "I_used" in fds:
            entry["I_used"] = {"Pstar": _jsonable(fds["Pstar"].values), "I": _jsonable(fds["I_used"].values)}
        out[group] = entry
    return out


def write_fits(fits: dict[str, xr.Dataset], outdir: Path, provenance: dict | None = None) -> tuple[Path, Path]:
    """``fits.nc`` (root group = the rate-law fits, other fits in netCDF groups of their
    name) and ``fits.json``; both written atomically (:mod:`wetshear.atomic`: temporary file,
    fsync, ``os.replace``, fsync of the folder)."""
    outdir = Path(outdir)
    prov = {f"provenance_{k}": str(v) for k, v in (provenance or {}).items()}
    nc, js = outdir / "fits.nc", outdir / "fits.json"
    history = f"{(provenance or {}).get('time_utc', '')} wetshear analyse (fits)"
    root = fits.get("rate", xr.Dataset())
    root = root.assign_attrs({**root.attrs, **prov, "groups": ",".join(k for k in fits if k != "rate"),
                              "title": "wetshear constitutive fits (SPEC 1.10, 2.6)"})
    root = labels_to_auxiliary(apply_cf(root, history=history))
    with atomic_path(nc) as tmp:
        root.to_netcdf(tmp, mode="w", engine="netcdf4", encoding=netcdf_encoding(root))
        for group, fds in fits.items():
            if group != "rate":
                fds = labels_to_auxiliary(apply_cf(fds.copy(), history=history))
                fds.to_netcdf(tmp, mode="a", group=group, engine="netcdf4",
                              encoding=netcdf_encoding(fds))
    write_bytes(js, dumps({"provenance": provenance or {}, **fits_to_json(fits)}).encode())
    return nc, js


def open_fits(path: Path, group: str | None = None) -> xr.Dataset:
    """Read one group of ``fits.nc`` (root = the rate-law fits; ``quasistatic``,
    ``yield_locus``, ``divergence``) into memory, with ``param`` (and any string axis) as an
    index again, so that ``open_fits(p)["value"].sel(param="mu0")`` works. With plain xarray,
    the parameter names are the label variable ``param_label(param)``
    (``ds.set_xindex("param_label")`` selects by them)."""
    with xr.open_dataset(path, group=group, engine="netcdf4") as ds:
        return auxiliary_to_labels(ds.load())


def pm(value: float, err: float) -> str:
    """``value ± err`` with the error to two significant digits and the value to match."""
    if not np.isfinite(value):
        return "nan"
    if not np.isfinite(err) or err <= 0:
        return f"{value:.4g} ± ?"
    digits = 1 - int(math.floor(math.log10(err)))
    if digits < 0 or digits > 7 or abs(value) >= 1e6:
        return f"{value:.4g} ± {err:.2g}"
    return f"{value:.{digits}f} ± {err:.{digits}f}"


def _coord_text(v) -> str:
    if isinstance(v, float):
        return "inf (dry)" if math.isinf(v) else f"{v:.4g}"
    return str(v)


def _pulls_text(x: np.ndarray, pull: np.ndarray, law: str) -> str:
    """``pulls (y - law)/err at I = 0.01 +0.41, 0.0316 -1.10, ...`` (dry P* as "dry")."""
    axis = {"Pstar": "P*", "Phi": "Phi"}.get(law.rsplit("_", 1)[-1], law.rsplit("_", 1)[-1])
    points = ", ".join(f"{'dry' if math.isinf(v) else f'{v:.3g}'} {q:+.2f}"
                       for v, q in zip(x, pull, strict=True))
    return f"pulls (y - law)/err at {axis} = {points}"


def format_table(fits: dict[str, xr.Dataset]) -> str:
    """A plain-text table of every fitted law with uncertainties (value ± err, err scaled by
    sqrt(chi2_red) when chi2_red > 1: the scale is printed), chi2_red, and under each row the
    pulls (y - law)/err of its points."""
    lines: list[str] = []
    for group, fds in fits.items():
        if "value" not in fds:
            if fds.attrs.get("message"):
                lines.append(f"[{group}] {fds.attrs['message']}")
            continue
        lines.append(f"[{group}] {fds.attrs.get('laws', fds.attrs.get('law', ''))}")
        gdims = [d for d in fds["value"].dims if d != "param"]
        laws = list(dict.fromkeys(fds["law"].values.tolist()))
        for law in laws:
            params = fds["param"].values[fds["law"].values == law].tolist()
            head = "".join(f"{d:>10}" for d in gdims) + "".join(f"{p:>22}" for p in params) + \
                f"{'chi2_red':>10}{'scale':>7}{'n':>4}"
            lines.append(f"  {law}")
            lines.append("  " + head)
            shape = tuple(fds.sizes[d] for d in gdims)
            for idx in np.ndindex(*shape) if shape else [()]:
                sub = fds.isel(dict(zip(gdims, idx, strict=False)))
                row = "".join(" " + f"{_coord_text(sub[d].values.item()):>9}" for d in gdims)
                for p in params:
                    row += " " + f"{pm(sub['value'].sel(param=p).item(), sub['value_err'].sel(param=p).item()):>21}"
                c = sub["chi2_red"].sel(param=params[0]).item()
                n = int(sub["n_points"].sel(param=params[0]).item())
                k = sub["err_scale"].sel(param=params[0]).item() if "err_scale" in sub else 1.0
                row += f"{c:>10.3g}{k:>7.3g}{n:>4}"
                m = str(sub["message"].sel(param=params[0]).item())
                lines.append("  " + row + (f"   ({m})" if m else ""))
                px, pull = _pulls_of(sub, law)
                if pull.size:
                    lines.append("      " + _pulls_text(px, pull, law))
        if "I_used" in fds:
            used = ", ".join(f"P*={p:g}: I={i:g}" for p, i in zip(fds["Pstar"].values, np.ravel(fds["I_used"].values), strict=False)
                             if np.isfinite(i))
            lines.append(f"  points at the smallest I: {used}")
    if lines:
        lines.append("errors are scaled by 'scale' = sqrt(chi2_red) where chi2_red > 1 "
                     "(fits.json: err_raw unscaled)")
    return "\n".join(lines)
