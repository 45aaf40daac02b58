#!/usr/bin/env python3
"""What snapshot frames (``sample.snapshots``, issue 28) cost and weigh, dem engine.

N = 4000 (default), wet (P* = 1, V = 1e-3 a^3: contacts and distant bridges, the largest
frames) and dry, 1 thread, the benchmark state of :mod:`wetshear.bench.dem` after a short
warm-up. Round by round, interleaved (this shared machine's speed drifts; only ratios of
one round mean anything): the time of ``steps`` steps, and the time of one snapshot as the
runner takes it (``simulation_frame``: the configuration of the interacting pairs and the
GSD frame) plus its share of appending to the trajectory and fsyncing (``Trajectory.append``),
a sample (``sim.sample()``), and the same frame written as extended XYZ. Reported (medians of per-round values):

* ``snapshot_seconds`` (build + write) and its parts, ``step_seconds``;
* ``share_of_steps_at_I`` / ``share_of_run_at_I``: snapshot time / wall time of 0.1 strain
  of shear at inertial number I (0.1 / (I dt) steps; the run's time adds its 10 samples
  at ``sample.every_strain`` = 0.01), for I = 1e-3 ... 0.562 (the chapter-2 range): the cost
  of ``snapshots: {every_strain: 0.1}``. Frames are appended as the runner does, ``--batch``
  (10) at a time at a checkpoint (``checkpoint.every_strain`` = 1); the write of a frame
  alone (a checkpoint after every frame) is reported too;
* ``first_frame_bytes`` (with the constant diameters, masses and types) and ``frame_bytes``
  (each later frame), pairs (bonds) per frame, ``xyz_frame_bytes`` (no pairs).

The suspension engine (N = 500 by default: at N = 4000 one round takes minutes) is timed the
same way against the wall time of 0.1 strain.

    python scripts/bench_snapshots.py [--N 4000] [--rounds 5] [--steps 200] [--batch 10]
                                      [--suspension-N 500] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

I_VALUES = (1e-3, 1e-2, 0.1, 0.316, 0.562)
STRAIN = 0.1


def _case(N: int, Pstar: float, rounds: int, steps: int, warmup: int, batch: int,
          folder: Path) -> dict:
    from wetshear.bench import dem as bench
    from wetshear.execution.trajectory import Trajectory, simulation_frame
    from wetshear.measure.snapshot import extxyz_frame

    bench._compile(Pstar, "pressure", "gear3", bench.BENCH_DT, 1)
    sim, origin, _ = bench._warmed_up(N, 1, Pstar, warmup=warmup)
    traj = Trajectory(folder / f"bench_{Pstar}.gsd")
    traj.append([simulation_frame(sim)])  # frame 0 (constant chunks); compiles the helpers
    first = traj.path.stat().st_size
    sim.sample()
    rows = []
    for _ in range(rounds):
        step = build = 0.0
        frames = []
        for _ in range(batch):  # the frames one checkpoint appends
            t0 = time.perf_counter()
            sim.advance_steps(steps)
            t1 = time.perf_counter()
            frames.append(simulation_frame(sim))
            t2 = time.perf_counter()
            step += (t1 - t0) / steps / batch
            build += (t2 - t1) / batch
        size0 = traj.path.stat().st_size
        t0 = time.perf_counter()
        traj.append(frames)
        t1 = time.perf_counter()
        traj.append([simulation_frame(sim)])  # a checkpoint after every frame: the worst case
        t2 = time.perf_counter()
        sim.sample()
        t3 = time.perf_counter()
        text = extxyz_frame(frames[-1])
        (folder / "frame.xyz").write_text(text)
        t4 = time.perf_counter()
        rows.append({"step": step, "build": build, "write": (t1 - t0) / batch,
                     "write_single": t2 - t1 - build, "sample": t3 - t2, "xyz": t4 - t3,
                     "bytes": (traj.path.stat().st_size - size0) / (batch + 1),
                     "xyz_bytes": len(text), "bonds": int(frames[-1].bonds.N)})
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    share_steps, share_run = {}, {}
    for I in I_VALUES:
        nsteps = STRAIN / (I * sim.dt)
        # the run's wall time of 0.1 strain: its steps and its 10 samples (every 0.01)
        share_steps[f"{I:g}"] = float(np.median(
            [(r["build"] + r["write"]) / (nsteps * r["step"]) for r in rows]))
        share_run[f"{I:g}"] = float(np.median(
            [(r["build"] + r["write"]) / (nsteps * r["step"] + 10 * r["sample"]) for r in rows]))
    return {"N": N, "Pstar": Pstar if math.isfinite(Pstar) else "inf", "start": origin,
            "rounds": rounds, "batch": batch, "dt": sim.dt, "step_seconds": med["step"],
            "sample_seconds": med["sample"],
            "snapshot_seconds": float(np.median([r["build"] + r["write"] for r in rows])),
            "build_seconds": med["build"], "write_seconds": med["write"],
            "single_frame_write_seconds": med["write_single"], "xyz_write_seconds": med["xyz"],
            "first_frame_bytes": first, "frame_bytes": med["bytes"], "bonds": med["bonds"],
            "xyz_frame_bytes": med["xyz_bytes"], "share_of_steps_at_I": share_steps,
            "share_of_run_at_I": share_run}


def _suspension_case(N: int, rounds: int, batch: int, folder: Path) -> dict:
    """The suspension engine (Vi = 0.01, pressure control): wall time of 0.1 strain measured
    on 0.02 strain per round (its time step adapts), the snapshot as for the dem engine."""
    from wetshear.execution.trajectory import Trajectory, simulation_frame
    from wetshear.suspension.engine import SuspensionSimulation
    from wetshear.suspension.params import SuspensionParams

    sim = SuspensionSimulation(SuspensionParams(N=N, Vi=0.01))
    sim.initialize(1)
    sim.advance_to(0.02)
    traj = Trajectory(folder / "bench_suspension.gsd")
    traj.append([simulation_frame(sim)])
    rows = []
    for _ in range(rounds):
        s0 = sim.strain
        t0 = time.perf_counter()
        sim.advance_to(s0 + 0.02)
        wall = (time.perf_counter() - t0) / (sim.strain - s0) * STRAIN
        t0 = time.perf_counter()
        frames = [simulation_frame(sim) for _ in range(batch)]
        size0 = traj.path.stat().st_size
        traj.append(frames)
        t2 = time.perf_counter()
        rows.append({"wall": wall, "snapshot": (t2 - t0) / batch,
                     "bytes": (traj.path.stat().st_size - size0) / batch,
                     "bonds": int(frames[-1].bonds.N)})
    med = {k: float(np.median([r[k] for r in rows])) for k in rows[0]}
    return {"engine": "suspension", "N": N, "rounds": rounds, "wall_per_0.1_strain": med["wall"],
            "snapshot_seconds": med["snapshot"], "frame_bytes": med["bytes"],
            "bonds": med["bonds"],
            "share": float(np.median([r["snapshot"] / r["wall"] for r in rows]))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--N", type=int, default=4000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=200, help="timed steps per round")
    ap.add_argument("--warmup", type=int, default=2000, help="steps before timing")
    ap.add_argument("--batch", type=int, default=10,
                    help="frames per append (checkpoint.every_strain / snapshots.every_strain)")
    ap.add_argument("--suspension-N", type=int, default=500,
                    help="N of the suspension case (0: skip it)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args(argv)
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for Pstar in (1.0, math.inf):
            r = _case(args.N, Pstar, args.rounds, args.steps, args.warmup, args.batch, Path(tmp))
            out.append(r)
            print(f"N = {r['N']}, P* = {r['Pstar']}: step {r['step_seconds'] * 1e3:.2f} ms, "
                  f"sample {r['sample_seconds'] * 1e3:.1f} ms, snapshot "
                  f"{r['snapshot_seconds'] * 1e3:.1f} ms = "
                  f"{r['snapshot_seconds'] / r['step_seconds']:.1f} steps (build "
                  f"{r['build_seconds'] * 1e3:.1f}, GSD write {r['write_seconds'] * 1e3:.1f} per "
                  f"frame in batches of {r['batch']}, "
                  f"{r['single_frame_write_seconds'] * 1e3:.1f} alone; extended XYZ "
                  f"{r['xyz_write_seconds'] * 1e3:.1f})", flush=True)
            print(f"   frame {r['frame_bytes'] / 1e6:.3f} MB ({r['bonds']:.0f} pairs; first "
                  f"frame {r['first_frame_bytes'] / 1e6:.3f} MB), extended XYZ "
                  f"{r['xyz_frame_bytes'] / 1e6:.3f} MB without pairs", flush=True)
            for key, what in (("share_of_steps_at_I", "of the steps"),
                              ("share_of_run_at_I", "of the run (steps + samples)")):
                print(f"   snapshots every 0.1 strain, share {what}: " + ", ".join(
                    f"I = {k}: {v * 100:.2f} %" for k, v in r[key].items()), flush=True)
        if args.suspension_N:
            r = _suspension_case(args.suspension_N, args.rounds, args.batch, Path(tmp))
            out.append(r)
            print(f"suspension N = {r['N']}: 0.1 strain {r['wall_per_0.1_strain']:.2f} s, "
                  f"snapshot {r['snapshot_seconds'] * 1e3:.1f} ms = {r['share'] * 100:.2f} %, "
                  f"frame {r['frame_bytes'] / 1e6:.3f} MB ({r['bonds']:.0f} pairs)", flush=True)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
