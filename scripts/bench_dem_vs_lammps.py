#!/usr/bin/env python3
"""LAMMPS and wetshear back to back on the same state: the peer throughput ratio (issue 3).

Both start from ``shared/bench/lammps/steady_vc_phi0.5766.data.gz`` (N = 4000,
Phi = 0.5766, steady shear at I = 0.1), dt = 5e-4, skin 0.2 a, Hertz–Mindlin mu = 0.3,
kappa = 8400, zeta = 0.98, warm-up then the median of NREP timed segments:

* LAMMPS: ``bench.sh`` (``in.bench``: volume-controlled, velocity Verlet, 1 MPI rank);
* wetshear: :func:`wetshear.bench.dem.run_interleaved` in a fresh subprocess, its cases'
  segments interleaved — volume control (the deck's set-up) and pressure control (the
  target set-up: Gear-3, sigma_22 = P), dry, 1 thread (and 2 threads with
  ``--threads 1 2``).

Order: LAMMPS, then ``--blocks`` times (wetshear block, LAMMPS): each block's ratio uses the
mean of the two LAMMPS runs around it, and the median over blocks is reported (this VM's
speed drifts by +-30 % from minute to minute). LAMMPS (``lmp`` from
``apt-get install -y lammps``) missing: its part is skipped.

    python scripts/bench_dem_vs_lammps.py [--quick] [--threads 1 2] [--blocks B] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from wetshear.bench.dem import peer_dir, run_interleaved_subprocess  # noqa: E402


def run_lammps(nwarm: int, nbench: int, nrep: int) -> dict | None:
    script = peer_dir() / "bench.sh"
    if shutil.which("lmp") is None or not script.is_file():
        print(f"LAMMPS skipped: {'lmp not installed' if shutil.which('lmp') is None else f'{script} missing'}")
        return None
    env = dict(os.environ, NWARM=str(nwarm), NBENCH=str(nbench), NREP=str(nrep))
    out = subprocess.run(["bash", str(script)], env=env, capture_output=True, text=True,
                         timeout=1800)
    if out.returncode != 0:
        print(f"LAMMPS failed:\n{out.stderr[-2000:]}")
        return None
    m = re.search(r"lammps_particle_steps_per_s=(\d+)", out.stdout)
    segs = [float(x) for x in re.findall(r"-> ([0-9.eE+]+) particle-steps/s", out.stdout)]
    return {"particle_steps_per_s": float(m.group(1)), "segments": segs}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--quick", action="store_true", help="short segments (noisy; a smoke test)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--blocks", type=int, default=None,
                    help="wetshear blocks, each between two LAMMPS runs (default 3, quick 1)")
    ap.add_argument("--json", type=Path, help="write all results to this file")
    args = ap.parse_args(argv)
    nwarm, nbench, nrep = (500, 1000, 1) if args.quick else (2000, 5000, 3)
    blocks = args.blocks or (1 if args.quick else 3)
    print(f"N = 4000, dt = 5e-4, skin 0.2, I = 0.1; warm-up {nwarm}, {nrep} x {nbench} timed steps "
          f"per run; LAMMPS, then {blocks} x (wetshear cases interleaved, LAMMPS): each wetshear "
          "block is compared with the mean of the LAMMPS runs around it (the machine drifts)")
    cases = [dict(N=4000, threads=t, Pstar=math.inf, control=c, start="lammps")
             for t in args.threads for c in ("volume", "pressure")]
    results = {"lammps": [], "wetshear": []}
    lmp = run_lammps(nwarm, nbench, nrep)
    if lmp:
        results["lammps"].append(lmp)
        print(f"LAMMPS (1 rank)           : {lmp['particle_steps_per_s']:.4g} particle-steps/s")
    ratios: dict[tuple, list[float]] = {}
    for blk in range(blocks):
        rows = run_interleaved_subprocess(cases, nrep, 4000 * nbench, warmup=nwarm)
        for r in rows:
            r["block"] = blk
            print(f"wetshear gear3 {r['control']:8s} {r['threads']} thread(s): "
                  f"{r['particle_steps_per_s']:.4g} particle-steps/s (rebuild every "
                  f"{r['steps_per_rebuild'] or 0:.0f} steps, Phi {r['Phi']:.4f})")
        results["wetshear"] += rows
        after = run_lammps(nwarm, nbench, nrep) if lmp else None
        if after:
            results["lammps"].append(after)
            print(f"LAMMPS (1 rank)           : {after['particle_steps_per_s']:.4g} particle-steps/s")
            ref = 0.5 * (results["lammps"][-2]["particle_steps_per_s"] + after["particle_steps_per_s"])
            for r in rows:
                r["ratio_to_lammps"] = r["particle_steps_per_s"] / ref
                ratios.setdefault((r["control"], r["threads"]), []).append(r["ratio_to_lammps"])
    if ratios:
        print("ratio wetshear / LAMMPS (1 rank), per block against the LAMMPS runs around it:")
        summary = {}
        for (control, threads), q in ratios.items():
            summary[f"{control}_{threads}"] = {"median": float(np.median(q)), "blocks": q}
            print(f"  {control:8s} {threads} thread(s): median {np.median(q):.3f}  "
                  f"(blocks: {', '.join(f'{x:.3f}' for x in q)})")
        results["summary"] = summary
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
