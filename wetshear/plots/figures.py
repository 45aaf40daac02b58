"""The standard figures of a campaign (SPEC §1.8, §1.10, §2.6), drawn from the merged
dataset (PRODUCT.md names), its fits (:func:`wetshear.analysis.fits.fit_campaign`) and, for
time series, the run folders.

Every figure function has the signature ``f(ctx) -> list[Path]`` and returns ``[]`` after a
log message when the variables it needs are absent (or all NaN), so one missing measurement
never stops the others. :func:`make_figures` calls them all.

Conventions: rate axes (I, Vi) and P* are logarithmic; the dry runs (P* = inf) are drawn at
the right end of a P* axis, at 3x the largest finite P*, with the tick labelled "dry" and a
dashed line separating them from the wet points;
error bars are the blocking errors (``<name>_err``); several seeds are drawn as their
replica-combined point (mean, error max(sqrt(sum err^2)/n, std/sqrt(n)):
:func:`wetshear.statistics.selection.combine_replicas`, as the fits use them); fitted laws
are drawn as lines in the colour of their data. The fitted figures (mu*, Phi against I or
Vi) draw the runs a fit left out apart, with open markers and a legend entry naming the
reason (:func:`wetshear.statistics.selection.exclusions`, with the ``include_*`` choices the
fits record in their attributes): localized (squares), drifting (triangles), ordered
(hexagons: a crystallised packing, Q6 > 0.15), no blocking plateau (diamonds; "(fitted)" when
the fit used them, the default).
"""

from __future__ import annotations

import itertools
import json
import logging
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import xarray as xr

from wetshear.plots.style import colors, label, new_figure, save, units_of
from wetshear.statistics.selection import (
    INCLUDE_NO_PLATEAU,
    REASONS,
    combine_replicas,
    excluded,
    exclusions,
)

log = logging.getLogger("wetshear.plots")


@dataclass
class FigureContext:
    """What the figure functions draw from.

    Attributes
    ----------
    ds : merged dataset (:func:`wetshear.analysis.merge.merge_campaign`).
    fits : fit groups (``rate``, ``quasistatic``, ``yield_locus``, ``divergence``), may be {}.
    outdir : folder the figures are written into.
    timeseries : ``run_id -> {column: array}``, a run's stored time series (the caller reads
        run folders; plots/ only draws), or None.
    isotropic : optional dataset of the isotropic-viscosity campaign (``eta_r`` over ``Phi``).
    max_runs : at most this many runs in the per-run figures (profiles, pdfs).
    """

    ds: xr.Dataset
    fits: dict[str, xr.Dataset] = field(default_factory=dict)
    outdir: Path = Path("figures")
    timeseries: Callable[[str], dict] | None = None
    isotropic: xr.Dataset | None = None
    max_runs: int = 6


# -- helpers --------------------------------------------------------------------------------
def has(ds: xr.Dataset | None, *names: str) -> bool:
    """All ``names`` are in ``ds`` with at least one finite value."""
    if ds is None:
        return False
    for n in names:
        if n not in ds:
            return False
        v = ds[n].values
        if v.dtype.kind not in "fiu" or not np.isfinite(v.astype(float)).any():
            return False
    return True


def _skip(name: str, why: str) -> list[Path]:
    log.info("figure %s skipped: %s", name, why)
    return []


def seed_mean(da: xr.DataArray, err: xr.DataArray | None):
    """The replica-combined values over ``seed`` (NaN-aware): with errors, mean and
    max(propagated, between-replica) error of
    :func:`wetshear.statistics.selection.combine_replicas`; without, the plain mean."""
    if "seed" not in da.dims:
        return da, err
    if err is None:
        return da.mean("seed", skipna=True), None
    if not np.isfinite(err).any():  # values without bars: average them, no bar
        return da.mean("seed", skipna=True), err.isel(seed=0, drop=True)
    mean, error, _ = combine_replicas(da, err.fillna(0.0).where(np.isfinite(da)))
    return mean, error


def fmt_value(dim: str, v) -> str:
    if isinstance(v, (float, np.floating)) and math.isinf(v):
        return "dry" if dim == "Pstar" else "inf"
    if isinstance(v, (float, np.floating)):
        return f"{v:.3g}"
    return str(v)


SYMBOLS = {"Pstar": "$P^*$", "I": "$I$", "Vi": r"$\mathcal{V}$", "V": "$V$"}


def series_label(sel: dict) -> str:
    parts = []
    for d, v in sel.items():
        if d == "seed":  # per-run figures show the first seed only
            continue
        text = fmt_value(d, v)
        parts.append(text if text == "dry" else f"{SYMBOLS.get(d, d)}={text}")
    return ", ".join(parts)


def series(ds: xr.Dataset, name: str, x: str):
    """Yield (selection, x values, y, yerr) of variable ``name`` against axis ``x`` for every
    combination of the other axes (seeds averaged); series with no finite point are left out."""
    da, err = seed_mean(ds[name], ds[f"{name}_err"] if f"{name}_err" in ds else None)
    others = [d for d in da.dims if d != x]
    for combo in itertools.product(*[da[d].values for d in others]):
        sel = dict(zip(others, combo, strict=False))
        y = da.sel(sel).values.astype(float)
        if not np.isfinite(y).any():
            continue
        e = err.sel(sel).values.astype(float) if err is not None else np.full_like(y, np.nan)
        yield sel, da[x].values, y, e


def pstar_positions(p: np.ndarray) -> tuple[np.ndarray, float | None]:
    """x positions of P* values on a log axis: inf at 3x the largest finite value."""
    p = np.asarray(p, float)
    finite = p[np.isfinite(p)]
    dry_x = 3.0 * finite.max() if finite.size else 100.0
    return np.where(np.isinf(p), dry_x, p), (dry_x if np.isinf(p).any() else None)


def mark_dry(ax, dry_x: float | None, xmin: float | None = None) -> None:
    """Label the dry position "dry" on a log P* axis (its tick reads "dry", a dashed line
    separates it from the finite P*) and keep the axis on the data."""
    if dry_x is None:
        return
    lo = xmin if xmin is not None else ax.get_xlim()[0]
    ax.set_xlim(lo / 1.5, dry_x * 1.5)
    # 1-2-5 ticks when the finite P* span less than two decades, else decades
    span = (dry_x / 3.0) / lo if lo > 0 else 1e9
    subs = (1.0, 2.0, 5.0) if span < 100 else (1.0,)
    ticks = [m * t for t in 10.0 ** np.arange(-3, 4) for m in subs
             if lo / 1.5 <= m * t < dry_x / 2]
    ax.set_xticks(ticks + [dry_x], [f"{t:g}" for t in ticks] + ["dry"])
    ax.minorticks_off()
    ax.axvline(dry_x / math.sqrt(3.0), color="grey", ls="--", lw=0.6)


def errorbar(ax, x, y, e, color, lbl, marker="o"):
    ok = np.isfinite(y)
    ax.errorbar(np.asarray(x)[ok], y[ok], yerr=np.where(np.isfinite(e), e, 0)[ok], fmt=marker,
                color=color, ms=3.5, lw=0.8, label=lbl, mfc="white" if marker != "o" else color)


