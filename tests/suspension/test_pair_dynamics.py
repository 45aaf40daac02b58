"""Two-sphere lubrication dynamics (SPEC §2.1, §3: dg/dt = -F g / A) and the time scheme.

The force-law checks run with the fine ``rate`` step rule, so that their tolerance tests the
law and not the step; the exponential squeeze and separation run with both rules, each held
to what it promises: ``rate`` (x_obj on the first-order change of xi_N per step) reproduces
ln g to 1e-3 absolute; ``error`` (x_obj on the predictor-corrector discrepancy, the default)
reproduces the squeeze rate F/A to within x_obj / 2 relative (its trapezoidal steps have
h = F dt / A ~ sqrt(2 x_obj), each short of the exact decay by h^3/6)."""

import numpy as np
import pytest

A = 3.0 * np.pi / 8.0  # 3 pi eta0 a^2 / 8 for unit spheres
G_MIN = 1e-4


def _run(sim, force, pair_gap, until):
    """Push the grains together with ``force`` (negative = pull), record (t, g)."""
    sim.external_force = np.array([[0.0, 0.0, force], [0.0, 0.0, -force]])
    ts, gs = [sim.time], [pair_gap(sim)]
    while not until(sim.time, gs[-1]):
        sim.step()
        ts.append(sim.time)
        gs.append(pair_gap(sim))
        assert len(ts) < 20000
    return np.array(ts), np.array(gs)


def _assert_exponential(rule, x_obj, lng, exact):
    if rule == "rate":
        np.testing.assert_allclose(lng, exact, atol=1e-3)
    else:
        # relative error of the decay rate, measured on the whole history
        assert np.max(np.abs(lng - exact)) <= 0.5 * x_obj * np.max(np.abs(exact))
        assert np.max(np.abs(lng - exact)) > 0.0


@pytest.mark.parametrize("rule", ["rate", "error"])
def test_squeezed_pair_gap_decays_exponentially_with_rate_F_over_A(vorticity_pair, pair_gap, rule):
    F, g0 = 2.0, 0.05
    sim = vorticity_pair(g0, dt_rule=rule)
    t, g = _run(sim, F, pair_gap, lambda t, g: g < 2 * G_MIN)
    # ln g is linear in t with slope -F/A (T1.57) until g_min
    _assert_exponential(rule, sim.params.x_obj, np.log(g / g0), -F * t / A)


def test_squeezed_pair_follows_the_regularized_law_below_g_min(vorticity_pair, pair_gap):
    F = 1.0
    sim = vorticity_pair(1.5 * G_MIN, dt_rule="rate")
    t, g = _run(sim, F, pair_gap, lambda t, g: g < 0.0)
    sel = (g < 0.9 * G_MIN) & (g > 0.1 * G_MIN)
    assert sel.sum() > 10
    # tangent-line resistance xi = A (2/g_min - g/g_min^2): A(2g/g_min - g^2/(2 g_min^2)) + F t is constant
    invariant = A * (2 * g / G_MIN - g**2 / (2 * G_MIN**2)) + F * t
    assert np.ptp(invariant[sel]) < 1e-3 * 1.5 * A
    # in contact the spring balances the force: g -> -F / K_N
    _run(sim, F, pair_gap, lambda tt, gg: tt > t[-1] + 40.0)
    assert pair_gap(sim) == pytest.approx(-F / sim.kn, rel=1e-3)


@pytest.mark.parametrize("rule", ["rate", "error"])
def test_pair_under_tension_separates_exponentially(vorticity_pair, pair_gap, rule):
    F, g0 = 1.0, 1e-3
    sim = vorticity_pair(g0, dt_rule=rule)
    t, g = _run(sim, -F, pair_gap, lambda t, g: g > 0.05)
    _assert_exponential(rule, sim.params.x_obj, np.log(g / g0), F * t / A)


def test_trapezoidal_step_is_second_order(vorticity_pair, pair_gap):
    # the rate rule makes dt proportional to x_obj (the error rule's sqrt(x_obj) makes the
    # error linear in x_obj: tests/suspension/test_dt_rule.py)
    F, g0 = 1.0, 0.05
    errors = []
    for x_obj in (0.04, 0.02):
        sim = vorticity_pair(g0, x_obj=x_obj, dt_rule="rate")
        t, g = _run(sim, F, pair_gap, lambda t, g: t >= 1.0)
        errors.append(abs(np.log(g[-1] / g0) + F * t[-1] / A))
    assert 3.3 < errors[0] / errors[1] < 4.8


def test_squeeze_with_stokes_drag_follows_the_series_resistance_law(vorticity_pair, pair_gap):
    # symmetric squeeze of two free grains with one-body drag c = 3 pi:
    # (c + 2 A / g) dg/dt = -2 F  =>  c (g - g0) + 2 A ln(g / g0) = -2 F t
    F, g0, c = 1.0, 0.05, 3.0 * np.pi
    sim = vorticity_pair(g0, stokes_drag=True, dt_rule="rate")
    t, g = _run(sim, F, pair_gap, lambda t, g: g < 2 * G_MIN)
    lhs = c * (g - g0) + 2 * A * np.log(g / g0)
    np.testing.assert_allclose(lhs, -2 * F * t, atol=2e-3 * 2 * A)
