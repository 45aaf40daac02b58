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
    # The reported bar is the larger of the curve's highest level with >= 4 blocks and its
    # exponential extrapolation, never the naive one.
    usable = r.levels[r.levels[:, 1] >= 4]
    assert r.err == pytest.approx(max(usable[:, 2].max(), r.err_model))
    assert r.err >= usable[:, 2].max()
    assert r.err > 2.0 * r.naive_err


def _expected_levels(sigma, tau, n):
    """The blocking curve an exponentially correlated series has on average (the formula the
    extrapolation fits), levels as blocking_levels gives them."""
    from wetshear.statistics.blocking import _mean_variance

    r = np.exp(-1.0 / tau)
    rows, B, nk = [], 1, n
    while nk >= 2:
        s2 = sigma**2 * (_mean_variance(B, r) - _mean_variance(nk * B, r)) / (nk - 1)
        rows.append((B, nk, np.sqrt(s2), np.sqrt(s2 / (2 * (nk - 1)))))
        B, nk = 2 * B, nk // 2
    return np.array(rows)


def _mean_variance_levels(tau, n):
    from wetshear.statistics.blocking import _mean_variance

    lv = _expected_levels(1.0, tau, n)
    return _mean_variance(lv[:, 0], np.exp(-1.0 / tau)) / 1.0


def test_expected_blocking_curve_of_ar1_matches_monte_carlo():
    # The exact finite-length expectation E[s_k^2] = (v(B) - v(n_k B)) / (n_k - 1), mean
    # subtraction included, against the average over 400 AR(1) series of 512 samples.
    from wetshear.statistics.blocking import blocking_levels

    phi, n = 0.97, 512
    sigma, tau = 1.0 / np.sqrt(1.0 - phi**2), -1.0 / np.log(phi)
    samples = np.array([blocking_levels(ar1(phi, n, 100 + s))[:, 2] ** 2 for s in range(2000)])
    mc = samples.mean(axis=0)
    se = samples.std(axis=0, ddof=1) / np.sqrt(len(samples))  # the Monte Carlo mean's own error
    exact = _expected_levels(sigma, tau, n)[:, 2] ** 2
    assert np.all(np.abs(mc - exact) < 4.0 * se)
    # and the formula without the finite-length term (v(n_k B) dropped) is rejected at the
    # last levels, where the mean subtraction matters
    naive = sigma**2 * _mean_variance_levels(tau, n)
    assert np.abs(mc[-3] - naive[-3]) > 4.0 * se[-3]


def test_extrapolation_recovers_the_process_from_its_expected_curve():
    from scipy.special import digamma

    from wetshear.statistics.blocking import _mean_variance, exponential_extrapolation

    for tau, n in [(50.0, 1000), (300.0, 4096), (5.0, 256)]:
        lv = _expected_levels(2.0, tau, n)
        # the typical curve: each level at exp(E[log s_k]), chi-square with n_k - 1 dof
        nu = lv[:, 1] - 1.0
        lv[:, 2] *= np.exp(0.5 * (digamma(0.5 * nu) - np.log(0.5 * nu)))
        err, tau_fit = exponential_extrapolation(lv, n)
        assert tau_fit == pytest.approx(tau, rel=1e-4)
        assert err == pytest.approx(2.0 * np.sqrt(_mean_variance(n, np.exp(-1.0 / tau))), rel=1e-4)


def test_no_plateau_bars_of_short_series_are_less_biased():
    # AR(1) with 2 tau_int = 199 samples, 1000 samples (5 correlation times): the curve's highest
    # level alone gives a median bar ~0.63 of the true error and covers the true mean ~46 % of
    # the time; with the extrapolation ~1.2 and ~0.73 (docs/measurements.md).
    phi, n = 0.99, 1000
    from wetshear.statistics.blocking import _mean_variance

    exact = np.sqrt(_mean_variance(n, phi) / (1.0 - phi**2))  # finite-n exact error
    res = [blocking(ar1(phi, n, 1000 + s)) for s in range(200)]
    assert not any(r.plateau for r in res)
    highest = np.array([r.levels[r.levels[:, 1] >= 4][:, 2].max() for r in res])
    err = np.array([r.err for r in res])
    means = np.array([r.mean for r in res])
    assert np.median(highest) / exact < 0.72
    assert 0.9 < np.median(err) / exact < 1.4
    assert np.mean(np.abs(means) < err) > np.mean(np.abs(means) < highest) + 0.08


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