def _localized_along(ds: xr.Dataset, sel: dict, x: str) -> np.ndarray:
    """Boolean mask along axis ``x`` of the runs at ``sel`` flagged localized (any seed)."""
    if "localized" not in ds:
        return np.zeros(ds.sizes[x], bool)
    da = ds["localized"].sel({k: v for k, v in sel.items() if k in ds["localized"].dims})
    other = [d for d in da.dims if d != x]
    return (da.fillna(0) > 0).any(dim=other).values if other else (da.fillna(0) > 0).values


def _fit_params(fits: xr.Dataset | None, sel: dict, params: list[str]):
    """Fitted values of ``params`` at the group point ``sel`` (None when absent or NaN)."""
    if fits is None or "value" not in fits:
        return None
    try:
        sub = fits["value"].sel({k: v for k, v in sel.items() if k in fits["value"].dims})
        vals = [float(sub.sel(param=p)) for p in params]
    except (KeyError, ValueError):
        return None
    return vals if all(np.isfinite(vals)) else None


def rate_axis(ds: xr.Dataset) -> str | None:
    for x in ("I", "Vi"):
        if x in ds.dims:
            return x
    return None


# -- figures: rheology ----------------------------------------------------------------------
#: open marker of the runs a fit left out, per reason (:data:`REASONS`)
EXCLUDED_MARKERS = {"localized": "s", "drifting": "^", "ordered": "h", "no_plateau": "D"}


def _fit_includes(fit: xr.Dataset | None) -> dict[str, bool]:
    """The ``include_*`` choices the fit ``fit`` records (none recorded: the defaults)."""
    attrs = fit.attrs if fit is not None else {}
    defaults = {"include_localized": 0, "include_drifting": 0, "include_ordered": 0,
                "include_no_plateau": int(INCLUDE_NO_PLATEAU)}
    return {k: bool(int(attrs.get(k, d))) for k, d in defaults.items()}


def fit_exclusions(ds: xr.Dataset, var: str, fit: xr.Dataset | None) -> dict[str, xr.DataArray]:
    """The runs the fit ``fit`` left out of its ``var`` points, per reason, with the
    ``include_*`` choices it records (none recorded: the defaults, all left out)."""
    return exclusions(ds, var, **_fit_includes(fit))


def _per_run_along(da: xr.DataArray, sel: dict, x: str) -> np.ndarray:
    """Values of ``da`` at ``sel`` as (len(x), runs at each x) (e.g. the seeds)."""
    sub = da.sel({k: v for k, v in sel.items() if k in da.dims})
    sub = sub.transpose(x, ...)
    return np.asarray(sub.values, float).reshape(sub.sizes[x], -1)


def draw_fitted_and_excluded(ax, ds: xr.Dataset, var: str, x: str, sel: dict, color,
                             lbl: str | None, reasons: dict[str, xr.DataArray],
                             labelled: set) -> tuple[np.ndarray, np.ndarray]:
    """Draw the points of ``var`` along ``x`` at ``sel`` that a fit uses (filled, replicas
    combined; an open diamond where a run in it has no blocking plateau of ``var``, its bar
    extrapolated, not converged) and each run it left out (open marker of its reason, one legend entry
    per reason across the figure: ``labelled`` holds those already given). Returns the x
    and y of the fitted points (NaN where none)."""
    err_name = f"{var}_err"
    drop = xr.zeros_like(ds[var], dtype=bool)
    for mask in reasons.values():
        drop = drop | mask
    kept = ds[var].where(~drop)
    kept_err = ds[err_name].where(~drop) if err_name in ds else None
    y, e = seed_mean(kept.sel({k: v for k, v in sel.items() if k in kept.dims}),
                     None if kept_err is None else
                     kept_err.sel({k: v for k, v in sel.items() if k in kept_err.dims}))
    xv = ds[x].values.astype(float)
    y = np.asarray(y.transpose(x, ...).values, float).reshape(xv.size)
    e = np.full_like(y, np.nan) if e is None else np.asarray(e.transpose(x, ...).values, float).reshape(xv.size)
    weak = np.zeros(xv.size, bool)  # fitted points with a run that has no plateau of var
    if f"{var}_plateau" in ds:
        flag = _per_run_along((ds[f"{var}_plateau"] == 0) & ~drop & np.isfinite(ds[var]), sel, x)
        weak = flag.astype(bool).any(axis=1)
    errorbar(ax, xv, np.where(weak, np.nan, y), e, color, lbl)
    if weak.any():
        text = None if "weak" in labelled else f"{REASONS['no_plateau']} (fitted)"
        labelled.add("weak")
        errorbar(ax, xv, np.where(weak, y, np.nan), e, color, text, marker=EXCLUDED_MARKERS["no_plateau"])
    values = _per_run_along(ds[var], sel, x)
    errors = _per_run_along(ds[err_name], sel, x) if err_name in ds else np.full_like(values, np.nan)
    for reason, mask in reasons.items():
        m = _per_run_along(mask, sel, x).astype(bool) & np.isfinite(values)
        if not m.any():
            continue
        for k in range(values.shape[1]):
            if not m[:, k].any():
                continue
            text = None if reason in labelled else f"{REASONS[reason]} (not fitted)"
            labelled.add(reason)
            errorbar(ax, xv, np.where(m[:, k], values[:, k], np.nan), errors[:, k], color, text,
                     marker=EXCLUDED_MARKERS[reason])
    return xv, y


def _rate_figure(ctx: FigureContext, name: str, var: str, fit_params: list[str] | None,
                 model: Callable | None, fname: str, ylog: bool = False) -> list[Path]:
    ds = ctx.ds
    x = rate_axis(ds)
    if x is None or not has(ds, var):
        return _skip(fname, f"needs {var} over I or Vi")
    fig, axs = new_figure()
    ax = axs[0, 0]
    groups = list(series(ds, var, x))
    fit = ctx.fits.get("rate")
    reasons = fit_exclusions(ds, var, fit)
    labelled: set = set()
    for (sel, _, _, _), c in zip(groups, colors(len(groups)), strict=False):
        xv, y = draw_fitted_and_excluded(ax, ds, var, x, sel, c, series_label(sel), reasons,
                                         labelled)
        p = _fit_params(fit, sel, fit_params) if fit_params else None
        if p is not None and model is not None and np.isfinite(y).any():
            xs = np.geomspace(np.nanmin(xv[np.isfinite(y)]), np.nanmax(xv[np.isfinite(y)]), 100)
            ax.plot(xs, model(xs, *p), "-", color=c, lw=0.8)
    marked = bool(labelled)
    ax.set_xscale("log")
    if ylog:
        ax.set_yscale("log")
    ax.set_xlabel(label(x))
    ax.set_ylabel(label(var, units_of(ds[var])))
    if len(groups) > 1 or marked:
        ax.legend(loc="best")
    return save(fig, ctx.outdir, fname)


def fig_mu_rate(ctx):
    """mu*(I) per P* (or mu*(Vi)) with the fitted mu0 + c I^alpha (T2.12)."""
    x = rate_axis(ctx.ds) or "I"
    return _rate_figure(ctx, "mu", "mu", ["mu0", "c", "alpha"], lambda s, a, b, p: a + b * s**p, f"mu_{x}")


