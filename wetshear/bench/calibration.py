"""The throughput calibration of a machine: what ``wetshear plan`` and the ETAs of
``wetshear status`` turn step counts into seconds with.

``wetshear bench --calibrate`` measures it (:func:`calibrate`, a few minutes) and stores it
in the user cache, one file per wetshear version (:func:`calibration_path`:
``$WETSHEAR_CACHE_DIR``, else ``$XDG_CACHE_HOME/wetshear``, else ``~/.cache/wetshear``;
``calibration-<version>.json``), since a new version's kernels may be faster or slower.
Without one, :data:`DEFAULT` is used: the 2-core development VM of docs/benchmarks.md
(Intel Xeon, Emerald Rapids, 2 vCPU), idle.

What is measured (wall time, ``time.perf_counter``; the machine as it is at that moment,
so calibrate on the machine, and under the load, the campaign will run with):

* dem, 1 thread, the benchmark state of :mod:`wetshear.bench.dem` (I = 0.1, dt = 5e-4,
  pressure control): seconds per step at N = 4000 dry and wet (P* = 1, V = 1e-3) and at
  N = 500 dry, interleaved; a step costs ``step_seconds + N particle_step_seconds``
  (the fixed part is the step loop's per-call and serial work, ~15 % of a step at N = 300);
* dem, 2 threads against 1 and two 1-thread processes against one (the control of
  :func:`wetshear.bench.dem.run_concurrency_control`), where the machine has 2 cores;
* the cost of one ``sample()`` and one ``microstructure()`` at N = 500 and 4000 (a fixed part
  plus a part per grain), and of a fresh packing at N = 500 and 2000 (a power of N);
* the suspension engine: seconds per step at N = 500, Vi = 0.01, pressure control, after
  250 steps of shear from a fresh packing, and its ``sample()``;
* the start-up of a worker process (imports, the numba cache load), once per worker.
"""

from __future__ import annotations

import logging
import math
import os
import socket
import time
from pathlib import Path
from typing import Callable

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from wetshear import __version__
from wetshear.atomic import read_json, write_json

log = logging.getLogger("wetshear.bench")

FORMAT = 1
"""Version of the file layout (a file of another format is ignored, with a warning)."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid")


class DemThroughput(_Model):
    """dem engine, 1 thread unless said otherwise; seconds of wall time."""

    particle_step_seconds: float = Field(gt=0, description="per grain and step, dry, N-proportional part")
    step_seconds: float = Field(ge=0, description="per step, the part independent of N")
    wet_ratio: float = Field(gt=0, description="dry / wet cost of the N-proportional part (P* = 1, V = 1e-3)")
    speedup_2_threads: float = Field(gt=0, description="2 threads / 1 thread, N = 4000")
    concurrency_efficiency: float = Field(
        gt=0, le=1.5, description="throughput of two 1-thread processes at once / (2 x one alone)")
    sample_seconds: float = Field(ge=0, description="one sample(), fixed part")
    sample_seconds_per_grain: float = Field(ge=0)
    microstructure_seconds: float = Field(ge=0, description="one microstructure(), fixed part")
    microstructure_seconds_per_grain: float = Field(ge=0)
    packing_seconds_1000: float = Field(ge=0, description="a fresh packing of 1000 grains")
    packing_exponent: float = Field(gt=0, description="packing seconds ~ N^exponent")


class SuspensionThroughput(_Model):
    step_seconds_500: float = Field(gt=0, description="per step at N = 500, Vi = 0.01, frictionless")
    step_exponent: float = Field(gt=0, description="seconds per step ~ N^exponent (docs/benchmarks.md: 1.47)")
    sample_seconds_500: float = Field(ge=0)
    packing_seconds_500: float = Field(ge=0)


class Calibration(_Model):
    """One machine's throughput; see the module docstring for what each field measures."""

    format: int = FORMAT
    wetshear_version: str
    description: str
    host: str | None = None
    cores: int | None = None
    measured_utc: str | None = None
    load_average: float | None = Field(None, description="1-minute load average when measured")
    dem: DemThroughput
    suspension: SuspensionThroughput
    run_overhead_seconds: float = Field(
        0.3, ge=0, description="per run, besides its steps, samples and packing: set-up, "
                               "checkpoints, result.json")
    startup_seconds: float = Field(
        3.0, ge=0, description="per worker process, once: imports and the numba cache load")
    source: str = Field("default", description="default | the file it was read from")


