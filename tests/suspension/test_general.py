"""The general case of the suspension model (SPEC §2.7): rotations, tangential lubrication,
frictional contacts.

* the resistance matrix with rotations and the epsdot row is the Hessian of a dissipation
  function written out independently here (numpy), and positive definite;
* the solution balances every force and torque, and the antisymmetric pair stress is
  exactly the one-body torques' (so the total antisymmetric stress vanishes);
* two grains: a sliding and a rolling pair against the analytic xi_T and the drags, the
  rolling-without-sliding mode resisted by the rotational drag alone, a frictional pair
  under a normal load that sticks below mu F_N and slides at exactly mu F_N;
* the tangential spring is objective, follows its pair across list rebuilds and
  checkpoints (bitwise restart);
* the central-force special case is unchanged bit for bit (the trajectory hash of the
  code before the general case existed, same run ids).
"""

import hashlib
import json

import numpy as np
import pytest
import scipy.sparse as sp

from tests.suspension.helpers import assert_hessian_of, branch_vector
from wetshear.campaign.identity import run_id
from wetshear.space.lees_edwards import wrap_positions
from wetshear.suspension import general as gen
from wetshear.suspension.engine import SuspensionSimulation, make_state
from wetshear.suspension.packing import random_configuration, species_diameters
from wetshear.suspension.params import SuspensionParams

NB = 6


def _dense_sim(seed, N=30, control="pressure", size_ratio=1.4, Phi=0.55, **kw):
    kw.setdefault("tangential_lubrication", True)
    p = SuspensionParams(N=N, Vi=0.05, Phi=Phi, control=control,
                         polydispersity={"size_ratio": size_ratio}, **kw)
    sim = SuspensionSimulation(p)
    d = species_diameters(N, size_ratio, 0.5)
    pos, box = random_configuration(N, Phi, d, seed, (1.0, 1.0, 1.0), 0.0)
    rng = np.random.default_rng(seed)
    pos += 0.004 * rng.standard_normal(pos.shape)  # contacts and regularised gaps
    box = np.array(box)
    wrap_positions(pos, *box, 0.37 * box[0])
    sim.initialize(0, start=make_state(pos, d, box, shift=0.37 * box[0]))
    if sim.friction:
        # give every contact a tangential spring (half of them at the cone: sliding)
        cont = np.flatnonzero(sim._system(sim._pos, sim._box, sim._shift)["gap"] < 0)
        xt = 1e-5 * rng.standard_normal((sim._pi.shape[0], 3))
        sim._xt = np.where(np.isin(np.arange(xt.shape[0]), cont)[:, None], xt, 0.0)
        sim._slide = np.isin(np.arange(xt.shape[0]), cont[::2])
    return sim


def _full(sim, sysm):
    s = sim._solver
    L = sp.csc_matrix((sysm["data"], s.indices, s.indptr), shape=(s.n, s.n))
    return (L + L.T - sp.diags(L.diagonal())).toarray()


def _xi_t_equal_spheres(g, g_min, g_max):
    """SPEC §2.1 for unit spheres: (pi/2) ln(1/(2g)), tangent line below g_min, 0 above g_max."""
    if g > g_max:
        return 0.0
    if g > g_min:
        return 0.5 * np.pi * np.log(1.0 / (2.0 * g))
    return 0.5 * np.pi * (np.log(1.0 / (2.0 * g_min)) - (g - g_min) / g_min)


def _jo_g(lam):
    """log(1/xi) coefficients of Jeffrey & Onishi (1984) for radius ratio lam = R_j / R_i:
    Y^A_11, Y^B_11, Y^C_11 and Y^C_12 (the g-functions LF-DEM tabulates)."""
    return ((4 / 15) * lam * (2 + lam + 2 * lam**2) / (1 + lam) ** 3,
            -(1 / 5) * lam * (4 + lam) / (1 + lam) ** 2,
            (2 / 5) * lam / (1 + lam),
            (4 / 5) * lam**2 / (1 + lam) ** 4)


