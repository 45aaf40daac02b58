"""The plots of one run (``wetshear show RUN_DIR``), PNG into ``RUN_DIR/plots/``:
``timeseries.png`` (mu, Phi, sigma22/P, z_c against strain with the detected transient
marked and the steady mean ± err band) and, when there are microstructure samples,
``profiles.png``, ``distributions.png`` and ``ages_clusters.png``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wetshear.plots.style import plt, write_figure

TS_PANELS = (("mu", r"$\mu = |\sigma_{12}|/\sigma_{22}$ (1)"),
             ("Phi", r"solid fraction $\Phi$ (1)"),
             ("sigma22_over_P", r"$\sigma_{22}/P$ (1)"),
             ("z_c", r"contacts per grain $z_c$ (1)"))


def write_plots(out: Path, ts: dict, result: dict, micro: dict) -> list[Path]:
    """Write the PNG plots of one run into ``out``; returns the paths written."""
    out = Path(out)
    written = []
    st = result.get("steady") or {}
    values = result.get("values") or {}
    tr = st.get("transient_strain")
    if ts and "strain" in ts:
        panels = [(k, lab) for k, lab in TS_PANELS if k in ts]
        if panels:
            out.mkdir(parents=True, exist_ok=True)
            fig, axes = plt.subplots(len(panels), 1, figsize=(6, 1.8 * len(panels)),
                                     sharex=True, squeeze=False)
            strain = np.asarray(ts["strain"], float)
            for ax, (k, lab) in zip(axes[:, 0], panels, strict=True):
                ax.plot(strain, np.asarray(ts[k], float), lw=0.6, color="C0")
                v = values.get(k) or {}
                if tr is not None:
                    ax.axvspan(strain[0], tr, color="0.85", lw=0, label="transient")
                if v.get("mean") is not None:
                    m, e = v["mean"], v.get("err") or 0.0
                    ax.axhline(m, color="C3", lw=0.8)
                    ax.axhspan(m - e, m + e, color="C3", alpha=0.25, lw=0)
                ax.set_ylabel(lab)
            axes[-1, 0].set_xlabel(r"shear strain $\gamma$ (1)")
            axes[0, 0].legend(loc="best", fontsize=7)
            fig.tight_layout()
            path = write_figure(fig, out / "timeseries.png", dpi=120)
            plt.close(fig)
            written.append(path)
    ms = result.get("microstructure") or {}
    if ms:
        out.mkdir(parents=True, exist_ok=True)
        written += _micro_plots(out, ms)
    return written


def _curve(ms, name):
    m = ms.get(name)
    if not m or m.get("mean") is None or not isinstance(m["mean"], list):
        return None
    coords = m.get("coords") or {}
    y = np.array([np.nan if v is None else v for v in m["mean"]], dtype=float)
    if y.ndim != 1:
        return None
    x = np.asarray(next(iter(coords.values())), float) if coords else np.arange(len(y))
    e = m.get("err")
    e = np.array([np.nan if v is None else v for v in e], float) if isinstance(e, list) else None
    return x, y, e


def _panel(ax, ms, names, xlabel, ylabel, logy=False):
    drawn = False
    for name, label in names:
        c = _curve(ms, name)
        if c is None or not np.isfinite(c[1]).any():
            continue
        x, y, e = c
        ax.plot(x, y, label=label, lw=0.9)
        if e is not None and e.shape == y.shape:
            ax.fill_between(x, y - e, y + e, alpha=0.25, lw=0)
        drawn = True
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if logy and drawn:
        ax.set_yscale("log")
    if drawn:
        ax.legend(fontsize=6)
    return drawn


def _micro_plots(out: Path, ms: dict) -> list[Path]:
    figs = {
        "profiles.png": [
            (("velocity_profile", r"$v_1/(\dot\gamma L_2)$"),), r"$x_2/L_2$ (1)",
            r"velocity $v_1/(\dot\gamma L_2)$ (1)", False],
        "distributions.png": [
            (("force_pdf_c_mean", "contacts"),), r"$F^N/\langle F^N\rangle$ (1)",
            "pdf (1)", True],
        "ages_clusters.png": [
            (("contact_age_hist", "contacts"), ("bridge_age_hist", "bridges")),
            r"age $\tau\dot\gamma$ (1)", "count per grain (1)", True],
    }
    extra = {
        "profiles.png": ((("solid_fraction_profile", r"$\Phi(x_2)$"),), r"$x_2/L_2$ (1)",
                         r"solid fraction (1)", False),
        "distributions.png": ((("gap_pdf", "gaps"),), r"gap $g/a$ (1)", "pdf (1)", False),
        "ages_clusters.png": ((("z_of_h", "z(h)"),), r"gap $h/a$ (1)",
                              r"cumulative coordination $z(h)$ (1)", False),
    }
    written = []
    for fname, spec in figs.items():
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(7, 2.8))
        d1 = _panel(a1, ms, *spec)
        d2 = _panel(a2, ms, *extra[fname])
        if d1 or d2:
            fig.tight_layout()
            written.append(write_figure(fig, out / fname, dpi=120))
        plt.close(fig)
    return written
