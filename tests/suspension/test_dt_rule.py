"""Adaptive time step (SPEC §2.4): the rate rule and the predictor-corrector ("error") rule
on hand-made pairs, the limiter bookkeeping, and x_obj halving (slow)."""

import pickle

import numpy as np
import pytest

from wetshear.statistics.blocking import blocking
from wetshear.suspension import resistance as rs
from wetshear.suspension.engine import LIMITERS, SuspensionSimulation
from wetshear.suspension.params import SuspensionParams

G_MIN, G_MAX = 1e-4, 0.1


def _pairs(gaps, normals):
    """Unit spheres 0-1, 2-3, ... with the given gaps along the given unit normals."""
    m = len(gaps)
    n = np.array(normals, float)
    n /= np.linalg.norm(n, axis=1)[:, None]
    r = n * (1.0 + np.array(gaps))[:, None]
    pi = np.arange(0, 2 * m, 2, dtype=np.int64)
    return pi, pi + 1, r, np.array(gaps, float), n, np.ones(2 * m)


def test_rate_rule_on_hand_made_pairs(warm_kernels):
    # pair 0: approaching at 1e-3 along e3 with gap 1e-2 -> relative rate 0.1
    # pair 1: on the tangent line (g = g_min/2), approaching at 1e-5 -> 1e-5/(1.5 g_min)
    # pair 2: in contact (g = -g_min), separating at 3e-5 -> 3e-5/(3 g_min) = 0.1
    # pair 3: beyond the cutoff, fast: ignored
    pi, pj, r, gap, n, d = _pairs([1e-2, 0.5 * G_MIN, -G_MIN, 0.2], [[0, 0, 1]] * 4)
    vt = np.zeros((8, 3))
    vt[1, 2], vt[3, 2], vt[5, 2], vt[7, 2] = -1e-3, -1e-5, 3e-5, -10.0
    rx, rn = rs.pair_rates(pi, pj, r, gap, d, n, vt, 0.0, 0.0, G_MIN, G_MAX)
    assert rx == pytest.approx(0.1) and rn == 0.0
    vt[3, 2] = -4e-4  # now the tangent-line pair dominates: 4e-4 / 1.5e-4
    rx, _ = rs.pair_rates(pi, pj, r, gap, d, n, vt, 0.0, 0.0, G_MIN, G_MAX)
    assert rx == pytest.approx(4e-4 / (1.5 * G_MIN))
    # sliding: the normal turns at |w_t| / |r|; the imposed shear enters through r_2
    vt[:] = 0.0
    vt[1, 0] = 0.02
    _, rn = rs.pair_rates(pi, pj, r, gap, d, n, vt, 0.0, 0.0, G_MIN, G_MAX)
    assert rn == pytest.approx(0.02 / 1.01)