def _jo_levers_and_rolling(di, dj, xt, dist):
    """Lubrication lever arms and the rolling resistance of the complete Jeffrey–Onishi form,
    from the sliding drag xt: l_i = -(2/3) R_i Y^B_11 / Y^A_11 (scaled to the distance), and
    k_R from Y^C_11 less the sliding drag's own torque."""
    Ri = di / 2
    gA, gB, gC, _ = _jo_g(dj / di)
    li = -(2 / 3) * Ri * gB / gA
    L = xt / (6 * np.pi * Ri * gA)  # the log factor of this gap
    kr = 6 * np.pi * L * ((4 / 3) * Ri**3 * gC - Ri * gA * li**2)
    li_d = dist * li / (Ri + dj / 2)
    return li_d, dist - li_d, kr


def _potential(sim, u):
    """W - power of (P, contact springs, external) for the unknowns u, in plain numpy (an
    independent transcription of SPEC §2.7, T1.61-1.65; the dashpot of a sticking contact
    as a tangential resistance)."""
    p = sim.params
    N = p.N
    pos, d, box, sh = sim._pos, sim._diam, sim._box, sim._shift
    g = u[:NB * N].reshape(N, NB)
    vt, om = g[:, :3], g[:, 3:]
    eps = u[NB * N] if sim.pressure else 0.0
    w_inf = np.array([0.0, 0.0, -0.5 * sim.gamma_dot])
    total = 0.5 * np.sum(3 * np.pi * d[:, None] * vt**2) + 0.5 * np.sum(np.pi * d[:, None] ** 3 * (om - w_inf) ** 2)
    total -= box.prod() * eps if sim.pressure else 0.0
    key = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(sim._pi, sim._pj, strict=True))}
    for i in range(N):
        for j in range(i + 1, N):
            r = branch_vector(pos, i, j, box, sh)
            dm = 0.5 * (d[i] + d[j])
            dist = np.linalg.norm(r)
            gap = dist - dm
            if gap > p.g_max * dm:
                continue
            n = r / dist
            a = d[i] * d[j] / (2 * (d[i] + d[j]))
            gm = p.g_min * dm
            gl = 0.0 if p.contact_lubrication == "held" and gap < 0 else gap
            xn = 6 * np.pi * a**2 / gl if gl > gm else 6 * np.pi * a**2 * (2 / gm - gl / gm**2)
            Ri, Rj = d[i] / 2, d[j] / 2
            pref = 6 * np.pi * 4 * Ri * Rj * (2 * Ri**2 + Ri * Rj + 2 * Rj**2) / (15 * (Ri + Rj) ** 3)
            lg = np.log(dm / (2 * gl)) if gl > gm else np.log(dm / (2 * gm)) - (gl - gm) / gm
            xt = max(pref * lg, 0.0) if p.tangential_lubrication else 0.0
            q = key[(i, j)]
            xd = sim.dashpot if sim.friction and gap < 0 and not sim._slide[q] else 0.0
            li, lj = dist * d[i] / (d[i] + d[j]), dist * d[j] / (d[i] + d[j])
            lli, llj, kr = li, lj, 0.0
            if p.lubrication_model == "jeffrey_onishi":
                lli, llj, kr = _jo_levers_and_rolling(d[i], d[j], xt, dist)
            aff = np.array([-sim.gamma_dot * r[1], eps * r[1], 0.0])
            dv = vt[i] - vt[j] + aff + np.cross(li * om[i] + lj * om[j], n)
            dvl = vt[i] - vt[j] + aff + np.cross(lli * om[i] + llj * om[j], n)
            roll = om[i] - om[j] - n * (n @ (om[i] - om[j]))
            dn = n @ dv
            dtan = dv - dn * n
            dltan = dvl - (n @ dvl) * n
            total += 0.5 * xn * dn**2 + 0.5 * xd * dtan @ dtan + 0.5 * xt * dltan @ dltan \
                + 0.5 * kr * roll @ roll
            if gap < 0:
                fc = sim.kn * (-gap) * n + (sim.kt * sim._xt[q] if sim.friction else 0.0)
                total += fc @ dv  # the contact force on j does the power -F_c . dV
    return total


