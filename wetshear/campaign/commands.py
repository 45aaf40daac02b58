"""``wetshear expand CAMPAIGN [--json]``: list the runs a campaign defines (no side effects).

The JSON form is a list of objects
``{"run_id", "engine", "params", "seed", "axes", "init", "after", "stop", "run_dir"}``
(``stop`` = ``{"strain", "rel_error", "min_strain"}``). The output is standard JSON:
infinite values (dry runs, ``Pstar: .inf``) are the strings ``"inf"`` / ``"-inf"`` and NaN is
``null``, as in every JSON file wetshear writes
(:func:`wetshear.atomic.jsonable`).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import click

from wetshear.campaign.expand import load_campaign
from wetshear.campaign.spec import Campaign, RunSpec


def run_record(campaign: Campaign, run: RunSpec) -> dict[str, Any]:
    """The JSON-ready description of one run (``expand --json`` prints a list of these)."""
    return {
        "run_id": run.run_id,
        "engine": run.engine,
        "params": run.params,
        "seed": run.seed,
        "axes": run.axes,
        "init": run.init,
        "after": run.after,
        "stop": {"strain": run.stop.strain, "rel_error": run.stop.rel_error,
                 "min_strain": run.stop.min_strain},
        "run_dir": str(campaign.run_dir(run)),
    }


def format_value(v: Any) -> str:
    """Compact text of an axis value for tables (``inf``, ``0.001``, ``maugis``)."""
    if isinstance(v, float):
        return "inf" if math.isinf(v) and v > 0 else f"{v:.6g}"
    if isinstance(v, dict):
        return ",".join(f"{k}={format_value(x)}" for k, x in v.items())
    return str(v)


def runs_table(campaign: Campaign) -> str:
    """A plain-text table: run id, one column per axis, seed, init."""
    axis_names = [a for a in campaign.axes if a != "seed"]
    header = ["run_id", *axis_names, "seed", "init"]
    rows = []
    for run in campaign.runs:
        init = (f"after {run.after} ({run.init['chain']})" if run.after
                else "random packing")
        rows.append([run.run_id, *(format_value(run.axes[a]) for a in axis_names),
                     str(run.seed), init])
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)).rstrip()]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    return "\n".join(lines)


def expand_command(path: str | Path, as_json: bool = False) -> None:
    """Print the runs of the campaign at ``path`` (table, or a JSON list with ``as_json``)."""
    campaign = load_campaign(path)
    if as_json:
        from wetshear.atomic import dumps

        click.echo(dumps([run_record(campaign, r) for r in campaign.runs]))
        return
    n = len(campaign.runs)
    chained = sum(r.after is not None for r in campaign.runs)
    axes = ", ".join(f"{k} ({len(v)})" for k, v in campaign.axes.items()) or "none"
    click.echo(f"campaign {campaign.name}: {n} run{'s' * (n != 1)} of engine "
               f"'{campaign.engine}', axes {axes}"
               + (f", {chained} chained" if chained else "")
               + f"; output {campaign.output}")
    click.echo(runs_table(campaign))
