"""Contact law (SPEC §1.2): Hertz collisions, damping, Coulomb friction, Elata–Berryman
unloading and objectivity, checked against closed forms and invariances."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wetshear.dem.contact import HERTZ_DURATION_CONSTANT, tangential_stiffness_ratio
from wetshear.dem.params import DEMParams

ET = 8400.0**1.5
K_HERTZ = ET / 3.0  # N_e = k h^(3/2), a_eff = 1
MSTAR = 0.5


def collide(make_two_grain_sim, v, zeta, dt=None, mu=0.3, integrator="gear3", normal_clamp=True,
            max_contact_times=3.0):
    """Head-on collision at relative speed v, run until the grains separate (gap > 0 after
    a contact, and the engine reports no contact) or for ``max_contact_times`` undamped
    Hertz contact times. Returns (time in overlap, max overlap, relative normal speed
    after / v (the restitution e when separated), t_c, analytic h_max, separated)."""
    h_max = (5 * MSTAR * v**2 / (4 * K_HERTZ)) ** 0.4
    t_c = HERTZ_DURATION_CONSTANT * h_max / v
    dt = dt or t_c / 400
    p = DEMParams(N=2, I=1e-9, zeta=zeta, mu=mu, control="volume", dt=dt, integrator=integrator,
                  normal_clamp=normal_clamp)
    gap0 = 2 * v * dt  # touch after ~2 steps
    sim = make_two_grain_sim(p, (5.5, 6, 6), (6.5 + gap0, 6, 6), (v / 2, 0, 0), (-v / 2, 0, 0))
    in_contact = 0
    hmax = 0.0
    separated = False
    for _ in range(int(max_contact_times * t_c / dt) + 10):
        sim.advance_steps(1)
        x = sim.positions()
        h = 1.0 - (x[1, 0] - x[0, 0])
        if h > 0:
            in_contact += 1
            hmax = max(hmax, h)
        elif in_contact:
            separated = not sim.configuration().pairs.contact.any()
            break
    vel = sim.velocities()
    e = (vel[1, 0] - vel[0, 0]) / v
    return in_contact * dt, hmax, e, t_c, h_max, separated


def restitution_reference(zeta, normal_clamp=True, v=0.1, t_max=10.0):
    """Restitution of the Hertz + zeta law (T1.7–1.10) from an accurate integration of the
    two-body ODE m* h'' = -(N_e + N_v), N_e = (Et/3) sqrt(a_eff) h^(3/2),
    N_v = zeta sqrt(2 m* Et) (a_eff h)^(1/4) h' (a_eff = 1), with N_e + N_v clamped at 0
    if ``normal_clamp``. The law is scale free, so e depends on zeta only.
    Returns (e, separated); e = speed at t_max / v when the pair never reaches h = 0."""
    damp = zeta * math.sqrt(2.0 * MSTAR * ET)

    def rhs(t, y):
        h = max(y[0], 0.0)
        f = K_HERTZ * h**1.5 + damp * h**0.25 * y[1]
        return [y[1], -(max(f, 0.0) if normal_clamp else f) / MSTAR]

    def separation(t, y):
        return y[0] if t > 1e-12 else 1.0

    separation.terminal = True
    separation.direction = -1
    sol = solve_ivp(rhs, (0.0, t_max), [0.0, v], events=separation, method="DOP853",
                    rtol=1e-12, atol=1e-16)
    return -sol.y[1, -1] / v, len(sol.t_events[0]) > 0


@pytest.mark.parametrize("integrator", ["gear3", "verlet"])
@pytest.mark.parametrize("v", [0.03, 0.3])
def test_elastic_hertz_collision_matches_analytic_duration_and_overlap(make_two_grain_sim, v, integrator):
    duration, hmax, e, t_c, h_max, separated = collide(make_two_grain_sim, v, zeta=0.0,
                                                       integrator=integrator)
    assert separated
    assert duration == pytest.approx(t_c, rel=0.01)
    assert hmax == pytest.approx(h_max, rel=1e-3)
    # zeta = 0: kinetic energy is conserved to integrator order
    assert e == pytest.approx(1.0, abs=1e-4)


# one time step for every impact speed (t_c(0.2)/400): the speeds see 400 to 630 steps per
# contact, so agreement across the decade is physics (a scale-free law), not a rescaled
# copy of one discrete trajectory
DT_RESTITUTION = 5.75e-5
LAMMPS_RESTITUTION = 0.123  # shared/bench/lammps/tests/check_contact.sh (limit_damping)


def test_restitution_is_velocity_independent(make_two_grain_sim):
    """With the normal clamp (default) the pair separates with e = e(zeta) for any impact
    speed, equal to the accurate ODE solution and to LAMMPS' limit_damping value."""
    e_ref, separated_ref = restitution_reference(0.98)
    assert separated_ref
    es = []
    for v in (0.02, 0.06, 0.2):
        _, _, e, _, _, separated = collide(make_two_grain_sim, v, zeta=0.98, dt=DT_RESTITUTION)
        assert separated
        es.append(e)
    # measured 0.12308 / 0.12312 / 0.12318 vs the reference 0.122954 (first-order error of
    # the clamp kink, ~dt/t_c; halves with dt)
    assert max(es) - min(es) < 0.005 * e_ref
    assert es == pytest.approx([e_ref] * 3, rel=0.005)
    assert e_ref == pytest.approx(LAMMPS_RESTITUTION, rel=0.03)