@pytest.mark.parametrize("control,mu,model,held", [("pressure", 0.0, "pair", False),
                                                   ("rate", 0.0, "pair", False),
                                                   ("pressure", 0.5, "pair", False),
                                                   ("pressure", 0.5, "jeffrey_onishi", False),
                                                   ("rate", 0.5, "jeffrey_onishi", True)])
def test_resistance_matrix_with_rotations_is_the_hessian_of_the_dissipation_function(
        warm_kernels, control, mu, model, held):
    sim = _dense_sim(11, control=control, mu=mu, lubrication_model=model,
                     contact_lubrication="held" if held else "tangent_line")
    sysm = sim._system(sim._pos, sim._box, sim._shift)
    assert sim.ndof == NB * sim.params.N + (control == "pressure")
    if mu:
        assert np.any(sysm["xid"] > 0) and np.any(sysm["slide"] & (sysm["gap"] < 0))
    assert_hessian_of(lambda x: _potential(sim, x), _full(sim, sysm), sysm["b"],
                      np.random.default_rng(0))


@pytest.mark.parametrize("seed,mu,model", [(1, 0.0, "pair"), (2, 0.5, "pair"), (3, 0.5, "pair"),
                                           (3, 0.5, "jeffrey_onishi")])
def test_resistance_matrix_with_rotations_is_positive_definite(warm_kernels, seed, mu, model):
    sim = _dense_sim(seed, N=40, mu=mu, lubrication_model=model)
    sysm = sim._system(sim._pos, sim._box, sim._shift)
    assert np.any(sysm["gap"] < 0) and np.any((sysm["gap"] > 0) & (sysm["gap"] < 1e-3))
    A = _full(sim, sysm)
    assert np.array_equal(A, A.T)
    assert np.linalg.eigvalsh(A).min() > 0.0


def test_pair_matrix_without_one_body_drag_is_singular_for_rolling_without_sliding(warm_kernels):
    # SPEC §2.7: omega_i = -omega_j about an axis normal to n leaves dV unchanged; only the
    # rotational drag resists it, and the model refuses rotations without it
    sim = _dense_sim(4, N=30, size_ratio=1.0, Phi=0.5, stokes_drag=True)
    sysm = sim._system(sim._pos, sim._box, sim._shift)
    A = _full(sim, sysm)
    N = sim.params.N
    for i in range(N):
        for k in range(NB):
            A[NB * i + k, NB * i + k] -= sim._drag[i] if k < 3 else sim._rdrag[i]
    assert np.linalg.eigvalsh(A).min() < 1e-8 * np.abs(A).max()
    with pytest.raises(ValueError, match="stokes_drag: false is allowed only for the central-force case"):
        SuspensionParams(tangential_lubrication=True, stokes_drag=False)
    with pytest.raises(ValueError, match="stokes_drag: false"):
        SuspensionParams(mu=0.3, stokes_drag=False)


@pytest.mark.parametrize("mu,model", [(0.0, "pair"), (0.5, "pair"), (0.5, "jeffrey_onishi")])
def test_solution_balances_every_force_and_torque_and_the_antisymmetric_stress_vanishes(
        warm_kernels, mu, model):
    sim = _dense_sim(5, N=60, mu=mu, lubrication_model=model)
    m = sim._measure()
    sysm = m["sys"]
    F = m["fh"] + m["fc"]  # force on j by i
    lev, levl, n = sysm["lev"], sysm["levl"], sysm["nrm"]
    net = -sim._drag[:, None] * m["vt"]
    torque = -sim._rdrag[:, None] * (m["omega"] - [0.0, 0.0, -0.5 * sim.gamma_dot])
    np.add.at(net, sim._pj, F)
    np.add.at(net, sim._pi, -F)
    # T1.65, R_ij = l_i n: the tangential lubrication at its own lever arms (Jeffrey–Onishi),
    # the rest at the contact point; the rolling couples -+k_R (omega_i - omega_j)_t
    Fc = F - m["fh_t"]
    for f, lv in ((Fc, lev), (m["fh_t"], levl)):
        np.add.at(torque, sim._pi, -lv[:, :1] * np.cross(n, f))
        np.add.at(torque, sim._pj, -lv[:, 1:] * np.cross(n, f))
    dw = m["omega"][sim._pi] - m["omega"][sim._pj]
    roll = sysm["xir"][:, None] * (dw - np.sum(dw * n, axis=1)[:, None] * n)
    assert (np.abs(roll).max() > 0) == (model == "jeffrey_onishi")
    np.add.at(torque, sim._pi, -roll)
    np.add.at(torque, sim._pj, roll)
    scale = np.abs(F).max()
    assert np.abs(net).max() < 1e-6 * scale
    assert np.abs(torque).max() < 1e-6 * scale
    st = sim.stress()
    assert np.abs(st["antisymmetric"]).max() > 1e-6  # the pair sum alone is not symmetric
    np.testing.assert_allclose(st["antisymmetric"] + st["one_body_antisymmetric"], 0.0,
                               atol=1e-6 * np.abs(st["total"]).max())
    s = sim.sample()
    assert s["sigma22_over_P"] == pytest.approx(1.0, abs=1e-5)
    assert s["sigma_antisymmetric"] < 1e-5
    if mu:
        assert 0.0 < s["sliding_fraction"] < 1.0 and s["sigma12_friction_share"] != 0.0


