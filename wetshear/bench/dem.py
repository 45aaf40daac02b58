"""Throughput of the ``dem`` engine after the flow is established (``wetshear bench``).

The benchmark problem is the peer problem of ``shared/bench/lammps`` (README there):
dry Hertz–Mindlin spheres, mu = 0.3, kappa = 8400, zeta = 0.98, simple shear at I = 0.1,
dt = 5e-4, Verlet skin 0.2 a, Gear-3, normal-stress control (sigma_22 = P). Wet variant:
P* = 1, V = 1e-3 a^3 (Maugis, D0 = 0.1 a).

Start states, in order of preference:

* ``lammps``: the peer's steady volume-controlled state ``steady_vc_phi0.5766.data.gz``
  (N = 4000, Phi = 0.5766, strain 11 of shear at I = 0.1), replicated nx x 1 x nz along the
  flow and vorticity directions for N = 4000 nx nz (an exact periodic image: the same
  work per grain, so cost per particle-step versus N is measured on identical physics);
  the data file has no contact history, so the warm-up (2000 steps, as ``bench.sh``)
  rebuilds it;
* ``packing``: :func:`wetshear.dem.packing.random_packing` dilated to Phi = 0.59 with the
  affine streaming velocity, sheared for a longer warm-up (strain 0.5) so that the flow is
  established.

Timing: compilation (or numba cache load) of every kernel, on a 64-grain lattice with the
same model, is timed separately (``compile_seconds``, with ``numba_cache_hits`` of the step
loop to show whether the cache was used; cached runs take ~0.1 s); then the state is built
(``setup_seconds``), ``warmup`` steps establish the flow, and ``repeats`` segments of
``steps`` steps are timed (``time.perf_counter``; the median is reported).
``particle_steps_per_s = N steps / seconds``.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import numpy as np

from wetshear.atomic import dumps_strict

PEER_DIR_ENV = "WETSHEAR_LAMMPS_BENCH_DIR"
PEER_STATE = "steady_vc_phi0.5766.data.gz"
BENCH_DT = 5.0e-4
BENCH_SKIN = 0.2
BENCH_I = 0.1
PACKING_PHI = 0.59


def peer_dir() -> Path:
    """Folder of the LAMMPS peer set-up (``$WETSHEAR_LAMMPS_BENCH_DIR``, else ``lammps/`` of
    :func:`wetshear.peers.shared_bench_dir`)."""
    env = os.environ.get(PEER_DIR_ENV)
    if env:
        return Path(env)
    from wetshear.peers import peer_path

    return peer_path("lammps")


def peer_state_path() -> Path | None:
    p = peer_dir() / PEER_STATE
    return p if p.is_file() else None


def _replication(N: int) -> tuple[int, int] | None:
    """(nx, nz) with 4000 nx nz = N and nx in {nz, nz + 1} (as cubic as possible), or None."""
    if N % 4000:
        return None
    k = N // 4000
    for nz in range(int(math.isqrt(k)), 0, -1):
        if k % nz == 0:
            return k // nz, nz
    return None


def bench_state(N: int, start: str = "auto", seed: int = 0):
    """Positions (N, 3), box (3,), velocities (N, 3), angular velocities (N, 3), image shift
    Delta and the name of the start state used (``lammps`` or ``packing``)."""
    from wetshear.bench.lammps_io import read_lammps_data

    path = peer_state_path()
    rep = _replication(N)
    if start in ("auto", "lammps") and path is not None and rep is not None:
        d = read_lammps_data(path)
        nx, nz = rep
        pos0 = d.lees_edwards_positions()
        L = d.box
        pos, vel, om = [], [], []
        for ix in range(nx):
            for iz in range(nz):
                pos.append(pos0 + np.array([ix * L[0], 0.0, iz * L[2]]))
                vel.append(d.velocities)
                om.append(d.angular_velocities)
        box = np.array([nx * L[0], L[1], nz * L[2]])
        # the image lattice of the replica is periodic in L1 already: Delta mod L1 serves
        return (np.concatenate(pos), box, np.concatenate(vel), np.concatenate(om),
                d.delta, "lammps")
    if start == "lammps":
        raise FileNotFoundError(f"no LAMMPS start state for N = {N} (needs {PEER_STATE} in "
                                f"{peer_dir()} and N a multiple of 4000)")
    from wetshear.dem.packing import random_packing

    pos, box = random_packing(N, seed)
    phi = N * math.pi / 6.0 / np.prod(box)
    f = (phi / PACKING_PHI) ** (1.0 / 3.0)
    pos, box = pos * f, box * f
    vel = np.zeros((N, 3))
    vel[:, 0] = BENCH_I * pos[:, 1]
    om = np.zeros((N, 3))
    om[:, 2] = -0.5 * BENCH_I
    return pos, box, vel, om, 0.0, "packing"


def make_simulation(N: int, threads: int = 1, Pstar: float = math.inf, *, control: str = "pressure",
                    integrator: str = "gear3", start: str = "auto", dt: float = BENCH_DT,
                    schedule: str = "blocks", migration: dict | None = None):
    """A :class:`DEMSimulation` in the benchmark state (not yet warmed up); ``migration``:
    a ``capillary.migration`` block (liquid migration, docs/migration.md) for wet cases."""
    from wetshear.dem import kernel as K
    from wetshear.dem.engine import DEMSimulation
    from wetshear.dem.params import DEMParams

    pos, box, vel, om, delta, origin = bench_state(N, start)
    extra = {} if migration is None else {"capillary": {"migration": migration}}
    params = DEMParams(N=N, I=BENCH_I, Pstar=Pstar, V=1e-3, dt=dt, skin=BENCH_SKIN,
                       control=control, integrator=integrator, schedule=schedule, **extra)
    sim = DEMSimulation(params, threads=threads)
    sim.set_configuration(pos, box, velocities=vel, angular_velocities=om)
    if delta != 0.0:
        # TODO(core): set_configuration has no image-shift argument yet; set the cell's
        # Delta and rebuild the list so that pairs across the sheared boundary are right.
        sim._a["cell"][K.K_DELTA] = delta
        sim._rebuild()
    return sim, origin


def _compile(Pstar: float, control: str, integrator: str, dt: float, threads: int) -> None:
    """Compile (or load from the numba cache) every kernel the benchmark uses, on a
    64-grain simple-cubic lattice, so that the timed run includes no compilation."""
    from wetshear.dem.engine import DEMSimulation
    from wetshear.dem.params import DEMParams

    n = 4
    spacing = 1.05
    grid = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    params = DEMParams(N=n**3, I=BENCH_I, Pstar=Pstar, V=1e-3, dt=dt, skin=BENCH_SKIN,
                       control=control, integrator=integrator)
    sim = DEMSimulation(params, threads=threads)
    sim.set_configuration((grid + 0.5) * spacing, np.full(3, n * spacing))
    sim.advance_steps(2)
    sim.sample()


def default_warmup(origin: str, dt: float = BENCH_DT) -> int:
    """Warm-up steps of a benchmark start state: 2000 from the LAMMPS state (as ``bench.sh``),
    strain 0.5 from a packing."""
    return 2000 if origin == "lammps" else int(round(0.5 / (BENCH_I * dt)))


def _warmed_up(N: int, threads: int, Pstar: float, warmup: int | None = None, **kw):
    """(sim, origin, warm-up steps): :func:`make_simulation` advanced by ``warmup`` steps
    (default: :func:`default_warmup` of its start state)."""
    sim, origin = make_simulation(N, threads, Pstar, **kw)
    nwarm = warmup if warmup is not None else default_warmup(origin)
    sim.advance_steps(nwarm)
    return sim, origin, nwarm


def _select_threading_layer() -> None:
    # Measured on the shared 2-core machine under load (load average 3-5), N = 4000, dry,
    # 2 threads: OpenMP with GNU's default wait policy 0.2 - 0.35e6 particle-steps/s (threads
    # spin at every barrier while the other core is busy), OMP_WAIT_POLICY=PASSIVE 1.7 - 2.4e6,
    # workqueue 2.45 - 2.5e6, 1 thread 1.9 - 2.7e6: set OMP_WAIT_POLICY=PASSIVE when sharing.
    # TBB costs ~0.7 ms per parallel launch with 2 threads, OpenMP ~2.5 us (issue 3): use
    # OpenMP unless the user chose a layer (the Makefile exports omp as well).
    import numba

    if "NUMBA_THREADING_LAYER" not in os.environ:
        numba.config.THREADING_LAYER = "omp"


def run_benchmark(N: int | None = None, threads: int = 1, Pstar: float = math.inf,
                  steps: int | None = None, *, warmup: int | None = None, repeats: int = 1,
                  control: str = "pressure", integrator: str = "gear3", start: str = "auto",
                  dt: float = BENCH_DT) -> dict:
    """Build the state, compile, warm up, time ``steps`` steps; return the result dict.

    With ``repeats`` > 1, ``repeats`` segments of ``steps`` are timed and ``seconds`` is the
    median segment (as ``bench.sh`` does for LAMMPS).

    Defaults: N = 4000; steps such that N steps = 2e7 (5000 for N = 4000); warm-up 2000
    steps from the LAMMPS state, strain 0.5 (10000 steps) from a packing."""
    _select_threading_layer()
    import numba

    from wetshear.dem import kernel as K

    N = 4000 if N is None else int(N)
    threads = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
    steps = int(steps) if steps is not None else max(100, int(2e7 // N))
    t0 = time.perf_counter()
    _compile(Pstar, control, integrator, dt, threads)
    compile_seconds = time.perf_counter() - t0
    cache_hits = int(sum(K.run_steps.stats.cache_hits.values()))
    t0 = time.perf_counter()
    sim, origin = make_simulation(N, threads, Pstar, control=control, integrator=integrator,
                                  start=start, dt=dt)
    setup_seconds = time.perf_counter() - t0
    if warmup is None:
        warmup = default_warmup(origin, dt)
    sim.advance_steps(warmup)
    rebuilds0 = sim.rebuilds
    segments = []
    for _ in range(max(1, int(repeats))):
        t0 = time.perf_counter()
        sim.advance_steps(steps)
        segments.append(time.perf_counter() - t0)
    return _result(sim, N=N, threads=threads, steps=steps, segments=segments,
                   rebuilds=(sim.rebuilds - rebuilds0) / len(segments),
                   compile_seconds=compile_seconds, cache_hits=cache_hits, Pstar=Pstar,
                   integrator=integrator, control=control, dt=dt, origin=origin, warmup=warmup,
                   setup_seconds=setup_seconds)


def _result(sim, *, N, threads, steps, segments, rebuilds, compile_seconds, cache_hits, Pstar,
            integrator, control, dt, origin, warmup, **extra) -> dict:
    """The result dict of one benchmark case (``seconds`` = median timed segment); ``extra``
    fields are appended."""
    import numba

    seconds = float(np.median(segments))
    sample = sim.sample()
    try:
        layer = numba.threading_layer()
    except ValueError:
        layer = None
    return {
        "engine": "dem",
        "N": N,
        "threads": threads,
        "steps": steps,
        "seconds": seconds,
        "particle_steps_per_s": N * steps / seconds,
        "segment_particle_steps_per_s": [N * steps / t for t in segments],
        "compile_seconds": compile_seconds,
        "numba_cache_hits": cache_hits,
        "Pstar": Pstar if math.isfinite(Pstar) else "inf",
        "integrator": integrator,
        "control": control,
        "dt": dt,
        "I": BENCH_I,
        "skin": BENCH_SKIN,
        "start": origin,
        "warmup_steps": warmup,
        "rebuilds": rebuilds,
        "steps_per_rebuild": steps / rebuilds if rebuilds else None,
        "threading_layer": layer,
        "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY"),
        "Phi": sample["Phi"],
        "mu": sample["mu"],
        "sigma22_over_P": sample["sigma22_over_P"],
        "z_c": sample["z_c"],
        "migration": getattr(sim, "migration", None) is not None,
        **extra,
    }


def bench_command(N: int | None = None, threads: int = 1, Pstar: float = math.inf,
                  steps: int | None = None, as_json: bool = False, **options) -> dict:
    """``wetshear bench --engine dem``: run :func:`run_benchmark` and print the result
    (one JSON object with ``--json``, otherwise a few readable lines)."""
    result = run_benchmark(N=N, threads=threads, Pstar=Pstar, steps=steps, **options)
    if as_json:
        print(dumps_strict(result))  # standard JSON: inf as "inf"
    else:
        r = result
        wet = "dry" if r["Pstar"] == "inf" else f"P* = {r['Pstar']}"
        print(f"dem bench: N = {r['N']}, {wet}, {r['threads']} thread(s), {r['integrator']}, "
              f"{r['control']} control, dt = {r['dt']}, start = {r['start']}")
        print(f"  {r['steps']} steps in {r['seconds']:.3f} s -> "
              f"{r['particle_steps_per_s']:.4g} particle-steps/s")
        print(f"  compile/cache load {r['compile_seconds']:.2f} s "
              f"(cache hits {r['numba_cache_hits']}), threading layer {r['threading_layer']}")
        print(f"  rebuilds {r['rebuilds']:g} (every {r['steps_per_rebuild'] or float('nan'):.0f} steps); "
              f"Phi = {r['Phi']:.4f}, mu = {r['mu']:.3f}, sigma22/P = {r['sigma22_over_P']:.3f}, "
              f"z_c = {r['z_c']:.2f}")
    return result


def run_sample_cost(N: int = 4000, Pstar: float = math.inf, repeats: int = 20,
                    steps: int = 200) -> dict:
    """The cost of one sample (``DEMSimulation.sample()``: the stress and the per-sample
    scalars the runner records every ``sample.every_strain``) against that of a step, on 1
    thread, after the benchmark's warm-up: ``sample_seconds`` (median of ``repeats``),
    ``step_seconds`` (``steps`` steps), and ``steps_per_sample`` = their ratio, the number
    of steps whose time one sample costs (at I = 0.562 and every_strain = 0.01 a sample
    comes every ~36 steps)."""
    _select_threading_layer()
    _compile(Pstar, "pressure", "gear3", BENCH_DT, 1)
    sim, _, _ = _warmed_up(N, 1, Pstar)
    sim.sample()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.sample()
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    sim.advance_steps(steps)
    step = (time.perf_counter() - t0) / steps
    sample = float(np.median(times))
    return {"N": N, "Pstar": Pstar if math.isfinite(Pstar) else "inf",
            "sample_seconds": sample, "step_seconds": step, "steps_per_sample": sample / step}


def run_interleaved(cases: list[dict], rounds: int = 10, particle_steps: float = 2e6,
                    progress=print, warmup: int | None = None) -> list[dict]:
    """Time several benchmark cases in one process, alternating their segments.

    ``cases``: dicts with ``N``, ``threads`` and ``Pstar`` (and optionally ``control``,
    ``integrator``, ``start``). Every case is compiled, built and warmed up as in
    :func:`run_benchmark` (``warmup`` overrides the warm-up steps); then ``rounds`` rounds each advance every case by one segment of
    about ``particle_steps`` particle-steps, in turn. On a machine whose speed drifts (a
    shared VM: +-30 % from minute to minute here) the cases of one round see the same
    conditions, so ratios between cases are taken per round (``round_seconds``) and their
    median is robust where ratios of separate runs are not.

    Returns one dict per case: the fields of :func:`run_benchmark` (``seconds`` = median
    segment) plus ``round_seconds`` (seconds per step in each round).
    """
    _select_threading_layer()
    import numba

    from wetshear.dem import kernel as K

    sims = []
    for kw in cases:
        kw = dict(kw)
        N = int(kw.pop("N"))
        threads = max(1, min(int(kw.pop("threads", 1)), numba.config.NUMBA_NUM_THREADS))
        Pstar = kw.pop("Pstar", math.inf)
        t0 = time.perf_counter()
        _compile(Pstar, kw.get("control", "pressure"), kw.get("integrator", "gear3"), BENCH_DT,
                 threads)
        compile_seconds = time.perf_counter() - t0
        cache_hits = int(sum(K.run_steps.stats.cache_hits.values()))
        sim, origin, nwarm = _warmed_up(N, threads, Pstar, warmup, **kw)
        steps = max(50, int(particle_steps // N))
        sims.append(dict(sim=sim, N=N, threads=threads, Pstar=Pstar, origin=origin, steps=steps,
                         warmup=nwarm, compile_seconds=compile_seconds, cache_hits=cache_hits,
                         rebuilds0=sim.rebuilds, times=[], opts=kw))
        progress(f"  prepared N = {N}, {threads} thread(s), P* = {Pstar} ({origin} start, "
                 f"{nwarm} warm-up steps)")
    for r in range(rounds):
        for c in sims:
            t0 = time.perf_counter()
            c["sim"].advance_steps(c["steps"])
            c["times"].append(time.perf_counter() - t0)
        progress(f"  round {r + 1}/{rounds}")
    out = []
    for c in sims:
        opts = c["opts"]
        out.append(_result(
            c["sim"], N=c["N"], threads=c["threads"], steps=c["steps"], segments=c["times"],
            rebuilds=(c["sim"].rebuilds - c["rebuilds0"]) / rounds,
            compile_seconds=c["compile_seconds"], cache_hits=c["cache_hits"], Pstar=c["Pstar"],
            integrator=opts.get("integrator", "gear3"), control=opts.get("control", "pressure"),
            dt=BENCH_DT, origin=c["origin"], warmup=c["warmup"],
            round_seconds=[t / c["steps"] for t in c["times"]], interleaved_rounds=rounds))
    return out


def run_interleaved_subprocess(cases: list[dict], rounds: int, particle_steps: float = 2e6,
                               warmup: int | None = None, echo: bool = False) -> list[dict]:
    """:func:`run_interleaved` in a fresh Python process (clean numba thread pool, OpenMP
    layer unless ``NUMBA_THREADING_LAYER`` is set); ``echo`` prints its progress lines."""
    import subprocess
    import sys

    code = ("import json, sys; from wetshear.bench.dem import run_interleaved; "
            "a = json.loads(sys.argv[1]); "
            "r = run_interleaved(a['cases'], a['rounds'], a['particle_steps'], "
            "progress=lambda m: print(m, flush=True), warmup=a['warmup']); "
            "print('RESULT ' + json.dumps(r))")
    env = dict(os.environ)
    env.setdefault("NUMBA_THREADING_LAYER", "omp")
    arg = json.dumps({"cases": cases, "rounds": rounds, "particle_steps": particle_steps,
                      "warmup": warmup})
    proc = subprocess.Popen([sys.executable, "-c", code, arg], env=env, stdout=subprocess.PIPE,
                            text=True, cwd=Path(__file__).resolve().parents[2])
    result = None
    for line in proc.stdout:
        if line.startswith("RESULT "):
            result = json.loads(line[len("RESULT "):])
        elif echo:
            print(line, end="", flush=True)
    if proc.wait() != 0 or result is None:
        raise RuntimeError(f"dem benchmark process failed (exit {proc.returncode})")
    return result


def _control_worker(conn, N: int, threads: int, Pstar: float, warmup: int | None) -> None:
    """One process of :func:`run_concurrency_control`: build and warm up its simulation,
    then, for each number of steps received, advance that many and send back the seconds."""
    _select_threading_layer()
    sim, origin, _ = _warmed_up(N, threads, Pstar, warmup)
    conn.send(("ready", origin))
    while True:
        steps = conn.recv()
        if steps is None:
            break
        t0 = time.perf_counter()
        sim.advance_steps(steps)
        conn.send(time.perf_counter() - t0)
    conn.close()


def run_concurrency_control(N: int = 4000, Pstar: float = math.inf, rounds: int = 10,
                            particle_steps: float = 2e6, warmup: int | None = None,
                            progress=print) -> dict:
    """What this machine gives two cores, measured on the benchmark itself: the control for
    the 2-thread speed-up.

    Three processes hold the same warmed-up state (N grains, P*): A and B on 1 thread each,
    C on 2 threads. Each round times one segment of about ``particle_steps`` particle-steps
    of A alone, then of A and B at once (two independent runs, no shared data, no
    synchronisation), then of C. Per round:

    * ``processes``: 2 t(A alone) / max(t(A), t(B) at once), the throughput of two
      independent 1-thread runs against one: the most two threads can reach on this machine
      (shared caches, memory bandwidth, a VM's sibling load), with no cost of threading;
    * ``threads``: t(A alone) / t(C), the 2-thread speed-up;
    * ``efficiency``: threads / processes, the part of the machine's two-core throughput
      that the threaded kernel reaches (barriers, load balance, serial parts).

    Returns the per-round lists and their medians, min and max."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    workers = []
    for threads in (1, 1, 2):
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_control_worker, args=(child, N, threads, Pstar, warmup),
                           daemon=True)
        proc.start()
        workers.append((proc, parent))
    try:
        for _proc, conn in workers:
            if not conn.poll(600):
                raise RuntimeError("concurrency-control worker did not start in 600 s")
            conn.recv()
        steps = max(50, int(particle_steps // N))
        (_, a), (_, b), (_, c) = workers
        per = {"alone": [], "pair": [], "two_threads": []}
        for r in range(rounds):
            a.send(steps)
            per["alone"].append(a.recv())
            a.send(steps)
            b.send(steps)
            per["pair"].append(max(a.recv(), b.recv()))
            c.send(steps)
            per["two_threads"].append(c.recv())
            progress(f"  control round {r + 1}/{rounds}")
    finally:
        for proc, conn in workers:
            try:
                conn.send(None)
            except OSError:
                pass
            proc.join(30)
            if proc.is_alive():
                proc.terminate()
    alone, pair, two = (np.array(per[k]) for k in ("alone", "pair", "two_threads"))
    ratios = {"processes": 2.0 * alone / pair, "threads": alone / two}
    ratios["efficiency"] = ratios["threads"] / ratios["processes"]
    out = {"N": N, "Pstar": Pstar if math.isfinite(Pstar) else "inf", "steps": steps,
           "rounds": rounds, "seconds": {k: list(map(float, v)) for k, v in per.items()}}
    for k, q in ratios.items():
        out[k] = {"median": float(np.median(q)), "min": float(q.min()), "max": float(q.max()),
                  "rounds": list(map(float, q))}
    return out
