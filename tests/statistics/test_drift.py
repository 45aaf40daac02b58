"""Drift of the steady window (issue 27, item 2): first third against last third, beyond
their combined blocking error; false-alarm rate on stationary AR(1) series."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from wetshear.statistics.blocking import blocking
from wetshear.statistics.steady import DRIFT_Z, drift_test, summarize


def ar1(n, phi, sd, rng):
    """Stationary AR(1) series (started in its stationary distribution)."""
    e = sd * np.sqrt(1 - phi**2) * rng.standard_normal(n)
    e[0] = sd * rng.standard_normal()
    return lfilter([1.0], [1.0, -phi], e)


def issue_27_run(seed=2):
    """The issue's example: N = 4000, I = 0.01, strain 4-8 past the transient; Phi falls
    from 0.5581 (strain 4-6) to 0.5517 (6-8) while the window's bar is about ±0.0016."""
    rng = np.random.default_rng(seed)
    strain = np.arange(4.0, 8.0, 0.005)
    trend = 0.5549 + 0.0128 * (6.0 - strain) / 4.0  # halves' means 0.5581, 0.5517
    phi = trend + ar1(len(strain), 0.98, 0.004, rng)
    return strain, phi


@pytest.mark.parametrize("phi", [0.0, 0.9])
def test_false_alarm_rate_of_a_stationary_series_is_about_5_percent(phi):
    """Two-sided 2-sigma test: ~4.6 % for exact bars. Measured with 300 series of 3000
    samples per correlation: 0.0 -> ~5 %, 0.9 -> ~4 % (documented in steady.py)."""
    rng = np.random.default_rng(27)
    flagged = [drift_test(ar1(3000, phi, 1.0, rng))["drifting"] for _ in range(300)]
    rate = np.mean(flagged)
    assert 0.01 <= rate <= 0.10, rate


def test_the_issues_drifting_window_is_flagged():
    strain, phi = issue_27_run()
    first, second = phi[strain < 6].mean(), phi[strain >= 6].mean()
    assert first - second == pytest.approx(0.0064, abs=0.001)
    r = blocking(phi)
    highest = r.levels[r.levels[:, 1] >= 4][:, 2].max()
    assert highest == pytest.approx(0.0016, abs=0.0004)  # the bar it reported
    # the curve still rises (a trend): its extrapolation now widens the bar to the drift's size
    assert not r.plateau and r.err > 2.0 * highest
    d = drift_test(phi)
    assert d["drifting"] and d["z"] > DRIFT_Z
    assert d["first"] > d["last"]


def test_short_window_gives_no_verdict():
    d = drift_test(np.zeros(60))
    assert d["drifting"] is None and d["z"] is None


def test_summarize_records_drift_per_key_column():
    rng = np.random.default_rng(3)
    n = 4000
    strain = np.arange(n) * 0.005
    mu = 0.4 + ar1(n, 0.8, 0.02, rng)
    phi = 0.56 - 0.01 * strain / strain[-1] + ar1(n, 0.8, 0.001, rng)
    out = summarize({"strain": strain, "mu": mu, "Phi": phi})
    assert out["steady"]["drift"]["Phi"] is True
    assert out["drifting"] is True
    assert set(out["steady"]["drift_test"]) == {"mu", "Phi"}
    stationary = summarize({"strain": strain, "mu": mu, "Phi": 0.56 + ar1(n, 0.8, 0.001, rng)})
    assert stationary["steady"]["drift"]["Phi"] is False


def test_the_suspension_viscosity_is_a_drift_column():
    """A suspension time series has eta_r: a trend in it flags the run while mu and Phi are
    stationary; the dem engine's series (no eta_r) is tested on mu and Phi only."""
    rng = np.random.default_rng(5)
    n = 4000
    strain = np.arange(n) * 0.005
    mu = 0.4 + ar1(n, 0.8, 0.02, rng)
    phi = 0.56 + ar1(n, 0.8, 0.001, rng)
    eta = 40.0 * (1 + 0.05 * strain / strain[-1]) + ar1(n, 0.8, 0.5, rng)
    out = summarize({"strain": strain, "mu": mu, "Phi": phi, "eta_r": eta})
    assert set(out["steady"]["drift_test"]) == {"mu", "Phi", "eta_r"}
    assert out["steady"]["drift"]["eta_r"] is True and out["drifting"] is True
    assert out["steady"]["drift"]["mu"] is False and out["steady"]["drift"]["Phi"] is False
    steady_eta = 40.0 + ar1(n, 0.8, 0.5, rng)
    quiet = summarize({"strain": strain, "mu": mu, "Phi": phi, "eta_r": steady_eta})
    assert quiet["steady"]["drift"]["eta_r"] is False and quiet["drifting"] is False
    # the stop rule waits for eta_r too
    from wetshear.statistics.steady import relative_error_reached

    ts = {"strain": strain, "mu": mu, "Phi": phi, "eta_r": eta}
    assert relative_error_reached({**ts, "eta_r": steady_eta}, "mu", 0.05)
    assert not relative_error_reached(ts, "mu", 0.05)