def test_unclamped_viscous_tension_never_lets_the_pair_separate(make_two_grain_sim):
    """Without the clamp (normal_clamp = false, bare T1.9) the tensile N_v ~ h^(1/4) dh/dt
    outlasts N_e ~ h^(3/2) on unloading: at zeta = 0.98 the pair creeps towards h = 0
    (overdamped: dh/dt ~ -h^(5/4), h ~ t^-4) and stays in contact, e = 0."""
    creep_ref, separated_ref = restitution_reference(0.98, normal_clamp=False, t_max=1.0)
    assert not separated_ref and 0.0 < creep_ref < 1e-5
    for v in (0.02, 0.2):
        duration, _, speed, t_c, _, separated = collide(
            make_two_grain_sim, v, zeta=0.98, dt=DT_RESTITUTION, normal_clamp=False,
            max_contact_times=20.0)
        assert not separated
        assert duration > 19.0 * t_c  # in overlap the whole time
        # still separating, but at a creep speed far below the clamped rebound (measured
        # 4.4e-6 at 20 t_c; the reference ODE gives 2.2e-7 at 1 time unit ~ 30-45 t_c)
        assert 0.0 < speed < 1e-4


def test_zeta_damping_shortens_nothing_but_dissipates(make_two_grain_sim):
    e_small = collide(make_two_grain_sim, 0.1, zeta=0.3)[2]
    e_large = collide(make_two_grain_sim, 0.1, zeta=0.9)[2]
    assert 0 < e_large < e_small < 1


def _probe_params(**kw):
    return DEMParams(N=2, I=1e-9, control="volume", **kw)


