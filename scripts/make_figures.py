"""`make figures`: regenerate every figure of the shipped campaigns from their data.

For the quickstart campaign the missing runs are run first (``wetshear run`` skips the
finished ones and resumes interrupted ones). The big campaigns (chapter 2 and variants,
suspension, isotropic viscosity) take days of CPU: they are merged, fitted and drawn from
whatever data they have (partial is fine), and their missing runs are run only with
``--run-all`` or when named with ``--run NAME``. Each campaign with data also gets a picture
of the cell of its representative runs (the ends of its first axis and its localized run of
smallest P*) in ``<output>/figures/snapshots/<run_id>.png``.

Usage::

    python scripts/make_figures.py [--run-all] [--run NAME ...] [--only NAME ...] [-j N]
"""

from __future__ import annotations

import argparse
import logging
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CAMPAIGNS = ROOT / "campaigns"
# the isotropic-viscosity dataset must exist before the suspension figures are drawn
ORDER = ["quickstart", "isotropic_viscosity", "suspension"]


def _has_data(campaign) -> bool:
    runs = Path(campaign.output) / "runs"
    return runs.is_dir() and any(runs.glob("*/result.json"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run-all", action="store_true", help="run the missing runs of every campaign")
    ap.add_argument("--run", action="append", default=["quickstart"], metavar="NAME",
                    help="also run the missing runs of this campaign (file stem); quickstart always")
    ap.add_argument("--only", action="append", default=None, metavar="NAME",
                    help="restrict to these campaigns (file stems)")
    ap.add_argument("-j", "--jobs", type=int, default=None)
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")

    from wetshear.analysis.commands import analyse_command
    from wetshear.analysis.render import campaign_snapshots
    from wetshear.campaign.expand import load_campaign

    files = sorted(CAMPAIGNS.glob("*.yaml"), key=lambda p: (ORDER.index(p.stem) if p.stem in ORDER
                                                            else len(ORDER), p.stem))
    if args.only:
        files = [f for f in files if f.stem in args.only]
    status = 0
    for path in files:
        campaign = load_campaign(path)
        if args.run_all or path.stem in args.run:
            cmd = [sys.executable, "-m", "wetshear.cli", "run", str(path)]
            if args.jobs:
                cmd += ["-j", str(args.jobs)]
            print(f"== {path.name}: running the missing runs", flush=True)
            rc = subprocess.call(cmd)
            if rc != 0:
                print(f"   {path.name}: wetshear run exited with {rc}; drawing what exists", flush=True)
                status = max(status, 1)
        if not _has_data(campaign):
            print(f"== {path.name}: no data yet (skipped; `wetshear run {path}` or --run {path.stem})")
            continue
        print(f"== {path.name}: merge, fits, figures -> {campaign.output}", flush=True)
        analyse_command(path, include_localized=False, figures=True)
        for picture in campaign_snapshots(campaign):  # the cell of its representative runs
            print(f"   {picture}", flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