def fig_phi_rate(ctx):
    """Phi(I) per P* (or Phi(Vi)) with the fitted 1/Phi = 1/Phi0 + e I^nu (T2.12)."""
    x = rate_axis(ctx.ds) or "I"
    return _rate_figure(ctx, "Phi", "Phi", ["Phi0", "e", "nu"],
                        lambda s, P0, e, n: 1.0 / (1.0 / P0 + e * s**n), f"Phi_{x}")


def fig_quasistatic(ctx):
    """mu*(P*) and Phi(P*) at the smallest I, with mu_inf + B P*^-beta, Phi_inf - C P*^-lambda."""
    ds, qs = ctx.ds, ctx.fits.get("quasistatic")
    if "Pstar" not in ds.dims or "I" not in ds.dims or not has(ds, "mu", "Phi"):
        return _skip("quasistatic", "needs mu, Phi over I and Pstar")
    if qs is None or "I_used" not in qs:
        return _skip("quasistatic", "no quasi-static fit")
    fig, axs = new_figure(ncols=2)
    I_used = qs["I_used"]
    gdims = [d for d in I_used.dims if d != "Pstar"]
    for gi, combo in enumerate(itertools.product(*[I_used[d].values for d in gdims])):
        sel = dict(zip(gdims, combo, strict=False))
        used = I_used.sel(sel).values
        for ax, var, params, model in (
                (axs[0, 0], "mu", ["mu_inf", "B", "beta"], lambda P, a, b, p: a + b * P**-p),
                (axs[0, 1], "Phi", ["Phi_inf", "C", "lambda"], lambda P, a, b, p: a - b * P**-p)):
            # the points the fit used: its exclusions applied, replicas combined
            drop = excluded(ds, var, **_fit_includes(qs))
            da, err = seed_mean(ds[var].where(~drop), ds[f"{var}_err"].where(~drop))
            ps = ds["Pstar"].values
            y = np.array([da.sel(sel | {"Pstar": p, "I": i}).item() if np.isfinite(i) else np.nan
                          for p, i in zip(ps, used, strict=False)])
            e = np.array([err.sel(sel | {"Pstar": p, "I": i}).item() if np.isfinite(i) else np.nan
                          for p, i in zip(ps, used, strict=False)])
            xpos, dry_x = pstar_positions(ps)
            c = colors(1)[0] if not gdims else colors(max(1, len(list(itertools.product(
                *[I_used[d].values for d in gdims])))))[gi]
            errorbar(ax, xpos, y, e, c, series_label(sel) or None)
            p = _fit_params(qs, sel, params)
            finite = ps[np.isfinite(ps)]
            if p is not None and finite.size:
                xs = np.geomspace(finite.min(), (dry_x / 1.5) if dry_x else finite.max(), 100)
                ax.plot(xs, model(xs, *p), "-", color=c, lw=0.8)
                if dry_x is not None:
                    ax.plot([dry_x], [p[0]], "_", color=c, ms=10)
            ax.set_xscale("log")
            mark_dry(ax, dry_x, finite.min() if finite.size else None)
            ax.set_xlabel(label("Pstar"))
            ax.set_ylabel(label(var))
    imin = np.nanmin(I_used.values) if np.isfinite(I_used.values).any() else np.nan
    axs[0, 0].set_title(f"smallest I ({imin:.3g})", fontsize=7)
    return save(fig, ctx.outdir, "quasistatic_Pstar")


