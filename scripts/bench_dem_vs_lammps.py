#!/usr/bin/env python3
"""LAMMPS and wetshear back to back on the same state: the peer throughput ratio (issue 3).

Both start from ``shared/bench/lammps/steady_vc_phi0.5766.data.gz`` (N = 4000,
Phi = 0.5766, steady shear at I = 0.1), dt = 5e-4, skin 0.2 a, Hertz–Mindlin mu = 0.3,
kappa = 8400, zeta = 0.98, warm-up then the median of NREP timed segments:

* LAMMPS: ``bench.sh`` (``in.bench``: volume-controlled, velocity Verlet, 1 MPI rank), and
  with ``--lammps-ranks 1 2`` also ``mpirun -np 2 lmp -in in.bench`` (same deck and variables);
* wetshear: :func:`wetshear.bench.dem.run_interleaved` in a fresh subprocess, its cases'
  segments interleaved — volume control (the deck's set-up) and pressure control (the
  target set-up: Gear-3, sigma_22 = P), dry, 1 thread (and 2 threads with
  ``--threads 1 2``).

Order: LAMMPS, then ``--blocks`` times (wetshear block, LAMMPS): each block's ratio uses the
mean of the two LAMMPS runs around it, and the median over blocks is reported (this VM's
speed drifts by +-30 % from minute to minute). LAMMPS (``lmp`` from
``apt-get install -y lammps``) missing: its part is skipped.

    python scripts/bench_dem_vs_lammps.py [--quick] [--threads 1 2] [--lammps-ranks 1 2]
                                          [--blocks B] [--json out.json]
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


def run_lammps(nwarm: int, nbench: int, nrep: int, ranks: int = 1) -> dict | None:
    """One LAMMPS timing: ``bench.sh`` for one rank; ``mpirun -np ranks lmp`` on the same
    deck (``in.bench``, same variables, median of the timed segments) for more."""
    script = peer_dir() / "bench.sh"
    if shutil.which("lmp") is None or not script.is_file():
        print(f"LAMMPS skipped: {'lmp not installed' if shutil.which('lmp') is None else f'{script} missing'}")
        return None
    if ranks > 1 and shutil.which("mpirun") is None:
        print(f"LAMMPS on {ranks} ranks skipped: mpirun not installed")
        return None
    env = dict(os.environ, NWARM=str(nwarm), NBENCH=str(nbench), NREP=str(nrep))
    if ranks == 1:
        out = subprocess.run(["bash", str(script)], env=env, capture_output=True, text=True,
                             timeout=1800)
        if out.returncode != 0:
            print(f"LAMMPS failed:\n{out.stderr[-2000:]}")
            return None
        m = re.search(r"lammps_particle_steps_per_s=(\d+)", out.stdout)
        segs = [float(x) for x in re.findall(r"-> ([0-9.eE+]+) particle-steps/s", out.stdout)]
        return {"ranks": 1, "particle_steps_per_s": float(m.group(1)), "segments": segs}
    root = ["--allow-run-as-root"] if os.geteuid() == 0 else []
    cmd = ["mpirun", *root, "--oversubscribe", "-np", str(ranks), "lmp", "-in", "in.bench",
           "-log", "none", "-var", "nwarm", str(nwarm), "-var", "nbench", str(nbench),
           "-var", "nrep", str(nrep)]
    out = subprocess.run(cmd, cwd=peer_dir(), capture_output=True, text=True, timeout=1800,
                         env=dict(env, OMP_NUM_THREADS="1"))
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms",
                       out.stdout)
    if out.returncode != 0 or len(loops) < 2:
        print(f"LAMMPS on {ranks} ranks failed:\n{(out.stderr or out.stdout)[-2000:]}")
        return None
    segs = [int(n) * int(st) / float(t) for t, _, st, n in loops[1:]]  # first: the warm-up
    return {"ranks": ranks, "particle_steps_per_s": float(np.median(segs)), "segments": segs}


def _lammps_round(nwarm, nbench, nrep, ranks) -> dict[int, dict]:
    out = {}
    for r in ranks:
        res = run_lammps(nwarm, nbench, nrep, r)
        if res:
            out[r] = res
            print(f"LAMMPS ({r} rank{'s' if r > 1 else ''})          : "
                  f"{res['particle_steps_per_s']:.4g} particle-steps/s")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--quick", action="store_true", help="short segments (noisy; a smoke test)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--blocks", type=int, default=None,
                    help="wetshear blocks, each between two LAMMPS runs (default 3, quick 1)")
    ap.add_argument("--json", type=Path, help="write all results to this file")
    ap.add_argument("--lammps-ranks", type=int, nargs="+", default=[1],
                    help="LAMMPS MPI rank counts timed in each LAMMPS run (e.g. 1 2)")
    args = ap.parse_args(argv)
    nwarm, nbench, nrep = (500, 1000, 1) if args.quick else (2000, 5000, 3)
    blocks = args.blocks or (1 if args.quick else 3)
    print(f"N = 4000, dt = 5e-4, skin 0.2, I = 0.1; warm-up {nwarm}, {nrep} x {nbench} timed steps "
          f"per run; LAMMPS, then {blocks} x (wetshear cases interleaved, LAMMPS): each wetshear "
          "block is compared with the mean of the LAMMPS runs around it (the machine drifts)")
    cases = [dict(N=4000, threads=t, Pstar=math.inf, control=c, start="lammps")
             for t in args.threads for c in ("volume", "pressure")]
    results = {"lammps": [], "wetshear": []}
    before = _lammps_round(nwarm, nbench, nrep, args.lammps_ranks)
    results["lammps"].append(before)
    ratios: dict[tuple, list[float]] = {}
    for blk in range(blocks):
        rows = run_interleaved_subprocess(cases, nrep, 4000 * nbench, warmup=nwarm)
        for r in rows:
            r["block"] = blk
            print(f"wetshear gear3 {r['control']:8s} {r['threads']} thread(s): "
                  f"{r['particle_steps_per_s']:.4g} particle-steps/s (rebuild every "
                  f"{r['steps_per_rebuild'] or 0:.0f} steps, Phi {r['Phi']:.4f})")
        results["wetshear"] += rows
        after = _lammps_round(nwarm, nbench, nrep, args.lammps_ranks) if before else {}
        results["lammps"].append(after)
        for ranks in set(before) & set(after):
            ref = 0.5 * (before[ranks]["particle_steps_per_s"] + after[ranks]["particle_steps_per_s"])
            for r in rows:
                r[f"ratio_to_lammps_{ranks}"] = r["particle_steps_per_s"] / ref
                ratios.setdefault((r["control"], r["threads"], ranks), []).append(
                    r[f"ratio_to_lammps_{ranks}"])
        before = after
    if ratios:
        print("ratio wetshear / LAMMPS, per block against the LAMMPS runs around it:")
        summary = {}
        for (control, threads, ranks), q in sorted(ratios.items()):
            summary[f"{control}_{threads}_vs_{ranks}"] = {"median": float(np.median(q)), "blocks": q}
            print(f"  {control:8s} {threads} thread(s) / LAMMPS {ranks} rank(s): median "
                  f"{np.median(q):.3f}  (blocks: {', '.join(f'{x:.3f}' for x in q)})")
        results["summary"] = summary
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
