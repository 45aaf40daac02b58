"""What one run costs before it runs: steps per unit strain, particle-steps, seconds, memory.

The step count per unit strain is known from the physics:

* ``dem``: a fixed time step, ``dt`` = dt_fraction x the Hertz contact time at the force
  scale max(P a^2, F0) (:func:`wetshear.dem.engine.default_time_step`), and gamma_dot = I,
  so a unit of strain takes exactly ``1 / (dt I)`` steps;
* ``suspension``: the error step rule adapts dt to the flow; the steps per unit strain are
  the measured steady values of ``campaigns/suspension_small.yaml`` (N = 500, pressure
  control, frictionless; docs/validation.md) interpolated in log Vi, times (N/500)^0.16 (the
  N = 1372 counts of docs/benchmarks.md are 1.12-1.24x those of N = 500), times 3.5 for
  friction (mu > 0: 3-4x more steps, measured at N = 500), (x_obj/0.01)^-0.5 for another
  x_obj (363 against 1,646 steps at x_obj = 0.2, Vi = 0.1) and the measured rate/error
  ratio (7-15x, N = 300) for ``dt_rule: rate``; under rate control the N = 500 counts at
  Phi = 0.55 and 0.58 (1,826, 1,932).

The seconds come from a :class:`~wetshear.bench.calibration.Calibration` of the machine:

* dem: a step costs ``step_seconds + N particle_step_seconds`` on 1 thread (dry; the
  N-part divided by ``wet_ratio`` with capillary bridges, by 0.88 for ``schedule: tiles``),
  measured at I = 0.1; away from it a dry step's cost follows its contacts
  (:data:`DRY_COST_PER_DECADE`) and the list rebuilds (2.5 % of a step at I = 0.1) come
  more often at larger I (:data:`REBUILD_EXPONENT`); on T threads it is divided by
  :func:`dem_thread_speedup`; plus one ``sample()`` per ``sample.every_strain``,
  one ``microstructure()`` per ``microstructure_every_strain``, a snapshot (~3 samples,
  docs/snapshots.md) per ``snapshots.every_strain``, a fresh packing for a run that does
  not start from a chained state, and a fixed per-run overhead;
* suspension: seconds per step ``step_seconds_500 (N/500)^step_exponent``, x 4.5 with
  rotations (mu > 0 or tangential lubrication; measured at N = 500), single-threaded
  (extra threads do nothing), plus samples and the packing.

What is modelled rather than measured is listed in :attr:`RunCost.modelled`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from wetshear.bench.calibration import Calibration

# -- suspension step counts (measured) --------------------------------------------------
#: (Vi, steady steps per unit strain): suspension_small, N = 500, pressure control,
#: frictionless, error rule, x_obj = 0.01 (docs/validation.md, docs/benchmarks.md).
SUSPENSION_STEPS_PRESSURE = ((1.0e-4, 85_100.0), (5.0e-4, 20_204.0), (1.0e-3, 12_716.0),
                             (5.0e-3, 4_936.0), (1.0e-2, 3_343.0), (5.0e-2, 1_824.0),
                             (1.0e-1, 1_646.0))
#: (Phi, steps per unit strain) under rate control, N = 500 (docs/benchmarks.md, against LF-DEM).
SUSPENSION_STEPS_RATE = ((0.55, 1_826.0), (0.58, 1_932.0))
#: (Vi, steps of dt_rule rate / steps of dt_rule error), N = 300 (docs/benchmarks.md).
SUSPENSION_RATE_RULE_FACTOR = ((1.0e-3, 15.4), (1.0e-2, 13.0), (1.0e-1, 7.0))
SUSPENSION_N_EXPONENT = 0.16
SUSPENSION_FRICTION_STEPS = 3.5
SUSPENSION_ROTATION_STEP_COST = 4.5
SUSPENSION_XOBJ_EXPONENT = -0.5

# -- dem -------------------------------------------------------------------------------
BENCH_I = 0.1
REBUILD_SHARE = 0.025  # of a 1-thread step at I = 0.1, N = 4000 (docs/benchmarks.md)
#: Steps between list rebuilds ~ I^-0.35: 385, 275, 167 and 110 steps at I = 0.01, 0.1,
#: 0.316 and 0.562 (N = 500, chained steady states of chapter2_small, issue 29).
REBUILD_EXPONENT = 0.35
#: A dry step's cost against the bench's I = 0.1 falls with the contacts as the flow turns
#: collisional: 1.11, 0.92, 0.85 at I = 0.01, 0.316, 0.562 (z_c 4.25, 1.99, 1.38 against
#: 3.27; same states), i.e. 1 - 0.15 log10(I / 0.1), kept within [0.8, 1.15] (z_c saturates
#: towards the quasi-static limit). Wet steps do not vary with I within 10 % (the bridges
#: outlive the contacts).
DRY_COST_PER_DECADE = 0.15
DRY_COST_RANGE = (0.8, 1.15)
TILES_COST = 1.0 / 0.88  # 1-thread cost of schedule: tiles against blocks (N = 32000)
SNAPSHOT_SAMPLES = 3.0  # a snapshot costs ~ 3 samples (docs/snapshots.md: 7.5-10 ms at N = 4000)
#: A dem sample() runs its compiled parts on the run's threads (issue 29 item 6): the serial
#: rest was 17 % of a 1-thread sample at N = 32000 and 23-32 % at N = 4000 (docs/benchmarks.md,
#: "Issue 29 item 6"); the compiled part splits over fixed blocks at ~0.87 efficiency (the
#: block model there). Modelled beyond 2 threads: no many-core machine was lent.
SAMPLE_SERIAL_SHARE = 0.25
SAMPLE_THREAD_EFFICIENCY = 0.87

#: Modelled thread speed-ups of the dem step (scripts/dem_thread_scaling.py: the work per
#: tile of a sheared state and the engine's thread plan; each schedule against its own
#: 1-thread time), at N = 4000 (``--tile 1``) and N = 32000 (``--tile 2``: the N = 4000 state
#: tiled 2 x 2 x 2), run with the session-11 kernel (issue 29). Model, not timings: the
#: development machine has 2 cores and no many-core machine was lent to measure them. Between
#: the two N they are interpolated in log N, and in log P between the listed thread counts.
DEM_THREAD_MODEL = {
    "blocks": {4000: {1: 1.0, 2: 1.97, 4: 3.85, 8: 7.35, 16: 8.12, 24: 8.12, 32: 8.56, 48: 8.56, 64: 8.56},
               32000: {1: 1.0, 2: 1.99, 4: 3.93, 8: 6.77, 16: 10.71, 24: 18.62, 32: 19.56, 48: 20.60, 64: 20.60}},
    "tiles": {4000: {1: 1.0, 2: 1.85, 4: 3.23, 8: 6.16, 16: 6.59, 24: 6.83, 32: 6.83, 48: 7.09, 64: 7.09},
              32000: {1: 1.0, 2: 1.99, 4: 3.90, 8: 7.37, 16: 13.14, 24: 17.45, 32: 23.64, 48: 27.75, 64: 43.29}},
}

# -- memory (measured: peak RSS of one process advancing one run) -----------------------
MEMORY_BASE = 250e6  # Python, numpy, numba, scipy and the kernels
DEM_BYTES_PER_GRAIN = 2.6e3  # N = 300 -> 4000: 236 -> 245 MB
SUSPENSION_BYTES_PER_GRAIN = 6.0e3
SUSPENSION_FACTOR_BYTES = 120.0  # x N^1.5: the Cholesky factor (6.1e6 entries at N = 4000)
SUSPENSION_ROTATION_MEMORY = 4.0  # 6 unknowns per grain: ~4x the factor


@dataclass(frozen=True)
class RunCost:
    """The predicted cost of one run (or of what is left of it).

    Attributes
    ----------
    steps_per_strain : float
        Time steps per unit strain.
    strain : float
        Strain the prediction covers.
    steps, particle_steps : float
        Over ``strain``.
    step_seconds : float
        Wall seconds per step on ``threads`` threads (samples excluded).
    seconds : float
        Wall seconds of the run alone on ``threads`` cores: steps, samples, packing, overhead.
    threads : int
        Threads the run is given (the suspension engine uses one of them).
    memory_bytes : float
        Peak resident memory of the process advancing it.
    modelled : list of str
        Parts of the prediction that rest on a model rather than on a measurement.
    """

    engine: str
    steps_per_strain: float
    strain: float
    steps: float
    particle_steps: float
    step_seconds: float
    seconds: float
    threads: int
    memory_bytes: float
    modelled: list[str] = field(default_factory=list)

    @property
    def core_seconds(self) -> float:
        """Cores held for the run's wall time (CPU time as clusters bill it)."""
        return self.seconds * self.threads

    def scaled(self, factor: float) -> float:
        """Seconds of the run if it ran ``factor`` times slower (sharing the machine)."""
        return self.seconds * factor