def test_step_error_is_the_predictor_corrector_discrepancy(warm_kernels):
    pi, pj, r, gap, n, d = _pairs([1e-3, 0.5 * G_MIN, 0.5], [[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    vt1, vt2 = np.zeros((6, 3)), np.zeros((6, 3))
    vt1[1, 2], vt2[1, 2] = -1e-3, -0.8e-3  # squeeze slows down: delta_g = dt/2 * 2e-4
    vt2[3, 0] = -2e-5  # tangent-line pair starts to approach: delta_g = dt/2 * 2e-5
    vt2[5, 1] = 5.0  # beyond the cutoff: ignored
    dt = 0.1
    ex, en = rs.step_error(pi, pj, r, gap, n, r, d, vt1, 0.0, vt2, 0.0, 0.0, dt, G_MIN, G_MAX)
    assert ex == pytest.approx(max(0.5 * dt * 2e-4 / 1e-3, 0.5 * dt * 2e-5 / (1.5 * G_MIN)))
    assert en == 0.0
    vt2[1, 1] = 0.03  # sideways change: the normal error is dt/2 |delta w_t| / |r|
    _, en = rs.step_error(pi, pj, r, gap, n, r, d, vt1, 0.0, vt2, 0.0, 0.0, dt, G_MIN, G_MAX)
    assert en == pytest.approx(0.5 * dt * 0.03 / 1.001)


def test_error_rule_shrinks_a_step_whose_discrepancy_exceeds_x_obj(vorticity_pair, pair_gap):
    sim = vorticity_pair(0.05, dt_rule="error")
    sim.external_force = np.array([[0.0, 0.0, 2.0], [0.0, 0.0, -2.0]])
    sim.step()
    sim._dt_next[0] *= 50.0  # a much too long proposal: rejected, then accepted shorter
    dt_try = sim._dt_next[0]
    sim.step()
    assert sim._limits[-1] >= 1 and sim.last_dt < dt_try
    # the accepted step obeys the rule: for a squeeze at relative rate h, discrepancy h^2/2
    h = 2.0 / (3.0 * np.pi / 8.0) * sim.last_dt
    assert 0.5 * h * h <= sim.params.x_obj * 1.05


def test_error_rule_squeeze_error_falls_linearly_with_x_obj(vorticity_pair, pair_gap):
    # discrepancy x_obj ~ h^2/2 and a second-order step: the error of ln g over a fixed
    # squeeze is ~ h^2 ~ x_obj
    A, F, g0 = 3.0 * np.pi / 8.0, 2.0, 0.05
    errs = []
    for x_obj in (0.004, 0.002):
        sim = vorticity_pair(g0, dt_rule="error", x_obj=x_obj)
        sim.external_force = np.array([[0.0, 0.0, F], [0.0, 0.0, -F]])
        while pair_gap(sim) > 1e-3:
            sim.step()
        errs.append(abs(np.log(pair_gap(sim) / g0) + F * sim.time / A))
    assert 1.6 < errs[0] / errs[1] < 2.5 and errs[1] < 5e-3


@pytest.mark.parametrize("rule", ["rate", "error"])
def test_limiter_shares_and_steps_per_strain_are_reported(warm_kernels, rule):
    sim = SuspensionSimulation(SuspensionParams(N=48, Vi=0.05, Phi=0.56, dt_rule=rule))
    sim.initialize(7)
    sim.advance_steps(30)
    row = sim.sample()
    shares = [row["dt_share_" + k] for k in LIMITERS]
    assert sum(shares) == pytest.approx(1.0) and min(shares) >= 0.0
    assert row["steps_per_strain"] == pytest.approx(30 / sim.strain)
    assert sim.sample()["steps_per_strain"] == row["steps_per_strain"]  # same step, same window
    s0, n0 = sim.strain, sim.steps
    sim.advance_steps(10)
    assert sim.sample()["steps_per_strain"] == pytest.approx(10 / (sim.strain - s0))
    info = sim.info()
    assert info["steps"] == n0 + 10 and sum(info["dt_shares"].values()) == pytest.approx(1.0)


def test_error_rule_restart_is_bitwise_identical(warm_kernels):
    p = SuspensionParams(N=48, Vi=0.05, Phi=0.56, dt_rule="error")
    ref = SuspensionSimulation(p)
    ref.initialize(7)
    ref.advance_steps(15)
    saved = pickle.loads(pickle.dumps(ref.state()))
    ref.advance_steps(15)
    other = SuspensionSimulation(p)
    other.load_state(saved)
    other.advance_steps(15)
    np.testing.assert_array_equal(ref.state()["positions"], other.state()["positions"])
    assert ref.time == other.time


def _window(params, start, strain, n=100):
    sim = SuspensionSimulation(params)
    sim.initialize(1, start=start)
    rows = []
    while sim.strain < strain:
        sim.advance_to(sim.strain + strain / n)
        rows.append(sim.sample())
    out = {}
    for c in ("mu", "Phi", "eta_r"):
        b = blocking(np.array([r[c] for r in rows]))
        out[c] = (b.mean, b.err)
    return out, sim.steps / sim.strain


@pytest.mark.slow
@pytest.mark.parametrize(("Vi", "rule"), [(0.1, "rate"), (0.1, "error"), (1e-3, "error")])
def test_halving_x_obj_changes_mu_phi_eta_less_than_their_error_bars(Vi, rule):
    # N = 300, pressure control: shear a fresh packing to strain 1 (at Vi = 0.01 for the
    # low-Vi case, so that its window starts near its steady state), then run the same
    # start for strain 1 at x_obj and x_obj/2
    base = dict(N=300, dt_rule=rule)
    pre = SuspensionSimulation(SuspensionParams(**base, Vi=max(Vi, 0.01), x_obj=0.04))
    pre.initialize(1)
    pre.advance_to(1.0)
    start = pre.state()
    full, n_full = _window(SuspensionParams(**base, Vi=Vi), start, 1.0)
    half, n_half = _window(SuspensionParams(**base, Vi=Vi, x_obj=0.005), start, 1.0)
    print(f"Vi = {Vi}, {rule}: steps/strain {n_full:.0f} / {n_half:.0f}; x_obj, x_obj/2:", full, half)
    assert n_half > 1.3 * n_full
    # the two windows start from one state but decorrelate within the window (the flow is
    # chaotic), so their means differ like independent estimates: within one combined error
    # bar only 68 % of the time for a perfect integrator. Two combined error bars (95 %)
    # tests the step rule, not the luck of one trajectory (a 1-sigma version failed at
    # 1.01 sigma at Vi = 1e-3 after a solver-tolerance change that left the averages alone)
    for c in ("mu", "Phi", "eta_r"):
        (a, ea), (b, eb) = full[c], half[c]
        assert abs(a - b) < 2.0 * np.hypot(ea, eb), (c, full[c], half[c])
