"""Normal-stress control at large I and the centre-of-mass frame of the kinetic stress
(SPEC §1.4, §1.7; issue 10 §1–2)."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.dem import kernel as K
from wetshear.dem.engine import DEMSimulation
from wetshear.dem.params import DEMParams
from wetshear.errors import RunFailure
from wetshear.statistics.blocking import blocking


def _fresh(params: DEMParams, seed: int = 1) -> DEMSimulation:
    sim = DEMSimulation(params)
    sim.initialize(seed)  # dense random packing, as a campaign's first run
    return sim


@pytest.mark.parametrize("Pstar", [np.inf, 1.0])
def test_fresh_packing_at_the_largest_I_does_not_run_away(warm_kernels, Pstar):
    """I = 0.562 from a fresh packing (the first run of every chapter-2 chain). With the
    cell's own rate dL2/dt s_2 counted as kinetic pressure, L2 ran away here and the run
    died in the neighbour search by strain ~0.9 (N = 300 and 500, dry and wet)."""
    sim = _fresh(DEMParams(N=300, I=0.562, Pstar=Pstar))
    L2 = []
    while sim.strain < 3.0:
        sim.advance_to(sim.strain + 0.05)
        L2.append(sim._a["cell"][K.K_L2])
    phi = 300 * np.pi / 6 / (np.array(L2) * sim._a["cell"][K.K_L1] * sim._a["cell"][K.K_L3])
    # a dense collisional flow: the study's Phi at I = 0.562 is ~0.5; the runaway went
    # below 0.2 before failing
    assert phi[len(phi) // 2:].min() > 0.38
    assert phi.max() < 0.66


def test_a_runaway_cell_ends_as_a_clean_run_failure(warm_kernels):
    """Whatever drives it, a cell dilated beyond any dense flow fails with a reason before
    the neighbour search allocates cells and pairs for it (never a MemoryError)."""
    sim = _fresh(DEMParams(N=300, I=0.1))
    sim.advance_steps(10)
    sim._a["cell"][K.K_L2] *= 40.0  # as if L2 had run away
    with pytest.raises(RunFailure, match="ran away"):
        sim.advance_steps(10)


def _series(sim, strain, every):
    rows = []
    while sim.strain < strain - 1e-12:
        sim.advance_to(sim.strain + every)
        rows.append(sim.sample())
    return {k: np.array([r[k] for r in rows]) for k in rows[0]}


def test_a_drift_of_the_grains_changes_neither_stress_nor_profile(warm_kernels):
    """The mean velocity of the grains is immaterial (Galilean invariance along 1 in the
    Lees–Edwards cell): kinetic stress, N1 and velocity profile are measured in the
    centre-of-mass frame (T1.15), where the peculiar field has zero mean."""
    sim = _fresh(DEMParams(N=300, I=0.316))
    sim.advance_to(1.0)
    before = sim.stress()
    profile = sim.microstructure()["velocity_profile"]
    L1, L2 = sim._a["cell"][K.K_L1], sim._a["cell"][K.K_L2]
    sim._a["s_dot"][:, 0] += 0.5 * sim.shear_rate * L2 / L1  # drift 0.5 gamma_dot L2 along 1
    after = sim.stress()
    np.testing.assert_allclose(after["kinetic"], before["kinetic"], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(sim.microstructure()["velocity_profile"], profile, rtol=1e-9)
    config = sim.configuration(full=False)
    np.testing.assert_allclose(config.peculiar_velocities().mean(axis=0), 0.0, atol=1e-12)


def test_a_run_with_a_large_drift_gives_the_same_N1(warm_kernels):
    """Two runs from one state, one with the grains drifting by gamma_dot L2 / 2 along 1
    (what pressure control leaves after the cell dilates, and chained runs inherit): the
    time-averaged N1 agrees within error bars. Without the centre-of-mass frame the drift
    added n m u^2 ~ 1.7 P to sigma_11."""
    base = _fresh(DEMParams(N=300, I=0.316))
    base.advance_to(1.0)
    start = base.state()
    out = []
    for drift in (0.0, 0.5):
        sim = DEMSimulation(DEMParams(N=300, I=0.316))
        sim.initialize(0, start=start)
        L1, L2 = sim._a["cell"][K.K_L1], sim._a["cell"][K.K_L2]
        sim._a["s_dot"][:, 0] += drift * sim.shear_rate * L2 / L1
        ts = _series(sim, 4.0, 0.02)
        b = blocking(ts["N1"])
        out.append((b.mean, b.err))
    (n1a, ea), (n1b, eb) = out
    assert abs(n1a - n1b) < 3 * np.hypot(ea, eb) + 1e-3
    assert abs(n1a) < 0.5  # the right order of magnitude (|N1| ~ 0.05 P at I = 0.316)


def test_a_chain_reaches_the_smallest_I_of_chapter2(warm_kernels):
    """The other end of chapter2.yaml's range: a state sheared at I = 0.1 chained to
    I = 1e-4 (wet, P* = 0.436: the smallest dt) keeps a dense, pressure-controlled packing
    (a few thousand steps: the chain hand-over, not a steady state)."""
    sim = _fresh(DEMParams(N=300, I=0.1, Pstar=0.436))
    sim.advance_to(1.0)
    slow = DEMSimulation(DEMParams(N=300, I=1e-4, Pstar=0.436))
    slow.initialize(0, start=sim.state())
    s22 = []
    for _ in range(20):
        slow.advance_steps(200)
        s22.append(slow.stress()["total"][1, 1])
    phi = slow.sample()["Phi"]
    assert 0.5 < phi < 0.66
    assert abs(np.mean(s22[10:]) - 1.0) < 0.2
