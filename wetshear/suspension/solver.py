"""Linear solver for Xi u = b (SPEC §2.4): sparse Cholesky reused as a CG preconditioner.

Choice (benchmarked on this project's 2-core machines, see docs/suspension.md and
docs/benchmarks.md, "Sparse Cholesky back ends"):

* ``cholmod`` (default when cvxopt imports; cvxopt and pymetis are normal dependencies, pip
  wheels that bundle CHOLMOD, OpenBLAS and METIS): CHOLMOD supernodal factorization through
  ``cvxopt.cholmod`` with a METIS nested-dissection ordering of the grain graph (pymetis;
  AMD alone gives 1.4x the fill at N = 1372 and 1.7x at N = 4000). The symbolic analysis is
  kept as long as the sparsity pattern (pair list with skin) is unchanged; the numeric factor
  of one step preconditions a lean PCG loop (numba mat-vec, one CHOLMOD solve per iteration)
  in later steps and is refreshed once an iteration count exceeds ``refactor_iterations``.
  The bundled OpenBLAS is held to one thread (runs are parallel across processes).
* ``splu`` (fallback when cvxopt is missing): scipy's SuperLU of the full symmetric matrix in
  symmetric mode (diagonal pivots, minimum degree on A^T + A; 2.5x faster than COLAMD with
  partial pivoting at N = 1372) used the same way.
* ``direct``: scipy ``spsolve`` at every solve (slow; reference).

Determinism: the preconditioner is a function of the matrix it was computed from (METIS runs
with its fixed default seed). That matrix (its data array; the pattern follows from the pair
list) is part of the engine state, so a restarted run rebuilds exactly the same factor and
takes the same iterations.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit

from wetshear.errors import RunFailure
from wetshear.numba_cache import refresh_if_changed
from wetshear.suspension.resistance import sym_matvec

try:  # CHOLMOD through cvxopt's wheel (a normal dependency; scipy fallback without it)
    from cvxopt import cholmod as _cholmod
    from cvxopt import matrix as _cvx_matrix
    from cvxopt import spmatrix as _cvx_spmatrix
except Exception:  # pragma: no cover - depends on the installation
    _cholmod = None

try:  # METIS nested dissection for CHOLMOD's ordering (AMD without it)
    import pymetis as _pymetis
except Exception:  # pragma: no cover - depends on the installation
    _pymetis = None

_blas_threads_set = False


def _single_thread_blas() -> None:
    """Hold the OpenBLAS bundled with cvxopt to one thread (best effort, once)."""
    global _blas_threads_set
    if _blas_threads_set or _cholmod is None:
        return
    _blas_threads_set = True
    import ctypes
    import glob
    import os

    import cvxopt

    root = os.path.dirname(os.path.dirname(cvxopt.__file__))
    for lib in glob.glob(os.path.join(root, "cvxopt.libs", "libopenblas*")) + \
            glob.glob(os.path.join(os.path.dirname(cvxopt.__file__), ".dylibs", "libopenblas*")):
        try:
            ctypes.CDLL(lib).openblas_set_num_threads(1)
        except (OSError, AttributeError):  # pragma: no cover - other builds
            pass


def cholmod_available() -> bool:
    return _cholmod is not None


def resolve_backend(name: str) -> str:
    """``auto`` -> ``cholmod`` when available, else ``splu``."""
    if name == "auto":
        return "cholmod" if _cholmod is not None else "splu"
    if name == "cholmod" and _cholmod is None:
        from wetshear.errors import InputError

        raise InputError("cvxopt (CHOLMOD) is not installed", key="solver.backend",
                         value=name, allowed="auto | splu | direct",
                         hint="pip install cvxopt pymetis (declared dependencies), or choose splu")
    return name


def nested_dissection(indptr: np.ndarray, indices: np.ndarray, n: int, block: int = 3) -> np.ndarray | None:
    """Fill-reducing ordering: METIS nested dissection of the grain graph, dense rows last.

    The unknowns are ``block`` (3) per grain, then a few coupled to (nearly) all others (the
    cell strain rate under pressure control); METIS orders the compressed grain graph (9x
    fewer edges than the dof graph) and the dense rows go last. ``None`` without pymetis."""
    if _pymetis is None:
        return None
    pat = sp.csc_matrix((np.ones(indices.shape[0]), indices, indptr), shape=(n, n))
    G = (pat + pat.T).tocsr()
    deg = np.diff(G.indptr)
    dense = deg > max(n // 10, 8 * float(np.median(deg)))
    m = block * ((n - int(dense.sum())) // block)
    if m == 0 or dense[:m].any():
        return None
    Q = sp.csr_matrix((np.ones(m), (np.arange(m), np.arange(m) // block)), shape=(m, m // block))
    H = (Q.T @ G[:m, :m] @ Q).tocsr()
    H.setdiag(0)
    H.eliminate_zeros()
    if H.nnz == 0:
        return None
    H.sort_indices()
    xadj, adjncy = H.indptr.astype(np.int64), H.indices.astype(np.int64)
    if hasattr(_pymetis, "CSRAdjacency"):  # pymetis >= 2025.2
        order = _pymetis.nested_dissection(_pymetis.CSRAdjacency(xadj, adjncy))
    else:
        order = _pymetis.nested_dissection(xadj=xadj, adjncy=adjncy)
    part = np.asarray(order[0], dtype=np.int64)
    perm = (block * part[:, None] + np.arange(block)).ravel()
    return np.concatenate([perm, np.arange(m, n)])


def _cvx_int(a: np.ndarray):
    """An integer cvxopt matrix (cvxopt reads the C ``long`` buffer format only)."""
    try:
        return _cvx_matrix(np.ascontiguousarray(a, dtype=np.int_))
    except TypeError:  # pragma: no cover - platforms where int_ is not C long
        return _cvx_matrix(np.asarray(a).tolist())


class _Cholmod:
    """CHOLMOD (cvxopt) supernodal L L^T of a fixed lower-triangle pattern."""

    def __init__(self, indptr: np.ndarray, indices: np.ndarray, n: int, block: int = 3):
        _single_thread_blas()
        cols = np.repeat(np.arange(n), np.diff(indptr))
        self.A = _cvx_spmatrix(1.0, _cvx_int(indices), _cvx_int(cols), (n, n))
        # cvxopt stores the entries column by column, rows sorted: map our data onto them
        ccs_rows = np.asarray(self.A.CCS[1]).ravel()
        order = np.lexsort((indices, cols))
        self.order = None if np.array_equal(order, np.arange(order.shape[0])) else order
        if not np.array_equal(ccs_rows, indices if self.order is None else indices[order]):
            raise RuntimeError("cvxopt changed the sparsity pattern (duplicate entries?)")
        _cholmod.options["supernodal"] = 2
        p = nested_dissection(indptr, indices, n, block)
        self.F = (_cholmod.symbolic(self.A, p=_cvx_int(p), uplo="L") if p is not None
                  else _cholmod.symbolic(self.A, uplo="L"))

    def factorize(self, data: np.ndarray) -> None:
        self.A.V = _cvx_matrix(data if self.order is None else data[self.order])
        _cholmod.options["supernodal"] = 2
        _cholmod.numeric(self.A, self.F)

    def solve(self, r: np.ndarray) -> np.ndarray:
        B = _cvx_matrix(r)
        _cholmod.solve(self.F, B)
        return np.asarray(B).ravel()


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
    constraint_rows, constraint_rtol : sequence of int, float
        Rows whose residual must also fall below ``constraint_rtol`` times the
        ``row_scale`` given to :meth:`solve` (``|b_k|`` without one): the cell balance
        sigma_22 = P under pressure control, which the energy-norm stop does not bound.
    """

    def __init__(self, backend: str, rtol: float = 1e-7, refactor_iterations: int = 8,
                 max_iterations: int = 200, constraint_rows=(), constraint_rtol: float = 1e-7):
        self.backend = backend
        self.constraint_rows = np.asarray(constraint_rows, dtype=np.int64)
        self.constraint_rtol = float(constraint_rtol)
        self.rtol = float(rtol)
        self.refactor_iterations = int(refactor_iterations)
        self.max_iterations = int(max_iterations)
        self.indptr = None
        self.indices = None
        self.block = 3
        self.factor = None  # callable r -> A0^{-1} r
        self.factor_data = None  # data of the matrix the factor was computed from
        self._symbolic = None
        self.needs_refactor = True
        self.timers = {"factorize": 0.0, "solve": 0.0}
        self.counts = {"factorizations": 0, "analyses": 0, "solves": 0, "iterations": 0}
        self.last_iterations = 0

    # -- pattern and factor -------------------------------------------------------------------
    def set_pattern(self, indptr: np.ndarray, indices: np.ndarray, block: int = 3) -> None:
        """A new sparsity pattern (after a pair-list rebuild): analysis and factor are stale.

        ``block``: unknowns per grain (3, or 6 with rotations), for the ordering."""
        self.block = int(block)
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
        if self.backend == "cholmod":
            if self._symbolic is None:
                self._symbolic = _Cholmod(self.indptr, self.indices, self.n, self.block)
                self.counts["analyses"] += 1
            try:
                self._symbolic.factorize(data)
            except ArithmeticError as exc:
                raise RunFailure("the resistance matrix is not positive definite "
                                 "(a grain without neighbours and no Stokes drag?)") from exc
            self.factor = self._symbolic.solve
        else:
            A = self._lower(data)
            full = (A + A.T - sp.diags(A.diagonal())).tocsc()
            if self.backend == "splu":
                lu = spla.splu(full, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                               options={"SymmetricMode": True})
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
              update: bool = True, row_scale: float = 0.0) -> np.ndarray:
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
        x, iters = self._pcg(data, b, x0, row_scale)
        if iters < 0:
            # no convergence with the old factor: refresh and retry (always converges)
            if not update:
                saved = (self.factor, self.factor_data, self.needs_refactor)
            self.factorize(data)
            x, iters = self._pcg(data, b, x, row_scale)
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

    def _pcg(self, data, b, x0, row_scale=0.0):
        """Preconditioned conjugate gradients; returns (x, iterations) or (x, -1).

        The vector work is in numba loops, not numpy's BLAS: numpy's OpenBLAS threads its
        dot products from n ~ 1e4 unknowns (N ~ 3300 grains) on, which made an N = 4000
        step 2.3x slower while another run kept the second core busy (as in every campaign
        with one run per core), and would make the sums depend on its thread count."""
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
        rz = _dot(r, z)
        rtol2 = self.rtol * self.rtol
        rows, ctol, scale = self.constraint_rows, self.constraint_rtol, float(row_scale)
        if rz <= rtol2 * abs(_dot(b, x)) and _rows_converged(r, b, rows, ctol, scale):
            return x, 0
        p = z.copy()
        for it in range(1, self.max_iterations + 1):
            sym_matvec(indptr, indices, data, p, Ap)
            pAp = _dot(p, Ap)
            if not pAp > 0.0:
                return x, -1
            _cg_update(rz / pAp, p, Ap, x, r)
            z = self.factor(r)
            rz_new = _dot(r, z)
            if rz_new <= rtol2 * abs(_dot(b, x)) and _rows_converged(r, b, rows, ctol, scale):
                return x, it
            _cg_direction(rz_new / rz, z, p)
            rz = rz_new
        return x, -1


@njit(cache=True)
def _rows_converged(r, b, rows, ctol, scale):
    """|r_k| <= ctol * scale (|b_k| when scale is 0) for every listed row k."""
    for q in range(rows.shape[0]):
        k = rows[q]
        if abs(r[k]) > ctol * (scale if scale > 0.0 else abs(b[k])):
            return False
    return True


@njit(cache=True)
def _dot(a, b):
    """a . b, summed in index order (single-threaded, reproducible)."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@njit(cache=True)
def _cg_update(alpha, p, Ap, x, r):
    """x += alpha p; r -= alpha Ap (in place)."""
    for i in range(x.shape[0]):
        x[i] += alpha * p[i]
        r[i] -= alpha * Ap[i]


@njit(cache=True)
def _cg_direction(beta, z, p):
    """p = z + beta p (in place)."""
    for i in range(p.shape[0]):
        p[i] = z[i] + beta * p[i]


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
