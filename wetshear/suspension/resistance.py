"""Pair lubrication, contacts and the sparse resistance matrix (SPEC §2.1, §2.3).

Unknowns u = (Vt_1 .. Vt_N, epsdot) (3N + 1 under pressure control, 3N at fixed volume),
grain-major: dof 3i + k is component k of Vt_i, dof 3N is epsdot.

The matrix comes from the dissipation function
``W = 1/2 sum_pairs dV^T R dV + 1/2 sum_i c_i |Vt_i|^2`` with
``dV = V_i - V_j = Vt_i - Vt_j - gamma_dot y e1 + epsdot y e2`` (y = r_ij^(2), nearest image),
``R = xi_N n n`` and the one-body Stokes drag ``c_i = 3 pi eta0 d_i``.
Minimising ``W - (P Omega epsdot - sum_pairs f_c n.dV) - sum_i F_ext,i . Vt_i`` gives
``Xi u = b`` with Xi = d^2W/du^2, symmetric by construction:

* Xi blocks: (i,i) += R, (j,j) += R, (j,i) = -R, (eps,i) += y R e2, (eps,j) -= y R e2,
  (eps,eps) += y^2 R_22, (i,i) += c_i I;
* b: i: gamma_dot y R e1 - f_c n + F_ext,i; j: -gamma_dot y R e1 + f_c n + F_ext,j;
  eps: gamma_dot y^2 R_21 - f_c y n_2 + P Omega.

The epsdot row is the cell balance sigma_22 = P (T3.4). Without drag the gauge Vt_1 = 0
(grain 0 here) pins the free rigid translation: its rows/columns become the identity, which
is exactly the removal of those 3 unknowns. With drag all 3N are unknowns (the drag fixes
the translation and every force balance then holds exactly).

Only the lower triangle is stored (CSC, row indices sorted). The sparsity pattern comes
from the pair list (pairs within cutoff + skin); pairs beyond the cutoff are explicit
zeros, so the pattern and its symbolic factorization survive until the list is rebuilt.

Pair laws for grains of diameters d_i, d_j (mean d = (d_i+d_j)/2; gaps scaled with d, so
monodisperse grains reproduce SPEC §2.1 with a = d):
``xi_N = 6 pi eta0 a_red^2 / g`` with ``a_red = d_i d_j / (2 (d_i + d_j))`` (Jeffrey–Onishi
leading squeeze term; = 3 pi eta0 a^2 / (8 g) for equal spheres), the tangent line at
``g_min d`` below it, 0 beyond ``g_max d``; contacts ``f_c = K_N (-g)`` for g < 0.
This module is the central-force special case (R = xi_N n n, 3 unknowns per grain). The
general case with rotations, tangential lubrication and frictional contacts (SPEC §2.7) is
:mod:`wetshear.suspension.general`; it shares the pattern builder (``block = 6``), the pair
geometry and the dt-rule kernels, which depend on the centres' motion only.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from wetshear.numba_cache import refresh_if_changed
from wetshear.space.lees_edwards import nearest_image_real as nearest_image


@njit(cache=True, inline="always")
def xi_normal(g, dmean, a_red2, g_min, g_max):
    """Regularised squeeze resistance xi_N(g) of one pair (SPEC §2.1), eta0 = 1."""
    gmin = g_min * dmean
    if g > g_max * dmean:
        return 0.0
    pref = 6.0 * np.pi * a_red2
    if g > gmin:
        return pref / g
    return pref * (2.0 / gmin - g / (gmin * gmin))


@njit(cache=True)
def pair_geometry(pos, diam, L1, L2, L3, shift, pi, pj):
    """Branch vectors r_ij = r_j - r_i (M, 3) and gaps (M,) of the listed pairs."""
    m = pi.shape[0]
    r = np.empty((m, 3))
    gap = np.empty(m)
    for p in range(m):
        i = pi[p]
        j = pj[p]
        dx, dy, dz = nearest_image(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1],
                                   pos[j, 2] - pos[i, 2], L1, L2, L3, shift)
        r[p, 0] = dx
        r[p, 1] = dy
        r[p, 2] = dz
        gap[p] = np.sqrt(dx * dx + dy * dy + dz * dz) - 0.5 * (diam[i] + diam[j])
    return r, gap


@njit(cache=True)
def pair_resistance(r, gap, diam, pi, pj, g_min, g_max):
    """Per-pair resistance tensors R = xi_N n n (M, 3, 3), normals n (M, 3), xi_N (M,)."""
    m = pi.shape[0]
    R = np.zeros((m, 3, 3))
    nrm = np.empty((m, 3))
    xin = np.empty(m)
    for p in range(m):
        di = diam[pi[p]]
        dj = diam[pj[p]]
        dmean = 0.5 * (di + dj)
        a_red = di * dj / (2.0 * (di + dj))
        dist = gap[p] + dmean
        for k in range(3):
            nrm[p, k] = r[p, k] / dist
        xn = xi_normal(gap[p], dmean, a_red * a_red, g_min, g_max)
        xin[p] = xn
        for a in range(3):
            for b in range(3):
                R[p, a, b] = xn * nrm[p, a] * nrm[p, b]
    return R, nrm, xin


@njit(cache=True)
def build_pattern(n_grains, pi, pj, pressure, block=3):
    """CSC pattern of the lower triangle for a pair list sorted by (i, j), i < j.

    ``block`` unknowns per grain (3: translations; 6: translations and rotations, SPEC §2.7),
    then epsdot under pressure control. Returns indptr (ndof+1,), indices (nnz,),
    diag_ptr (N, block), pair_ptr (M, block), eps_ptr (block N,) where diag_ptr[i, k] is the
    data index of (b i+k, b i+k) (rows b i+k..b i+b-1 follow), pair_ptr[p, k] that of
    (b j, b i+k) (rows b j..b j+b-1 follow), eps_ptr[c] that of (b N, c)."""
    m = pi.shape[0]
    nb = block
    pe = 1 if pressure else 0
    ndof = nb * n_grains + pe
    up = np.zeros(n_grains, np.int64)
    for p in range(m):
        up[pi[p]] += 1
    first = np.zeros(n_grains + 1, np.int64)
    for i in range(n_grains):
        first[i + 1] = first[i] + up[i]
    indptr = np.zeros(ndof + 1, np.int64)
    for i in range(n_grains):
        for k in range(nb):
            c = nb * i + k
            indptr[c + 1] = indptr[c] + (nb - k) + nb * up[i] + pe
    if pressure:
        indptr[ndof] = indptr[ndof - 1] + 1
    nnz = indptr[ndof]
    indices = np.empty(nnz, np.int64)
    diag_ptr = np.empty((n_grains, nb), np.int64)
    pair_ptr = np.empty((m, nb), np.int64)
    eps_ptr = np.full(nb * n_grains, -1, np.int64)
    for i in range(n_grains):
        for k in range(nb):
            c = nb * i + k
            q = indptr[c]
            diag_ptr[i, k] = q
            for l in range(k, nb):
                indices[q] = nb * i + l
                q += 1
            for p in range(first[i], first[i + 1]):
                j = pj[p]
                pair_ptr[p, k] = q
                for l in range(nb):
                    indices[q] = nb * j + l
                    q += 1
            if pressure:
                eps_ptr[c] = q
                indices[q] = nb * n_grains
                q += 1
    if pressure:
        indices[nnz - 1] = nb * n_grains
    return indptr, indices, diag_ptr, pair_ptr, eps_ptr


@njit(cache=True)
def assemble(nnz, n_grains, pressure, pi, pj, r, gap, R, nrm, diag_ptr, pair_ptr, eps_ptr,
             drag, kn, gamma_dot, P_omega, gauge, f_ext):
    """Lower-triangle data (nnz,) of Xi and the right-hand side b (ndof,); contact forces (M,).

    drag : (N,) one-body drag coefficients (zeros when off); gauge : pin grain 0 (Vt = 0);
    f_ext : (N, 3) external forces on the grains; P_omega = P * Omega."""
    m = pi.shape[0]
    ndof = 3 * n_grains + (1 if pressure else 0)
    data = np.zeros(nnz)
    b = np.zeros(ndof)
    fc = np.zeros(m)
    eps_diag = 0.0
    e = 3 * n_grains
    for p in range(m):
        i = pi[p]
        j = pj[p]
        y = r[p, 1]
        f = kn * (-gap[p]) if gap[p] < 0.0 else 0.0
        fc[p] = f
        use_i = not (gauge and i == 0)
        use_j = not (gauge and j == 0)
        for k in range(3):
            # diagonal blocks (lower part)
            if use_i:
                q = diag_ptr[i, k]
                for l in range(k, 3):
                    data[q] += R[p, l, k]
                    q += 1
            if use_j:
                q = diag_ptr[j, k]
                for l in range(k, 3):
                    data[q] += R[p, l, k]
                    q += 1
            if use_i and use_j:
                q = pair_ptr[p, k]
                for l in range(3):
                    data[q + l] -= R[p, l, k]
            if pressure:
                if use_i:
                    data[eps_ptr[3 * i + k]] += y * R[p, 1, k]
                if use_j:
                    data[eps_ptr[3 * j + k]] -= y * R[p, 1, k]
            shear_k = gamma_dot * y * R[p, k, 0]
            if use_i:
                b[3 * i + k] += shear_k - f * nrm[p, k]
            if use_j:
                b[3 * j + k] += -shear_k + f * nrm[p, k]
        if pressure:
            eps_diag += y * y * R[p, 1, 1]
            b[e] += gamma_dot * y * y * R[p, 1, 0] - f * y * nrm[p, 1]
    for i in range(n_grains):
        for k in range(3):
            q = diag_ptr[i, k]
            if gauge and i == 0:
                data[q] = 1.0
            else:
                data[q] += drag[i]
                b[3 * i + k] += f_ext[i, k]
    if pressure:
        data[nnz - 1] = eps_diag
        b[e] += P_omega
    return data, b, fc


@njit(cache=True)
def sym_matvec(indptr, indices, data, x, out):
    """out = A x for symmetric A stored as its lower triangle (CSC)."""
    n = indptr.shape[0] - 1
    for c in range(n):
        out[c] = 0.0
    for c in range(n):
        xc = x[c]
        acc = 0.0
        for q in range(indptr[c], indptr[c + 1]):
            rr = indices[q]
            v = data[q]
            out[rr] += v * xc
            if rr != c:
                acc += v * x[rr]
        out[c] += acc


@njit(cache=True)
def pair_forces(pi, pj, r, R, nrm, fc, vt, gamma_dot, epsdot):
    """Force on j by i (M, 3): hydrodynamic R dV and contact f_c n; and the split."""
    m = pi.shape[0]
    fh = np.empty((m, 3))
    fcont = np.empty((m, 3))
    for p in range(m):
        i = pi[p]
        j = pj[p]
        y = r[p, 1]
        dv0 = vt[i, 0] - vt[j, 0] - gamma_dot * y
        dv1 = vt[i, 1] - vt[j, 1] + epsdot * y
        dv2 = vt[i, 2] - vt[j, 2]
        for a in range(3):
            fh[p, a] = R[p, a, 0] * dv0 + R[p, a, 1] * dv1 + R[p, a, 2] * dv2
            fcont[p, a] = fc[p] * nrm[p, a]
    return fh, fcont


@njit(cache=True, inline="always")
def _xi_and_normal_change(d0, d1, d2, n0, n1, n2, g, gmin, dmean):
    """Relative change of xi_N and change of the normal for a relative displacement (or
    velocity) d of pair ij with normal n and gap g: (|n . d| / g_eff, |d_t| / |r|), g_eff = g
    above g_min and 2 g_min - g on the tangent line (so that the first is |d xi_N| / xi_N
    to first order), |r| = g + dmean (SPEC §2.4)."""
    dn = d0 * n0 + d1 * n1 + d2 * n2
    geff = g if g > gmin else 2.0 * gmin - g
    t0 = d0 - dn * n0
    t1 = d1 - dn * n1
    t2 = d2 - dn * n2
    return abs(dn) / geff, np.sqrt(t0 * t0 + t1 * t1 + t2 * t2) / (g + dmean)


@njit(cache=True)
def pair_rates(pi, pj, r, gap, diam, nrm, vt, gamma_dot, epsdot, g_min, g_max):
    """Largest relative rates of xi_N and of n among pairs within the cutoff (SPEC §2.4).

    Returns (max |d xi_N/dt| / xi_N, max |dn/dt|), both in 1/time."""
    m = pi.shape[0]
    rx = 0.0
    rn = 0.0
    for p in range(m):
        i = pi[p]
        j = pj[p]
        dmean = 0.5 * (diam[i] + diam[j])
        g = gap[p]
        if g > g_max * dmean:
            continue
        y = r[p, 1]
        # relative velocity of j with respect to i
        w0 = vt[j, 0] - vt[i, 0] + gamma_dot * y
        w1 = vt[j, 1] - vt[i, 1] - epsdot * y
        w2 = vt[j, 2] - vt[i, 2]
        rate, rate_n = _xi_and_normal_change(w0, w1, w2, nrm[p, 0], nrm[p, 1], nrm[p, 2], g,
                                             g_min * dmean, dmean)
        if rate > rx:
            rx = rate
        if rate_n > rn:
            rn = rate_n
    return rx, rn


@njit(cache=True)
def step_error(pi, pj, r1, gap1, nrm1, r2, diam, vt1, e1, vt2, e2, gamma_dot, dt, g_min, g_max):
    """Predictor-corrector discrepancy of one trapezoidal step, per pair (SPEC §2.4 rule).

    The Euler predictor moves pair ij by dt w1, the trapezoidal corrector by dt (w1 + w2)/2
    (w = relative velocity of j with respect to i at t, resp. at the predicted state), so
    they differ by delta = dt (w2 - w1) / 2. Returns the largest relative discrepancy of
    xi_N, ``|n . delta| / g_eff`` (g_eff = g above g_min, 2 g_min - g on the tangent line,
    so that it is |d xi_N| / xi_N to first order), and of the normal, ``|delta_t| / |r|``,
    among the pairs within the cutoff at t."""
    m = pi.shape[0]
    ex = 0.0
    en = 0.0
    for p in range(m):
        i = pi[p]
        j = pj[p]
        dmean = 0.5 * (diam[i] + diam[j])
        g = gap1[p]
        if g > g_max * dmean:
            continue
        y1 = r1[p, 1]
        y2 = r2[p, 1]
        d0 = 0.5 * dt * ((vt2[j, 0] - vt2[i, 0] + gamma_dot * y2) - (vt1[j, 0] - vt1[i, 0] + gamma_dot * y1))
        d1 = 0.5 * dt * ((vt2[j, 1] - vt2[i, 1] - e2 * y2) - (vt1[j, 1] - vt1[i, 1] - e1 * y1))
        d2 = 0.5 * dt * ((vt2[j, 2] - vt2[i, 2]) - (vt1[j, 2] - vt1[i, 2]))
        x, xn = _xi_and_normal_change(d0, d1, d2, nrm1[p, 0], nrm1[p, 1], nrm1[p, 2], g,
                                      g_min * dmean, dmean)
        if x > ex:
            ex = x
        if xn > en:
            en = xn
    return ex, en


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
