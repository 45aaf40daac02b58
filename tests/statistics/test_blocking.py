"""Flyvbjerg–Petersen blocking: analytic AR(1) errors, white noise, no-plateau flag."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from wetshear.statistics.blocking import blocking, blocking_columns


def ar1(phi: float, n: int, seed: int) -> np.ndarray:
    """x_t = phi x_{t-1} + e_t, e ~ N(0, 1), started in the stationary state."""
    rng = np.random.default_rng(seed)
    e = rng.standard_normal(n)
    e[0] /= np.sqrt(1.0 - phi**2)
    return lfilter([1.0], [1.0, -phi], e)


def ar1_standard_error(phi: float, n: int) -> float:
    """sqrt(var (1 + phi) / ((1 - phi) n)), var = 1/(1 - phi^2): 2 tau_int = (1+phi)/(1-phi)."""
    return np.sqrt(1.0 / (1.0 - phi**2) * (1.0 + phi) / ((1.0 - phi) * n))


@pytest.mark.parametrize("phi", [0.5, 0.9])
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_ar1_error_matches_analytic_value(phi, seed):
    n = 2**20
    r = blocking(ar1(phi, n, seed))
    assert r.plateau
    assert r.err == pytest.approx(ar1_standard_error(phi, n), rel=0.10)


def test_ar1_error_uncertainty_is_honest():
    # Over seeds, the spread of err around the analytic value matches the reported err_err.
    phi, n = 0.8, 2**17
    exact = ar1_standard_error(phi, n)
    z = [(r.err - exact) / r.err_err for r in (blocking(ar1(phi, n, s)) for s in range(20))]
    assert abs(np.mean(z)) < 1.0
    assert 0.4 < np.std(z) < 1.6


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_white_noise_gives_naive_error(seed):
    x = np.random.default_rng(seed).standard_normal(2**16)
    r = blocking(x)
    naive = np.std(x) / np.sqrt(len(x) - 1)
    assert r.plateau
    assert abs(r.err - naive) < 3.0 * r.err_err
    assert r.naive_err == pytest.approx(naive)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_short_correlated_series_has_no_plateau(seed):
    # 1000 samples of a process with 2 tau_int = 199 samples: no honest plateau exists.
    x = ar1(0.99, 1000, seed)
    r = blocking(x)
    assert not r.plateau
    # The reported bar is the largest of the levels with >= 4 blocks, never the naive one.
    usable = r.levels[r.levels[:, 1] >= 4]
    assert r.err == pytest.approx(usable[:, 2].max())
    assert r.err > 2.0 * r.naive_err


def test_constant_series_has_zero_error():
    r = blocking(np.full(100, 3.5))
    assert r.mean == 3.5 and r.err == 0.0 and r.plateau


def test_nan_samples_are_dropped():
    x = np.random.default_rng(0).standard_normal(4096)
    y = np.concatenate([x, [np.nan]])
    assert blocking(y).err == blocking(x).err


def test_columns_agree_with_single_series():
    X = np.stack([ar1(0.7, 2**14, s) for s in range(3)], axis=1)
    mean, err, _, plateau = blocking_columns(X)
    for k in range(3):
        r = blocking(X[:, k])
        assert mean[k] == pytest.approx(r.mean)
        assert err[k] == pytest.approx(r.err)
        assert plateau[k] == r.plateau
