"""Steady state: transient detection, averages of the ratio, localization, stop rule."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.signal import lfilter

from wetshear.statistics.steady import mser_truncation, relative_error_reached, summarize


def noise(n, phi, sd, rng):
    return lfilter([1.0], [1.0, -phi], sd * np.sqrt(1 - phi**2) * rng.standard_normal(n))


def sheared_run(n=6000, d_strain=0.01, relax=2.0, seed=0, delta=0.01):
    """Synthetic time series: exponential relaxation of mu and Phi towards steady values
    plus correlated noise; sigma12 and sigma22 fluctuate together."""
    rng = np.random.default_rng(seed)
    strain = np.arange(n) * d_strain
    s22 = 1.0 + noise(n, 0.8, 0.2, rng)
    mu = 0.35 + 0.3 * np.exp(-strain / relax) + noise(n, 0.8, 0.02, rng)
    Phi = 0.60 - 0.05 * np.exp(-strain / relax) + noise(n, 0.8, 0.002, rng)
    return {"strain": strain, "time": strain / 0.1, "mu": mu, "Phi": Phi,
            "sigma12": mu * s22, "sigma22_over_P": s22, "Delta_loc": np.full(n, delta)}


def test_transient_is_detected_after_the_relaxation():
    relax = 2.0
    out = summarize(sheared_run(relax=relax))
    st = out["steady"]
    # The offset 0.3 exp(-g/relax) drops below the noise (0.02) after ~2.7 relax; MSER cuts
    # where the bias is of the order of the standard error, well before half the run.
    assert 2.0 * relax < st["transient_strain"] < 0.5 * 60
    assert st["plateau_reached"]
    assert st["window"][0] == pytest.approx(st["transient_strain"])
    assert out["values"]["mu"]["mean"] == pytest.approx(0.35, abs=4 * out["values"]["mu"]["err"])


def test_mu_is_the_average_of_the_ratio_not_the_ratio_of_averages():
    ts = sheared_run()
    out = summarize(ts)
    i0 = out["steady"]["n_samples"]
    mu = ts["mu"][-i0:]
    assert out["values"]["mu"]["mean"] == pytest.approx(np.mean(mu), rel=1e-12)
    ratio_of_means = np.mean(ts["sigma12"][-i0:]) / np.mean(ts["sigma22_over_P"][-i0:])
    assert abs(ratio_of_means - np.mean(mu)) > 1e-6


def test_every_scalar_column_gets_value_error_and_units():
    out = summarize(sheared_run())
    for col in ("mu", "Phi", "sigma12", "sigma22_over_P", "Delta_loc"):
        v = out["values"][col]
        assert set(v) >= {"mean", "err", "plateau", "units", "long_name"}
    assert "strain" not in out["values"] and "time" not in out["values"]
    json.dumps(out, allow_nan=False)  # strictly JSON-able


@pytest.mark.parametrize("delta,localized", [(0.01, False), (0.2, True)])
def test_localization_flag_uses_mean_delta(delta, localized):
    out = summarize(sheared_run(delta=delta))
    assert out["localized"] is localized
    assert out["values"]["Delta_mean"]["mean"] == pytest.approx(delta)
    assert out["values"]["H_over_L2"]["mean"] == pytest.approx(1 - np.sqrt(delta))


def test_localization_from_velocity_profiles_when_no_column():
    ts = sheared_run()
    del ts["Delta_loc"]
    s = (np.arange(100) + 0.5) / 100
    slip = np.where(s < 0.5, 0.0, 1.0)  # two blocks sliding: Delta = 1
    micro = {"strain": np.linspace(0, 60, 30), "velocity_profile": np.tile(slip, (30, 1))}
    out = summarize(ts, micro)
    assert out["localized"]
    assert out["values"]["Delta_mean"]["mean"] == pytest.approx(1.0, rel=1e-3)
    m = out["microstructure"]["velocity_profile"]
    assert len(m["mean"]) == 100 and len(m["coords"]["x2_over_L2"]) == 100


def test_short_correlated_run_reports_no_plateau():
    rng = np.random.default_rng(3)
    n = 400
    ts = {"strain": np.arange(n) * 0.01, "mu": 0.4 + noise(n, 0.995, 0.05, rng),
          "Phi": 0.6 + noise(n, 0.995, 0.005, rng)}
    out = summarize(ts)
    assert not out["steady"]["plateau_reached"]
    assert not out["values"]["mu"]["plateau"]


def test_mser_finds_a_step_change():
    rng = np.random.default_rng(0)
    x = np.concatenate([np.full(500, 1.0), np.zeros(4500)]) + 0.1 * rng.standard_normal(5000)
    i, settled = mser_truncation(x)
    assert settled and 500 <= i <= 510


def test_relative_error_stop_rule():
    ts = sheared_run(n=20000)
    assert relative_error_reached(ts, "mu", 0.01)
    assert not relative_error_reached(ts, "mu", 1e-5)
    assert not relative_error_reached(ts, "mu", 0.01, min_strain=1000.0)
    assert not relative_error_reached({k: v[:50] for k, v in ts.items()}, "mu", 0.5)


def test_age_decay_is_fitted_on_the_accumulated_histograms():
    from wetshear.measure.ages import AGE_EDGES

    x = 0.5 * (AGE_EDGES[1:] + AGE_EDGES[:-1])
    rng = np.random.default_rng(0)
    hist = rng.poisson(2000 * np.exp(-x / 0.8), size=(20, len(x))) / 500.0  # per grain
    micro = {"strain": np.linspace(10, 60, 20), "contact_age_hist": hist}
    out = summarize(sheared_run(), micro)
    fit = out["values"]["contact_age_decay"]
    assert fit["mean"] == pytest.approx(0.8, abs=3 * fit["err"])
    assert fit["err"] < 0.02


def test_ordered_flag_from_the_microstructure_bond_order():
    """result["ordered"]: the steady-window mean of the microstructure's Q6 against
    ORDERED_Q6; None without a Q6 (older runs, no microstructure)."""
    from wetshear.measure.order import ORDERED_Q6

    rng = np.random.default_rng(4)
    n = 2000
    ts = {"strain": np.arange(n) * 0.01, "mu": 0.4 + 0.01 * rng.standard_normal(n),
          "Phi": 0.6 + 0.001 * rng.standard_normal(n)}
    strain_m = np.arange(0.0, 20.0, 0.5)
    for q6, expected in ((ORDERED_Q6 + 0.2, True), (0.04, False)):
        micro = {"strain": strain_m, "time": strain_m,
                 "Q6": q6 + 0.005 * rng.standard_normal(len(strain_m))}
        out = summarize(ts, micro)
        assert out["ordered"] is expected
        assert out["microstructure"]["Q6"]["mean"] == pytest.approx(q6, abs=0.01)
    assert summarize(ts)["ordered"] is None