def _interp_log(table, x: float) -> float:
    """Piecewise power law through ``table`` ((x, y), increasing x), extended with the end
    slopes."""
    xs = [math.log(a) for a, _ in table]
    ys = [math.log(b) for _, b in table]
    lx = math.log(x)
    if len(xs) == 1:
        return math.exp(ys[0])
    i = 0 if lx <= xs[0] else len(xs) - 2 if lx >= xs[-1] else \
        max(k for k in range(len(xs) - 1) if xs[k] <= lx)
    slope = (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i])
    return math.exp(ys[i] + slope * (lx - xs[i]))


def _interp_lin(table, x: float) -> float:
    """Linear interpolation, constant beyond the ends."""
    if x <= table[0][0]:
        return table[0][1]
    if x >= table[-1][0]:
        return table[-1][1]
    for (x0, y0), (x1, y1) in zip(table, table[1:], strict=False):
        if x0 <= x <= x1:
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    return table[-1][1]  # pragma: no cover


def dem_thread_speedup(threads: int, N: int, schedule: str, calibration: Calibration
                       ) -> tuple[float, bool]:
    """(speed-up of the dem step on ``threads`` threads against 1 thread of ``blocks``,
    modelled?). 2 threads: the calibration's measured speed-up (at N = 4000); more: the
    model of :data:`DEM_THREAD_MODEL` times the measured / modelled ratio at 2 threads (the
    part of the ideal a real machine keeps)."""
    if threads <= 1:
        return 1.0, False
    tables = DEM_THREAD_MODEL[schedule]

    def model(P: int) -> float:
        def at(n_ref: int) -> float:
            return _interp_log(sorted(tables[n_ref].items()), min(P, 64))

        lo, hi = at(4000), at(32000)
        w = min(max(math.log(N / 4000) / math.log(8.0), 0.0), 1.0)
        return math.exp((1 - w) * math.log(lo) + w * math.log(hi))

    keep = calibration.dem.speedup_2_threads / DEM_THREAD_MODEL["blocks"][4000][2]
    return model(threads) * keep, threads > 2