#: The shipped default: the 2-core development VM, idle (docs/benchmarks.md: dem 1.41-1.47e7
#: particle-steps/s dry on 1 thread at N = 4000, wet / dry 0.71, 2 threads 1.74-1.88, two
#: processes 1.82-1.98 of one, a sample 2.5-2.8 ms at N = 4000; the suspension engine
#: 17.9-21.5 ms per step at N = 1372, i.e. 4.9-5.9 ms at N = 500 by its N^1.47; the fixed parts
#: at small N and the microstructure and packing costs from `wetshear bench --calibrate`
#: on the same VM under load, scaled to the idle dem throughput).
DEFAULT = Calibration(
    wetshear_version=__version__,
    description="shipped default: the 2-core development VM (Intel Xeon, Emerald Rapids, "
                "2 vCPU), idle",
    cores=2,
    dem=DemThroughput(
        particle_step_seconds=6.6e-8, step_seconds=1.0e-5, wet_ratio=0.71,
        speedup_2_threads=1.80, concurrency_efficiency=0.95,
        sample_seconds=4.0e-4, sample_seconds_per_grain=5.0e-7,
        microstructure_seconds=2.3e-3, microstructure_seconds_per_grain=5.4e-6,
        packing_seconds_1000=5.0, packing_exponent=1.3),
    suspension=SuspensionThroughput(
        step_seconds_500=5.5e-3, step_exponent=1.47, sample_seconds_500=3.2e-4,
        packing_seconds_500=0.8),
)


def cache_dir() -> Path:
    """``$WETSHEAR_CACHE_DIR``, else ``$XDG_CACHE_HOME/wetshear``, else ``~/.cache/wetshear``."""
    env = os.environ.get("WETSHEAR_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "wetshear"


def calibration_path() -> Path:
    """Where this version's calibration is stored."""
    return cache_dir() / f"calibration-{__version__}.json"


def load_calibration(path: Path | None = None) -> Calibration:
    """This machine's calibration (``path``, default :func:`calibration_path`), or
    :data:`DEFAULT` when there is none or it cannot be used (a warning says why)."""
    path = calibration_path() if path is None else Path(path)
    try:
        record = read_json(path)
    except (OSError, ValueError) as exc:
        log.warning("ignoring the calibration %s (%s); using the shipped default", path, exc)
        return DEFAULT
    if record is None:
        return DEFAULT
    if not isinstance(record, dict) or record.get("format") != FORMAT \
            or record.get("wetshear_version") != __version__:
        log.warning("ignoring the calibration %s (another format or wetshear version); using "
                    "the shipped default; `wetshear bench --calibrate` measures this machine",
                    path)
        return DEFAULT
    try:
        return Calibration.model_validate({**record, "source": str(path)})
    except ValidationError as exc:
        log.warning("ignoring the calibration %s (%s); using the shipped default", path,
                    exc.errors()[0].get("msg"))
        return DEFAULT


def save_calibration(calibration: Calibration, path: Path | None = None) -> Path:
    """Write ``calibration`` (atomically) to ``path`` (default :func:`calibration_path`)."""
    path = calibration_path() if path is None else Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, calibration.model_dump(mode="json", exclude={"source"}))
    return path


# -- measuring --------------------------------------------------------------------------
def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - macOS
        return os.cpu_count() or 1


