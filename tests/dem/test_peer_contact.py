"""Two-sphere checks of ``shared/bench/lammps/tests/check_contact.sh``, done with wetshear's
contact law (SPEC §1.2) and compared with the closed forms and, when ``lmp`` is installed,
with the same contacts in LAMMPS' ``pair_style granular`` (hertz/material, tsuji damping
with zeta = 0.98, mindlin_rescale/force, limit_damping).

Where the two codes agree by construction (Hertz force, damping, Mindlin stiffness,
Elata–Berryman rescale, everything in a collision until the total normal force first
vanishes) the tests demand agreement. Where they differ by documented choice the tests
quantify the difference exactly:

* Coulomb cone: wetshear |T| <= mu N_e (SPEC), LAMMPS |T| <= mu |N_e + N_v|;
* tension: both clamp N_e + N_v at 0 (LAMMPS' ``limit_damping``, wetshear's default
  ``normal_clamp = true``), but LAMMPS zeroes the whole contact force then, wetshear only
  the normal part (the tangential force stays on its cone mu N_e). With
  ``normal_clamp = false`` wetshear keeps the tensile viscous force; in a head-on
  collision this changes only the last part of the unloading, hence the restitution
  (computed here by an accurate ODE integration of both variants).
"""

from __future__ import annotations

import math
import shutil
import subprocess

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wetshear.dem.contact import tangential_stiffness_ratio
from wetshear.dem.params import DEMParams
from wetshear.peers import peer_path

SHARED_TESTS = peer_path("lammps", "tests")
ET = 8400.0**1.5
K_HERTZ = ET / 3.0  # N_e = K_HERTZ h^(3/2) for a_eff = a = 1
MSTAR = 0.5
ZETA = 0.98
DT = 5e-4
H_UNIT = 2.4763e-4  # overlap with N_e = P a^2 = 1 (as in check_contact.sh)
DAMP = ZETA * math.sqrt(2.0 * MSTAR * ET)  # alpha_N = DAMP h^(1/4)  (T1.10)


def kn(h):
    return 0.5 * ET * math.sqrt(h)


# ---------------------------------------------------------------------------- LAMMPS side
def _lmp(deck, cwd, **var):
    args = ["lmp", "-in", deck, "-log", "none"]
    for k, v in var.items():
        args += ["-var", k, str(v)]
    out = subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    rows, on = [], False
    for line in out.stdout.splitlines():
        if line.startswith("Step"):
            on = True
            continue
        if line.startswith("Loop"):
            on = False
        if on and line.split():
            try:
                rows.append([float(x) for x in line.split()])
            except ValueError:  # a warning inside the thermo block
                pass
    return np.array(rows)


@pytest.fixture(scope="module")
def lammps():
    if shutil.which("lmp") is None:
        pytest.skip("LAMMPS (lmp) not installed: apt-get install -y lammps")
    if not SHARED_TESTS.is_dir():
        pytest.skip(f"peer decks not present at {SHARED_TESTS}")
    E = 8400**1.5 * (1 - 0.09)
    model = (f"hertz/material {E} -0.16469829 0.3 damping tsuji tangential "
             "mindlin_rescale/force NULL 0.0 0.3 limit_damping")

    def contact(vn, vt, ns):
        return _lmp("in.contact", SHARED_TESTS, h=H_UNIT, vn=vn, vt=vt, ns=ns, model=model)[-1]

    res = {
        "static": contact(0, 0, 0),
        "approach": contact(-0.01, 0, 1),
        "stick": contact(0, 1e-3, 10),
        "slide_in": contact(-0.01, 1.0, 20),
        "slide_out": contact(0.01, 1.0, 20),
    }
    for v in (0.02, 0.2):
        res[f"collision{v}"] = _lmp("in.collision", SHARED_TESTS, vrel=v)
    res["rescale"] = _lmp("in.rescale", SHARED_TESTS, tm="mindlin_rescale/force")
    return res


# -------------------------------------------------------------------------- wetshear side
def _params(**kw):
    return DEMParams(N=2, I=1e-9, control="volume", dt=DT, **kw)


R0 = np.array([9.5, 10.0, 10.0])
R1 = R0 + np.array([1.0 - H_UNIT, 0.0, 0.0])  # grain 1 at +x, overlap H_UNIT


