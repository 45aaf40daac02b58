"""scripts/error_bar_coverage.py (issue 27, item 1): truncation of a run's series, the coverage of the
replica mean by each run's own bar and the spread over the median bar, on synthetic
replicas whose truth is known."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from .test_drift import ar1

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "error_bar_coverage.py"


@pytest.fixture(scope="module")
def cov():
    spec = importlib.util.spec_from_file_location("coverage_script", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _replicas(R=60, n=4000, phi=0.9, seed=8):
    rng = np.random.default_rng(seed)
    strain = np.arange(n) * 0.005  # 20 strain units
    return [{"strain": strain, "mu": 0.5 + ar1(n, phi, 0.02, rng),
             "Phi": 0.55 + ar1(n, phi, 0.001, rng), "z_c": 4.0 + ar1(n, phi, 0.05, rng)}
            for _ in range(R)]


def test_truncation_keeps_what_a_shorter_run_would_have(cov):
    ts = _replicas(R=1)[0]
    sub = cov.truncated(ts, 5.0)
    assert sub["strain"][-1] == pytest.approx(5.0) and len(sub["mu"]) == 1001
    np.testing.assert_array_equal(sub["Phi"], ts["Phi"][:1001])


def test_right_bars_cover_the_replica_mean_about_68_percent(cov):
    per_run = [cov.analyse_run(ts, (10.0, 20.0), compare=False) for ts in _replicas()]
    rows, table = cov.summary_table(per_run, (10.0, 20.0), compare=False)
    assert len(rows) == 6 and "| mu | 20 | 60 |" in table
    for row in rows:
        b = row["blocking"]
        # 60 replicas: coverage known to ~0.06, spread/bar to ~0.09 (and the bars' own noise)
        assert 0.5 < b["coverage"] < 0.85, row
        assert 0.75 < b["spread_over_bar"] < 1.3, row
    assert cov.expected_coverage(24) == pytest.approx(0.6925, abs=1e-3)


def test_bars_three_times_too_small_are_caught(cov):
    rng = np.random.default_rng(1)
    means = rng.normal(0.0, 1.0, 400)  # coverage known to ~0.023
    honest = cov.coverage_stats(means, np.ones(400))
    small = cov.coverage_stats(means, np.full(400, 1 / 3))
    assert 0.6 < honest["coverage"] < 0.77 and honest["spread_over_bar"] == pytest.approx(1.0, abs=0.1)
    assert small["coverage"] < 0.4 and small["spread_over_bar"] > 2.4
    assert math.isnan(cov.coverage_stats([1.0, 2.0], [1.0, 1.0])["coverage"])


def test_a_chained_campaign_is_analysed_at_its_final_links(cov):
    from types import SimpleNamespace as Run

    runs = [Run(run_id="a1", after=None, seed=1), Run(run_id="b1", after="a1", seed=1),
            Run(run_id="a2", after=None, seed=2), Run(run_id="b2", after="a2", seed=2),
            Run(run_id="c", after=None, seed=3)]  # an unchained run is its own final link
    assert [r.run_id for r in cov.final_links(runs)] == ["b1", "b2", "c"]
    fresh = runs[-1:]
    assert cov.final_links(fresh) == fresh


def test_suspension_runs_get_an_eta_r_row(cov):
    """eta_r (the suspension engine's column) is reported when the series has it."""
    reps = _replicas(R=6, n=2000)
    rng = np.random.default_rng(3)
    for ts in reps:
        ts["eta_r"] = 50.0 + ar1(ts["strain"].size, 0.9, 2.0, rng)
    per_run = [cov.analyse_run(ts, (10.0,), compare=False) for ts in reps]
    rows, table = cov.summary_table(per_run, (10.0,), compare=False)
    assert [r["variable"] for r in rows] == ["mu", "Phi", "z_c", "eta_r"]
    assert "| eta_r | 10 | 6 |" in table
