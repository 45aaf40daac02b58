"""Figure style and output: matplotlib (Agg), publication sizes, PNG + PDF, axis labels with
units. Importing this module selects the non-interactive Agg backend."""

from __future__ import annotations

import logging
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from wetshear.atomic import atomic_path  # noqa: E402

log = logging.getLogger("wetshear.plots")

RC = {
    "figure.figsize": (3.4, 2.6),  # one journal column
    "figure.dpi": 150,
    "savefig.dpi": 300,
    "font.size": 8,
    "axes.labelsize": 9,
    "legend.fontsize": 6.5,
    "legend.frameon": False,
    "lines.linewidth": 1.0,
    "lines.markersize": 3.5,
    "errorbar.capsize": 1.5,
    "axes.grid": False,
    "xtick.direction": "in",
    "ytick.direction": "in",
    "xtick.top": True,
    "ytick.right": True,
    "savefig.bbox": "tight",
    "pdf.fonttype": 42,
}

#: Axis labels (mathtext) with units; reduced units a = m = P = 1 (dem), a = eta0 = P = 1.
LABELS = {
    "I": r"inertial number $I$",
    "Pstar": r"reduced pressure $P^*$",
    "Vi": r"viscous number $\mathcal{V}$",
    "V": r"meniscus volume $V/a^3$",
    "mu": r"$\mu^*$",
    "Phi": r"solid fraction $\Phi$",
    "z_c": r"$z_c$",
    "z_d": r"$z_d$",
    "z": r"$z$",
    "N1": r"$N_1/P$",
    "N2": r"$N_2/P$",
    "eta_r": r"$\eta/\eta_0$",
    "sigma": r"$\sigma$ [$F_0/a^2$]",
    "tau": r"$\tau$ [$F_0/a^2$]",
    "strain": r"strain $\gamma$",
    "Delta_loc": r"$\Delta(\gamma)$",
    "x2_over_L2": r"$x_2/L_2$",
    "velocity_profile": r"$v_1(x_2)/(\dot\gamma L_2)$",
    "solid_fraction_profile": r"$\Phi(x_2)$",
    "z_of_h": r"$z(h)$",
    "F12_c": r"contact fabric $F_{12}^c$",
    "F12_d": r"bridge fabric $F_{12}^d$",
    "force_anisotropy_12_c": r"force anisotropy $\mathcal{F}_{12}^c$",
    "force_anisotropy_12_d": r"force anisotropy $\mathcal{F}_{12}^d$",
    "length_anisotropy_12_c": r"length anisotropy $\mathcal{L}_{12}^c$",
    "length_anisotropy_12_d": r"length anisotropy $\mathcal{L}_{12}^d$",
    "sigma12_distant_share": r"$\sigma_{12}^{d}/\sigma_{12}$ (distant)",
    "sigma12_capillary_share": r"$\sigma_{12}^{cap}/\sigma_{12}$ (capillary)",
    "sigma12_tangential_share": r"$\sigma_{12}^{T}/\sigma_{12}$ (tangential)",
    "sigma12_contact_share": r"$\sigma_{12}^{c}/\sigma_{12}$ (contact)",
    "sigma12_friction_share": r"$\sigma_{12}^{c,T}/\sigma_{12}$ (friction)",
    "sigma12_lubrication_share": r"$\sigma_{12}^{L}/\sigma_{12}$ (lubrication)",
    "sigma12_tangential_lubrication_share": r"$\sigma_{12}^{L,T}/\sigma_{12}$ (tangential lubrication)",
    "sliding_fraction": "sliding fraction of the contacts",
    "J": r"viscous number $J = \mathcal{V}$",
    "z_plus": r"$z_+$",
    "z_minus": r"$z_-$",
    "rattlers": "rattler fraction",
    "h_over_a": r"gap $h/a$",
    "age_strain": r"age $\tau\dot\gamma$",
    "tau_cl": r"$\tau_{cl}\dot\gamma$",
}


def label(name: str, units: str | None = None) -> str:
    """Axis label of a variable: the table above, else the name with its units (the
    reduced unit of a dataset variable: its ``reduced_units``, see :func:`units_of`)."""
    if name in LABELS:
        return LABELS[name]
    text = name.replace("_", " ")
    return f"{text} [{units}]" if units and units != "1" else text


def units_of(da) -> str | None:
    """The unit to print for a dataset variable: ``reduced_units`` (e.g. "P") when the
    variable is in the engine's reduced units (its CF ``units`` is then "1"), else ``units``."""
    attrs = getattr(da, "attrs", {}) or {}
    return attrs.get("reduced_units") or attrs.get("units")


def new_figure(ncols: int = 1, nrows: int = 1, **kw):
    plt.rcParams.update(RC)
    w, h = RC["figure.figsize"]
    return plt.subplots(nrows, ncols, figsize=(w * ncols, h * nrows), squeeze=False,
                        layout="constrained", **kw)


def save(fig, outdir: Path, name: str) -> list[Path]:
    """Write ``<outdir>/<name>.png`` and ``.pdf``; close the figure."""
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    for ax in fig.axes:
        _tidy_log_ticks(ax)
    paths = []
    for ext in ("png", "pdf"):
        p = outdir / f"{name}.{ext}"
        write_figure(fig, p)
        paths.append(p)
    plt.close(fig)
    return paths


def write_figure(fig, path: Path, **savefig_kw) -> Path:
    """``fig.savefig`` into ``path`` atomically (:func:`wetshear.atomic.atomic_path`: a
    temporary file, fsync, rename, fsync of the folder); the format is ``path``'s suffix."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip("."), **savefig_kw)
    return path


def _tidy_log_ticks(ax) -> None:
    """Log axes spanning under ~2 decades: label 1-2-5 ticks in plain numbers instead of
    matplotlib's overlapping minor 'a x 10^b' labels."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, LogLocator, NullFormatter

    for axis, scale, lim in ((ax.xaxis, ax.get_xscale(), ax.get_xlim()),
                             (ax.yaxis, ax.get_yscale(), ax.get_ylim())):
        lo, hi = sorted(lim)
        if scale != "log" or lo <= 0 or np.log10(hi / lo) > 2.0:
            continue
        if isinstance(axis.get_major_locator(), FixedLocator):
            continue  # ticks set on purpose (the "dry" tick of a P* axis, categories)
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        axis.set_minor_formatter(NullFormatter())


def colors(n: int):
    """n distinguishable colours (viridis, dark to light, avoiding the pale end)."""
    cmap = plt.get_cmap("viridis")
    return [cmap(x) for x in np.linspace(0.0, 0.85, max(n, 1))]
