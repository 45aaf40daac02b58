"""Fixtures of the suspension-engine tests: small configurations, compiled kernels warm."""

import numpy as np
import pytest

from wetshear.suspension.engine import SuspensionSimulation, make_state
from wetshear.suspension.params import SuspensionParams


@pytest.fixture(scope="session")
def warm_kernels():
    """Compile (or load from cache) every numba kernel once per session."""
    p = SuspensionParams(N=16, Vi=0.05, Phi=0.45)
    sim = SuspensionSimulation(p)
    sim.initialize(3)
    sim.advance_steps(2)
    sim.sample()
    return True


def _pair_along_vorticity(gap, stokes_drag=False, Vi=1e-6, tangential_lubrication=True, **kw):
    # without drag the tangential term removes the free sideways motion of grain 1
    # (grain 0 is pinned by the gauge); it does not couple to the normal squeeze
    p = SuspensionParams(N=2, Vi=Vi, control="rate", stokes_drag=stokes_drag,
                         tangential_lubrication=tangential_lubrication, **kw)
    sim = SuspensionSimulation(p)
    pos = np.array([[1.5, 1.5, 1.0], [1.5, 1.5, 2.0 + gap]])
    sim.initialize(0, start=make_state(pos, np.ones(2), (3.0, 3.0, 3.5)))
    return sim


@pytest.fixture
def vorticity_pair(warm_kernels):
    """Factory: two unit spheres along e3 (untouched by the imposed shear), rate control."""
    return _pair_along_vorticity


@pytest.fixture
def pair_gap():
    """Function: the surface gap of grains 0 and 1."""

    def gap(sim):
        d = sim._pos[1] - sim._pos[0]
        return float(np.linalg.norm(d) - 1.0)

    return gap