def _probe_force(pair_probe, v1, steps):
    probe = pair_probe(_params())
    for _ in range(steps):
        f, _ = probe.step(R0, R1, v1=v1)
    return f  # force exerted by grain 0 on grain 1 (LAMMPS prints the force on atom 1 = our 0)


def test_elastic_normal_force_is_hertz(pair_probe, request):
    f = _probe_force(pair_probe, (0, 0, 0), 1)
    assert f[0] == pytest.approx(K_HERTZ * H_UNIT**1.5, rel=1e-12)
    assert f[0] == pytest.approx(1.0, rel=1e-4)


def test_viscous_force_is_two_zeta_sqrt_m_kn(pair_probe):
    f0 = _probe_force(pair_probe, (0, 0, 0), 1)
    f = _probe_force(pair_probe, (-0.01, 0, 0), 1)  # approaching at dh/dt = 0.01
    target = 0.01 * 2 * ZETA * math.sqrt(MSTAR * kn(H_UNIT))
    assert f[0] - f0[0] == pytest.approx(target, rel=1e-9)


def test_tangential_stiffness_is_mindlin(pair_probe):
    f = _probe_force(pair_probe, (0, 1e-3, 0), 10)  # 10 steps of stick at v_t = 1e-3
    kt = -f[1] / (10 * DT * 1e-3)
    assert kt == pytest.approx(tangential_stiffness_ratio(0.3) * kn(H_UNIT), rel=1e-9)


def test_gross_sliding_sits_on_the_elastic_coulomb_cone(pair_probe):
    for vn in (-0.01, 0.01):  # approaching and separating
        f = _probe_force(pair_probe, (vn, 1.0, 0), 20)
        assert abs(f[1]) == pytest.approx(0.3 * K_HERTZ * H_UNIT**1.5, rel=1e-9)


def test_unloading_rescales_tangential_force_by_stiffness_ratio(pair_probe):
    probe = pair_probe(_params())
    for _ in range(10):
        _, t_loaded = probe.step(R0, R1, v1=(0, 1e-3, 0))
    _, t_unloaded = probe.step(R0, R1 + np.array([H_UNIT / 2, 0, 0]))
    ratio = np.linalg.norm(t_unloaded) / np.linalg.norm(t_loaded)
    assert ratio == pytest.approx(math.sqrt(0.5), rel=1e-9)  # K_T ~ h^(1/2)


def _collision_reference(v, clamp, t_max=0.5):
    """Head-on Hertz + zeta collision from first touch, m* h'' = -(N_e + N_v) (clamped at
    0 if ``clamp``), integrated accurately. Returns (duration of repulsion t_f, peak force,
    restitution or None when the grains have not separated by t_max, dense solution)."""

    def normal_force(h, hd):
        hp = max(h, 0.0)
        return K_HERTZ * hp**1.5 + DAMP * hp**0.25 * hd

    def rhs(t, y):
        f = normal_force(*y)
        return [y[1], -(max(f, 0.0) if clamp else f) / MSTAR]

    def force_zero(t, y):
        return normal_force(*y) if t > 1e-9 else 1.0

    force_zero.direction = -1

    def separated(t, y):
        return y[0] if t > 1e-9 else 1.0

    separated.terminal = True
    separated.direction = -1
    sol = solve_ivp(rhs, (0, t_max), [0.0, v], events=[force_zero, separated], rtol=1e-11,
                    atol=1e-15, dense_output=True, max_step=2e-5)
    t_f = sol.t_events[0][0]
    ts = np.linspace(0, t_f, 4001)
    hs, hds = sol.sol(ts)
    peak = max(normal_force(h, hd) for h, hd in zip(hs, hds, strict=True))
    e = -sol.y[1, -1] / v if len(sol.t_events[1]) else None
    return t_f, peak, e, sol


NSTEPS = 600
GAP0 = 5e-4