def dem_steps_per_strain(params: dict[str, Any]) -> float:
    """Exact: 1 / (dt I)."""
    from wetshear.dem.engine import default_time_step
    from wetshear.dem.params import DEMParams

    p = DEMParams.model_validate(params)
    return 1.0 / (default_time_step(p) * p.I)


def suspension_steps_per_strain(params: dict[str, Any]) -> tuple[float, list[str]]:
    """(steps per unit strain, what is modelled) of a suspension run (module docstring)."""
    from wetshear.suspension.params import SuspensionParams

    p = SuspensionParams.model_validate(params)
    modelled = []
    if p.control == "rate":
        steps = _interp_lin(SUSPENSION_STEPS_RATE, p.Phi)
        modelled.append("rate control: steps per strain measured at Phi = 0.55 and 0.58 only")
    else:
        steps = _interp_log(SUSPENSION_STEPS_PRESSURE, p.Vi)
        if not SUSPENSION_STEPS_PRESSURE[0][0] <= p.Vi <= SUSPENSION_STEPS_PRESSURE[-1][0]:
            modelled.append("Vi outside 1e-4 ... 0.1: steps per strain extrapolated")
    if p.N != 500:
        steps *= (p.N / 500.0) ** SUSPENSION_N_EXPONENT
    if p.mu > 0:
        steps *= SUSPENSION_FRICTION_STEPS
        modelled.append("friction: 3.5x the frictionless steps (measured at N = 500)")
    if p.x_obj != 0.01:
        steps *= (p.x_obj / 0.01) ** SUSPENSION_XOBJ_EXPONENT
        modelled.append("x_obj != 0.01: steps ~ x_obj^-0.5 (measured at Vi = 0.1)")
    if p.dt_rule == "rate":
        steps *= _interp_log(SUSPENSION_RATE_RULE_FACTOR, p.Vi)
    return steps, modelled


def dem_memory(N: int) -> float:
    return MEMORY_BASE + DEM_BYTES_PER_GRAIN * N


def suspension_memory(N: int, rotations: bool) -> float:
    factor = SUSPENSION_FACTOR_BYTES * N**1.5 * (SUSPENSION_ROTATION_MEMORY if rotations else 1.0)
    return MEMORY_BASE + SUSPENSION_BYTES_PER_GRAIN * N + factor


