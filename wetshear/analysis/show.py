"""``wetshear show RUN_DIR``: one run's parameters, steady-state summary and plots.

The summary comes from ``result.json`` when the run has one, otherwise it is computed from
the stored time series with :func:`wetshear.analysis.steady.summarize` (and said so). Plots
(PNG, matplotlib Agg) go to ``RUN_DIR/plots/``: ``timeseries.png`` (mu, Phi,
sigma22/P, z_c against strain with the detected transient marked and the steady mean ± err
band) and, when there are microstructure samples, ``profiles.png``,
``distributions.png`` and ``ages_clusters.png``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import click
import numpy as np

from wetshear.errors import InputError

KEY_ORDER = ("mu", "Phi", "sigma22_over_P", "N1", "N2", "z_c", "z_d", "z_plus", "z_minus",
             "rattlers", "F12_c", "F12_d", "S_w", "Delta_mean", "H_over_L2")


def format_value(mean, err) -> str:
    """``mean ± err`` with err to 2 significant digits and mean to the same decimal."""
    if mean is None:
        return "n/a"
    if err is None or not math.isfinite(err) or err <= 0:
        return f"{mean:.6g}" + ("" if err is None else " ± 0")
    digits = max(0, 1 - int(math.floor(math.log10(err))))
    if digits > 12:
        return f"{mean:.6g} ± {err:.2g}"
    return f"{mean:.{digits}f} ± {err:.{digits}f}"


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def load_run(run_dir: Path):
    """(params, result, timeseries, microstructure) of a run folder; missing parts are
    None / {}. Uses :class:`wetshear.execution.store.RunStore` when available."""
    run_dir = Path(run_dir)
    try:
        from wetshear.execution.store import RunStore
    except ImportError:
        RunStore = None
    if RunStore is not None:
        store = RunStore(run_dir)
        params, result = store.params(), store.result()
        try:
            ts, micro = store.timeseries(), store.microstructure()
        except Exception:  # unreadable samples must not hide the summary
            ts, micro = {}, {}
    else:
        params = _read_json(run_dir / "params.json")
        result = _read_json(run_dir / "result.json")
        ts, micro = {}, {}
    return params, result, ts or {}, micro or {}


def summary_lines(params: dict | None, result: dict, computed: bool = False) -> list[str]:
    """The text printed by ``wetshear show`` (one string per line)."""
    lines = []
    p = params or {}
    rid = p.get("run_id") or result.get("run_id", "?")
    lines.append(f"run {rid}  engine {p.get('engine') or result.get('engine', '?')}  "
                 f"seed {p.get('seed', result.get('seed', '?'))}")
    axes = p.get("axes") or result.get("axes") or {}
    if axes:
        lines.append("axes: " + ", ".join(f"{k}={v}" for k, v in axes.items()))
    phys = p.get("params") or result.get("params") or {}
    if phys:
        flat = []
        for k, v in phys.items():
            if isinstance(v, dict):
                flat += [f"{k}.{kk}={vv}" for kk, vv in v.items()]
            else:
                flat.append(f"{k}={v}")
        lines.append("params: " + ", ".join(flat))
    if "state" in result or "strain" in result:
        lines.append(f"state: {result.get('state', '?')}  strain: {result.get('strain', '?')}")
    st = result.get("steady") or {}
    if computed:
        lines.append("(no result.json: summary computed from the stored time series)")
    if st:
        w = st.get("window") or [None, None]
        lines.append(f"transient: strain {st.get('transient_strain')}  window "
                     f"[{w[0]}, {w[1]}]  samples {st.get('n_samples')}  "
                     f"plateau reached: {'yes' if st.get('plateau_reached') else 'NO'}")
        lines.append(f"method: {st.get('method')}")
    lines.append(f"localized: {'YES' if result.get('localized') else 'no'}")
    values = result.get("values") or {}
    names = [k for k in KEY_ORDER if k in values] + sorted(k for k in values if k not in KEY_ORDER)
    if names:
        width = max(len(n) for n in names)
        lines.append("")
        lines.append(f"{'quantity':<{width}}  {'value ± err':<26} {'units':<6} plateau")
        for k in names:
            v = values[k]
            plateau = v.get("plateau")
            flag = ("-" if plateau is None else  # not a blocking error (e.g. a fit)
                    "yes" if plateau else "NO (err is a lower bound)")
            lines.append(f"{k:<{width}}  {format_value(v.get('mean'), v.get('err')):<26} "
                         f"{v.get('units', ''):<6} {flag}")
    return lines


def show_command(run_dir: Path, plots: bool = True) -> None:
    """Print the run's parameters and steady-state summary; write its plots."""
    run_dir = Path(run_dir)
    params, result, ts, micro = load_run(run_dir)
    if params is None and result is None and not ts:
        raise InputError(f"{run_dir}: not a run folder (no params.json, result.json or "
                         f"samples); pass <output>/runs/<run_id>")
    computed = False
    if result is None or "values" not in result:
        if not ts:
            result = result or {}
        else:
            from wetshear.analysis.steady import summarize

            result = {**(result or {}), **summarize(ts, micro or None)}
            computed = True
    for line in summary_lines(params, result, computed):
        click.echo(line)
    if plots:
        written = write_plots(run_dir / "plots", ts, result, micro)
        for path in written:
            click.echo(f"wrote {path}")
        if not written:
            click.echo("no samples to plot")


# -- plots --------------------------------------------------------------------------------
TS_PANELS = (("mu", r"$\mu = |\sigma_{12}|/\sigma_{22}$ (1)"),
             ("Phi", r"solid fraction $\Phi$ (1)"),
             ("sigma22_over_P", r"$\sigma_{22}/P$ (1)"),
             ("z_c", r"contacts per grain $z_c$ (1)"))


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def write_plots(out: Path, ts: dict, result: dict, micro: dict) -> list[Path]:
    """Write the PNG plots of one run into ``out``; returns the paths written."""
    plt = _plt()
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
            path = out / "timeseries.png"
            fig.savefig(path, dpi=120)
            plt.close(fig)
            written.append(path)
    ms = result.get("microstructure") or {}
    if ms:
        out.mkdir(parents=True, exist_ok=True)
        written += _micro_plots(plt, out, ms)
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


def _micro_plots(plt, out: Path, ms: dict) -> list[Path]:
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
            fig.savefig(out / fname, dpi=120)
            written.append(out / fname)
        plt.close(fig)
    return written