def test_xi_tangential_is_the_spec_law_for_equal_spheres_and_symmetric():
    for g in (-1e-5, 5e-5, 1e-4, 3e-3, 0.05, 0.1, 0.11):
        assert gen.xi_tangential(g, 1.0, 1.0, 1.0, 1e-4, 0.1) == pytest.approx(
            _xi_t_equal_spheres(g, 1e-4, 0.1), rel=1e-12, abs=1e-300)
    assert gen.xi_tangential(0.01, 1.2, 1.0, 1.4, 1e-4, 0.1) == gen.xi_tangential(0.01, 1.2, 1.4, 1.0, 1e-4, 0.1)


# -- two grains -------------------------------------------------------------------------------
def _pair(gap, **kw):
    """Two unit spheres along e3 (untouched by the imposed shear), rate control."""
    kw.setdefault("Vi", 1e-6)
    p = SuspensionParams(N=2, control="rate", **kw)
    sim = SuspensionSimulation(p)
    pos = np.array([[1.5, 1.5, 1.0], [1.5, 1.5, 2.0 + gap]])
    sim.initialize(0, start=make_state(pos, np.ones(2), (3.0, 3.0, 3.5)))
    return sim


def _symmetric_pair_solution(F, tau, xt, r):
    """Grains at -r/2 e3 (0) and +r/2 e3 (1), forces -F e1 / +F e1 and torques tau e2 on
    both: by symmetry V_1 = -V_0 = v e1, omega_0 = omega_1 = w e2, slip dV_t = r w - 2 v;
    force balance of 1: F - c v + xt s = 0; its torque balance: -(r/2) xt s + tau - c_r w = 0."""
    c, cr = 3 * np.pi, np.pi
    M = np.array([[-c - 2 * xt, xt * r], [xt * r, -(r / 2) * xt * r - cr]])
    v, w = np.linalg.solve(M, [-F, -tau])
    return v, w


@pytest.mark.parametrize("gap", [0.02, 5e-4, 5e-5])
def test_sliding_and_rolling_pairs_follow_the_analytic_xi_t_and_drags(warm_kernels, gap):
    sim = _pair(gap, tangential_lubrication=True)
    xt = _xi_t_equal_spheres(gap, 1e-4, 0.1)
    r = 1.0 + gap
    for F, tau in ((1.0, 0.0), (0.0, 1.0)):  # sliding under a couple of forces; rolling under torques
        sim.external_force = np.array([[-F, 0, 0], [F, 0, 0.0]])
        sim.external_torque = np.array([[0, tau, 0], [0, tau, 0.0]])
        sim._cache = None
        m = sim._measure()
        v, w = _symmetric_pair_solution(F, tau, xt, r)
        np.testing.assert_allclose(m["vt"][:, 0], [-v, v], rtol=1e-6)
        np.testing.assert_allclose(m["omega"][:, 1], [w, w], rtol=1e-6)
        # the pair force is xi_T times the slip at the mid-gap point (T1.61, T1.62)
        slip = r * w - 2 * v
        np.testing.assert_allclose(m["fh"][0], [xt * slip, 0, 0], rtol=1e-6, atol=1e-12)