def test_coulomb_limit_and_stick_slip_switch(pair_probe):
    mu = 0.3
    probe = pair_probe(_probe_params(mu=mu, zeta=0.0))
    h = 1e-3
    Ne = K_HERTZ * h**1.5
    KT = tangential_stiffness_ratio(0.3) * 1.5 * K_HERTZ * math.sqrt(h)
    vt = 0.02
    r0 = np.array([9.5, 10.0, 10.0])
    r1 = r0 + np.array([1.0 - h, 0, 0])
    T = []
    cone = []
    u = 0.0
    for k in range(400):  # j slides along +y, then back along -y
        v = vt if k < 200 else -vt
        u += v * probe.dt
        _, spring = probe.step(r0, r1 + np.array([0, u, 0]), v1=(0, v, 0))
        T.append(np.linalg.norm(spring) * np.sign(spring[1]))
        hk = 1.0 - math.hypot(1.0 - h, u)  # sliding along y slightly unloads the contact
        cone.append(mu * K_HERTZ * hk**1.5)
    T = np.array(T)
    cone = np.array(cone)
    assert np.all(np.abs(T) <= cone * (1 + 1e-9))
    # stick: T = -K_T u while below the cone (force on j opposes its sliding)
    n_stick = int(mu * Ne / (KT * vt * probe.dt))
    assert T[n_stick // 2] == pytest.approx(-KT * vt * probe.dt * (n_stick // 2 + 1), rel=0.02)
    # slip: saturated at the cone
    assert T[199] == pytest.approx(-cone[199], rel=1e-9)
    # reversal: sticks again, |T| leaves the cone at once
    assert abs(T[205]) < cone[205] * 0.99
    assert T[399] == pytest.approx(cone[399], rel=1e-9)


def test_elata_berryman_never_increases_elastic_tangential_energy(pair_probe):
    probe = pair_probe(_probe_params(mu=0.3, zeta=0.0))
    r0 = np.array([9.5, 10.0, 10.0])
    h0 = 2e-3
    ratio = tangential_stiffness_ratio(0.3)
    # load tangentially at fixed overlap (stick), then unload normally with no sliding
    u = 0.0
    for _ in range(20):
        u += 1e-6
        probe.step(r0, r0 + np.array([1 - h0, u, 0]), v1=(0, 1e-6 / probe.dt, 0))
    energies = []
    for k in range(1, 60):
        h = h0 * (1 - k / 60)
        _, spring = probe.step(r0, r0 + np.array([1 - h, u, 0]), v1=(1e-6, 0, 0))
        KT = ratio * 1.5 * K_HERTZ * math.sqrt(h)
        energies.append(float(spring @ spring) / (2 * KT))
    assert np.all(np.diff(energies) <= 1e-15)
    assert energies[-1] < energies[0]


def _rotate(vec, axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    vec = np.asarray(vec, float)
    return (vec * math.cos(angle) + np.cross(axis, vec) * math.sin(angle)
            + axis * (axis @ vec) * (1 - math.cos(angle)))


@pytest.mark.parametrize("axis", [(0, 0, 1), (1, 0, 0), (1, 1, 1)])
@pytest.mark.parametrize("Omega", [0.5, 8.0])
def test_rigidly_rotated_bonded_pair_keeps_its_forces_in_its_frame(pair_probe, axis, Omega):
    """A pair in contact with a loaded spring, rotated rigidly (positions, velocities and
    spins of a rigid body), keeps |T| and N and the spring's direction in the body frame.
    Omega = 8 turns the pair by more than 1e-3 rad per step: the SIMD contact batch hands
    such pairs to the exact objective rotation (its series holds below that)."""
    probe = pair_probe(_probe_params(mu=0.3, zeta=0.5))
    c = np.array([10.0, 10.0, 10.0])
    h = 1e-3
    half = np.array([(1 - h) / 2, 0, 0])
    for _ in range(10):  # load the spring (stick) by a small tangential motion along z
        f_start, sp_start = probe.step(c - half, c + half + np.array([0, 0, 0]), v1=(0, 0, 1e-3))
    f_start, sp_start = probe.step(c - half, c + half)
    assert Omega * probe.dt > 1e-3 or Omega < 1.0
    axis_u = np.asarray(axis, float) / np.linalg.norm(axis)
    wvec = Omega * axis_u
    angle = 0.0
    for _ in range(500):
        angle += Omega * probe.dt
        r0 = c + _rotate(-half, axis_u, angle)
        r1 = c + _rotate(half, axis_u, angle)
        f, sp = probe.step(r0, r1, v0=np.cross(wvec, r0 - c), v1=np.cross(wvec, r1 - c),
                           w0=wvec, w1=wvec)
    back = _rotate(sp, axis_u, -angle)
    assert np.linalg.norm(sp) == pytest.approx(np.linalg.norm(sp_start), rel=1e-9)
    assert np.linalg.norm(f) == pytest.approx(np.linalg.norm(f_start), rel=1e-6)
    # the spring follows the body frame to first order in the rotation per step
    tol = max(1e-3, Omega * probe.dt)
    np.testing.assert_allclose(back, sp_start, atol=tol * np.linalg.norm(sp_start))


def test_contact_batch_series_rotation_is_the_exact_one_where_it_claims_to_hold():
    """The branch-free contact law of the SIMD batch (series objective rotation) gives the
    exact law's bits to rounding wherever it does not flag the pair for the exact path, and
    flags every pair whose normal or spin turns by 1e-3 rad or more per step."""
    from wetshear.dem import kernel as K

    rng = np.random.default_rng(7)
    dt = 1e-3
    flagged = 0
    for scale in (1e-4, 1e-2, 1.0, 10.0):
        for _ in range(200):
            n = rng.normal(size=3)
            n /= np.linalg.norm(n)
            d = n * (1 - rng.uniform(0, 2e-3))
            v = rng.normal(size=3) * 1e-2
            ws = rng.normal(size=3) * scale
            t = rng.normal(size=3) * 1e-4
            t += n * (t @ n) * rng.uniform(0, 1) * min(1.0, scale)  # spring off the plane
            args = (*d, *v, *ws, *t, rng.uniform(0, 0.05), -0.1, 1.0, 1 / math.sqrt(2),
                    8400**1.5, 100.0, 0.8, 0.3, dt, True)
            series = K._contact(*args, False)
            exact = K._contact(*args, True)
            spin = 0.5 * dt * (ws @ (d / np.linalg.norm(d)))
            if abs(spin) >= 1e-3:
                assert series[-1]
            if series[-1]:
                flagged += 1
                continue
            np.testing.assert_allclose(series[:-1], exact[:-1], rtol=1e-12, atol=1e-300)
    assert flagged > 0
