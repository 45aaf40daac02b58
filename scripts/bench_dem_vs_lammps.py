#!/usr/bin/env python3
"""LAMMPS and wetshear back to back on the same state: the peer throughput ratio (issue 3).

Both start from ``shared/bench/lammps/steady_vc_phi0.5766.data.gz`` (N = 4000,
Phi = 0.5766, steady shear at I = 0.1), dt = 5e-4, skin 0.2 a, Hertz–Mindlin mu = 0.3,
kappa = 8400, zeta = 0.98, warm-up then the median of NREP timed segments:

* LAMMPS: ``bench.sh`` (``in.bench``: volume-controlled, velocity Verlet, 1 MPI rank);
* wetshear: ``run_benchmark`` in a fresh subprocess per case — volume control (the deck's
  set-up) and pressure control (the target set-up: Gear-3, sigma_22 = P), dry, 1 thread
  (and 2 threads with ``--threads 1 2``).

Order: LAMMPS, wetshear cases, LAMMPS again (so drifting machine load shows up as a
difference between the two LAMMPS numbers). Ratios use the mean of the two LAMMPS runs.
LAMMPS (``lmp`` from ``apt-get install -y lammps``) missing: its part is skipped.

    python scripts/bench_dem_vs_lammps.py [--quick] [--threads 1 2] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from wetshear.dem.bench import peer_dir  # noqa: E402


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


def run_wetshear(**kw) -> dict:
    code = ("import json, sys; from wetshear.dem.bench import run_benchmark; "
            "print('RESULT ' + json.dumps(run_benchmark(**json.loads(sys.argv[1]))))")
    env = dict(os.environ)
    env.setdefault("NUMBA_THREADING_LAYER", "omp")
    out = subprocess.run([sys.executable, "-c", code, json.dumps(kw)], env=env,
                         capture_output=True, text=True, timeout=3600)
    if out.returncode != 0:
        raise RuntimeError(f"wetshear bench failed:\n{out.stderr[-3000:]}")
    line = [x for x in out.stdout.splitlines() if x.startswith("RESULT ")][-1]
    return json.loads(line[len("RESULT "):])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--quick", action="store_true", help="short segments (noisy; a smoke test)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1])
    ap.add_argument("--json", type=Path, help="write all results to this file")
    args = ap.parse_args(argv)
    nwarm, nbench, nrep = (500, 1000, 1) if args.quick else (2000, 5000, 3)
    print(f"N = 4000, dt = 5e-4, skin 0.2, I = 0.1; warm-up {nwarm}, {nrep} x {nbench} timed steps "
          "(machine possibly shared: only same-run ratios mean anything)")
    results = {"lammps": []}
    lmp = run_lammps(nwarm, nbench, nrep)
    if lmp:
        results["lammps"].append(lmp)
        print(f"LAMMPS (1 rank)                      : {lmp['particle_steps_per_s']:.4g} particle-steps/s")
    cases = [(c, t) for t in args.threads for c in ("volume", "pressure")]
    results["wetshear"] = []
    for control, threads in cases:
        r = run_wetshear(N=4000, threads=threads, steps=nbench, warmup=nwarm, repeats=nrep,
                         control=control, start="lammps")
        results["wetshear"].append(r)
        print(f"wetshear gear3 {control:8s} {threads} thread(s): {r['particle_steps_per_s']:.4g} "
              f"particle-steps/s (compile {r['compile_seconds']:.2f} s, rebuild every "
              f"{r['steps_per_rebuild'] or 0:.0f} steps, Phi {r['Phi']:.4f})")
    lmp2 = run_lammps(nwarm, nbench, nrep) if lmp else None
    if lmp2:
        results["lammps"].append(lmp2)
        print(f"LAMMPS again                         : {lmp2['particle_steps_per_s']:.4g} particle-steps/s")
    if results["lammps"]:
        ref = sum(x["particle_steps_per_s"] for x in results["lammps"]) / len(results["lammps"])
        print(f"ratio wetshear/LAMMPS (LAMMPS mean {ref:.4g}):")
        best = max(max(x["segments"] or [x["particle_steps_per_s"]]) for x in results["lammps"])
        print(f"  (and best segment / best LAMMPS segment {best:.4g}: the least loaded moments)")
        for r in results["wetshear"]:
            ratio = r["particle_steps_per_s"] / ref
            r["ratio_to_lammps"] = ratio
            r["best_segment_ratio_to_lammps"] = max(r["segment_particle_steps_per_s"]) / best
            print(f"  {r['control']:8s} {r['threads']} thread(s): {ratio:.3f}  "
                  f"(best segments: {r['best_segment_ratio_to_lammps']:.3f})")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