def _sample_seconds(sample: Any, per_sample: float, per_micro: float) -> float:
    """Seconds of the sampling operations per unit strain."""
    out = per_sample / float(sample.every_strain) + per_micro / float(
        sample.microstructure_every_strain)
    snapshots = getattr(sample, "snapshots", None)
    if snapshots is not None:
        out += SNAPSHOT_SAMPLES * per_sample / float(snapshots.every_strain)
    return out


def run_cost(engine: str, params: dict[str, Any], strain: float, sample: Any,
             calibration: Calibration, *, threads: int = 1, fresh: bool = True) -> RunCost:
    """The cost of advancing a run of ``engine`` with ``params`` by ``strain`` on
    ``threads`` threads, alone on its cores.

    Parameters
    ----------
    sample : SampleRule
        The campaign's ``sample`` block (``every_strain``, ``microstructure_every_strain``,
        ``snapshots``).
    fresh : bool
        The run starts from a fresh packing (not chained, not resumed): its packing counts.
    """
    threads = max(1, int(threads))
    strain = max(float(strain), 0.0)
    modelled: list[str] = []
    if engine == "dem":
        from wetshear.dem.params import DEMParams

        p = DEMParams.model_validate(params)
        N = p.N
        spu = dem_steps_per_strain(params)
        d = calibration.dem
        wet = not p.dry
        per_grain = d.particle_step_seconds / (d.wet_ratio if wet else 1.0)
        if p.schedule == "tiles":
            per_grain *= TILES_COST
        rebuilds = (1.0 + REBUILD_SHARE * (p.I / BENCH_I) ** REBUILD_EXPONENT) / (
            1.0 + REBUILD_SHARE)
        if not wet:
            lo, hi = DRY_COST_RANGE
            per_grain *= min(max(1.0 - DRY_COST_PER_DECADE * math.log10(p.I / BENCH_I), lo), hi)
        speedup, thread_model = dem_thread_speedup(threads, N, p.schedule, calibration)
        if thread_model:
            modelled.append(f"{threads} threads: the thread-scaling model of docs/benchmarks.md")
        step = (d.step_seconds + N * per_grain) * rebuilds / speedup
        per_sample = (d.sample_seconds + N * d.sample_seconds_per_grain) * (1.25 if wet else 1.0)
        if threads > 1:
            per_sample *= SAMPLE_SERIAL_SHARE + (1.0 - SAMPLE_SERIAL_SHARE) / (
                SAMPLE_THREAD_EFFICIENCY * threads)
            modelled.append(f"sample() on {threads} threads: {SAMPLE_SERIAL_SHARE:.0%} serial, "
                            "the rest split over the threads (docs/benchmarks.md, issue 29 item 6)")
        per_micro = d.microstructure_seconds + N * d.microstructure_seconds_per_grain
        setup = calibration.run_overhead_seconds + (
            d.packing_seconds_1000 * (N / 1000.0) ** d.packing_exponent if fresh else 0.0)
        memory = dem_memory(N)
    elif engine == "suspension":
        from wetshear.suspension.params import SuspensionParams

        p = SuspensionParams.model_validate(params)
        N = p.N
        spu, modelled = suspension_steps_per_strain(params)
        s = calibration.suspension
        rotations = bool(p.mu > 0 or p.tangential_lubrication)
        step = s.step_seconds_500 * (N / 500.0) ** s.step_exponent
        if rotations:
            step *= SUSPENSION_ROTATION_STEP_COST
            modelled.append("rotations: 4.5x the frictionless cost per step (measured at N = 500)")
        if N > 2000 or N < 300:
            modelled.append("cost per step ~ N^1.47 (measured N = 500 ... 4000)")
        per_sample = s.sample_seconds_500 * N / 500.0
        per_micro = per_sample
        setup = calibration.run_overhead_seconds + (
            s.packing_seconds_500 * (N / 500.0) ** 1.5 if fresh else 0.0)
        memory = suspension_memory(N, rotations)
    else:
        N = int(params.get("N", 1))
        return RunCost(engine, math.nan, strain, math.nan, math.nan, math.nan, math.nan,
                       threads, MEMORY_BASE, [f"no cost model for engine {engine!r}"])
    steps = spu * strain
    seconds = setup + strain * (spu * step + _sample_seconds(sample, per_sample, per_micro))
    return RunCost(engine, spu, strain, steps, steps * N, step, seconds, threads, memory,
                   modelled)
