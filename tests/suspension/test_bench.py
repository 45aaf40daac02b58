"""The suspension benchmark's chained, strain-window measurement (scripts/bench_suspension.py)."""

import pytest

from wetshear.suspension.bench import steady_chain


def test_steady_chain_times_each_vi_from_the_previous_state(warm_kernels):
    rows = steady_chain(60, [(0.05, 0.02, 0.02), (0.01, 0.0, 0.01)], Phi=0.5)
    first, second = rows
    assert first["Vi"] == 0.05 and second["Vi"] == 0.01
    # the second starts where the first stopped (chained), windows are in strain
    assert second["strain_window"][0] == pytest.approx(0.0)
    assert first["strain_window"][1] - first["strain_window"][0] >= 0.02
    for r in rows:
        assert r["steps"] > 0 and r["steps_per_unit_strain"] == pytest.approx(
            r["steps"] / (r["strain_window"][1] - r["strain_window"][0]))
        assert r["cpu_minutes_per_unit_strain"] > 0 and sum(r["dt_shares"].values()) == pytest.approx(1)
    assert second["Phi"] != pytest.approx(0.5, abs=1e-6)  # from the sheared state, not a fresh packing
