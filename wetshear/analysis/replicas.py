"""Replica-combined values (issue 27, item 3): the runs that differ only by ``seed``
(:func:`combine_replicas` lives in :mod:`wetshear.statistics.selection`, shared with the
figures).

For a variable ``x`` with blocking errors ``e_i`` over the ``n`` replicas (seeds) of a grid
point that have both finite:

* mean ``m = (1/n) sum x_i`` (equal weights: the replicas are runs of the same length and
  their own bars are what is in question);
* error ``max(propagated, between)`` with ``propagated = sqrt(sum e_i^2) / n`` (the error of
  the mean if the bars are right) and ``between = std(x_i, ddof=1) / sqrt(n)`` (what the
  replicas' scatter says; needs n >= 2): the larger of the two, so bars that are too small
  (a slow variable such as Phi, docs/measurements.md) are caught by the scatter and a
  lucky small scatter of few replicas does not shrink honest bars;
* count ``n``.

:func:`wetshear.analysis.merge.merge_campaign` writes them as ``<x>_rep``, ``<x>_rep_err``,
``<x>_rep_n`` (campaigns with several seeds; the runs the fits leave out by default,
localized, drifting and ordered, left out) and
:mod:`wetshear.analysis.fits` fits the combined points (after its own masks).
"""

from __future__ import annotations

import xarray as xr

from wetshear.statistics.selection import combine_replicas, excluded

__all__ = ["COMBINED", "combine_replicas", "combined_for_fits", "replica_variables"]

#: variables combined over replicas (those present)
COMBINED = ("mu", "Phi", "eta_r", "z_c")


def replica_variables(ds: xr.Dataset, dim: str = "seed") -> dict[str, xr.DataArray]:
    """``<x>_rep``, ``<x>_rep_err``, ``<x>_rep_n`` for the :data:`COMBINED` variables of
    ``ds`` (values of runs the fits leave out by default, localized or drifting,
    :func:`wetshear.statistics.selection.exclusions`, left out); empty when ``ds`` has fewer
    than two replicas."""
    if dim not in ds.dims or ds.sizes[dim] < 2:
        return {}
    out = {}
    for name in COMBINED:
        if name not in ds or f"{name}_err" not in ds:
            continue
        m, e, n = combine_replicas(ds[name].where(~excluded(ds, name)), ds[f"{name}_err"], dim)
        attrs = dict(ds[name].attrs)
        long_name = attrs.get("long_name", name)
        out[f"{name}_rep"] = m.assign_attrs(
            {**attrs, "long_name": f"{long_name}, mean over the replicas (seeds)"})
        out[f"{name}_rep_err"] = e.assign_attrs(
            {"units": attrs.get("units", "1"),
             "long_name": f"error of {name}_rep: max(propagated, between-replica)"})
        out[f"{name}_rep_n"] = n.assign_attrs(
            {"units": "1", "long_name": f"replicas in {name}_rep"})
    return out


def combined_for_fits(ds: xr.Dataset, dim: str = "seed") -> xr.Dataset:
    """``ds`` with its :data:`COMBINED` variables replaced by the replica-combined ones on a
    single ``dim`` entry (the first seed's label), so each grid point is one fitted point;
    unchanged with fewer than two replicas."""
    if dim not in ds.dims or ds.sizes[dim] < 2:
        return ds
    out = ds.isel({dim: [0]})
    for name in COMBINED:
        if name not in ds or f"{name}_err" not in ds:
            continue
        m, e, _ = combine_replicas(ds[name], ds[f"{name}_err"], dim)
        for var, val in ((name, m), (f"{name}_err", e)):
            axis = ds[var].dims.index(dim)
            out[var] = val.expand_dims({dim: out[dim].values}, axis=axis).assign_attrs(
                ds[var].attrs)
    out.attrs["replicas_combined"] = int(ds.sizes[dim])
    return out
