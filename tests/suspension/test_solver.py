"""Linear solver back ends (SPEC §2.4): same solution, CHOLMOD from the declared wheels,
METIS ordering, clean fallback to scipy without them."""

import numpy as np
import pytest
import scipy.sparse as sp

from wetshear.errors import InputError, RunFailure
from wetshear.suspension import solver as solver_mod
from wetshear.suspension.engine import SuspensionSimulation
from wetshear.suspension.params import SuspensionParams

needs_cholmod = pytest.mark.skipif(not solver_mod.cholmod_available(), reason="cvxopt missing")


def _velocities(backend, steps=4, dt_rule="error"):
    p = SuspensionParams(N=40, Vi=0.05, Phi=0.56, dt_rule=dt_rule,
                         solver={"backend": backend, "rtol": 1e-10})
    sim = SuspensionSimulation(p)
    sim.initialize(2)
    sim.advance_steps(steps)
    return sim._u.copy(), sim


def _spd_lower(n_grains=30, dense_row=True, seed=0, shuffle=False):
    """A random SPD matrix with 3x3 grain blocks (+ one dense row), lower-triangle CSC."""
    rng = np.random.default_rng(seed)
    nb = n_grains
    pairs = {(i, j) for i, j in rng.integers(0, nb, size=(4 * nb, 2)) if i != j}
    n = 3 * nb + (1 if dense_row else 0)
    M = sp.lil_matrix((n, n))
    for i, j in pairs:
        B = rng.normal(size=(3, 3))
        M[3 * i:3 * i + 3, 3 * j:3 * j + 3] = B
        M[3 * j:3 * j + 3, 3 * i:3 * i + 3] = B.T
    if dense_row:
        v = rng.normal(size=n - 1)
        M[n - 1, :n - 1] = v
        M[:n - 1, n - 1] = v[:, None]
    M = M.tocsr()
    M = M + sp.diags(np.abs(M).sum(axis=1).A1 + 1.0)  # diagonally dominant -> SPD
    L = sp.tril(M).tocsc()
    L.sort_indices()
    indptr, indices, data = L.indptr.copy(), L.indices.copy(), L.data.copy()
    if shuffle:  # rows unsorted within each column
        for c in range(n):
            k = np.arange(indptr[c], indptr[c + 1])
            p = rng.permutation(k)
            indices[k], data[k] = indices[p], data[p]
    return indptr, indices, data, M.toarray()


@needs_cholmod
@pytest.mark.parametrize("backend", ["splu", "direct"])
def test_every_backend_gives_the_same_trajectory_to_solver_tolerance(warm_kernels, backend):
    ref, _ = _velocities("cholmod")
    other, _ = _velocities(backend)
    np.testing.assert_allclose(other, ref, rtol=1e-6, atol=1e-8 * np.abs(ref).max())


def test_declared_dependencies_give_the_cholmod_backend():
    # cvxopt and pymetis are normal dependencies: `make test` checks the fast path is in use
    assert solver_mod.resolve_backend("auto") == "cholmod"
    assert solver_mod._pymetis is not None


def test_auto_backend_falls_back_to_scipy_without_cholmod(monkeypatch):
    monkeypatch.setattr(solver_mod, "_cholmod", None)
    assert solver_mod.resolve_backend("auto") == "splu"
    with pytest.raises(InputError):
        solver_mod.resolve_backend("cholmod")


@needs_cholmod
def test_reused_factor_keeps_cg_iterations_low_and_is_refreshed(warm_kernels):
    # with the rate rule's short steps (at N = 40 the error rule's steps change the matrix
    # enough to refresh the factor at nearly every step)
    _, sim = _velocities("cholmod", steps=30, dt_rule="rate")
    c = sim._solver.counts
    # one factorization serves several steps, and no solve needed many iterations
    assert c["factorizations"] < c["solves"] / 4
    assert c["iterations"] / c["solves"] <= sim._solver.refactor_iterations + 1