def fig_yield_locus(ctx):
    """Yield locus tau(sigma) = mu_inf sigma + B sigma^(1-beta) (T2.29) and the apparent
    cohesion of the secant (sigma, 2 sigma); the data points tau = mu* P* at sigma = P*."""
    yl = ctx.fits.get("yield_locus")
    if yl is None or not has(yl, "tau"):
        return _skip("yield_locus", "no quasi-static fit")
    fig, axs = new_figure(ncols=2)
    s = yl["sigma"].values
    tau = yl["tau"].values.reshape(-1, s.size)
    terr = yl["tau_err"].values.reshape(-1, s.size)
    coh = yl["cohesion"].values.reshape(-1, s.size)
    cerr = yl["cohesion_err"].values.reshape(-1, s.size)
    ax, ax2 = axs[0]
    for k, c in zip(range(tau.shape[0]), colors(tau.shape[0]), strict=False):
        ax.plot(s, tau[k], "-", color=c, label="fit (T2.29)")
        ax.fill_between(s, tau[k] - terr[k], tau[k] + terr[k], color=c, alpha=0.25, lw=0)
        ax2.plot(s, coh[k], "-", color=c)
        ax2.fill_between(s, coh[k] - cerr[k], coh[k] + cerr[k], color=c, alpha=0.25, lw=0)
    qs = ctx.fits.get("quasistatic")
    ds = ctx.ds
    if qs is not None and "I_used" in qs and has(ds, "mu"):
        mu, mue = seed_mean(ds["mu"], ds["mu_err"])
        used = np.ravel(qs["I_used"].values)[: ds.sizes["Pstar"]]
        pts = [(p, mu.sel(Pstar=p, I=i).values.ravel()[0], mue.sel(Pstar=p, I=i).values.ravel()[0])
               for p, i in zip(ds["Pstar"].values, used, strict=False) if np.isfinite(p) and np.isfinite(i)]
        if pts:
            p, m, e = (np.array(v) for v in zip(*pts, strict=False))
            ax.errorbar(p, m * p, yerr=e * p, fmt="o", color="k", ms=3, label=r"$\mu^* P^*$ (data)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(label("sigma"))
    ax.set_ylabel(label("tau"))
    ax.legend()
    ax2.set_xscale("log")
    ax2.set_xlabel(label("sigma"))
    ax2.set_ylabel(r"apparent cohesion $c$ [$F_0/a^2$]")
    return save(fig, ctx.outdir, "yield_locus")


def _vs_rate_and_pstar(ctx, names: list[str], fname: str, ylabel: str | None = None) -> list[Path]:
    """Variables ``names`` versus the rate axis (per other axis) and, when there is a P* axis,
    versus P* at the smallest I: one row per variable."""
    ds = ctx.ds
    names = [n for n in names if has(ds, n)]
    x = rate_axis(ds)
    if not names or x is None:
        return _skip(fname, "variables absent")
    with_p = "Pstar" in ds.dims and ds.sizes["Pstar"] > 1 and x == "I"
    fig, axs = new_figure(ncols=2 if with_p else 1, nrows=len(names))
    for row, var in enumerate(names):
        ax = axs[row, 0]
        groups = list(series(ds, var, x))
        for (sel, xv, y, e), c in zip(groups, colors(len(groups)), strict=False):
            errorbar(ax, xv, y, e, c, series_label(sel))
        ax.set_xscale("log")
        ax.set_xlabel(label(x))
        ax.set_ylabel(ylabel or label(var, units_of(ds[var])))
        if row == 0 and len(groups) > 1:
            ax.legend(loc="best")
        if with_p:
            ax = axs[row, 1]
            da, err = seed_mean(ds[var], ds[f"{var}_err"] if f"{var}_err" in ds else None)
            ps = ds["Pstar"].values
            y, e = [], []
            for p in ps:
                col = da.sel(Pstar=p)
                col = col.isel({d: 0 for d in col.dims if d != "I"})
                ok = np.flatnonzero(np.isfinite(col.values))
                y.append(col.values[ok[0]] if ok.size else np.nan)
                ecol = err.sel(Pstar=p).isel({d: 0 for d in col.dims if d != "I"}) if err is not None else None
                e.append(ecol.values[ok[0]] if ok.size and ecol is not None else np.nan)
            xpos, dry_x = pstar_positions(ps)
            errorbar(ax, xpos, np.array(y), np.array(e), colors(1)[0], "smallest I")
            ax.set_xscale("log")
            finite = ps[np.isfinite(ps)]
            mark_dry(ax, dry_x, finite.min() if finite.size else None)
            ax.set_xlabel(label("Pstar"))
            ax.set_ylabel(ylabel or label(var, units_of(ds[var])))
    return save(fig, ctx.outdir, fname)


def fig_coordination(ctx):
    """z_c, z_d (and z, z+, z-) versus I per P* and versus P* at the smallest I."""
    return _vs_rate_and_pstar(ctx, ["z_c", "z_d", "z", "z_plus", "z_minus"], "coordination")


def fig_stress_shares(ctx):
    """Shares of sigma_12: distant, capillary, tangential, contact (T2.14, 2.15)."""
    return _vs_rate_and_pstar(ctx, ["sigma12_distant_share", "sigma12_capillary_share",
                                    "sigma12_tangential_share", "sigma12_contact_share"], "stress_shares")


def fig_normal_stress_differences(ctx):
    """N1, N2 versus I (T2.16)."""
    return _vs_rate_and_pstar(ctx, ["N1", "N2"], "normal_stress_differences")


def _tensor_component(ds: xr.Dataset, name: str, i: int = 0, j: int = 1) -> xr.DataArray | None:
    """Component (i, j) of a (…, 3, 3) microstructure tensor variable."""
    if name not in ds or ds[name].ndim < 2 or ds[name].shape[-2:] != (3, 3):
        return None
    d1, d2 = ds[name].dims[-2:]
    return ds[name].isel({d1: i, d2: j}, drop=True)


def fig_anisotropy(ctx):
    """Fabric F_12 and force (and branch-length) anisotropy 12-components for contacts and
    distant bridges, versus I and P* (SPEC §1.8, Appendix A)."""
    ds = ctx.ds.copy()
    names = []
    for n in ("F12_c", "F12_d"):
        if has(ds, n):
            names.append(n)
    for tensor, new in (("fabric_c", "F12_c"), ("fabric_d", "F12_d"),
                        ("force_anisotropy_c", "force_anisotropy_12_c"),
                        ("force_anisotropy_d", "force_anisotropy_12_d"),
                        ("length_anisotropy_c", "length_anisotropy_12_c"),
                        ("length_anisotropy_d", "length_anisotropy_12_d")):
        comp = _tensor_component(ds, tensor)
        if comp is not None and new not in names:
            ds[new] = comp
            err = _tensor_component(ds, f"{tensor}_err")
            if err is not None:
                ds[f"{new}_err"] = err
            names.append(new)
    for n in ds.data_vars:  # scalar anisotropy columns (any naming with "aniso" and 12)
        if (re.search(r"aniso.*12|12.*aniso", str(n)) and not str(n).endswith(("_err", "_plateau"))
                and str(n) not in names and ds[n].ndim == ds["mu"].ndim):
            names.append(str(n))
    return _vs_rate_and_pstar(FigureContext(ds, ctx.fits, ctx.outdir), names, "anisotropy")


# -- figures: the standard quantities against every campaign axis ----------------------------
#: Quantities drawn against every campaign axis (one panel each; the stress shares share one).
AXIS_QUANTITIES = ["mu", "Phi", "z_c", "z_d", "eta_r"]
SHARES = ["sigma12_contact_share", "sigma12_distant_share", "sigma12_capillary_share",
          "sigma12_tangential_share"]
MAX_CURVES = 6


def campaign_axes(ds: xr.Dataset) -> list[str]:
    """The campaign axes of a merged dataset (its dimensions ``state`` spans, less ``seed``)."""
    ref = ds["state"] if "state" in ds else ds["mu"] if "mu" in ds else None
    return [] if ref is None else [str(d) for d in ref.dims if d != "seed"]


def axis_kind(ds: xr.Dataset, dim: str) -> str:
    """How to draw axis ``dim``: "pstar" (log, dry point labelled), "log" (positive values
    spanning a factor >= 10, or a logspace grid), "linear" (other numbers), "category"
    (strings, booleans)."""
    v = ds[dim].values
    if v.dtype.kind not in "fiu":
        return "category"
    v = v.astype(float)
    if dim == "Pstar":
        return "pstar"
    finite = v[np.isfinite(v)]
    if finite.size >= 2 and (finite > 0).all():
        ratio = finite.max() / finite.min()
        if ratio >= 10:
            return "log"
        steps = np.diff(np.log(np.sort(finite)))
        if finite.size >= 3 and np.allclose(steps, steps[0], rtol=1e-3) and \
                not np.allclose(np.diff(np.sort(finite)), np.diff(np.sort(finite))[0], rtol=1e-3):
            return "log"
    return "linear"


def _axis_positions(ds: xr.Dataset, dim: str) -> tuple[np.ndarray, float | None]:
    kind = axis_kind(ds, dim)
    if kind == "pstar":
        return pstar_positions(ds[dim].values)
    if kind == "category":
        return np.arange(ds.sizes[dim], dtype=float), None
    return ds[dim].values.astype(float), None


def _format_axis(ax, ds: xr.Dataset, dim: str, dry_x: float | None) -> None:
    kind = axis_kind(ds, dim)
    if kind in ("log", "pstar"):
        ax.set_xscale("log")
    if kind == "pstar":
        p = ds[dim].values.astype(float)
        finite = p[np.isfinite(p)]
        mark_dry(ax, dry_x, finite.min() if finite.size else None)
    elif kind == "category":
        ax.set_xticks(np.arange(ds.sizes[dim]), [fmt_value(dim, v) for v in ds[dim].values])
        ax.set_xlim(-0.5, ds.sizes[dim] - 0.5)
    ax.set_xlabel(label(dim) if dim in SYMBOLS or dim in ("I", "Pstar", "Vi")
                  else ds[dim].attrs.get("campaign_axis", dim))


def _axis_series(ds: xr.Dataset, var: str, dim: str, max_curves: int = MAX_CURVES):
    """The series of ``var`` against ``dim``: one per combination of the other axes with at
    least two finite points (seeds averaged); at most ``max_curves``, those with the most
    points first (then in grid order)."""
    out = [g for g in series(ds, var, dim) if np.isfinite(g[2]).sum() >= 2]
    if len(out) > max_curves:
        order = sorted(range(len(out)), key=lambda k: -int(np.isfinite(out[k][2]).sum()))
        out = [out[k] for k in sorted(order[:max_curves])]
    return out


def axis_figure(ctx: FigureContext, dim: str) -> list[Path]:
    """mu*, Phi, z_c, z_d (eta/eta0 for suspensions) and the sigma_12 shares against the
    campaign axis ``dim``, with error bars, one curve per combination of the other axes
    (at most :data:`MAX_CURVES`; the label names the other axes' values)."""
    ds = ctx.ds
    fname = f"vs_{dim}"
    panels: list[list[str]] = [[q] for q in AXIS_QUANTITIES if has(ds, q)]
    shares = [q for q in SHARES if has(ds, q)]
    if shares:
        panels.append(shares)
    panels = [p for p in panels if any(_axis_series(ds, q, dim) for q in p)]
    if not panels:
        return _skip(fname, f"no quantity with two or more values along {dim}")
    xpos, dry_x = _axis_positions(ds, dim)
    # legend entries name only the other axes that differ between the curves drawn; the
    # values they share are the figure's title
    shown = [sel for q in panels[0][:1] for sel, *_ in _axis_series(ds, q, dim)]
    varying = {d for d in (shown[0] if shown else {}) if len({repr(s[d]) for s in shown}) > 1}
    common = {d: v for d, v in (shown[0] if shown else {}).items() if d not in varying}

    def short(sel):
        return series_label({d: v for d, v in sel.items() if d in varying}) or None

    ncols = min(len(panels), 3)
    fig, axs = new_figure(ncols=ncols, nrows=math.ceil(len(panels) / ncols))
    for k, names in enumerate(panels):
        ax = axs[k // ncols, k % ncols]
        if len(names) == 1:
            groups = _axis_series(ds, names[0], dim)
            for (sel, _, y, e), c in zip(groups, colors(len(groups)), strict=False):
                errorbar(ax, xpos, y, e, c, short(sel))
            ax.set_ylabel(label(names[0], units_of(ds[names[0]])))
            if len(groups) > 1 and k == 0:
                ax.legend(loc="best")
        else:  # the stress shares: one marker per share, first series of the other axes
            for name, c, m in zip(names, colors(len(names)), "osD^", strict=False):
                groups = _axis_series(ds, name, dim, max_curves=1)
                if groups:
                    _, _, y, e = groups[0]
                    errorbar(ax, xpos, y, e, c, label(name), marker=m)
                    if short(groups[0][0]):
                        ax.set_title(short(groups[0][0]), fontsize=6)
            ax.set_ylabel(r"share of $\sigma_{12}$")
            ax.legend(loc="best")
        _format_axis(ax, ds, dim, dry_x)
    for k in range(len(panels), axs.size):
        axs[k // ncols, k % ncols].set_visible(False)
    if series_label(common):
        fig.suptitle(series_label(common), fontsize=7)
    return save(fig, ctx.outdir, fname)


def fig_campaign_axes(ctx):
    """The standard quantities against every campaign axis with several values (``vs_<axis>``),
    whatever the engine: a campaign over V alone gets ``vs_V``."""
    written: list[Path] = []
    for dim in campaign_axes(ctx.ds):
        if ctx.ds.sizes[dim] > 1:
            written += axis_figure(ctx, dim)
    return written


# -- figures: per-run profiles and distributions ------------------------------------------------
def chosen_runs(ds: xr.Dataset, max_runs: int = 6) -> list[dict]:
    """Runs to show in per-run figures (first seed): the run at the smallest rate with a
    result for each value of the other axes; when that gives fewer than ``max_runs`` runs
    (e.g. the localization campaign, one P*), every run with a result, evenly thinned to
    ``max_runs``."""
    x = rate_axis(ds) or next(iter(campaign_axes(ds)), None)
    if "mu" not in ds or x is None:
        return []
    mu = ds["mu"]
    if "seed" in mu.dims:
        mu = mu.isel(seed=0)
    others = [d for d in mu.dims if d != x]
    smallest, every = [], []
    for combo in itertools.product(*[mu[d].values for d in others]):
        sel = dict(zip(others, combo, strict=True))
        col = mu.sel(sel) if sel else mu
        ok = np.flatnonzero(np.isfinite(col.values))
        runs = [sel | {x: col[x].values[k]} for k in ok]
        if "seed" in ds.dims:
            runs = [r | {"seed": ds["seed"].values[0]} for r in runs]
        smallest += runs[:1]
        every += runs
    out = smallest if len(smallest) >= max_runs or len(every) == len(smallest) else every
    if len(out) > max_runs:
        out = [out[k] for k in np.linspace(0, len(out) - 1, max_runs).round().astype(int)]
    return out


def _curve_coordinate(ds: xr.Dataset, name: str, sel: dict) -> tuple[np.ndarray, str]:
    """x values of a 1-D microstructure curve: the shared coordinate of its extra dimension
    or its per-run coordinate variable (``<dim>_values``), else the index."""
    dim = ds[name].dims[-1]
    if f"{dim}_values" in ds:
        return ds[f"{dim}_values"].sel(sel).values, dim.removeprefix(f"{name}_")
    if dim in ds.coords:
        return ds[dim].values, dim
    return np.arange(ds.sizes[dim]), dim


def _curves_figure(ctx: FigureContext, names: list[str], fname: str, *, xlabel: str | None = None,
                   ylog: bool = False, xlog: bool = False, ylabel: str | None = None) -> list[Path]:
    ds = ctx.ds
    campaign_dims = set(ds["mu"].dims) if "mu" in ds else set()
    names = [n for n in names if n in ds and len(set(ds[n].dims) - campaign_dims) == 1 and has(ds, n)]
    if not names:
        return _skip(fname, "no such profile/distribution in the dataset")
    runs = chosen_runs(ds, ctx.max_runs)
    if not runs:
        return _skip(fname, "no finished run")
    fig, axs = new_figure(ncols=min(len(names), 3), nrows=math.ceil(len(names) / 3))
    for k, name in enumerate(names):
        ax = axs[k // 3, k % 3]
        positive = False
        xname = name
        for sel, c in zip(runs, colors(len(runs)), strict=False):
            y = ds[name].sel(sel).values
            if not np.isfinite(y).any():
                continue
            positive |= bool(np.any(np.isfinite(y) & (y > 0)))
            x, xname = _curve_coordinate(ds, name, sel)
            if x.shape != y.shape:
                x = np.arange(y.size)
            ax.plot(x, y, "-", color=c, label=series_label(sel))
        if ylog and positive:
            ax.set_yscale("log")
        elif ylog:  # e.g. bridge ages of a suspension: nothing to show on a log axis
            ax.text(0.5, 0.5, "no positive values", transform=ax.transAxes, ha="center",
                    va="center", fontsize=7)
        if xlog:
            ax.set_xscale("log")
        ax.set_xlabel(xlabel or label(xname))
        ax.set_ylabel(ylabel or label(name, units_of(ds[name])))
        ax.set_title(name.replace("_", " "), fontsize=7)
        if k == 0:
            ax.legend(loc="best")
    for k in range(len(names), axs.size):
        axs[k // 3, k % 3].set_visible(False)
    return save(fig, ctx.outdir, fname)


def _matching(ds: xr.Dataset, pattern: str) -> list[str]:
    return [str(n) for n in ds.data_vars if re.search(pattern, str(n))
            and not str(n).endswith(("_err", "_plateau", "_values"))]


def velocity_in_com_frame(ds: xr.Dataset) -> xr.Dataset:
    """``ds`` with ``velocity_profile`` shifted to the centre-of-mass frame: the mass-weighted
    mean velocity (weights: ``solid_fraction_profile`` when present, else uniform) removed per
    run, so that profiles of runs whose cell drifts are comparable."""
    if "velocity_profile" not in ds or ds["velocity_profile"].ndim < 1:
        return ds
    v = ds["velocity_profile"]
    dim = v.dims[-1]
    w = ds["solid_fraction_profile"] if ("solid_fraction_profile" in ds
                                         and ds["solid_fraction_profile"].dims == v.dims) else xr.ones_like(v)
    w = w.where(np.isfinite(v) & np.isfinite(w), 0.0)
    com = (v.fillna(0.0) * w).sum(dim) / w.sum(dim).where(w.sum(dim) > 0)
    out = ds.copy()
    out["velocity_profile"] = (v - com).assign_attrs(v.attrs)
    out["velocity_profile"].attrs["long_name"] = (v.attrs.get("long_name", "velocity profile")
                                                  + ", centre-of-mass frame")
    return out


def fig_velocity_profiles(ctx):
    """Velocity (centre-of-mass frame) and solid-fraction profiles over x2/L2 for chosen
    runs (T2.3)."""
    ds = velocity_in_com_frame(ctx.ds)
    return _curves_figure(FigureContext(ds, ctx.fits, ctx.outdir, ctx.timeseries, ctx.isotropic, ctx.max_runs),
                          _matching(ds, r"(velocity|solid_fraction)_profile"), "profiles",
                          xlabel=r"$x_2/L_2$")


def fig_force_pdfs(ctx):
    """Normal-force pdfs for contacts and distant bridges (normalized by <F^N> and F0)."""
    return _curves_figure(ctx, _matching(ctx.ds, r"^force_pdf"), "force_pdfs", ylog=True)


def fig_gap_pdfs(ctx):
    """Gap and deflection pdfs P(h/a)."""
    return _curves_figure(ctx, _matching(ctx.ds, r"^(gap|deflection)_pdf"), "gap_pdfs", ylog=True)


def fig_age_pdfs(ctx):
    """Contact and bridge age distributions in strain units (exponential tails)."""
    return _curves_figure(ctx, _matching(ctx.ds, r"age.*(pdf|hist)|(pdf|hist).*age"), "age_pdfs",
                          ylog=True, xlabel=r"age $\tau\dot\gamma$")


def fig_clusters(ctx):
    """Mass-averaged cluster size <S>_m versus minimum bond age tau_cl (T2.28)."""
    return _curves_figure(ctx, _matching(ctx.ds, r"cluster_mass_size|mass_averaged_size|S_m"), "clusters",
                          xlabel=r"$\tau_{cl}\dot\gamma$", ylabel=r"$\langle S\rangle_m$", ylog=True)


def fig_cluster_histograms(ctx):
    """Cluster-size histograms in bins of log10(size) (width 1/4), one curve per tau_cl, for
    the first chosen run (SPEC §1.8)."""
    ds = ctx.ds
    name = "cluster_size_hist"
    if not has(ds, name) or ds[name].ndim != ds["mu"].ndim + 2:
        return _skip("cluster_histograms", "no cluster-size histograms")
    runs = [sel for sel in chosen_runs(ds, ctx.max_runs) if np.isfinite(ds[name].sel(sel).values).any()]
    if not runs:
        return _skip("cluster_histograms", "no finished run with clusters")
    h = ds[name].sel(runs[0])
    d_tau, d_size = h.dims
    fig, axs = new_figure()
    ax = axs[0, 0]
    taus = h[d_tau].values if d_tau in h.coords else np.arange(h.shape[0])
    xs = h[d_size].values if d_size in h.coords else np.arange(h.shape[1])
    for k, c in zip(range(h.shape[0]), colors(h.shape[0]), strict=False):
        y = h.values[k]
        ax.step(xs, np.where(y > 0, y, np.nan), where="mid", color=c, label=rf"$\tau_{{cl}}\dot\gamma$={taus[k]:g}")
    ax.set_yscale("log")
    ax.set_xlabel(r"$\log_{10}$ cluster size")
    ax.set_ylabel("clusters per sample")
    ax.set_title(series_label(runs[0]), fontsize=7)
    ax.legend(loc="best")
    return save(fig, ctx.outdir, "cluster_histograms")


def fig_z_of_h(ctx):
    """Cumulative coordination z(h) versus gap (SPEC §1.8)."""
    return _curves_figure(ctx, _matching(ctx.ds, r"^z_of_h"), "z_of_h", xlabel=r"gap $h/a$")


def fig_delta_gamma(ctx):
    """Delta(gamma) (T2.9) time series of chosen runs, read from their run folders."""
    ds = ctx.ds
    if ctx.timeseries is None or "run_id" not in ds:
        return _skip("Delta_gamma", "no run folders")
    runs = chosen_runs(ds, ctx.max_runs)
    curves = []
    for sel in runs:
        rid = str(ds["run_id"].sel(sel).item())
        if not rid:
            continue
        try:
            ts = ctx.timeseries(rid)
        except Exception as exc:  # a run being written, a corrupt segment: just skip it
            log.info("Delta_gamma: run %s unreadable (%s)", rid, exc)
            continue
        # "Delta_loc" is the localization index (T2.9); the engine's "image_shift" is the
        # Lees-Edwards image shift, not to be confused with it
        if "Delta_loc" not in ts or "strain" not in ts:
            continue
        curves.append((sel, ts["strain"], ts["Delta_loc"]))
    if not curves:
        return _skip("Delta_gamma", "no Delta time series in the chosen runs")
    fig, axs = new_figure()
    ax = axs[0, 0]
    for (sel, g, d), c in zip(curves, colors(len(curves)), strict=False):
        ax.plot(g, d, "-", color=c, lw=0.7, label=series_label(sel))
    ax.axhline(0.05, color="grey", ls=":", lw=0.8)
    ax.set_xlabel(label("strain"))
    ax.set_ylabel(label("Delta_loc"))
    ax.legend(loc="best")
    return save(fig, ctx.outdir, "Delta_gamma")


# -- figures: suspensions ---------------------------------------------------------------------
def fig_viscosity(ctx):
    """eta/eta0 versus Phi with the divergence fit A (1 - Phi/Phi*)^-alpha (T1.56) and the
    isotropic-suspension viscosity curve eta_i(Phi) when available."""
    ds = ctx.ds
    if "Vi" not in ds.dims and "Phi_param" in ds.dims and has(ds, "eta_r"):
        # the isotropic-viscosity campaign itself: eta_i over the imposed Phi
        return _isotropic_figure(ctx)
    if not has(ds, "eta_r", "Phi") or "Vi" not in ds.dims:
        return _skip("viscosity", "needs eta_r and Phi over Vi")
    fig, axs = new_figure()
    ax = axs[0, 0]
    # the divergence fit uses a run's point when neither its eta_r nor its Phi is left out;
    # the others are drawn apart, per reason (a run counts under its first one)
    fit = ctx.fits.get("divergence")
    reasons: dict[str, xr.DataArray] = {}
    for var in ("eta_r", "Phi"):
        for reason, mask in fit_exclusions(ds, var, fit).items():
            reasons[reason] = reasons[reason] | mask if reason in reasons else mask
    taken = xr.zeros_like(ds["eta_r"], dtype=bool)
    for reason in list(reasons):
        reasons[reason] = reasons[reason] & ~taken
        taken = taken | reasons[reason]

    def combined(keep):
        e, ee = seed_mean(ds["eta_r"].where(keep), ds["eta_r_err"].where(keep) if "eta_r_err" in ds else None)
        f, fe = seed_mean(ds["Phi"].where(keep), ds["Phi_err"].where(keep) if "Phi_err" in ds else None)
        return e, ee, f, fe

    sets = [("fitted", ~taken, "o", None)] + [
        (reason, mask, EXCLUDED_MARKERS[reason], "white") for reason, mask in reasons.items()]
    drawn = [(name, marker, mfc, combined(mask)) for name, mask, marker, mfc in sets]
    eta = drawn[0][3][0]
    # one curve per combination of the axes other than Vi (e.g. stokes_drag), each with
    # the divergence fit of its own group
    extra = [d for d in eta.dims if d != "Vi"]
    groups = [dict(zip(extra, vals, strict=True))
              for vals in itertools.product(*[eta[d].values.tolist() for d in extra])]
    for sel, color in zip(groups, colors(len(groups)), strict=True):
        def pick(a, sel=sel):
            return None if a is None else a.sel(sel) if sel else a
        tag = ", ".join(f"{k}={v}" for k, v in sel.items())
        fitted_x = np.empty(0)
        for name, marker, mfc, (e, ee, f, fe) in drawn:
            y, x = pick(e).values.ravel(), pick(f).values.ravel()
            ye = pick(ee).values.ravel() if ee is not None else np.zeros_like(y)
            xe = pick(fe).values.ravel() if fe is not None else np.zeros_like(x)
            keep = np.isfinite(x) & np.isfinite(y) & (y > 0)
            if name == "fitted":
                fitted_x = x[keep]
            text = "sheared, pressure imposed" if name == "fitted" else f"{REASONS[name]} (not fitted)"
            if keep.any():
                ax.errorbar(x[keep], y[keep], yerr=np.nan_to_num(ye[keep]),
                            xerr=np.nan_to_num(xe[keep]), fmt=marker, color=color, ms=3.5,
                            mfc=mfc or color, label=text + (f" ({tag})" if tag else ""))
        # the fitted curve spans the points it was fitted to
        p = _fit_params(fit, sel, ["A", "Phi_star", "alpha_eta"])
        if p is not None and fitted_x.size and p[1] > fitted_x.min() - 0.02 + 1e-3:
            xs = np.linspace(fitted_x.min() - 0.02, min(p[1] - 1e-3, fitted_x.max() + 0.01), 100)
            ax.plot(xs, p[0] * (1 - xs / p[1]) ** -p[2], "-", color=color,
                    label=rf"$A(1-\Phi/\Phi^*)^{{-\alpha}}$, $\Phi^*$={p[1]:.3f}")
    iso = ctx.isotropic
    if iso is not None and has(iso, "eta_r"):
        ie, iee = seed_mean(iso["eta_r"], iso.get("eta_r_err"))
        xdim = "Phi" if "Phi" in ie.dims else ie.dims[0]
        ax.errorbar(ie[xdim].values, ie.values.ravel(), yerr=None if iee is None else np.nan_to_num(iee.values.ravel()),
                    fmt="s-", color="tab:red", ms=3, mfc="white", label=r"isotropic $\eta_i(\Phi)$")
    ax.set_yscale("log")
    ax.set_xlabel(label("Phi"))
    ax.set_ylabel(label("eta_r"))
    ax.legend(loc="best")
    return save(fig, ctx.outdir, "viscosity_Phi")


def _isotropic_figure(ctx) -> list[Path]:
    ds = ctx.ds
    eta, err = seed_mean(ds["eta_r"], ds.get("eta_r_err"))
    if "seed" in ds["eta_r"].dims and ds.sizes["seed"] > 1:
        # each run is a near-instantaneous value: the scatter between seeds is the error bar
        n = np.isfinite(ds["eta_r"]).sum("seed")
        err = ds["eta_r"].std("seed", ddof=1, skipna=True) / np.sqrt(n.where(n > 1))
    others = [d for d in eta.dims if d != "Phi_param"]
    if others:
        eta = eta.isel({d: 0 for d in others})
        err = err.isel({d: 0 for d in others}) if err is not None else None
    fig, axs = new_figure()
    ax = axs[0, 0]
    ax.errorbar(eta["Phi_param"].values, eta.values, yerr=None if err is None else np.nan_to_num(err.values),
                fmt="s-", color="tab:red", ms=3, mfc="white", label=r"isotropic $\eta_i(\Phi)$ (pair lubrication)")
    ax.set_yscale("log")
    ax.set_xlabel(label("Phi"))
    ax.set_ylabel(label("eta_r"))
    ax.legend(loc="best")
    return save(fig, ctx.outdir, "isotropic_viscosity")


def fig_suspension_structure(ctx):
    """Contact share of sigma_12, N1, N2, coordination (z_c, z) and fabric versus Vi."""
    if "Vi" not in ctx.ds.dims:
        return _skip("suspension_structure", "no Vi axis")
    return _vs_rate_and_pstar(ctx, ["sigma12_contact_share", "N1", "N2", "z_c", "z", "F12_c"],
                              "suspension_structure")


# -- figures: frictional suspensions (SPEC §2.7) -------------------------------------------
#: The rheology of Boyer, Guazzelli & Pouliquen, "Unifying suspension and granular rheology",
#: Phys. Rev. Lett. 107, 188301 (2011): a fit to pressure-imposed experiments on frictional
#: spheres, J = eta0 gamma_dot / P (= Vi under pressure control), over J ~ 1e-6 ... 0.2;
#: mu1 = 0.32 +- 0.03, phi_m = 0.585 +- 0.002 (SPEC §2.7). Its J and (5/2) phi_m J^(1/2)
#: terms are long-range hydrodynamics, absent from a pair-lubrication model.
BOYER_2011 = {"mu1": 0.32, "mu2": 0.7, "J0": 0.005, "phi_m": 0.585}


def boyer_mu(J, mu1=BOYER_2011["mu1"], mu2=BOYER_2011["mu2"], J0=BOYER_2011["J0"],
             phi_m=BOYER_2011["phi_m"]):
    """mu(J) = mu1 + (mu2 - mu1)/(1 + J0/J) + J + (5/2) phi_m J^(1/2) (Boyer et al. 2011)."""
    J = np.asarray(J, float)
    return mu1 + (mu2 - mu1) / (1.0 + J0 / J) + J + 2.5 * phi_m * np.sqrt(J)


def boyer_phi(J, phi_m=BOYER_2011["phi_m"]):
    """phi(J) = phi_m / (1 + J^(1/2)) (Boyer et al. 2011)."""
    return phi_m / (1.0 + np.sqrt(np.asarray(J, float)))


def friction_axis(ds: xr.Dataset) -> str | None:
    """The dimension of a campaign axis over the friction coefficient ``mu`` (``mu_param``,
    see :mod:`wetshear.analysis.merge`), or None."""
    try:
        dim = json.loads(ds.attrs.get("renamed_axes", "{}")).get("mu")
    except (TypeError, ValueError):
        dim = None
    if dim is None and "mu_param" in ds.dims:
        dim = "mu_param"
    return dim if dim in ds.dims else None


def campaign_base_mu(ds: xr.Dataset) -> float:
    """The friction coefficient ``mu`` of the campaign's ``base`` block (the merged dataset's
    ``campaign_json``); 0 (the engine default) when absent."""
    try:
        raw = json.loads(ds.attrs.get("campaign_json", "{}"))
        return float((raw.get("base") or {}).get("mu", 0.0))
    except (TypeError, ValueError, AttributeError):
        return 0.0


def frictional_part(ds: xr.Dataset) -> tuple[xr.Dataset | None, str]:
    """The runs of a suspension dataset with friction mu > 0 (a ``mu`` campaign axis is cut to
    its values > 0, else the campaign's ``base`` mu decides), and a title naming mu; (None,
    why) when there are none."""
    if ds.attrs.get("engine") != "suspension":
        return None, "not a suspension campaign"
    dim = friction_axis(ds)
    if dim is not None:
        keep = np.asarray(ds[dim].values, float) > 0.0
        if not keep.any():
            return None, "no run with friction mu > 0"
        return ds.isel({dim: np.flatnonzero(keep)}), ""
    mu = campaign_base_mu(ds)
    if not mu > 0.0:
        return None, "frictionless runs (mu = 0)"
    return ds, rf"friction $\mu$ = {mu:g}"


def fig_frictional_rheology(ctx):
    """mu*(J) and Phi(J), J = Vi, of frictional suspensions (mu > 0, SPEC §2.7) with the law
    of Boyer, Guazzelli & Pouliquen (2011), :data:`BOYER_2011`, drawn for comparison."""
    name = "frictional_rheology"
    ds, title = frictional_part(ctx.ds)
    if ds is None:
        return _skip(name, title)
    if "Vi" not in ds.dims or not has(ds, "mu", "Phi"):
        return _skip(name, "needs mu and Phi over Vi")
    fig, axs = new_figure(ncols=2)
    J = np.asarray(ds["Vi"].values, float)
    J = J[np.isfinite(J) & (J > 0)]
    for ax, var, law in ((axs[0, 0], "mu", boyer_mu), (axs[0, 1], "Phi", boyer_phi)):
        groups = list(series(ds, var, "Vi"))
        marked = False
        for (sel, xv, y, e), c in zip(groups, colors(len(groups)), strict=False):
            loc = _localized_along(ds, sel, "Vi")
            errorbar(ax, xv, np.where(loc, np.nan, y), e, c, series_label(sel) or "simulation")
            if loc.any():
                errorbar(ax, xv, np.where(loc, y, np.nan), e, c,
                         None if marked else "localized", marker="s")
                marked = True
        if J.size:
            js = np.geomspace(J.min() / 2.0, J.max() * 2.0, 200)
            ax.plot(js, law(js), "--", color="k", lw=0.8, label="Boyer et al. 2011")
        ax.set_xscale("log")
        ax.set_xlabel(label("J"))
        ax.set_ylabel(label(var))
        ax.legend(loc="best")
    if title:
        axs[0, 0].set_title(title, fontsize=7)
    return save(fig, ctx.outdir, name)


#: sigma_12 shares of the general case (SPEC §2.7): friction is the tangential part of the
#: contact share, tangential lubrication the tangential part of the lubrication share.
FRICTIONAL_SHARES = ["sigma12_contact_share", "sigma12_friction_share",
                     "sigma12_lubrication_share", "sigma12_tangential_lubrication_share"]
#: Columns only the general case (rotations on) emits.
ROTATIONAL_COLUMNS = ("sigma12_friction_share", "sigma12_lubrication_share",
                      "sigma12_tangential_lubrication_share", "sliding_fraction")


def fig_frictional_shares(ctx):
    """The sigma_12 shares (contact, friction, lubrication, tangential lubrication) and the
    sliding fraction of the contacts versus J = Vi, for suspensions with rotations on
    (mu > 0 or tangential lubrication, SPEC §2.7)."""
    name = "frictional_stress_shares"
    ds = ctx.ds
    if ds.attrs.get("engine") != "suspension" or "Vi" not in ds.dims:
        return _skip(name, "needs a suspension campaign over Vi")
    if not any(has(ds, n) for n in ROTATIONAL_COLUMNS):
        return _skip(name, "no rotational columns (mu = 0, no tangential lubrication)")
    shares = [n for n in FRICTIONAL_SHARES if has(ds, n)]
    sliding = has(ds, "sliding_fraction")
    fig, axs = new_figure(ncols=int(bool(shares)) + int(sliding))
    col = 0
    if shares:
        ax = axs[0, col]
        markers = "osD^v<>"
        for var, c in zip(shares, colors(len(shares)), strict=False):
            for k, (sel, xv, y, e) in enumerate(series(ds, var, "Vi")):
                text = label(var) + (f" ({series_label(sel)})" if series_label(sel) else "")
                errorbar(ax, xv, y, e, c, text, marker=markers[k % len(markers)])
        ax.axhline(0.0, color="grey", lw=0.5)
        ax.set_xscale("log")
        ax.set_xlabel(label("J"))
        ax.set_ylabel(r"share of $\sigma_{12}$")
        ax.legend(loc="best")
        col += 1
    if sliding:
        ax = axs[0, col]
        groups = list(series(ds, "sliding_fraction", "Vi"))
        for (sel, xv, y, e), c in zip(groups, colors(len(groups)), strict=False):
            errorbar(ax, xv, y, e, c, series_label(sel) or None)
        ax.set_xscale("log")
        ax.set_xlabel(label("J"))
        ax.set_ylabel(label("sliding_fraction"))
        if len(groups) > 1:
            ax.legend(loc="best")
    return save(fig, ctx.outdir, name)


FIGURES: list[Callable[[FigureContext], list[Path]]] = [
    fig_campaign_axes, fig_mu_rate, fig_phi_rate, fig_quasistatic, fig_yield_locus, fig_coordination,
    fig_stress_shares, fig_normal_stress_differences, fig_anisotropy, fig_delta_gamma,
    fig_velocity_profiles, fig_force_pdfs, fig_gap_pdfs, fig_age_pdfs, fig_clusters,
    fig_cluster_histograms, fig_z_of_h,
    fig_viscosity, fig_suspension_structure, fig_frictional_rheology, fig_frictional_shares,
]


def make_figures(ds: xr.Dataset, fits: dict[str, xr.Dataset] | None, outdir: Path, *,
                 timeseries: Callable[[str], dict] | None = None,
                 isotropic: xr.Dataset | None = None) -> list[Path]:
    """Draw every standard figure the data allow into ``outdir`` (PNG and PDF); returns the
    files written. ``timeseries(run_id)``: a run's time series (for Delta(gamma)). A figure
    that fails is logged and skipped (never fatal for the others)."""
    ctx = FigureContext(ds, fits or {}, Path(outdir), timeseries, isotropic)
    written: list[Path] = []
    for f in FIGURES:
        try:
            written += f(ctx)
        except Exception as exc:  # one broken figure must not lose the others
            log.warning("figure %s failed: %s: %s", f.__name__, type(exc).__name__, exc)
            import matplotlib.pyplot as plt

            plt.close("all")
    return written
