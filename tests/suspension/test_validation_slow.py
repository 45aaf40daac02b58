"""Slow validation against the peer code LF-DEM (../shared/bench/lfdem/README.md)."""

import numpy as np
import pytest

from wetshear.statistics.blocking import blocking
from wetshear.suspension.engine import SuspensionSimulation
from wetshear.suspension.params import SuspensionParams


@pytest.mark.slow
def test_relative_viscosity_matches_lfdem_at_phi_055():
    # LF-DEM, N = 500 bidisperse 1:1.4, Phi = 0.55, rate control, kn = 1e4 F0/a1, window
    # strain 1-2: eta_r = 11.5 +- 1 (README). Same model here: kappa = 3 pi 1e4 at Vi = 1,
    # regularisation scale g_min = 5e-5 mean diameters (LF-DEM's 1e-4 mean radii).
    p = SuspensionParams(N=500, Vi=1.0, control="rate", Phi=0.55, kappa=3 * np.pi * 1e4,
                         g_min=5e-5, polydispersity={"size_ratio": 1.4})
    sim = SuspensionSimulation(p)
    sim.initialize(1)
    sim.advance_to(1.0)
    etas = []
    for k in range(1, 101):
        sim.advance_to(1.0 + 0.01 * k)
        etas.append(sim.sample()["eta_r"])
    res = blocking(np.array(etas))
    assert abs(res.mean - 11.5) < 2.0 * np.hypot(1.0, res.err)
