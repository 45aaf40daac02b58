"""The cost model of one run (wetshear.bench.cost): step counts from the physics, seconds
from a calibration, the thread model, memory."""

from __future__ import annotations

import math

import pytest

from wetshear.bench.calibration import DEFAULT
from wetshear.bench.cost import (
    SUSPENSION_STEPS_PRESSURE,
    dem_steps_per_strain,
    dem_thread_speedup,
    run_cost,
    suspension_steps_per_strain,
)
from wetshear.campaign.schema import SampleRule

SAMPLE = SampleRule()


def dem(**kw):
    from wetshear.dem.params import DEMParams

    return DEMParams(**kw).model_dump(mode="json")


def suspension(**kw):
    from wetshear.suspension.params import SuspensionParams

    return SuspensionParams(**kw).model_dump(mode="json")


@pytest.mark.parametrize("I, Pstar", [(0.1, math.inf), (1e-3, 1.0), (0.562341, 0.436)])
def test_dem_steps_per_strain_is_one_over_dt_times_I(I, Pstar):
    from wetshear.dem.engine import DEMSimulation

    sim = DEMSimulation(dem(N=64, I=I, Pstar=Pstar))
    assert dem_steps_per_strain(dem(N=64, I=I, Pstar=Pstar)) == pytest.approx(
        1.0 / (sim.dt * I), rel=1e-12)


def test_a_strong_capillary_force_shortens_the_dem_time_step():
    # dt follows the contact time at the force scale max(P a^2, F0): F0 = 1/0.436 > P a^2
    assert dem_steps_per_strain(dem(I=0.1, Pstar=0.436)) > dem_steps_per_strain(
        dem(I=0.1, Pstar=1.0)) == pytest.approx(dem_steps_per_strain(dem(I=0.1)))


def test_dem_wall_time_adds_steps_samples_packing_and_overhead():
    d = DEFAULT.dem
    params = dem(N=4000, I=0.1)
    cost = run_cost("dem", params, 2.0, SAMPLE, DEFAULT, fresh=True)
    spu = dem_steps_per_strain(params)
    step = d.step_seconds + 4000 * d.particle_step_seconds  # I = 0.1: the bench's rebuilds
    sample = d.sample_seconds + 4000 * d.sample_seconds_per_grain
    micro = d.microstructure_seconds + 4000 * d.microstructure_seconds_per_grain
    packing = d.packing_seconds_1000 * 4.0 ** d.packing_exponent
    expected = DEFAULT.run_overhead_seconds + packing + 2.0 * (spu * step + sample / 0.01
                                                               + micro / 0.5)
    assert cost.seconds == pytest.approx(expected, rel=1e-12)
    assert cost.steps == pytest.approx(2.0 * spu) and cost.particle_steps == pytest.approx(
        2.0 * spu * 4000)
    chained = run_cost("dem", params, 2.0, SAMPLE, DEFAULT, fresh=False)
    assert cost.seconds - chained.seconds == pytest.approx(packing)


def test_wet_runs_cost_more_per_step_than_dry_ones():
    dry = run_cost("dem", dem(N=4000, I=0.1), 1.0, SAMPLE, DEFAULT)
    wet = run_cost("dem", dem(N=4000, I=0.1, Pstar=1.0), 1.0, SAMPLE, DEFAULT)
    assert wet.step_seconds / dry.step_seconds == pytest.approx(1 / DEFAULT.dem.wet_ratio, rel=0.05)


def test_two_threads_use_the_calibrated_speedup_and_more_are_modelled():
    s2, modelled2 = dem_thread_speedup(2, 4000, "blocks", DEFAULT)
    assert s2 == pytest.approx(DEFAULT.dem.speedup_2_threads) and not modelled2
    s16, modelled16 = dem_thread_speedup(16, 4000, "blocks", DEFAULT)
    assert modelled16 and s2 < s16 < 16
    # at N = 4000 the 8 blocks of a sweep cap the blocks schedule; N = 32000 scales further
    assert dem_thread_speedup(16, 32000, "blocks", DEFAULT)[0] > s16
    assert dem_thread_speedup(64, 32000, "tiles", DEFAULT)[0] > dem_thread_speedup(
        64, 32000, "blocks", DEFAULT)[0]
    one = run_cost("dem", dem(N=4000), 1.0, SAMPLE, DEFAULT, threads=1)
    many = run_cost("dem", dem(N=4000), 1.0, SAMPLE, DEFAULT, threads=16)
    assert one.step_seconds / many.step_seconds == pytest.approx(s16)
    assert many.modelled and not one.modelled


@pytest.mark.parametrize("Vi, steps", SUSPENSION_STEPS_PRESSURE)
def test_suspension_steps_per_strain_are_the_measured_ones_at_N_500(Vi, steps):
    assert suspension_steps_per_strain(suspension(N=500, Vi=Vi))[0] == pytest.approx(steps)


def test_suspension_steps_grow_as_Vi_falls_with_N_and_with_friction():
    values = [suspension_steps_per_strain(suspension(N=500, Vi=v))[0]
              for v in (0.2, 0.07, 0.02, 2e-3, 7e-4, 2e-4, 5e-5)]
    assert values == sorted(values)
    base = suspension_steps_per_strain(suspension(N=500, Vi=1e-3))[0]
    assert suspension_steps_per_strain(suspension(N=1372, Vi=1e-3))[0] == pytest.approx(
        base * (1372 / 500) ** 0.16)
    frictional, modelled = suspension_steps_per_strain(suspension(N=500, Vi=1e-3, mu=0.5))
    assert frictional == pytest.approx(3.5 * base) and modelled


def test_suspension_cost_per_step_follows_its_power_of_N():
    a = run_cost("suspension", suspension(N=500, Vi=0.01), 1.0, SAMPLE, DEFAULT)
    b = run_cost("suspension", suspension(N=4000, Vi=0.01), 1.0, SAMPLE, DEFAULT)
    assert b.step_seconds / a.step_seconds == pytest.approx(8.0 ** DEFAULT.suspension.step_exponent)
    # single-threaded: more threads cost the same wall time and more core time
    c = run_cost("suspension", suspension(N=500, Vi=0.01), 1.0, SAMPLE, DEFAULT, threads=4)
    assert c.seconds == pytest.approx(a.seconds) and c.core_seconds == pytest.approx(4 * a.seconds)


def test_memory_grows_with_N():
    small = run_cost("dem", dem(N=500), 1.0, SAMPLE, DEFAULT).memory_bytes
    large = run_cost("dem", dem(N=32000), 1.0, SAMPLE, DEFAULT).memory_bytes
    assert 1e8 < small < large < 1e9
    s = [run_cost("suspension", suspension(N=n), 1.0, SAMPLE, DEFAULT).memory_bytes
         for n in (500, 4000)]
    assert s[0] < s[1]


def test_an_engine_without_a_cost_model_gives_nan():
    cost = run_cost("toy", {"N": 8}, 1.0, SAMPLE, DEFAULT)
    assert math.isnan(cost.seconds) and cost.modelled