def _engine_collision(make_two_grain_sim, v, normal_clamp=True):
    """The check_contact.sh collision in the engine: gap 5e-4 a, speeds +-v/2, dt = 5e-4,
    600 steps. Returns (steps with repulsive normal force, peak force, final relative
    separation speed / v, steps in overlap, final overlap)."""
    sim = make_two_grain_sim(_params(normal_clamp=normal_clamp), (5.5, 6, 6), (6.5 + GAP0, 6, 6), (v / 2, 0, 0),
                             (-v / 2, 0, 0))
    n_force = 0
    peak = 0.0
    n_overlap = 0
    for _ in range(NSTEPS):
        sim.advance_steps(1)
        pairs = sim.configuration().pairs
        fn = float(pairs.force_normal_elastic[0] + pairs.force_normal_viscous[0])
        if pairs.contact[0]:
            n_overlap += 1
            if fn > 0:
                n_force += 1
            peak = max(peak, fn)
    vel = sim.velocities()
    x = sim.positions()
    return n_force, peak, (vel[1, 0] - vel[0, 0]) / v, n_overlap, 1.0 - (x[1, 0] - x[0, 0])


@pytest.mark.parametrize("v", [0.02, 0.2])
def test_collision_repulsive_phase_matches_the_hertz_zeta_solution(make_two_grain_sim, v):
    n_force, peak, _, _, _ = _engine_collision(make_two_grain_sim, v)
    t_f, peak_ref, _, _ = _collision_reference(v, clamp=True)
    assert n_force == pytest.approx(t_f / DT, abs=1.5)
    # the steep onset of N_v ~ h^(1/4) makes the sampled peak overshoot at first order in
    # dt / t_f (measured: 1.0 dt/t_f, i.e. 1.9% at 51 steps per contact, 3.0% at 32; 0.2% at
    # dt = 1e-4 and 0.05% at 2.5e-5 for v = 0.02: it converges to the reference)
    assert peak == pytest.approx(peak_ref, rel=1.5 * DT / t_f)


@pytest.mark.parametrize("v", [0.02, 0.2])
def test_clamped_collision_rebounds_with_the_clamped_law_restitution(make_two_grain_sim, v):
    """With the normal clamp (default) the pair separates within the 600 steps with the
    restitution of the accurate clamped solution (velocity independent, 0.123 at
    zeta = 0.98), up to the first-order error of the force kink at the clamp."""
    t_f, _, e_ref, _ = _collision_reference(v, clamp=True)
    _, _, speed, n_overlap, h = _engine_collision(make_two_grain_sim, v)
    assert h < 0.0 and n_overlap < NSTEPS / 2  # separated, free flight since
    assert speed == pytest.approx(e_ref, rel=DT / t_f)


@pytest.mark.parametrize("v", [0.02, 0.2])
def test_unclamped_viscous_tension_keeps_the_pair_together(make_two_grain_sim, v):
    """SPEC §1.2 without the normal clamp (``normal_clamp = false``): once N_e + N_v < 0 the viscous force
    (~ h^(1/4) dh/dt) outlasts the elastic one (~ h^(3/2)) and, at zeta = 0.98, stops the
    separation before h = 0: the pair creeps towards h = 0 and never separates, i.e. the
    restitution coefficient is 0 (LAMMPS, which clamps, gives 0.123). The engine follows
    the reference solution of its own law."""
    t_touch = GAP0 / v
    t_end = NSTEPS * DT - t_touch
    _, _, e_ref, sol = _collision_reference(v, clamp=False, t_max=t_end)
    assert e_ref is None  # the reference pair has not separated either
    h_ref, hd_ref = sol.sol(t_end)
    _, _, speed, n_overlap, h = _engine_collision(make_two_grain_sim, v, normal_clamp=False)
    assert n_overlap == pytest.approx(t_end / DT, abs=1.5)  # in overlap to the end
    assert h == pytest.approx(h_ref, rel=0.05)
    assert speed == pytest.approx(-hd_ref / v, rel=0.1)
    assert 0 < speed < 1e-3