def test_rolling_without_sliding_is_resisted_by_the_rotational_drag_alone(warm_kernels):
    sim = _pair(1e-3, tangential_lubrication=True)
    sim.external_torque = np.array([[0, 1.0, 0], [0, -1.0, 0.0]])
    m = sim._measure()
    np.testing.assert_allclose(m["omega"][:, 1], [1 / np.pi, -1 / np.pi], rtol=1e-9)
    assert np.abs(m["vt"]).max() < 1e-12 and np.abs(m["fh"]).max() < 1e-9


def _two_grains(d0, d1, gap, **kw):
    """Grains of diameters d0, d1 along e3, rate control, no imposed flow to speak of."""
    p = SuspensionParams(N=2, control="rate", Vi=1e-9, tangential_lubrication=True,
                         polydispersity={"size_ratio": max(d0, d1) / min(d0, d1)}, **kw)
    sim = SuspensionSimulation(p)
    pos = np.array([[3.0, 3.0, 2.0], [3.0, 3.0, 2.0 + 0.5 * (d0 + d1) + gap]])
    sim.initialize(0, start=make_state(pos, np.array([d0, d1]), (6.0, 6.0, 7.0)))
    return sim


@pytest.mark.parametrize("d1", [1.0, 1.4, 2.0])
def test_jeffrey_onishi_pair_block_has_the_y_functions_of_two_spheres(warm_kernels, d1):
    # the 12 x 12 pair block (one-body drags removed) against Jeffrey & Onishi's log terms:
    # F_0 from U_0 (Y^A_11), from omega_0 and omega_1 (Y^B_11, Y^B_21), torques from
    # omega_0, omega_1 (Y^C_11, Y^C_12, Y^C_22); normal e3, tangential e1 / rotations e2
    # (at a gap of 1e-8: the lever arms are scaled to the centre distance, |r| / (R_0 + R_1)
    # = 1 + 1e-8 from the at-contact values of the asymptotics)
    g = 1e-8
    sim = _two_grains(1.0, d1, g, lubrication_model="jeffrey_onishi")
    sysm = sim._system(sim._pos, sim._box, sim._shift)
    A = _full(sim, sysm)[:12, :12]
    for i in range(2):
        for k in range(NB):
            A[NB * i + k, NB * i + k] -= sim._drag[i] if k < 3 else sim._rdrag[i]
    R0, R1 = 0.5, 0.5 * d1
    lam, ro = R1 / R0, R0 + R1
    gA, gB, gC, gC12 = _jo_g(lam)
    gA_, gB_, gC_, _ = _jo_g(1 / lam)
    L = A[0, 0] / (6 * np.pi * R0 * gA)  # the regularised ln(1/xi) of this gap
    assert L > 5
    U0, W0, U1, W1 = 0, 4, 6, 10  # U_0 e1, omega_0 e2, U_1 e1, omega_1 e2
    six = 6 * np.pi * L
    tol = dict(rtol=1e-7)
    np.testing.assert_allclose(A[U1, U1], six * R1 * gA_, rtol=1e-12)
    np.testing.assert_allclose(A[U0, U1], -six * R0 * gA, rtol=1e-12)
    np.testing.assert_allclose(A[U0, W0], -six * (2 / 3) * R0**2 * gB, **tol)
    np.testing.assert_allclose(A[U0, W1], -six * (ro**2 / 6) * (4 * lam**2 / (1 + lam) ** 2) * gB_,
                               **tol)
    np.testing.assert_allclose(A[W0, W0], six * (4 / 3) * R0**3 * gC, **tol)
    np.testing.assert_allclose(A[W1, W1], six * (4 / 3) * R1**3 * gC_, **tol)
    np.testing.assert_allclose(A[W0, W1], six * (ro**3 / 6) * gC12, **tol)
    # a rigid motion of the pair (rotation about any axis, with its translations) costs nothing
    rng = np.random.default_rng(1)
    x = sim._pos
    for _ in range(3):
        w, c, v = rng.standard_normal((3, 3))
        u = np.concatenate([np.concatenate([v + np.cross(w, x[g] - c), w]) for g in range(2)])
        assert abs(u @ A @ u) < 1e-12 * np.abs(A).max() * (u @ u)
    # the pair model: no rolling resistance, lubrication at the contact point
    B = _full(_two_grains(1.0, d1, g), sim._system(sim._pos, sim._box, sim._shift))
    assert sysm["xir"][0] > 0 and not np.array_equal(A, B[:12, :12])


