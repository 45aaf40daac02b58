"""Blocking (renormalization-group) error bars of Flyvbjerg & Petersen (1989) (SPEC §1.9).

The mean of a serially correlated time series has a standard error larger than the naive
``std/sqrt(n)``. Successive pairwise block averaging ``x'_i = (x_{2i} + x_{2i+1}) / 2``
leaves the mean unchanged; the naive standard error of the blocked series,
``s_k = sqrt(var_k / (n_k - 1))``, grows with the level ``k`` until the blocks
(``B = 2**k`` samples) are longer than the correlation time, then stays on a plateau
equal to the true standard error. Each level's estimate has its own uncertainty
``s_k / sqrt(2 (n_k - 1))`` (Flyvbjerg & Petersen, Eq. 28).

Plateau criterion (documented choice)
-------------------------------------
1. Optimal level (Wolff 2004, Eq. 47; Lee et al., PRE 83, 066706 (2011), Eq. 14): the
   smallest level whose block size satisfies ``B**3 > 2 n (s_k / s_0)**4``, i.e. where the
   bias ~ tau/B of the blocked estimate is below its statistical error.
2. That level must still hold at least ``min_blocks`` blocks (default 16: the bar itself is
   then known to ~18 %), and
3. every higher level that still has ``min_blocks`` blocks must agree with it:
   ``s_j - s_k <= 2 sqrt(ds_j**2 + ds_k**2)`` (a still-rising curve is not a plateau).

If any condition fails, ``plateau = False`` and the reported error is the larger of

* the *largest* ``s_k`` over the levels with at least 4 blocks (the curve's highest point), and
* the curve's **exponential extrapolation**: the two parameters (variance sigma^2, correlation
  time tau) of a process with autocorrelation exp(-t/tau) are fitted to every level's s_k
  (least squares on log s_k, weights 2 (n_k - 1), each level's log s_k corrected for its
  chi-square bias with n_k - 1 degrees of freedom) using the *exact* expectation of the blocked
  estimate for such a process, finite length and mean subtraction included,
  ``E[s_k^2] = sigma^2 (v(B_k) - v(n_k B_k)) / (n_k - 1)`` with ``v(m)`` the variance of a mean
  of m unit-variance samples; the bar is ``sigma sqrt(v(n))``. It corrects the bias that makes
  a curve which has not levelled off under-estimate the error when the series holds only a few
  correlation times (measured in docs/measurements.md: on AR(1) series of 5-10 correlation
  times the median bar goes from 0.63-0.77 to 1.05-1.12 of the true error; on the replica
  campaigns' Phi series of 5-10 strain units the replicas' spread over the bar goes from
  1.2-2.1 to 0.7-1.3). A series with a trend (non-stationary) fits tau at its upper bound
  (10 n) and gets a bar of the order of the series' own standard deviation: flagged, and the
  drift test says why. ``err_err`` keeps the highest level's relative uncertainty.

The bar is flagged, never silently reported as converged: with few correlation times in the
window even the extrapolation is uncertain (its own tau comes from the same short series), so
treat a ``plateau = False`` bar as an estimate of the right size, not a converged one.

Why not a package: ``pyblock`` (PyPI, last release 2020, tested on Python <= 3.4,
pandas-centred) implements step 1 only and returns NaN without a usable bar when it fails;
we need the plateau flag, the fallback and plain-numpy inputs, which is ~60 lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: fewest blocks at which a blocked standard error counts as a plateau value.
MIN_BLOCKS = 16
#: fewest blocks a level needs to enter the conservative fallback.
FALLBACK_MIN_BLOCKS = 4


@dataclass(frozen=True)
class BlockingResult:
    """Outcome of :func:`blocking`.

    Attributes
    ----------
    mean : float
        Sample mean (units of the series).
    err : float
        Standard error of the mean: the plateau value, or (``plateau=False``) the
        conservative fallback.
    err_err : float
        Uncertainty of ``err`` at the chosen level.
    plateau : bool
        Whether a plateau was found (see the module docstring).
    level : int
        Chosen blocking level (block size ``2**level`` samples); -1 if none.
    n : int
        Number of samples.
    levels : (K, 4) float64
        Per level: block size B, number of blocks n_k, s_k, ds_k.
    """

    mean: float
    err: float
    err_err: float
    plateau: bool
    level: int
    n: int
    levels: np.ndarray
    #: the exponential extrapolation of the curve (module docstring; NaN on a plateau)
    err_model: float = float("nan")
    #: its fitted correlation time in samples (NaN on a plateau)
    tau_model: float = float("nan")

    @property
    def naive_err(self) -> float:
        """The uncorrelated estimate std/sqrt(n - 1) (level 0)."""
        return float(self.levels[0, 2]) if len(self.levels) else float("nan")

    @property
    def correlation_factor(self) -> float:
        """(err / naive_err)**2 = 2 tau_int (samples), the statistical inefficiency."""
        return float((self.err / self.naive_err) ** 2) if self.naive_err > 0 else float("nan")


def blocking_levels(x: np.ndarray) -> np.ndarray:
    """Standard error of the mean at each pairwise blocking level.

    Parameters
    ----------
    x : (n,) float
        Time series with equal spacing.

    Returns
    -------
    (K, 4) float64
        Columns: block size B = 2**k, number of blocks n_k (>= 2), s_k, ds_k where
        ``s_k = sqrt(var_k / (n_k - 1))`` (var with ddof = 0) and
        ``ds_k = s_k / sqrt(2 (n_k - 1))``.
    """
    x = np.asarray(x, dtype=np.float64)
    rows = []
    size = 1
    while len(x) >= 2:
        n_k = len(x)
        s = np.sqrt(np.var(x) / (n_k - 1))
        rows.append((size, n_k, s, s / np.sqrt(2.0 * (n_k - 1))))
        m = n_k // 2
        x = 0.5 * (x[: 2 * m : 2] + x[1 : 2 * m : 2])
        size *= 2
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def blocking(x: np.ndarray, *, min_blocks: int = MIN_BLOCKS) -> BlockingResult:
    """Mean and Flyvbjerg–Petersen standard error of a correlated series.

    Parameters
    ----------
    x : (n,) float
        Equally spaced samples (NaNs are dropped).
    min_blocks : int
        Fewest blocks at the chosen level for the plateau to count (module docstring).

    Returns
    -------
    BlockingResult
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    n = len(x)
    lv = blocking_levels(x)
    if n == 0:
        return BlockingResult(float("nan"), float("nan"), float("nan"), False, -1, 0, lv)
    mean = float(np.mean(x))
    if n < 2:
        return BlockingResult(mean, float("nan"), float("nan"), False, -1, n, lv)
    err, err_err, plateau, level = _choose(lv[:, 0], lv[:, 1], lv[:, 2:3], lv[:, 3:4], n,
                                           min_blocks)
    err, err_err, plateau = float(err[0]), float(err_err[0]), bool(plateau[0])
    err_model = tau_model = float("nan")
    if not plateau:
        err_model, tau_model = exponential_extrapolation(lv, n)
        if err_model > err:
            err_err *= err_model / err  # the same relative uncertainty as the highest level
            err = err_model
    return BlockingResult(mean, err, err_err, plateau, int(level[0]), n, lv,
                          err_model, tau_model)