def test_collision_against_lammps(make_two_grain_sim, lammps):
    """Same collision in both codes: identical until N_e + N_v first vanishes (duration of
    repulsion, peak force). Both then clamp the normal force at 0 and the grains fly apart
    with the clamped law's restitution, which is velocity independent (the law is
    scale-free); without the clamp (``normal_clamp = false``) they stay together."""
    e_lmp = []
    for v in (0.02, 0.2):
        rows = lammps[f"collision{v}"]  # step, fx on atom 1, vx of atom 1
        n_lmp = int(np.count_nonzero(rows[:, 1]))
        peak_lmp = float(np.max(-rows[:, 1]))
        e_lmp.append(-2 * rows[-1, 2] / v)
        n_force, peak, speed, _, _ = _engine_collision(make_two_grain_sim, v)
        assert n_force == pytest.approx(n_lmp, abs=1)
        # both sampled peaks overshoot the converged one at first order in dt / t_f
        # (Gear-3 by ~1.0 dt/t_f, LAMMPS' velocity Verlet by ~2.4 dt/t_f)
        t_f, peak_ref, _, _ = _collision_reference(v, clamp=False)
        assert peak == pytest.approx(peak_ref, rel=1.5 * DT / t_f)
        assert peak_lmp == pytest.approx(peak_ref, rel=3.0 * DT / t_f)
        _, _, e_clamped, _ = _collision_reference(v, clamp=True)
        # LAMMPS = the clamped law, up to its first-order time discretization
        assert e_lmp[-1] == pytest.approx(e_clamped, rel=DT / t_f)
        # wetshear (default clamp) rebounds like LAMMPS, both within their first-order
        # time-discretization errors of the clamped solution
        assert speed == pytest.approx(e_lmp[-1], rel=2 * DT / t_f)
        _, _, speed_unclamped, _, _ = _engine_collision(make_two_grain_sim, v, normal_clamp=False)
        assert speed_unclamped < 0.01 * e_lmp[-1]
    assert e_lmp[0] == pytest.approx(e_lmp[1], rel=0.02)


def test_static_contact_laws_agree_with_lammps(pair_probe, lammps):
    # LAMMPS prints the force on atom 1, at the smaller x: minus the force on our grain 1
    f0 = _probe_force(pair_probe, (0, 0, 0), 1)
    assert f0[0] == pytest.approx(-lammps["static"][1], rel=1e-6)
    fd = _probe_force(pair_probe, (-0.01, 0, 0), 1)
    assert fd[0] - f0[0] == pytest.approx(lammps["static"][1] - lammps["approach"][1], rel=1e-6)
    ft = _probe_force(pair_probe, (0, 1e-3, 0), 10)
    assert ft[1] == pytest.approx(-lammps["stick"][2], rel=1e-6)
    rows = lammps["rescale"]  # thermo at step 10: loaded, then after halving the overlap
    loaded, unloaded = rows[rows[:, 0] == 10][:2]
    assert unloaded[2] / loaded[2] == pytest.approx(math.sqrt(0.5), rel=1e-5)


def test_coulomb_and_tension_differences_from_lammps_are_the_documented_ones(pair_probe, lammps):
    Ne = K_HERTZ * H_UNIT**1.5
    Nv = 0.01 * 2 * ZETA * math.sqrt(MSTAR * kn(H_UNIT))
    # approaching: LAMMPS' cone uses N_e + N_v, ours N_e
    _, fx, fy = lammps["slide_in"]
    assert abs(fy) == pytest.approx(0.3 * abs(fx), rel=1e-5)
    assert abs(fx) == pytest.approx(Ne + Nv, rel=1e-5)
    f = _probe_force(pair_probe, (-0.01, 1.0, 0), 20)
    assert f[0] == pytest.approx(Ne + Nv, rel=1e-9)
    assert abs(f[1]) / abs(fy) == pytest.approx(Ne / (Ne + Nv), rel=1e-5)
    # separating faster than N_v = N_e: LAMMPS zeroes the whole contact force; our clamp
    # zeroes the normal part only (the cone stays mu N_e); unclamped we keep the tension
    _, fx, fy = lammps["slide_out"]
    assert fx == 0.0 and fy == 0.0
    f = _probe_force(pair_probe, (0.01, 1.0, 0), 20)
    assert f[0] == 0.0
    assert abs(f[1]) == pytest.approx(0.3 * Ne, rel=1e-9)
    probe = pair_probe(_params(normal_clamp=False))
    for _ in range(20):
        f, _ = probe.step(R0, R1, v1=(0.01, 1.0, 0))
    assert f[0] == pytest.approx(Ne - Nv, rel=1e-9) and f[0] < 0
    assert abs(f[1]) == pytest.approx(0.3 * Ne, rel=1e-9)