def test_jeffrey_onishi_resists_rolling_without_sliding(warm_kernels):
    # equal spheres: k_R = (3/5) R^2 xi_T; torques +-tau e2 roll the pair without sliding,
    # resisted by the rotational drag and 2 k_R: omega = tau / (pi + 2 k_R)
    sim = _two_grains(1.0, 1.0, 1e-3, lubrication_model="jeffrey_onishi")
    sim.external_torque = np.array([[0, 1.0, 0], [0, -1.0, 0.0]])
    m = sim._measure()
    kr = 0.15 * _xi_t_equal_spheres(1e-3, 1e-4, 0.1)
    np.testing.assert_allclose(m["omega"][:, 1], [1 / (np.pi + 2 * kr), -1 / (np.pi + 2 * kr)],
                               rtol=1e-9)
    assert np.abs(m["vt"]).max() < 1e-12
    with pytest.raises(ValueError, match="needs tangential_lubrication: true"):
        SuspensionParams(lubrication_model="jeffrey_onishi")


def test_held_contact_lubrication_keeps_the_g0_value_inside_overlaps(warm_kernels):
    # contact_lubrication: held (LF-DEM's at-contact resistance): every overlap has the
    # lubrication of g = 0; the SPEC's tangent line grows with the overlap
    held = _two_grains(1.0, 1.4, -2e-4, contact_lubrication="held")
    touch = _two_grains(1.0, 1.4, 0.0)
    line = _two_grains(1.0, 1.4, -2e-4)
    h, t, ln = (s._system(s._pos, s._box, s._shift) for s in (held, touch, line))
    assert h["gap"][0] < 0 and abs(t["gap"][0]) < 1e-12
    assert h["xi"][0] == pytest.approx(t["xi"][0], rel=1e-9)
    assert h["xit"][0] == pytest.approx(t["xit"][0], rel=1e-9)
    assert ln["xi"][0] > 1.5 * t["xi"][0] and ln["xit"][0] > t["xit"][0]
    with pytest.raises(ValueError, match="general case only"):
        SuspensionParams(contact_lubrication="held")


def _follower_load(sim, load, Ft):
    """Normal load along the current line of centres, a tangential couple along the current
    tangent t (the e1 direction projected) and the torques -(r/2) Ft n x t on both grains
    that balance it: no net force or torque on the pair, and no buckling torque of a load
    with a fixed direction."""
    r = sim._pos[1] - sim._pos[0]
    n = r / np.linalg.norm(r)
    t = np.array([1.0, 0.0, 0.0]) - n[0] * n
    t /= np.linalg.norm(t)
    f = Ft * t - load * n
    sim.external_force = np.array([-f, f])
    tau = -0.5 * np.linalg.norm(r) * Ft * np.cross(n, t)
    sim.external_torque = np.array([tau, tau])
    sim._cache = None


def _loaded_contact(mu, load, ratio, until=15.0):
    """Frictional pair in contact, pressed by ``load``, sheared by the tangential couple
    ``ratio * mu * load`` with the torques that leave it at rest while it sticks (tangential
    spring relaxation time tau_c = 1)."""
    kw = dict(mu=mu, Vi=1e-6, contact_relaxation=1e-6, tangential_lubrication=True)
    sim = _pair(-load / 1e5, **kw)  # the equilibrium overlap load / K_N
    Ft = ratio * mu * load
    while sim.time < until:
        _follower_load(sim, load, Ft)
        sim.step()
    _follower_load(sim, load, Ft)
    return sim, Ft


