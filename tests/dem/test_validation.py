"""Short steady-shear validation runs (SPEC §1.4–1.5): stress control and dt convergence."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.dem.engine import DEMSimulation, placeholder_packing
from wetshear.dem.params import DEMParams


def _steady(params, seed=5, transient=1.0):
    sim = DEMSimulation(params)
    pos, box = placeholder_packing(params.N, seed)
    sim.set_configuration(pos, box)
    sim.advance_to(transient)
    return sim


def _series(sim, strain, every_steps):
    rows = []
    while sim.strain < strain:
        sim.advance_steps(every_steps)
        rows.append(sim.sample())
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


@pytest.mark.slow
@pytest.mark.parametrize("Pstar", [np.inf, 1.0])
def test_stress_control_holds_sigma22_at_P_on_average(warm_kernels, Pstar):
    """M d2L2/dt2 = (Omega/L2)(sigma_22 - P): the time average of sigma_22/P is 1 (within
    1%) in steady shear, sampled densely enough to resolve the L2 oscillation."""
    sim = _steady(DEMParams(N=500, I=0.1, Pstar=Pstar), transient=1.0)
    ts = _series(sim, 2.5, every_steps=20)
    assert np.mean(ts["sigma22_over_P"]) == pytest.approx(1.0, abs=0.01)
    # no runaway of the cell: L2 stays within a few per cent of its mean
    assert np.std(ts["L2"]) < 0.03 * np.mean(ts["L2"])


def _blocked_mean(x, nblocks=8):
    blocks = np.array_split(x, nblocks)
    means = np.array([b.mean() for b in blocks])
    return means.mean(), means.std(ddof=1) / np.sqrt(nblocks)


@pytest.mark.slow
def test_halving_the_default_time_step_changes_mu_and_phi_within_error_bars(warm_kernels):
    base = DEMParams(N=256, I=0.1)
    sim = _steady(base, transient=1.0)
    start = sim.state()
    results = []
    for factor in (1.0, 0.5):
        params = base.model_copy(update={"dt": sim.dt * factor})
        run = DEMSimulation(params)
        run.initialize(0, start=start)  # chaining: same grains, strain restarts at 0
        ts = _series(run, 3.0, every_steps=int(200 / factor))
        results.append((_blocked_mean(ts["mu"]), _blocked_mean(ts["Phi"])))
    (mu1, emu1), (phi1, ephi1) = results[0]
    (mu2, emu2), (phi2, ephi2) = results[1]
    # 3 combined standard errors: each error comes from only 8 blocks (7 degrees of
    # freedom), so a 2-sigma bound fails by chance in ~8% of runs per quantity. Measured
    # (normal clamp on, N = 256, strain 3): Phi = 0.5760 / 0.5787 / 0.5754 +- 0.0008 at
    # dt x 1, 1/2, 1/4 -- non-monotonic, i.e. noise, no systematic dt dependence.
    assert abs(mu1 - mu2) < 3 * np.hypot(emu1, emu2)
    assert abs(phi1 - phi2) < 3 * np.hypot(ephi1, ephi2)


@pytest.mark.slow
@pytest.mark.parametrize("Pstar", [np.inf, 0.436])
def test_stress_control_at_the_largest_I_from_a_fresh_packing(warm_kernels, Pstar):
    """I = 0.562 (the first run of every chapter-2 chain), fresh dense packing, N = 500:
    the cell reaches a steady state (issue 10 §1): sigma_22/P averages to 1 within its
    error bar and 1 %-level accuracy, and L2 fluctuates by a few per cent only."""
    from wetshear.statistics.blocking import blocking

    sim = DEMSimulation(DEMParams(N=500, I=0.562, Pstar=Pstar))
    sim.initialize(1)
    sim.advance_to(4.0)
    ts = _series(sim, 16.0, every_steps=int(0.01 / (sim.dt * sim.shear_rate)))
    b = blocking(ts["sigma22_over_P"])
    assert abs(b.mean - 1.0) < max(0.01, 3 * b.err)
    assert np.std(ts["L2"]) < 0.03 * np.mean(ts["L2"])
    assert 0.45 < np.mean(ts["Phi"]) < 0.55


@pytest.mark.slow
def test_halving_the_time_step_at_the_largest_I(warm_kernels):
    """dt-halving at I = 0.562 (issue 10 §1): mu* and Phi within 3 combined errors."""
    from wetshear.statistics.blocking import blocking

    base = DEMParams(N=500, I=0.562)
    sim = DEMSimulation(base)
    sim.initialize(1)
    sim.advance_to(4.0)
    start = sim.state()
    out = []
    for factor in (1.0, 0.5):
        run = DEMSimulation(base.model_copy(update={"dt": sim.dt * factor}))
        run.initialize(0, start=start)
        ts = _series(run, 10.0, every_steps=int(0.01 / (run.dt * run.shear_rate)))
        out.append({k: blocking(ts[k]) for k in ("mu", "Phi")})
    for k in ("mu", "Phi"):
        a, b = out[0][k], out[1][k]
        assert abs(a.mean - b.mean) < 3 * np.hypot(a.err, b.err), (k, a.mean, b.mean)