def _median(values: list[float]) -> float:
    values = sorted(values)
    n = len(values)
    return 0.5 * (values[(n - 1) // 2] + values[n // 2])


def _timed(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return _median(times)


def _line(a_n: tuple[float, float], b_n: tuple[float, float]) -> tuple[float, float]:
    """(intercept, slope) of the line through (N_a, t_a) and (N_b, t_b), both >= 0."""
    (na, ta), (nb, tb) = a_n, b_n
    slope = max((tb - ta) / (nb - na), 0.0)
    return max(ta - slope * na, 0.0), slope


def measure_dem(progress: Callable[[str], None] = print, rounds: int = 4) -> dict:
    """The dem fields of :class:`DemThroughput` on this machine (see the module docstring)."""
    from wetshear.bench.dem import (
        BENCH_DT,
        _compile,
        _select_threading_layer,
        _warmed_up,
        run_concurrency_control,
    )
    from wetshear.dem.packing import random_packing

    _select_threading_layer()
    for pstar in (math.inf, 1.0):
        _compile(pstar, "pressure", "gear3", BENCH_DT, 1)
    cases = {"dry4000": (4000, math.inf), "wet4000": (4000, 1.0), "dry500": (500, math.inf)}
    sims = {}
    for name, (N, pstar) in cases.items():
        sims[name] = _warmed_up(N, 1, pstar)[0]
        progress(f"  prepared dem N = {N}, P* = {pstar}")
    per_step: dict[str, list[float]] = {k: [] for k in cases}
    for r in range(rounds):
        for name, sim in sims.items():
            steps = max(200, int(4e6 // sim.params.N))
            t0 = time.perf_counter()
            sim.advance_steps(steps)
            per_step[name].append((time.perf_counter() - t0) / steps)
        progress(f"  dem round {r + 1}/{rounds}")
    t = {k: _median(v) for k, v in per_step.items()}
    fixed, per_grain = _line((500, t["dry500"]), (4000, t["dry4000"]))
    wet_per_grain = max(t["wet4000"] - fixed, 1e-12) / 4000
    sample = {name: _timed(sims[name].sample, 7) for name in ("dry500", "dry4000")}
    micro = {name: _timed(sims[name].microstructure, 3) for name in ("dry500", "dry4000")}
    s0, s1 = _line((500, sample["dry500"]), (4000, sample["dry4000"]))
    m0, m1 = _line((500, micro["dry500"]), (4000, micro["dry4000"]))
    pack = {N: _timed(lambda N=N: random_packing(N, 1), 1) for N in (500, 2000)}
    exponent = math.log(pack[2000] / pack[500]) / math.log(4.0) if pack[500] > 0 else 1.25
    progress(f"  packings: N = 500 {pack[500]:.2f} s, N = 2000 {pack[2000]:.2f} s")
    out = {"particle_step_seconds": per_grain, "step_seconds": fixed,
           "wet_ratio": per_grain / wet_per_grain,
           "speedup_2_threads": DEFAULT.dem.speedup_2_threads,
           "concurrency_efficiency": DEFAULT.dem.concurrency_efficiency,
           "sample_seconds": s0, "sample_seconds_per_grain": s1,
           "microstructure_seconds": m0, "microstructure_seconds_per_grain": m1,
           "packing_seconds_1000": pack[500] * 2.0 ** exponent, "packing_exponent": exponent}
    if available_cores() >= 2:
        control = run_concurrency_control(N=4000, rounds=3, particle_steps=4e6,
                                          progress=progress)
        out["speedup_2_threads"] = control["threads"]["median"]
        out["concurrency_efficiency"] = min(control["processes"]["median"] / 2.0, 1.5)
    return out


def measure_suspension(progress: Callable[[str], None] = print, steps: int = 150,
                       warmup: int = 250) -> dict:
    """The fields of :class:`SuspensionThroughput` (N = 500, Vi = 0.01, pressure control;
    timed after ``warmup`` steps of shear: the first steps from a fresh packing, with fewer
    contacts, are 10-25 % cheaper than the sheared state's, issue 29)."""
    from wetshear.suspension.engine import SuspensionSimulation
    from wetshear.suspension.params import SuspensionParams

    sim = SuspensionSimulation(SuspensionParams(N=500, Vi=0.01))
    t0 = time.perf_counter()
    sim.initialize(1)
    packing = time.perf_counter() - t0
    sim.advance_steps(warmup)
    t0 = time.perf_counter()
    sim.advance_steps(steps)
    per_step = (time.perf_counter() - t0) / steps
    sample = _timed(sim.sample, 5)
    progress(f"  suspension N = 500: {1e3 * per_step:.2f} ms per step")
    sim.close()
    return {"step_seconds_500": per_step, "step_exponent": DEFAULT.suspension.step_exponent,
            "sample_seconds_500": sample, "packing_seconds_500": packing}


def measure_startup() -> float:
    """Wall seconds for a fresh Python process to import the runner and both engines and
    take two dem steps (the numba cache load): what a pool or Dask worker pays once."""
    import subprocess
    import sys

    code = ("import wetshear.execution.runner, wetshear.suspension.engine; "
            "from wetshear.bench.dem import _compile; import math; "
            "_compile(math.inf, 'pressure', 'gear3', 5e-4, 1)")
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    return time.perf_counter() - t0


def calibrate(progress: Callable[[str], None] = print) -> Calibration:
    """Measure this machine (4 minutes on the development VM under a load of 4)."""
    import datetime as _dt

    progress("calibrating the dem engine ...")
    dem = measure_dem(progress)
    progress("calibrating the suspension engine ...")
    suspension = measure_suspension(progress)
    startup = measure_startup()
    progress(f"  worker start-up {startup:.2f} s")
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover - not on every platform
        load = None
    return Calibration(
        wetshear_version=__version__,
        description=f"measured on {socket.gethostname()} by `wetshear bench --calibrate`",
        host=socket.gethostname(), cores=available_cores(),
        measured_utc=_dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        load_average=load, dem=DemThroughput(**dem),
        suspension=SuspensionThroughput(**suspension), startup_seconds=startup)


def calibrate_command(as_json: bool = False) -> Calibration:
    """``wetshear bench --calibrate``: measure, store, print where and what."""
    from wetshear.atomic import dumps_strict

    calibration = calibrate(progress=lambda m: print(m, flush=True) if not as_json else None)
    path = save_calibration(calibration)
    if as_json:
        print(dumps_strict({**calibration.model_dump(mode="json"), "source": str(path)}))
    else:
        d, s = calibration.dem, calibration.suspension
        print(f"calibration stored in {path}")
        print(f"  dem, 1 thread: {1.0 / d.particle_step_seconds:.3g} particle-steps/s dry "
              f"(+ {1e6 * d.step_seconds:.1f} us per step), wet / dry {d.wet_ratio:.2f}; "
              f"2 threads {d.speedup_2_threads:.2f}x, two processes "
              f"{2 * d.concurrency_efficiency:.2f}x")
        print(f"  dem sample {1e3 * (d.sample_seconds + 4000 * d.sample_seconds_per_grain):.2f} ms "
              f"at N = 4000; packing {d.packing_seconds_1000:.1f} s at N = 1000 (~N^"
              f"{d.packing_exponent:.2f})")
        print(f"  suspension: {1e3 * s.step_seconds_500:.2f} ms per step at N = 500")
    return calibration
