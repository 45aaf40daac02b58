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


class _SidewaysHeldPair(SuspensionSimulation):
    """Test engine: grain 1 of a pair along e3 is held in e1 and e2 by a (test-only) drag.

    Without one-body drag the normal-only pair matrix leaves grain 1's sideways motion free
    (grain 0 is pinned by the gauge); the hold removes that null space without touching the
    squeeze along e3 (nothing pushes sideways, so the held velocities are zero)."""

    def _system(self, pos, box, shift):
        sysm = super()._system(pos, box, shift)
        for k in (0, 1):
            sysm["data"][self._diag_ptr[1, k]] += 1.0
        return sysm


def _pair_along_vorticity(gap, stokes_drag=False, Vi=1e-6, **kw):
    p = SuspensionParams(N=2, Vi=Vi, control="rate", stokes_drag=stokes_drag, **kw)
    sim = (SuspensionSimulation if stokes_drag else _SidewaysHeldPair)(p)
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