@pytest.mark.parametrize("ratio", [0.98, 0.5])
def test_frictional_pair_below_the_cone_sticks_and_comes_to_rest(warm_kernels, ratio):
    mu, load = 0.5, 2.0
    sim, Ft = _loaded_contact(mu, load, ratio)
    m = sim._measure()
    assert not sim._slide[0]
    # at rest: the spring carries the tangential couple, the normal spring the load
    assert np.abs(m["vt"]).max() < 1e-6 * Ft and np.abs(m["omega"][:, 1]).max() < 1e-6 * Ft
    n = m["sys"]["nrm"][0]
    assert abs(n[2] - 1.0) < 1e-6
    # the pair force balances the applied one (follower load: along the current n and t);
    # what the slip left after 15 relaxation times carries in lubrication and dashpot is
    # below 1e-4 of it
    f_applied = -sim.external_force[1]
    np.testing.assert_allclose(m["fc"][0] + m["fh"][0], f_applied, rtol=1e-7, atol=1e-7 * Ft)
    np.testing.assert_allclose(m["fc"][0], f_applied, rtol=1e-4, atol=1e-4 * Ft)
    t = f_applied - (f_applied @ n) * n
    np.testing.assert_allclose(sim.kt * sim._xt[0], t, rtol=1e-4, atol=1e-4 * Ft)


def test_frictional_pair_beyond_the_cone_slides_at_exactly_mu_fn(warm_kernels):
    mu, load = 0.5, 2.0
    sim, Ft = _loaded_contact(mu, load, 1.02)
    m = sim._measure()
    assert sim._slide[0]
    fn = sim.kn * (-m["sys"]["gap"][0])
    assert np.linalg.norm(sim.kt * sim._xt[0]) == pytest.approx(mu * fn, rel=1e-12)
    # sliding: the friction force is mu F_N (no dashpot), the grains keep slipping
    np.testing.assert_allclose(np.linalg.norm(m["fc_t"][0]), mu * fn, rtol=1e-12)
    assert m["vt"][1, 0] - m["vt"][0, 0] > 1e-4


def test_no_solved_contact_force_exceeds_the_coulomb_cone(warm_kernels):
    # the dashpot of a sticking contact carries what the solve says; a contact whose spring
    # plus dashpot force exceeds mu F_N is switched to sliding and the system solved again
    # (without the switch, 26 of 486 contact samples of this run exceed the cone, by up to 2.4x)
    sim = _frictional_run(N=60)
    worst = 0.0
    for _ in range(30):
        sim.advance_steps(10)
        m = sim._measure()
        gap = m["sys"]["gap"]
        cont = gap < 0
        ft = np.linalg.norm(m["fc_t"][cont], axis=1)
        assert np.all(ft <= sim.params.mu * sim.kn * (-gap[cont]) * (1 + 1e-9))
        worst = max(worst, float(np.max(ft / (sim.params.mu * sim.kn * (-gap[cont])), initial=0)))
    assert worst > 0.99  # sliding contacts are at the cone
    assert sim.info()["coulomb_switches_per_step"] > 0.0


def test_tangential_spring_is_objective_under_a_rotation_of_the_normal():
    rng = np.random.default_rng(2)
    n0 = np.array([0.0, 0.0, 1.0])
    xi0 = np.array([[3e-6, -1e-6, 0.0]])
    th = 0.02
    n1 = np.array([np.sin(th), 0.0, np.cos(th)])
    xi, slide = gen.update_tangential(np.array([0]), np.array([1]), xi0, np.zeros((1, 3)),
                                      np.zeros((2, 3)), 1.0, np.array([-1e-5]), n1[None, :],
                                      np.zeros((1, 3)), np.zeros(1), 1e5, 5e4, 0.5)
    assert not slide[0]
    assert np.linalg.norm(xi[0]) == pytest.approx(np.linalg.norm(xi0[0]), rel=1e-12)
    assert abs(xi[0] @ n1) < 1e-18
    # a spin of both grains about the normal by the same angle turns the spring with them
    w = 0.1 * n1 * np.ones((2, 3))
    xs, _ = gen.update_tangential(np.array([0]), np.array([1]), xi, np.zeros((1, 3)), w, 1.0,
                                  np.array([-1e-5]), n1[None, :], np.zeros((1, 3)), np.zeros(1),
                                  1e5, 5e4, 0.5)
    assert np.linalg.norm(xs[0]) == pytest.approx(np.linalg.norm(xi[0]), rel=1e-12)
    assert np.dot(xs[0], xi[0]) / np.linalg.norm(xi[0]) ** 2 == pytest.approx(np.cos(0.1), rel=1e-9)
    # an open pair forgets its spring
    xo, _ = gen.update_tangential(np.array([0]), np.array([1]), xi0, rng.standard_normal((1, 3)),
                                  np.zeros((2, 3)), 1.0, np.array([1e-3]), n0[None, :],
                                  np.zeros((1, 3)), np.zeros(1), 1e5, 5e4, 0.5)
    assert not xo.any()


