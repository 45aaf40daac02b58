"""Linear solver back ends (SPEC §2.4): same solution, clean fallback without CHOLMOD."""

import numpy as np
import pytest

from wetshear.errors import InputError
from wetshear.suspension import solver as solver_mod
from wetshear.suspension.engine import SuspensionSimulation
from wetshear.suspension.params import SuspensionParams


def _velocities(backend, steps=4):
    p = SuspensionParams(N=40, Vi=0.05, Phi=0.56, solver={"backend": backend, "rtol": 1e-10})
    sim = SuspensionSimulation(p)
    sim.initialize(2)
    sim.advance_steps(steps)
    return sim._u.copy(), sim


@pytest.mark.parametrize("backend", ["splu", "direct"])
def test_every_backend_gives_the_same_trajectory_to_solver_tolerance(warm_kernels, backend):
    if not solver_mod.cholmod_available():
        pytest.skip("CHOLMOD not installed")
    ref, _ = _velocities("cholmod")
    other, _ = _velocities(backend)
    np.testing.assert_allclose(other, ref, rtol=1e-6, atol=1e-8 * np.abs(ref).max())


def test_auto_backend_falls_back_to_scipy_without_cholmod(monkeypatch):
    monkeypatch.setattr(solver_mod, "_cholmod", None)
    assert solver_mod.resolve_backend("auto") == "splu"
    with pytest.raises(InputError):
        solver_mod.resolve_backend("cholmod")


def test_reused_factor_keeps_cg_iterations_low_and_is_refreshed(warm_kernels):
    if not solver_mod.cholmod_available():
        pytest.skip("CHOLMOD not installed")
    _, sim = _velocities("cholmod", steps=30)
    c = sim._solver.counts
    # one factorization serves several steps, and no solve needed many iterations
    assert c["factorizations"] < c["solves"] / 4
    assert c["iterations"] / c["solves"] <= sim._solver.refactor_iterations + 1
