"""``wetshear show RUN_DIR``: one run's parameters, steady-state summary and plots.

The summary comes from ``result.json`` when the run has one, otherwise it is computed from
the stored time series with :func:`wetshear.statistics.steady.summarize` (and said so). The
plots (:func:`wetshear.plots.run.write_plots`) go to ``RUN_DIR/plots/``; with ``--render``
also the picture of the cell, ``RUN_DIR/plots/snapshot.png``
(:func:`wetshear.analysis.render.render_run`).
"""

from __future__ import annotations

import math
from pathlib import Path

import click

from wetshear.errors import InputError
from wetshear.execution.store import RunStore
from wetshear.plots.run import write_plots
from wetshear.statistics.steady import summarize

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


def load_run(run_dir: Path):
    """(params, result, timeseries, microstructure) of a run folder
    (:class:`wetshear.execution.store.RunStore`); missing parts are None / {}."""
    store = RunStore(Path(run_dir))
    params, result = store.params(), store.result()
    try:
        ts, micro = store.timeseries(), store.microstructure()
    except Exception:  # unreadable samples must not hide the summary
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
                    "yes" if plateau else "NO (err extrapolated from the blocking curve)")
            lines.append(f"{k:<{width}}  {format_value(v.get('mean'), v.get('err')):<26} "
                         f"{v.get('units', ''):<6} {flag}")
    return lines


def show_command(run_dir: Path, plots: bool = True, render: bool = False) -> None:
    """Print the run's parameters and steady-state summary; write its plots (and, with
    ``render``, the picture of its latest state)."""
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
    if render:
        from wetshear.analysis.render import render_run

        click.echo(f"wrote {render_run(run_dir)}")
