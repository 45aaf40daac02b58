"""Linear solver for Xi u = b (SPEC §2.4): sparse Cholesky reused as a CG preconditioner.

Choice (benchmarked on this project's 2-core machines, see docs/suspension.md):

* ``cholmod`` (default when scikit-sparse is importable): CHOLMOD supernodal factorization
  with its default fill-reducing ordering (better than plain AMD at N >= 1000; simplicial
  is 2.5x slower at N = 500). The symbolic analysis is kept as long as the sparsity pattern
  (pair list with skin) is unchanged; the numeric factor of one step preconditions a lean
  PCG loop (numba mat-vec, one CHOLMOD solve per iteration) in later steps and is
  refreshed once an iteration count exceeds ``refactor_iterations``.
* ``splu`` (fallback when CHOLMOD is missing): scipy's SuperLU of the full symmetric matrix
  (COLAMD ordering) used the same way.
* ``direct``: scipy ``spsolve`` at every solve (slow; reference).

Determinism: the preconditioner is a function of the matrix it was computed from. That
matrix (its data array; the pattern follows from the pair list) is part of the engine
state, so a restarted run rebuilds exactly the same factor and takes the same iterations.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from wetshear.errors import RunFailure
from wetshear.suspension.resistance import sym_matvec

try:  # optional: CHOLMOD through scikit-sparse
    from sksparse import cholmod as _cholmod
except Exception:  # pragma: no cover - depends on the installation
    _cholmod = None


def cholmod_available() -> bool:
    return _cholmod is not None


def resolve_backend(name: str) -> str:
    """``auto`` -> ``cholmod`` when available, else ``splu``."""
    if name == "auto":
        return "cholmod" if _cholmod is not None else "splu"
    if name == "cholmod" and _cholmod is None:
        from wetshear.errors import InputError

        raise InputError("scikit-sparse (CHOLMOD) is not installed", key="solver.backend",
                         value=name, allowed="auto | splu | direct",
                         hint="run scripts/install_cholmod.sh or choose splu")
    return name


class PreconditionedSolver:
    """Solves SPD systems with a fixed sparsity pattern, reusing one factorization.

    Parameters
    ----------
    backend : str
        ``cholmod`` | ``splu`` | ``direct``.
    rtol : float
        Relative error in the energy norm: stop when ``sqrt(r.M^-1 r) <= rtol sqrt(b.u)``.
        With a factor of a nearby matrix as M, ``M^-1 r`` is close to the error itself, so
        this bounds the error of the velocities in the dissipation norm, independent of the
        (ill-)conditioning that makes plain residual tests either too strict or too loose.
    refactor_iterations : int
        Refactorize before the next solve once a solve needed more iterations than this.
    max_iterations : int
        A solve that does not converge in this many iterations is repeated with a fresh
        factor (then converges in one or two).
    """

    def __init__(self, backend: str, rtol: float = 1e-7, refactor_iterations: int = 8,
                 max_iterations: int = 200):
        self.backend = backend
        self.rtol = float(rtol)
        self.refactor_iterations = int(refactor_iterations)
        self.max_iterations = int(max_iterations)
        self.indptr = None
        self.indices = None
        self.factor = None  # callable r -> A0^{-1} r
        self.factor_data = None  # data of the matrix the factor was computed from
        self._symbolic = None
        self.needs_refactor = True
        self.timers = {"factorize": 0.0, "solve": 0.0}
        self.counts = {"factorizations": 0, "analyses": 0, "solves": 0, "iterations": 0}
        self.last_iterations = 0

    # -- pattern and factor -------------------------------------------------------------------
    def set_pattern(self, indptr: np.ndarray, indices: np.ndarray) -> None:
        """A new sparsity pattern (after a pair-list rebuild): analysis and factor are stale."""
        self.indptr = indptr
        self.indices = indices
        self.n = indptr.shape[0] - 1
        self._symbolic = None
        self.factor = None
        self.factor_data = None
        self.needs_refactor = True

    def _lower(self, data: np.ndarray) -> sp.csc_matrix:
        return sp.csc_matrix((data, self.indices, self.indptr), shape=(self.n, self.n))

    def factorize(self, data: np.ndarray) -> None:
        t0 = time.perf_counter()
        A = self._lower(data)
        if self.backend == "cholmod":
            if self._symbolic is None:
                self._symbolic = _cholmod.analyze(A, mode="supernodal", ordering_method="default")
                self.counts["analyses"] += 1
            try:
                self._symbolic.cholesky_inplace(A)
            except _cholmod.CholmodNotPositiveDefiniteError as exc:
                raise RunFailure("the resistance matrix is not positive definite "
                                 "(a grain without neighbours and no Stokes drag?)") from exc
            self.factor = self._symbolic.solve_A
        else:
            full = (A + A.T - sp.diags(A.diagonal())).tocsc()
            if self.backend == "splu":
                lu = spla.splu(full, permc_spec="COLAMD")
                self.factor = lu.solve
            else:
                self.factor = None
                self._full = full
        self.factor_data = data.copy()
        self.needs_refactor = False
        self.counts["factorizations"] += 1
        self.timers["factorize"] += time.perf_counter() - t0

    def restore(self, factor_data: np.ndarray | None, needs_refactor: bool) -> None:
        """Rebuild the preconditioner from the stored matrix data (restart)."""
        if factor_data is not None and factor_data.shape[0] == self.indices.shape[0]:
            self.factorize(np.asarray(factor_data, dtype=np.float64))
        self.needs_refactor = bool(needs_refactor) or self.factor_data is None

    # -- solve ---------------------------------------------------------------------------------
    def solve(self, data: np.ndarray, b: np.ndarray, x0: np.ndarray | None = None,
              update: bool = True) -> np.ndarray:
        """Solve A u = b (A given by its lower-triangle data on the current pattern).

        ``update=False`` solves without touching the refresh schedule or the factor
        (measurements between steps), so that sampling never changes a trajectory."""
        if self.backend == "direct":
            t0 = time.perf_counter()
            A = self._lower(data)
            full = (A + A.T - sp.diags(A.diagonal())).tocsc()
            x = spla.spsolve(full, b)
            self.timers["solve"] += time.perf_counter() - t0
            self.last_iterations = 0
            return np.asarray(x)
        if self.factor is None:
            # (a measurement solve keeps needs_refactor, so the next step refactors anyway)
            keep = self.needs_refactor
            self.factorize(data)
            self.needs_refactor = keep if not update else False
        elif update and self.needs_refactor:
            self.factorize(data)
        t0 = time.perf_counter()
        x, iters = self._pcg(data, b, x0)
        if iters < 0:
            # no convergence with the old factor: refresh and retry (always converges)
            if not update:
                saved = (self.factor, self.factor_data, self.needs_refactor)
            self.factorize(data)
            x, iters = self._pcg(data, b, x)
            if not update:
                self.factor, self.factor_data, self.needs_refactor = saved
            if iters < 0:
                raise RunFailure("conjugate gradients did not converge with a fresh factor")
        self.timers["solve"] += time.perf_counter() - t0
        if update:
            self.counts["solves"] += 1
            self.counts["iterations"] += iters
            self.last_iterations = iters
            if iters > self.refactor_iterations:
                self.needs_refactor = True
        return x

    def _pcg(self, data, b, x0):
        """Preconditioned conjugate gradients; returns (x, iterations) or (x, -1)."""
        n = b.shape[0]
        indptr, indices = self.indptr, self.indices
        Ap = np.empty(n)
        if not np.any(b):
            return np.zeros(n), 0
        if x0 is None or x0.shape[0] != n:
            x = self.factor(b)
        else:
            x = x0.copy()
        sym_matvec(indptr, indices, data, x, Ap)
        r = b - Ap
        z = self.factor(r)
        rz = r @ z
        rtol2 = self.rtol * self.rtol
        if rz <= rtol2 * abs(b @ x):
            return x, 0
        p = z.copy()
        for it in range(1, self.max_iterations + 1):
            sym_matvec(indptr, indices, data, p, Ap)
            pAp = p @ Ap
            if not pAp > 0.0:
                return x, -1
            alpha = rz / pAp
            x += alpha * p
            r -= alpha * Ap
            z = self.factor(r)
            rz_new = r @ z
            if rz_new <= rtol2 * abs(b @ x):
                return x, it
            p *= rz_new / rz
            p += z
            rz = rz_new
        return x, -1