@pytest.mark.parametrize("backend", ["cholmod", "splu"])
@pytest.mark.parametrize("shuffle", [False, True])
def test_factor_solves_the_stored_matrix(backend, shuffle):
    if backend == "cholmod" and not solver_mod.cholmod_available():
        pytest.skip("cvxopt missing")
    indptr, indices, data, A = _spd_lower(shuffle=shuffle)
    s = solver_mod.PreconditionedSolver(backend)
    s.set_pattern(indptr, indices)
    s.factorize(data)
    b = np.random.default_rng(1).normal(size=A.shape[0])
    np.testing.assert_allclose(A @ s.factor(b), b, rtol=0, atol=1e-10 * np.abs(b).max())
    # and the PCG solve on a perturbed matrix with the same pattern converges to its solution
    data2 = data * (1.0 + 0.01 * np.random.default_rng(2).random(data.shape[0]))
    x = s.solve(data2, b)
    s2 = solver_mod.PreconditionedSolver("direct")
    s2.set_pattern(indptr, indices)
    np.testing.assert_allclose(x, s2.solve(data2, b), rtol=1e-6, atol=1e-9)


@needs_cholmod
def test_not_positive_definite_is_a_run_failure():
    indptr, indices, data, A = _spd_lower(dense_row=False)
    diag = np.flatnonzero(indices == np.repeat(np.arange(A.shape[0]), np.diff(indptr)))
    bad = data.copy()
    bad[diag[5]] = -1.0
    s = solver_mod.PreconditionedSolver("cholmod")
    s.set_pattern(indptr, indices)
    with pytest.raises(RunFailure):
        s.factorize(bad)


def test_nested_dissection_keeps_grains_together_and_dense_rows_last():
    if solver_mod._pymetis is None:
        pytest.skip("pymetis missing")
    indptr, indices, _, A = _spd_lower(n_grains=200)
    n = A.shape[0]
    p = solver_mod.nested_dissection(indptr, indices, n)
    assert sorted(p.tolist()) == list(range(n))
    assert p[-1] == n - 1  # the dense row (strain-rate unknown) last
    blocks = p[:-1].reshape(-1, 3)
    assert np.all(blocks % 3 == [0, 1, 2]) and np.all(blocks // 3 == blocks[:, :1] // 3)
    # deterministic: a restarted run rebuilds the same factor
    np.testing.assert_array_equal(p, solver_mod.nested_dissection(indptr, indices, n))


@needs_cholmod
def test_cholmod_without_pymetis_uses_amd(monkeypatch):
    monkeypatch.setattr(solver_mod, "_pymetis", None)
    indptr, indices, data, A = _spd_lower()
    assert solver_mod.nested_dissection(indptr, indices, A.shape[0]) is None
    s = solver_mod.PreconditionedSolver("cholmod")
    s.set_pattern(indptr, indices)
    s.factorize(data)
    b = np.ones(A.shape[0])
    np.testing.assert_allclose(A @ s.factor(b), b, atol=1e-10)


def test_pressure_control_holds_sigma22_to_the_constraint_tolerance(warm_kernels):
    # the energy-norm stop (rtol) alone let sigma_22/P drift by up to 2 % at rtol = 1e-4;
    # the cell-balance row has its own stop, constraint_rtol, relative to P Omega
    p = SuspensionParams(N=100, Vi=0.05, Phi=0.56)
    assert p.solver.rtol >= 1e-5  # a loose energy-norm tolerance is what makes this matter
    sim = SuspensionSimulation(p)
    sim.initialize(3)
    worst = 0.0
    for _ in range(15):
        sim.advance_steps(4)
        worst = max(worst, abs(sim.sample()["sigma22_over_P"] - 1.0))
    assert worst <= 1.01 * p.solver.constraint_rtol
    # without the row stop the same run misses P by far more
    loose = SuspensionSimulation(SuspensionParams(N=100, Vi=0.05, Phi=0.56,
                                                 solver={"constraint_rtol": 5e-3}))
    loose.initialize(3)
    worst_loose = 0.0
    for _ in range(15):
        loose.advance_steps(4)
        worst_loose = max(worst_loose, abs(loose.sample()["sigma22_over_P"] - 1.0))
    assert worst_loose > 10 * worst