def _mean_variance(m, r):
    """Variance of the mean of ``m`` consecutive samples of a unit-variance process with
    autocorrelation ``r**lag``: (1 + 2 sum_{l<m} (1 - l/m) r^l) / m (closed form; 1 - r and
    1 - r^m through expm1, accurate to ~1e-9 up to tau = -1/log r ~ 1e7)."""
    m = np.asarray(m, dtype=np.float64)
    a = -math.log(r)  # 1/tau
    q = -math.expm1(-a)
    g = r / q - r * (-np.expm1(-a * m)) / (m * q * q)
    return (1.0 + 2.0 * g) / m


def exponential_extrapolation(levels: np.ndarray, n: int) -> tuple[float, float]:
    """Standard error of the mean from an exponential-correlation fit to the blocking curve.

    Parameters
    ----------
    levels : (K, 4) float
        :func:`blocking_levels` of the series (B, n_k, s_k, ds_k).
    n : int
        Number of samples.

    Returns
    -------
    err : float
        ``sigma sqrt(v(n))`` of the fitted process (module docstring); NaN when the curve has
        fewer than three levels or the series is constant.
    tau : float
        Fitted correlation time in samples (bounded to 0.1 ... 10 n).
    """
    from scipy.optimize import least_squares
    from scipy.special import digamma

    B, nk, s = levels[:, 0], levels[:, 1], levels[:, 2]
    if len(B) < 3 or not np.all(s > 0):
        return float("nan"), float("nan")
    weight = np.sqrt(2.0 * (nk - 1.0))
    # log s_k is a biased estimate of log sqrt(E[s_k^2]): with s_k^2 ~ E[s_k^2] chi2_nu / nu,
    # nu = n_k - 1, E[log s_k] = log sqrt(E[s_k^2]) + (psi(nu/2) - log(nu/2)) / 2 (-0.64 at
    # n_k = 2, -0.14 at 4, -0.02 at 32): without it the last levels, few blocks each, pull the
    # fit low (docs/measurements.md: median bar 0.79 instead of 1.12 of the true error on AR(1))
    nu = nk - 1.0
    log_s = np.log(s) - 0.5 * (digamma(0.5 * nu) - np.log(0.5 * nu))

    def residual(p):
        r = math.exp(-math.exp(-p[1]))  # p[1] = log tau
        pred = (_mean_variance(B, r) - _mean_variance(nk * B, r)) / (nk - 1.0)
        return (p[0] + 0.5 * np.log(pred) - log_s) * weight  # p[0] = log sigma

    tau0 = max(0.5 * (s.max() / s[0]) ** 2, 0.5)
    lo, hi = math.log(0.1), math.log(10.0 * n)
    p0 = [math.log(s[0] * math.sqrt(n)), min(max(math.log(tau0), lo), hi)]
    fit = least_squares(residual, p0, bounds=([-np.inf, lo], [np.inf, hi]))
    sigma, tau = math.exp(fit.x[0]), math.exp(fit.x[1])
    return float(sigma * math.sqrt(_mean_variance(n, math.exp(-1.0 / tau)))), float(tau)


