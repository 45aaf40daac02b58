"""The general case of the suspension model (SPEC §2.7): rotations, tangential lubrication,
frictional contacts.

Unknowns u = (Vt_1, omega_1, .., Vt_N, omega_N, epsdot), grain-major with 6 per grain
(dof 6i+k: component k of Vt_i for k < 3, of omega_i for k >= 3), epsdot last under
pressure control (6N + 1 unknowns; 6N at fixed volume). The one-body drags are always on
here (the rotational one is what makes the matrix definite, see below), so no gauge.

Relative velocity at the pair's mid-gap point (T1.61), r = x_j - x_i (nearest image),
n = r/|r|, y = r^(2)::

    dV = Vt_i - Vt_j - gamma_dot y e1 + epsdot y e2 + (l_i omega_i + l_j omega_j) x n

with lever arms ``l_i = |r| d_i / (d_i + d_j)`` (= r/2 for equal spheres, as in T1.61; for
unequal ones the point that divides the centre line in the ratio of the radii, the contact
point at g = 0; l_i + l_j = |r| exactly, which is what makes the antisymmetric pair stress
equal the one-body torques, below). Pair drag (T1.62) ``F = R dV`` on j by i with
``R = xi_N n n + xi_T (1 - n n)``, moments (T1.65) on i ``-l_i n x F`` and on j
``-l_j n x F``.

Writing dV = B u + c (B: 3 x 13 over (Vt_i, omega_i, Vt_j, omega_j, epsdot), c =
-gamma_dot y e1), the dissipation function

    W = 1/2 sum_pairs dV^T R dV + 1/2 sum_i [c_i |Vt_i|^2 + c_r,i |omega_i - omega_inf|^2]

(c_i = 3 pi eta0 d_i, c_r,i = pi eta0 d_i^3, omega_inf = -gamma_dot/2 e3 the vorticity of the
imposed flow: a grain that spins with the liquid feels no rotational drag) gives
``Xi = sum_pairs B^T R B + diag(c, c_r)``, symmetric by construction, and the right-hand side
``b = sum_pairs B^T (gamma_dot y R e1 - F_c) + (0, c_r omega_inf) + F_ext + P Omega e_eps``
where F_c is the contact force on j by i, applied at the same mid-gap point, so that its
power is -F_c . dV: ``F_c = K_N (-g) n + K_T xi_t (+ dashpot)``. The pair-only matrix
with rotations is singular also for "rolling without sliding" (omega_i = -omega_j
about an axis normal to n leaves dV unchanged at equal lever arms); the rotational drag
removes that null space (SPEC §2.7).

Tangential contact spring (SPEC §1.2, §2.7): ``xi_t`` is the elastic tangential
displacement of the contact point, ``xi_t = int dV_t dt`` (force on j by i ``K_T xi_t``),
carried objectively from step to step (rotated with the normal and spun about it by the
mean spin of the two grains, :func:`wetshear.pairs.objective_rotation`, as in the dem
engine) and reset when the contact opens. Coulomb: ``|F_T| <= mu F_N`` with F_N = K_N (-g)
the elastic normal force; beyond it xi_t is rescaled onto the cone and the contact is
marked sliding.

Stiff springs and dt (the choice SPEC §2.7 asks for): a sticking contact gets a tangential
dashpot ``gamma_T (1 - n n)`` in the matrix, ``gamma_T = K_T tau_c`` with the contact
relaxation time ``tau_c = contact_relaxation / gamma_dot`` (LF-DEM's model; default
1e-3 strains). The stiff tangential mode then relaxes on tau_c instead of xi_T/K_T
(~1e-4 time units at K_T = 5e4 against a log drag), and the explicit spring update is
stable for dt up to ~ (xi_T + gamma_T)/K_T ~ tau_c: the cap ``dt <= contact_stability
(xi_T + gamma_T)/K_T`` costs at most 1/(contact_stability * contact_relaxation) = 2000
steps per unit strain, below what the error rule takes at Vi <= 0.05. A sliding contact
has no dashpot (its force is mu F_N, not more). The dashpot acts as the constraint that
holds a contact stuck: a contact that closes with a tangential velocity needs more than
mu F_N to stop and slides at once, as a Coulomb contact should; once stuck, the dashpot's
share relaxes on tau_c (~ tau_c gamma_dot = 1e-3 of the force in steady loading). The
stick/slip test therefore uses the spring plus dashpot force, both on every solve (the
engine switches sticking contacts beyond the cone to sliding and solves again, so no
solved force exceeds the cone) and at the end of a step (:func:`update_tangential`). Implicit springs (backward Euler of K_T in the solve) would
need dt before the first solve of a step and a re-solve at every rejected dt; the dashpot
keeps the matrix a function of the configuration only, so the factor reuse and the error
step rule are unchanged.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from wetshear.numba_cache import refresh_if_changed
from wetshear.pairs import objective_rotation
from wetshear.suspension.resistance import xi_normal

NB = 6  # unknowns per grain


@njit(cache=True, inline="always")
def xi_tangential(g, dmean, di, dj, g_min, g_max):
    """Regularised tangential lubrication xi_T(g) of one pair (SPEC §2.1, §2.7), eta0 = 1.

    Jeffrey–Onishi leading log term of relative sliding,
    ``6 pi eta0 * 4 R_i R_j (2 R_i^2 + R_i R_j + 2 R_j^2) / (15 (R_i + R_j)^3) * ln(1/xi)``
    with radii R = d/2 and xi = g / (dmean/2); for equal spheres of diameter a this is the
    SPEC's ``(pi eta0 a / 2) ln(a / (2 g))``. Below ``g_min dmean`` the tangent line of the
    log at g_min, 0 beyond ``g_max dmean``, never negative."""
    if g > g_max * dmean:
        return 0.0
    ri = 0.5 * di
    rj = 0.5 * dj
    s = ri + rj
    pref = 6.0 * np.pi * 4.0 * ri * rj * (2.0 * ri * ri + ri * rj + 2.0 * rj * rj) / (15.0 * s * s * s)
    gmin = g_min * dmean
    if g > gmin:
        v = pref * math.log(0.5 * dmean / g)
    else:
        v = pref * (math.log(0.5 * dmean / gmin) - (g - gmin) / gmin)
    return v if v > 0.0 else 0.0


@njit(cache=True, inline="always")
def jeffrey_onishi_factors(di, dj):
    """Lever fraction f_i and rolling ratio k_R / xi_T (an area) of the complete
    Jeffrey–Onishi leading log terms of two spheres of diameters di, dj (SPEC §2.7).

    With radii R_i, R_j = lambda R_i, the log(1/xi) parts of Y^A_11, Y^B_11, Y^C_11 (Jeffrey &
    Onishi 1984; LF-DEM's ``func_g2_YA``, ``func_g2_YB``, ``func_g2_YC``)::

        g_A = (4/15) lambda (2 + lambda + 2 lambda^2) / (1 + lambda)^3
        g_B = -(1/5) lambda (4 + lambda) / (1 + lambda)^2
        g_C = (2/5) lambda / (1 + lambda)

    are, exactly, a sliding drag xi_T = 6 pi eta0 R_i g_A ln(1/xi) on the relative velocity
    at the point at l_i = -(2/3) R_i g_B / g_A from the centre of i (l_i + l_j = R_i + R_j:
    the Y^B couplings of both grains), plus a rolling resistance k_R on the tangential part of
    omega_i - omega_j with ``k_R = 6 pi eta0 ln(1/xi) ((4/3) R_i^3 g_C - R_i g_A l_i^2)``, which
    reproduces Y^C_11, Y^C_12 and Y^C_22 together (tests/suspension/test_general.py checks
    the whole 12 x 12 block against the Y functions). Both parts vanish for a rigid motion of
    the pair. Equal spheres: f = 1/2, k_R / xi_T = (3/5) R^2."""
    ri = 0.5 * di
    lam = dj / di
    l1 = 1.0 + lam
    g_a = (4.0 / 15.0) * lam * (2.0 + lam + 2.0 * lam * lam) / (l1 * l1 * l1)
    g_b = -0.2 * lam * (4.0 + lam) / (l1 * l1)
    g_c = 0.4 * lam / l1
    li = -(2.0 / 3.0) * ri * g_b / g_a
    frac = li / (ri * l1)
    ratio = ((4.0 / 3.0) * ri * ri * ri * g_c - ri * g_a * li * li) / (ri * g_a)
    return frac, ratio


@njit(cache=True)
def pair_coefficients(r, gap, diam, pi, pj, g_min, g_max, tangential, dashpot, sliding, mu_on,
                      jeffrey_onishi, held):
    """Normals n (M, 3), lever arms (M, 2) of the contact point, those of the tangential
    lubrication (M, 2), xi_N (M,), lubrication xi_T (M,), the rolling resistance k_R (M,) and
    the contact dashpot coefficient (M,): ``dashpot`` on sticking contacts (gap < 0, not
    sliding) when friction is on, else 0. ``tangential``: xi_T on (else 0);
    ``jeffrey_onishi``: the complete Jeffrey–Onishi form (:func:`jeffrey_onishi_factors`:
    lubrication lever arms of Y^B and k_R of Y^C), else the pair drag of T1.62 (lubrication
    at the contact point, k_R = 0). ``held``: overlapping pairs keep the lubrication of
    g = 0 (else the tangent lines continue into the overlap)."""
    m = pi.shape[0]
    nrm = np.empty((m, 3))
    lev = np.empty((m, 2))
    levl = np.empty((m, 2))
    xin = np.empty(m)
    xit = np.zeros(m)
    xir = np.zeros(m)
    xid = np.zeros(m)
    for p in range(m):
        di = diam[pi[p]]
        dj = diam[pj[p]]
        dmean = 0.5 * (di + dj)
        a_red = di * dj / (2.0 * (di + dj))
        g = gap[p]
        dist = g + dmean
        for k in range(3):
            nrm[p, k] = r[p, k] / dist
        lev[p, 0] = dist * di / (di + dj)
        lev[p, 1] = dist * dj / (di + dj)
        levl[p, 0] = lev[p, 0]
        levl[p, 1] = lev[p, 1]
        gl = 0.0 if held and g < 0.0 else g
        xin[p] = xi_normal(gl, dmean, a_red * a_red, g_min, g_max)  # the special case's law
        if tangential:
            xit[p] = xi_tangential(gl, dmean, di, dj, g_min, g_max)
            if jeffrey_onishi:
                frac, ratio = jeffrey_onishi_factors(di, dj)
                levl[p, 0] = dist * frac
                levl[p, 1] = dist - levl[p, 0]
                xir[p] = ratio * xit[p]
        if mu_on and g < 0.0 and not sliding[p]:
            xid[p] = dashpot
    return nrm, lev, levl, xin, xit, xir, xid


@njit(cache=True, inline="always")
def _local_b(n0, n1, n2, li, lj, y, pressure, B):
    """B (3 x 13): dV = B (Vt_i, omega_i, Vt_j, omega_j, epsdot) + c (module docstring);
    omega x n = A omega with A = [[0, n2, -n1], [-n2, 0, n0], [n1, -n0, 0]]."""
    for a in range(3):
        for c in range(13):
            B[a, c] = 0.0
        B[a, a] = 1.0
        B[a, 6 + a] = -1.0
    A = ((0.0, n2, -n1), (-n2, 0.0, n0), (n1, -n0, 0.0))
    for a in range(3):
        for c in range(3):
            B[a, 3 + c] = li * A[a][c]
            B[a, 9 + c] = lj * A[a][c]
    if pressure:
        B[1, 12] = y


@njit(cache=True, inline="always")
def _pair_tensor(n0, n1, n2, xn, xt, R):
    """R = xn n n + xt (1 - n n) (3 x 3)."""
    nv = (n0, n1, n2)
    for a in range(3):
        for c in range(3):
            R[a, c] = (xn - xt) * nv[a] * nv[c]
        R[a, a] += xt


@njit(cache=True, inline="always")
def _add_btrb(B, R, RB, K, w, nloc, gy, fcon, p, with_springs, b_loc):
    """K += B^T R B (lower triangle, nloc x nloc) and b_loc += B^T (gamma_dot y R e1 - F_c)
    (F_c, the spring force of pair p, if ``with_springs``); gy = gamma_dot y."""
    for a in range(3):
        for c in range(nloc):
            RB[a, c] = R[a, 0] * B[0, c] + R[a, 1] * B[1, c] + R[a, 2] * B[2, c]
        w[a] = gy * R[a, 0] - (fcon[p, a] if with_springs else 0.0)
    for rr in range(nloc):
        for c in range(rr + 1):
            K[rr, c] += B[0, rr] * RB[0, c] + B[1, rr] * RB[1, c] + B[2, rr] * RB[2, c]
    for c in range(nloc):
        b_loc[c] += B[0, c] * w[0] + B[1, c] * w[1] + B[2, c] * w[2]


@njit(cache=True)
def assemble(nnz, n_grains, pressure, pi, pj, r, nrm, lev, levl, xin, xit, xir, xid, fcon,
             diag_ptr, pair_ptr, eps_ptr, drag, rdrag, gamma_dot, P_omega, f_ext, jeffrey_onishi):
    """Lower-triangle data (nnz,) of Xi and the right-hand side b (ndof,).

    fcon (M, 3): contact force on j by i (spring parts; the dashpot xid is in the matrix);
    drag, rdrag (N,): one-body translational and rotational drag; f_ext (N, 6): external
    forces and torques. ``jeffrey_onishi``: the tangential lubrication xi_T acts at the lever
    arms ``levl`` (the contact forces and dashpot at ``lev``) and the rolling resistance xir
    on the tangential part of omega_i - omega_j (:func:`jeffrey_onishi_factors`); otherwise
    levl = lev and xir = 0, one product B^T R B per pair."""
    m = pi.shape[0]
    ndof = NB * n_grains + (1 if pressure else 0)
    nloc = 13 if pressure else 12
    data = np.zeros(nnz)
    b = np.zeros(ndof)
    eps_diag = 0.0
    e = NB * n_grains
    B = np.empty((3, 13))
    R = np.empty((3, 3))
    RB = np.empty((3, 13))
    K = np.empty((13, 13))
    w = np.empty(3)
    b_loc = np.empty(13)
    for p in range(m):
        if xin[p] == 0.0 and xit[p] == 0.0 and xid[p] == 0.0 \
                and fcon[p, 0] == 0.0 and fcon[p, 1] == 0.0 and fcon[p, 2] == 0.0:
            continue  # listed but beyond the cutoff: an explicit zero of the pattern
        i = pi[p]
        j = pj[p]
        y = r[p, 1]
        n0, n1, n2 = nrm[p, 0], nrm[p, 1], nrm[p, 2]
        K[:, :] = 0.0
        b_loc[:] = 0.0
        _local_b(n0, n1, n2, lev[p, 0], lev[p, 1], y, pressure, B)
        if jeffrey_onishi:
            # contact point: squeeze, dashpot, springs; lubrication point: xi_T; rolling
            _pair_tensor(n0, n1, n2, xin[p], xid[p], R)
            _add_btrb(B, R, RB, K, w, nloc, gamma_dot * y, fcon, p, True, b_loc)
            if xit[p] != 0.0:
                _local_b(n0, n1, n2, levl[p, 0], levl[p, 1], y, pressure, B)
                _pair_tensor(n0, n1, n2, 0.0, xit[p], R)
                _add_btrb(B, R, RB, K, w, nloc, gamma_dot * y, fcon, p, False, b_loc)
            kr = xir[p]
            nv = (n0, n1, n2)
            for a in range(3):
                for c in range(a + 1):
                    t = kr * ((1.0 if a == c else 0.0) - nv[a] * nv[c])
                    K[3 + a, 3 + c] += t
                    K[9 + a, 9 + c] += t
                for c in range(3):
                    K[9 + a, 3 + c] -= kr * ((1.0 if a == c else 0.0) - nv[a] * nv[c])
        else:
            _pair_tensor(n0, n1, n2, xin[p], xit[p] + xid[p], R)
            _add_btrb(B, R, RB, K, w, nloc, gamma_dot * y, fcon, p, True, b_loc)
        # scatter K (lower triangle in global order: i-block < j-block < epsdot)
        for c in range(6):
            q = diag_ptr[i, c]
            for rr in range(c, 6):
                data[q + rr - c] += K[rr, c]
            q = pair_ptr[p, c]
            for rr in range(6):
                data[q + rr] += K[6 + rr, c]
            q = diag_ptr[j, c]
            for rr in range(c, 6):
                data[q + rr - c] += K[6 + rr, 6 + c]
            if pressure:
                data[eps_ptr[NB * i + c]] += K[12, c]
                data[eps_ptr[NB * j + c]] += K[12, 6 + c]
        if pressure:
            eps_diag += K[12, 12]
        for c in range(6):
            b[NB * i + c] += b_loc[c]
            b[NB * j + c] += b_loc[6 + c]
        if pressure:
            b[e] += b_loc[12]
    w_inf = -0.5 * gamma_dot  # vorticity of the imposed flow, along e3
    for i in range(n_grains):
        for k in range(6):
            q = diag_ptr[i, k]
            data[q] += drag[i] if k < 3 else rdrag[i]
            b[NB * i + k] += f_ext[i, k]
        b[NB * i + 5] += rdrag[i] * w_inf
    if pressure:
        data[nnz - 1] = eps_diag
        b[e] += P_omega
    return data, b


@njit(cache=True)
def relative_velocities(pi, pj, r, nrm, lev, u, n_grains, pressure, gamma_dot):
    """dV (M, 3) of every listed pair at its mid-gap point (T1.61), from the solution u."""
    m = pi.shape[0]
    eps = u[NB * n_grains] if pressure else 0.0
    dv = np.empty((m, 3))
    for p in range(m):
        i = pi[p]
        j = pj[p]
        n0, n1, n2 = nrm[p, 0], nrm[p, 1], nrm[p, 2]
        wx = lev[p, 0] * u[NB * i + 3] + lev[p, 1] * u[NB * j + 3]
        wy = lev[p, 0] * u[NB * i + 4] + lev[p, 1] * u[NB * j + 4]
        wz = lev[p, 0] * u[NB * i + 5] + lev[p, 1] * u[NB * j + 5]
        y = r[p, 1]
        dv[p, 0] = u[NB * i] - u[NB * j] - gamma_dot * y + (wy * n2 - wz * n1)
        dv[p, 1] = u[NB * i + 1] - u[NB * j + 1] + eps * y + (wz * n0 - wx * n2)
        dv[p, 2] = u[NB * i + 2] - u[NB * j + 2] + (wx * n1 - wy * n0)
    return dv


@njit(cache=True)
def pair_forces(nrm, xin, xit, xid, fcon, dv, dvl):
    """Forces on j by i (M, 3): lubrication normal, lubrication tangential (on dvl, the
    relative velocity at the lubrication's point: dv but for the Jeffrey–Onishi lever arms),
    contact (spring parts + dashpot), contact tangential (spring + dashpot)."""
    m = nrm.shape[0]
    fn = np.empty((m, 3))
    ft = np.empty((m, 3))
    fc = np.empty((m, 3))
    fct = np.empty((m, 3))
    for p in range(m):
        dn = nrm[p, 0] * dv[p, 0] + nrm[p, 1] * dv[p, 1] + nrm[p, 2] * dv[p, 2]
        dln = nrm[p, 0] * dvl[p, 0] + nrm[p, 1] * dvl[p, 1] + nrm[p, 2] * dvl[p, 2]
        fcn = fcon[p, 0] * nrm[p, 0] + fcon[p, 1] * nrm[p, 1] + fcon[p, 2] * nrm[p, 2]
        for a in range(3):
            t = dv[p, a] - dn * nrm[p, a]
            fn[p, a] = xin[p] * dn * nrm[p, a]
            ft[p, a] = xit[p] * (dvl[p, a] - dln * nrm[p, a])
            fct[p, a] = fcon[p, a] - fcn * nrm[p, a] + xid[p] * t
            fc[p, a] = fcn * nrm[p, a] + fct[p, a]
    return fn, ft, fc, fct


@njit(cache=True)
def contact_forces(gap, nrm, xi_t, kn, kt):
    """Spring parts of the contact force on j by i (M, 3): K_N (-g) n + K_T xi_t."""
    m = gap.shape[0]
    f = np.zeros((m, 3))
    for p in range(m):
        if gap[p] < 0.0:
            fnorm = kn * (-gap[p])
            for a in range(3):
                f[p, a] = fnorm * nrm[p, a] + kt * xi_t[p, a]
    return f


@njit(cache=True)
def beyond_cone(gap, nrm, fcon, xid, dv, kn, mu):
    """Sticking contacts (dashpot xid > 0) whose tangential force, spring plus dashpot
    ``xid dV_t`` of the solution dv, exceeds mu F_N (M,) bool."""
    m = gap.shape[0]
    out = np.zeros(m, np.bool_)
    for p in range(m):
        if not (gap[p] < 0.0 and xid[p] > 0.0):
            continue
        n0, n1, n2 = nrm[p, 0], nrm[p, 1], nrm[p, 2]
        dn = n0 * dv[p, 0] + n1 * dv[p, 1] + n2 * dv[p, 2]
        fn = n0 * fcon[p, 0] + n1 * fcon[p, 1] + n2 * fcon[p, 2]
        fx = fcon[p, 0] - fn * n0 + xid[p] * (dv[p, 0] - dn * n0)
        fy = fcon[p, 1] - fn * n1 + xid[p] * (dv[p, 1] - dn * n1)
        fz = fcon[p, 2] - fn * n2 + xid[p] * (dv[p, 2] - dn * n2)
        limit = mu * kn * (-gap[p])
        out[p] = fx * fx + fy * fy + fz * fz > limit * limit
    return out


@njit(cache=True)
def onto_cone(gap, nrm, xt, xid, dv, which, kn, kt, mu):
    """Springs (M, 3) with those of the ``which`` contacts replaced by the cone point along
    their spring + dashpot force: ``(mu F_N / K_T) F / |F|``."""
    out = xt.copy()
    for p in range(gap.shape[0]):
        if not which[p]:
            continue
        n0, n1, n2 = nrm[p, 0], nrm[p, 1], nrm[p, 2]
        dn = n0 * dv[p, 0] + n1 * dv[p, 1] + n2 * dv[p, 2]
        tn = n0 * xt[p, 0] + n1 * xt[p, 1] + n2 * xt[p, 2]
        fx = kt * (xt[p, 0] - tn * n0) + xid[p] * (dv[p, 0] - dn * n0)
        fy = kt * (xt[p, 1] - tn * n1) + xid[p] * (dv[p, 1] - dn * n1)
        fz = kt * (xt[p, 2] - tn * n2) + xid[p] * (dv[p, 2] - dn * n2)
        f = math.sqrt(fx * fx + fy * fy + fz * fz)
        if f > 0.0:
            s = mu * kn * (-gap[p]) / (kt * f)
            out[p, 0] = fx * s
            out[p, 1] = fy * s
            out[p, 2] = fz * s
    return out


@njit(cache=True)
def update_tangential(pi, pj, xi0, dv_mean, omega_mean, dt, gap, nrm, dv_end, dashpot_end,
                      kn, kt, mu):
    """Tangential spring displacement and sliding flags after a move of duration dt.

    xi0 (M, 3): displacement before the move (in the old contact frames); dv_mean (M, 3),
    omega_mean (N, 3): mean relative velocity at the mid-gap points and mean angular
    velocities over the move; gap, nrm: the new geometry; dv_end (M, 3) and dashpot_end (M,)
    the relative velocity and dashpot coefficient of the system at the end of the move (the
    dashpot force counts in the stick/slip test). Open pairs (gap >= 0) are reset.
    Returns xi (M, 3), sliding (M,) bool."""
    m = pi.shape[0]
    xi = np.zeros((m, 3))
    sliding = np.zeros(m, np.bool_)
    for p in range(m):
        if not gap[p] < 0.0:
            continue
        i = pi[p]
        j = pj[p]
        n0, n1, n2 = nrm[p, 0], nrm[p, 1], nrm[p, 2]
        spin = dt * 0.5 * (n0 * (omega_mean[i, 0] + omega_mean[j, 0])
                           + n1 * (omega_mean[i, 1] + omega_mean[j, 1])
                           + n2 * (omega_mean[i, 2] + omega_mean[j, 2]))
        tx, ty, tz = objective_rotation(xi0[p, 0], xi0[p, 1], xi0[p, 2], n0, n1, n2, spin)
        dn = n0 * dv_mean[p, 0] + n1 * dv_mean[p, 1] + n2 * dv_mean[p, 2]
        tx += dt * (dv_mean[p, 0] - dn * n0)
        ty += dt * (dv_mean[p, 1] - dn * n1)
        tz += dt * (dv_mean[p, 2] - dn * n2)
        en = n0 * dv_end[p, 0] + n1 * dv_end[p, 1] + n2 * dv_end[p, 2]
        gd = dashpot_end[p]
        fx = kt * tx + gd * (dv_end[p, 0] - en * n0)
        fy = kt * ty + gd * (dv_end[p, 1] - en * n1)
        fz = kt * tz + gd * (dv_end[p, 2] - en * n2)
        limit = mu * kn * (-gap[p])
        f2 = fx * fx + fy * fy + fz * fz
        if f2 > limit * limit:
            s = limit / (kt * math.sqrt(f2))
            xi[p, 0] = fx * s
            xi[p, 1] = fy * s
            xi[p, 2] = fz * s
            sliding[p] = True
        else:
            xi[p, 0] = tx
            xi[p, 1] = ty
            xi[p, 2] = tz
    return xi, sliding


def carry_history(old_i, old_j, new_i, new_j, n_grains, *arrays):
    """Carry per-pair arrays from an old pair list to a new one (both sorted by (i, j));
    pairs new to the list get zeros."""
    old_key = old_i.astype(np.int64) * n_grains + old_j
    new_key = new_i.astype(np.int64) * n_grains + new_j
    pos = np.searchsorted(old_key, new_key)
    pos_c = np.minimum(pos, max(old_key.shape[0] - 1, 0))
    found = (old_key.shape[0] > 0) & (old_key[pos_c] == new_key) if old_key.shape[0] else \
        np.zeros(new_key.shape[0], bool)
    out = []
    for a in arrays:
        n = np.zeros((new_key.shape[0],) + a.shape[1:], dtype=a.dtype)
        if old_key.shape[0]:
            n[found] = a[pos_c[found]]
        out.append(n)
    return out


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
