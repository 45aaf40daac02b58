"""Which runs of a merged dataset a fit may use, and replica-combined points (issue 27).

Shared by the fits (:mod:`wetshear.analysis.fits`) and the figures
(:mod:`wetshear.plots.figures`), so a figure draws exactly the points a fit used, and the
runs it left out apart, each with its reason.

Reasons a run's value of a variable is left out (each unless its ``include_*`` is set):

* ``localized``: ``localized == 1`` (SPEC §1.8; the average is not a homogeneous flow);
* ``drifting``: ``drifting == 1`` (the drift test of :mod:`wetshear.statistics.steady`:
  the steady window still trends in a key column);
* ``ordered``: ``ordered == 1`` (the steady window's mean bond order Q6 exceeds
  :data:`wetshear.measure.order.ORDERED_Q6`: the packing crystallised, a different phase);
* ``no_plateau``: ``<var>_plateau == 0`` (the blocking curve of this variable reached no
  plateau: its bar is extrapolated, not converged, SPEC §1.9), only when asked
  (``include_no_plateau=False``; default :data:`INCLUDE_NO_PLATEAU`).

Why values without a plateau are fitted by default: measured on 48 fresh-packing replicas
(dem, N = 500, I = 0.1, P* = 1; docs/measurements.md "Coverage"), Phi reaches a blocking
plateau in no run at any length up to 20 strain units, yet its no-plateau bar (the curve's
exponential extrapolation, :mod:`wetshear.statistics.blocking`) matches the replicas' spread
(spread/bar 1.03, 0.97, 0.79 at 5, 10, 20 strain), and mu*'s is right at every length;
leaving such values out would leave most campaigns of that size without a Phi fit. The fits' sqrt(chi2_red) scaling and the replicas'
scatter catch the bars that are too small; the figures draw these points apart (open
diamonds) all the same.

NaN flags (results written before a flag existed) leave the run in.

Replica combination (:func:`combine_replicas`): for a variable ``x`` with blocking errors
``e_i`` over the ``n`` replicas (seeds) of a grid point that have both finite: mean ``m =
(1/n) sum x_i``; error ``max(propagated, between)``, ``propagated = sqrt(sum e_i^2) / n``
(the error of the mean if the bars are right), ``between = std(x_i, ddof=1) / sqrt(n)``
(the replicas' scatter; needs n >= 2); count ``n``.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

#: Exclusion reasons in the order they are reported (a run with several counts under the
#: first), with their legend text.
REASONS = {"localized": "localized", "drifting": "drifting", "ordered": "ordered (Q6)",
           "no_plateau": "no blocking plateau"}
#: values whose blocking curve reached no plateau are fitted unless asked (module docstring)
INCLUDE_NO_PLATEAU = True


def exclusions(ds: xr.Dataset, var: str, *, include_localized: bool = False,
               include_drifting: bool = False, include_ordered: bool = False,
               include_no_plateau: bool = INCLUDE_NO_PLATEAU) -> dict[str, xr.DataArray]:
    """{reason: boolean mask over the runs (the dims of ``ds[var]``)} of the runs whose
    value of ``var`` is left out (module docstring); a reason appears only when it is
    active (not included) and its flag exists. Each run counts under its first reason."""
    flags = {
        "localized": None if include_localized or "localized" not in ds else ds["localized"] == 1,
        "drifting": None if include_drifting or "drifting" not in ds else ds["drifting"] == 1,
        "ordered": None if include_ordered or "ordered" not in ds else ds["ordered"] == 1,
        "no_plateau": None if include_no_plateau or f"{var}_plateau" not in ds
        else ds[f"{var}_plateau"] == 0,
    }
    out: dict[str, xr.DataArray] = {}
    taken = xr.zeros_like(ds[var], dtype=bool)
    for reason, flag in flags.items():
        if flag is None:
            continue
        flag = flag.broadcast_like(ds[var]) & ~taken
        out[reason] = flag
        taken = taken | flag
    return out


def excluded(ds: xr.Dataset, var: str, **include) -> xr.DataArray:
    """Boolean mask of the runs whose ``var`` is left out, for any reason."""
    mask = xr.zeros_like(ds[var], dtype=bool)
    for flag in exclusions(ds, var, **include).values():
        mask = mask | flag
    return mask


def combine_replicas(da: xr.DataArray, err: xr.DataArray, dim: str = "seed"
                     ) -> tuple[xr.DataArray, xr.DataArray, xr.DataArray]:
    """(mean, error, count) of ``da`` over ``dim`` (module docstring); NaN where no
    replica has a finite value and error."""
    ok = np.isfinite(da) & np.isfinite(err)
    x = da.where(ok)
    e = err.where(ok)
    n = ok.sum(dim)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = x.sum(dim) / n
        prop = np.sqrt((e**2).sum(dim)) / n
        between = x.std(dim, ddof=1) / np.sqrt(n)
    between = between.where(n >= 2)
    error = xr.where(np.isfinite(between), np.fmax(prop, between), prop)
    mean, error = mean.where(n > 0), error.where(n > 0)
    return mean, error, n.astype(float)
