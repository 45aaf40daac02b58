#!/usr/bin/env python3
"""The liquid-migration comparison of ``campaigns/migration*.yaml`` (issue 30,
docs/migration.md) as a markdown table, from the runs' ``result.json``.

    python scripts/migration_report.py campaigns/migration_small.yaml [--json out.json]

Per run (P*, I, constant V or migration): mu*, Phi, z_d, S_w (T2.2) and S_w_bridges,
<Delta>, w_band and w_outside (w/<w> inside and outside the sheared band, with their
blocking errors) and the mean bridge volume; below the table, the bridge-volume pdf of
each migration run (V_b/V_max, averaged microstructure samples past the transient).
The last column is the paired difference w_band - w_outside per sample past the transient
with its own blocking error (from the time series). Values are the steady-state means and
blocking errors of ``result.json``; "-" where a run
has no such value (constant V: no liquid columns), "n/p" after an error where the blocking
found no plateau (the series is too short for a trusted error bar).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from wetshear.campaign.expand import load_campaign
from wetshear.execution.runner import run_store
from wetshear.statistics.blocking import blocking

COLUMNS = ("mu", "Phi", "z_d", "S_w", "S_w_bridges", "Delta_mean", "w_band", "w_outside",
           "bridge_volume_mean", "w_spread")


def _fmt(v: dict | None) -> str:
    if not v or v.get("mean") is None:
        return "-"
    m, e = v["mean"], v.get("err")
    if e is None:
        return f"{m:.4g}"
    return f"{m:.4g} ± {e:.2g}" + ("" if v.get("plateau", True) else " n/p")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", type=Path)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    camp = load_campaign(args.campaign)
    rows = []
    for spec in camp.runs:
        path = camp.run_dir(spec) / "result.json"
        if not path.exists():
            continue
        r = json.loads(path.read_text())
        mig = r["params"]["capillary"].get("migration")
        # the paired difference w_band - w_outside past the transient, with its own
        # blocking error (the two series are correlated: one liquid, one band per sample)
        diff = None
        if mig:
            ts = run_store(camp.output, spec.run_id).timeseries()
            t0 = r["steady"]["transient_strain"] or 0.0
            keep = np.asarray(ts["strain"]) >= t0
            d = (np.asarray(ts["w_band"]) - np.asarray(ts["w_outside"]))[keep]
            d = d[np.isfinite(d)]
            if len(d) > 1:
                b = blocking(d)
                diff = {"mean": float(b.mean), "err": float(b.err), "plateau": bool(b.plateau)}
        rows.append({"w_band_minus_outside": diff, "run_id": r["run_id"], "Pstar": r["params"]["Pstar"], "I": r["params"]["I"],
                     "liquid": "migration" if mig else "constant V", "strain": r["strain"],
                     "transient": r["steady"]["transient_strain"], "localized": r["localized"],
                     "values": {k: r["values"].get(k) for k in COLUMNS},
                     "bridge_volume_pdf": (r["microstructure"].get("bridge_volume_pdf") or {}).get("mean")})
    rows.sort(key=lambda x: (x["Pstar"], -x["I"], x["liquid"]))
    print("| P* | I | liquid | strain (transient) | " + " | ".join(COLUMNS)
          + " | w_band - w_outside |")
    print("|" + "---|" * (5 + len(COLUMNS)))
    for x in rows:
        print(f"| {x['Pstar']:g} | {x['I']:g} | {x['liquid']} | {x['strain']:.3g} "
              f"({x['transient'] if x['transient'] is None else round(x['transient'], 2)}) | "
              + " | ".join(_fmt(x["values"][k]) for k in COLUMNS) + " | "
              + _fmt(x["w_band_minus_outside"]) + " |")
    print("\nbridge-volume pdf, V_b/V_max in 20 bins of 0.05 (migration runs):")
    for x in rows:
        if x["bridge_volume_pdf"] is not None:
            pdf = " ".join(f"{p:.2f}" if p is not None else "nan" for p in x["bridge_volume_pdf"])
            print(f"  P* = {x['Pstar']:g}, I = {x['I']:g}: {pdf}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