def test_springs_follow_their_pairs_into_a_new_list():
    old_i, old_j = np.array([0, 0, 2]), np.array([1, 3, 3])
    new_i, new_j = np.array([0, 1, 2]), np.array([3, 2, 3])
    xt = np.array([[1.0, 0, 0], [2.0, 0, 0], [3.0, 0, 0]])
    sl = np.array([False, True, False])
    a, b = gen.carry_history(old_i, old_j, new_i, new_j, 4, xt, sl)
    np.testing.assert_array_equal(a[:, 0], [2.0, 0.0, 3.0])
    np.testing.assert_array_equal(b, [True, False, False])


def _frictional_run(N=50, **kw):
    p = SuspensionParams(N=N, Vi=0.01, Phi=0.55, mu=0.5, tangential_lubrication=True, **kw)
    sim = SuspensionSimulation(p)
    sim.initialize(2)
    return sim


def test_frictional_restart_is_bitwise_identical_across_list_rebuilds(warm_kernels):
    a = _frictional_run()
    a.advance_steps(30)
    saved = {k: np.copy(v) for k, v in a.state().items()}
    a.advance_steps(60)
    b = _frictional_run()
    b.load_state(saved)
    b.advance_steps(60)
    sa, sb = a.state(), b.state()
    assert set(sa) == set(sb) and "tangential_displacement" in sa
    for k in sa:
        np.testing.assert_array_equal(sa[k], sb[k], err_msg=k)
    assert np.any(sa["tangential_displacement"]) and a._solver.counts["factorizations"] > 0


def _trajectory_hash(control):
    p = SuspensionParams(N=60, Vi=0.01, Phi=0.55, control=control, polydispersity={"size_ratio": 1.4})
    s = SuspensionSimulation(p)
    s.initialize(4)
    s.advance_steps(40)
    st = s.state()
    h = hashlib.sha256()
    for k in sorted(st):
        h.update(k.encode())
        h.update(np.ascontiguousarray(st[k]).tobytes())
    h.update(json.dumps(s.sample(), sort_keys=True).encode())
    return h.hexdigest()


#: the hashes of the same trajectory, state and sample with the code before issue 26
SPECIAL_CASE_HASHES = {
    "pressure": "30aefc89ccb12fce80ff9c3619d49a353ebe3da5f71cba6cad9cad349106aa18",
    "rate": "151a5dc74c0445908f3bd82e519c8105e6e826c3c05d93bb6b2bda7ec3013104",
}


@pytest.mark.parametrize("control", ["pressure", "rate"])
def test_central_force_special_case_is_unchanged_bit_for_bit(warm_kernels, control):
    assert _trajectory_hash(control) == SPECIAL_CASE_HASHES[control]


def test_frictionless_defaults_keep_their_run_ids():
    base = SuspensionParams(N=500, Vi=0.01).model_dump(mode="json")
    explicit = SuspensionParams(N=500, Vi=0.01, mu=0.0, tangential_lubrication=False,
                                tangential_stiffness=0.5, contact_relaxation=1e-3).model_dump(mode="json")
    old = {k: v for k, v in base.items() if k not in ("mu", "tangential_stiffness", "contact_relaxation")}
    assert run_id("suspension", base, 1) == run_id("suspension", explicit, 1) \
        == run_id("suspension", old, 1)
    fric = SuspensionParams(N=500, Vi=0.01, mu=0.5).model_dump(mode="json")
    assert run_id("suspension", fric, 1) != run_id("suspension", base, 1)
