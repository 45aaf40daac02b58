"""``wetshear bench --engine suspension``: cost per step, split, and cost per unit strain.

Times ``steps`` trapezoidal steps (two solves each) after a short warm-up and reports the
time per step split into matrix build (pair geometry, resistances, assembly), Cholesky
factorization (analysis included) and solve (preconditioned CG), the steps per unit strain
over the window and the wall time per unit strain. Numbers from a fresh packing are those
of the early transient; runs chained from a sheared state are the production figure.
"""

from __future__ import annotations

import time

import numpy as np

from wetshear.atomic import dumps_strict
from wetshear.suspension.engine import SuspensionSimulation
from wetshear.suspension.params import SuspensionParams


def _timed(sim: SuspensionSimulation, advance) -> dict:
    """Run ``advance()`` on ``sim`` with its timers and solver counters zeroed: wall and CPU
    seconds, steps, strain, solver counts and the time split per step over that span."""
    for k in sim.timers:
        sim.timers[k] = 0.0
    n0, s0, c0 = sim.steps, sim.strain, dict(sim._solver.counts)
    t0, cpu0 = time.perf_counter(), time.process_time()
    advance()
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    steps = sim.steps - n0
    return {"wall": wall, "cpu": cpu, "steps": steps, "dstrain": sim.strain - s0,
            "counts": {k: sim._solver.counts[k] - c0[k] for k in c0},
            "split": {k: v / steps for k, v in sim.timers.items()}}


def measure(params: SuspensionParams, seed: int = 1, steps: int = 200, warmup: int = 20,
            start=None, threads: int = 1) -> dict:
    """Run ``warmup`` + ``steps`` steps and return the timing record (seconds, per step)."""
    sim = SuspensionSimulation(params, threads=threads)
    t0 = time.perf_counter()
    sim.initialize(seed, start=start)
    t_init = time.perf_counter() - t0
    sim.advance_steps(warmup)
    t = _timed(sim, lambda: sim.advance_steps(steps))
    wall, cpu, dstrain, counts, split = t["wall"], t["cpu"], t["dstrain"], t["counts"], t["split"]
    per_step = wall / steps
    steps_per_strain = steps / dstrain if dstrain > 0 else float("inf")
    row = sim.sample()
    return {
        "engine": "suspension", "N": params.N, "threads": threads, "steps": steps,
        "seconds": wall, "seconds_per_step": per_step, "cpu_seconds_per_step": cpu / steps,
        "build_seconds_per_step": split["build"], "factorize_seconds_per_step": split["factorize"],
        "solve_seconds_per_step": split["solve"],
        "other_seconds_per_step": max(per_step - split["build"] - split["factorize"] - split["solve"], 0.0),
        "particle_steps_per_s": params.N * steps / wall,
        "steps_per_unit_strain": steps_per_strain,
        "seconds_per_unit_strain": per_step * steps_per_strain,
        "cg_iterations_per_solve": counts["iterations"] / max(counts["solves"], 1),
        "factorizations": counts["factorizations"], "analyses": counts["analyses"],
        "Vi": params.Vi, "control": params.control, "Phi": row["Phi"], "eta_r": row["eta_r"],
        "mu": row["mu"], "strain": sim.strain, "init_seconds": t_init,
        "backend": sim._solver.backend,
    }


def measure_strain(sim: SuspensionSimulation, strain: float) -> dict:
    """Advance ``sim`` by ``strain`` and time it: steps and seconds per unit strain (wall
    and CPU; minutes per unit strain is what a campaign pays), time split per step."""
    s0 = sim.strain
    t = _timed(sim, lambda: sim.advance_to(s0 + strain))
    wall, cpu, steps, dstrain, counts = t["wall"], t["cpu"], t["steps"], t["dstrain"], t["counts"]
    row = sim.sample()
    info = sim.info()
    return {
        "N": sim.params.N, "Vi": sim.params.Vi, "control": sim.params.control,
        "dt_rule": sim.params.dt_rule, "strain_window": [s0, sim.strain], "steps": steps,
        "steps_per_unit_strain": steps / dstrain,
        "seconds_per_step": wall / steps, "cpu_seconds_per_step": cpu / steps,
        "seconds_per_unit_strain": wall / dstrain, "cpu_minutes_per_unit_strain": cpu / dstrain / 60.0,
        "split_seconds_per_step": t["split"],
        "cg_iterations_per_solve": counts["iterations"] / max(counts["solves"], 1),
        "factorizations_per_step": counts["factorizations"] / steps,
        "dt_shares": info["dt_shares"], "Phi": row["Phi"], "mu": row["mu"], "eta_r": row["eta_r"],
    }


def steady_chain(N: int, schedule, seed: int = 1, **kw) -> list[dict]:
    """Campaign-style chain from a fresh packing: for each ``(Vi, settle, window)`` start
    from the previous state, shear ``settle`` strain units, then time ``window`` of them
    (:func:`measure_strain`). The first settle should be long enough to leave the
    compaction transient of the fresh packing (~1 strain unit)."""
    out, state = [], None
    for vi, settle, window in schedule:
        sim = SuspensionSimulation(SuspensionParams(N=N, Vi=vi, **kw))
        sim.initialize(seed, start=state)
        if settle > 0:
            sim.advance_to(settle)
        rec = measure_strain(sim, window)
        rec["settle_strain"] = settle
        out.append(rec)
        state = sim.state()
    return out


def bench_command(N: int | None = None, threads: int = 1, Vi: float | None = None,
                  steps: int | None = None, as_json: bool = False) -> dict:
    """CLI entry: N = 1372, Vi = 0.01 (pressure control, fresh packing at Phi = 0.58) by default."""
    params = SuspensionParams(N=N or 1372, Vi=Vi if Vi is not None else 0.01)
    rec = measure(params, steps=steps or 100, threads=threads)
    if as_json:
        print(dumps_strict(rec))  # standard JSON: inf as "inf"
    else:
        ms = 1e3
        print(f"suspension engine, N = {rec['N']}, Vi = {rec['Vi']}, {rec['control']} control, "
              f"solver {rec['backend']}, {rec['steps']} steps")
        print(f"  cpu time per step   {rec['cpu_seconds_per_step'] * ms:8.2f} ms")
        print(f"  time per step       {rec['seconds_per_step'] * ms:8.2f} ms  "
              f"(build {rec['build_seconds_per_step'] * ms:.2f}, factorize "
              f"{rec['factorize_seconds_per_step'] * ms:.2f}, solve {rec['solve_seconds_per_step'] * ms:.2f}, "
              f"other {rec['other_seconds_per_step'] * ms:.2f})")
        print(f"  CG iterations/solve {rec['cg_iterations_per_solve']:8.1f}  "
              f"factorizations {rec['factorizations']}, analyses {rec['analyses']}")
        print(f"  steps / unit strain {rec['steps_per_unit_strain']:8.0f}")
        print(f"  wall s / unit strain{rec['seconds_per_unit_strain']:9.1f}")
        print(f"  particle steps / s  {rec['particle_steps_per_s']:8.3g}")
    return rec


def scaling(Ns=(500, 1372, 4000), **kw) -> list[dict]:
    """Cost per step against N (same parameters otherwise); fits the exponent."""
    recs = [measure(SuspensionParams(N=n, **kw)) for n in Ns]
    x = np.log([r["N"] for r in recs])
    y = np.log([r["seconds_per_step"] for r in recs])
    slope = float(np.polyfit(x, y, 1)[0]) if len(recs) > 1 else float("nan")
    for r in recs:
        r["cost_exponent"] = slope
    return recs