def blocking_columns(X: np.ndarray, *, min_blocks: int = MIN_BLOCKS):
    """:func:`blocking`'s plateau rule applied to each column of ``X`` at once (no NaN
    handling). A column without plateau gets the curve's highest level only, not the
    exponential extrapolation (one least-squares fit per histogram bin would cost more than
    the microstructure sample; such a bar may be too small: a lower bound, flagged by ``plateau``).

    Parameters
    ----------
    X : (n, m) float
        ``m`` series of ``n`` equally spaced samples (e.g. histogram bins over samples).

    Returns
    -------
    mean, err, err_err : (m,) float64
    plateau : (m,) bool
    """
    X = np.asarray(X, dtype=np.float64)
    X = X.reshape(len(X), -1)
    n, m = X.shape
    if n < 2:
        nan = np.full(m, np.nan)
        return X.mean(axis=0) if n else nan, nan, nan, np.zeros(m, bool)
    mean = X.mean(axis=0)
    B, nk, S, dS = [], [], [], []
    size, Y = 1, X
    while len(Y) >= 2:
        n_k = len(Y)
        s = np.sqrt(Y.var(axis=0) / (n_k - 1))
        B.append(size), nk.append(n_k), S.append(s), dS.append(s / np.sqrt(2.0 * (n_k - 1)))
        h = n_k // 2
        Y = 0.5 * (Y[: 2 * h : 2] + Y[1 : 2 * h : 2])
        size *= 2
    err, err_err, plateau, _ = _choose(np.array(B, float), np.array(nk, float), np.array(S),
                                       np.array(dS), n, min_blocks)
    return mean, err, err_err, plateau


def _choose(B, nk, s, ds, n, min_blocks):
    """The plateau rule of the module docstring, vectorized over columns.

    B, nk : (K,) block sizes and block counts; s, ds : (K, m). Returns err, err_err (m,),
    plateau (m,) bool, level (m,) int."""
    K, m = s.shape
    cols = np.arange(m)
    s0 = s[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = B[:, None] ** 3 > 2.0 * n * (s / s0) ** 4
    found = ok.any(axis=0)
    level = np.where(found, np.argmax(ok, axis=0), 0)
    plateau = found & (nk[level] >= min_blocks)
    higher = (np.arange(K)[:, None] > level[None, :]) & (nk[:, None] >= min_blocks)
    tol = 2.0 * np.sqrt(ds**2 + ds[level, cols] ** 2)
    rising = higher & (s - s[level, cols] > tol)
    plateau &= ~rising.any(axis=0)

    # Conservative fallback: the largest bar over the levels that still have a few blocks.
    usable = nk >= FALLBACK_MIN_BLOCKS
    if not usable.any():
        usable = np.ones(K, bool)
    masked = np.where(usable[:, None], s, -np.inf)
    fallback = np.argmax(masked, axis=0)
    level = np.where(plateau, level, fallback)
    err = s[level, cols]
    err_err = ds[level, cols]
    exact = s0 == 0.0  # constant series: the mean is exact
    plateau = plateau | exact
    return err, err_err, plateau, np.where(exact, 0, level)
