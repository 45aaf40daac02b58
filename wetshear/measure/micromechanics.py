"""Micro-mechanical stress estimates, first order in the anisotropies (SPEC §1.8,
T2.19, T2.25–2.27), next to the direct values they approximate.

With a the mean diameter, n = N/Omega and ``3 Phi z/(pi a^2) = n z a / 2``:
* T2.25 ``sigma_12^{N,c} ≈ (3 Phi z_c/(pi a^2)) <F^{N,c}> [F_12^c + 𝓕_12^c]``;
  direct: ``(1/Omega) Σ_contacts (F.n) n_1 r_2`` (normal part of the contact stress);
* T2.26 ``sigma_12^d ≈ (3 Phi z_d l0/(pi a^2)) <F^{N,d}> [F_12^d + 𝓕_12^d + 𝓛_12^d]``,
  l0 = <l_d>/a; direct: the distant-bridge stress (central forces);
* T2.27 ``N1^c ≈ (3 Phi z_c/(pi a^2)) <F^{N,c}> [(F_11^c - F_22^c) + (𝓕_11^c - 𝓕_22^c)]``;
* diagonal ``sigma_aa^{N,c} ≈ (n z_c a/2) <F^{N,c}> [1/3 + (F_aa^c - 1/3) + (𝓕_aa^c - 1/3)]``;
* T2.19 ``𝒫 ≈ (Phi z/(pi a^2)) <F^N> + (Phi z_d/(pi a^3)) <F^{N,d} g>``.
  The pair part of the pressure is exactly ``(Phi/(pi a^3)) z <F^N l>`` (tangential
  forces are normal to the branch and do not enter the trace); T2.19 writes l = a + g and
  drops the contact deflections (g = -h, h ~ 1e-3 a). ``pressure_identity`` keeps them
  (exact, monodisperse), ``pressure_T219`` is the formula as printed.
"""

from __future__ import annotations

import numpy as np

from wetshear.measure.coordination import bond_normal_force, coordination
from wetshear.measure.fabric import Fabric
from wetshear.measure.stress import Stress, pair_stress


def micromechanics(config, *, method: str = "binned") -> dict[str, np.ndarray | float]:
    """Direct and estimated stresses (module docstring); stress units.

    Returns
    -------
    dict with floats ``sigma12_Nc_direct``, ``sigma12_Nc_estimate``, ``sigma12_d_direct``,
    ``sigma12_d_estimate``, ``sigma12_Nc_estimate_moment``, ``sigma12_d_estimate_moment``,
    ``N1_c_direct``, ``N1_c_estimate``, ``pressure_direct``
    (tr sigma / 3, kinetic included), ``pressure_pairs`` (pair part), ``pressure_identity``,
    ``pressure_T219``, and (3,) arrays ``sigma_diag_Nc_direct``, ``sigma_diag_Nc_estimate``.
    """
    p = config.pairs
    a = float(np.mean(config.diameters))
    Phi = config.solid_fraction
    V = config.volume
    zc = coordination(config)
    fab = Fabric(method).compute(config)
    contact = np.asarray(p.contact, bool)
    distant = np.asarray(p.bridge, bool) & ~contact
    n = p.normal if len(p.i) else np.zeros((0, 3))
    fn = bond_normal_force(p)
    sig_nc = pair_stress(fn[contact, None] * n[contact], p.branch[contact], V)
    sig_d = pair_stress(p.force[distant], p.branch[distant], V)
    pref_c = 3.0 * Phi * zc["z_c"] / (np.pi * a**2) * fab.mean_force_c
    Fc, Kc = fab.fabric_c, fab.force_c
    l0 = fab.mean_length_d / a
    pref_d = 3.0 * Phi * zc["z_d"] * l0 / (np.pi * a**2) * fab.mean_force_d
    est_d = pref_d * (fab.fabric_d[0, 1] + fab.force_d[0, 1] + fab.length_d[0, 1]) \
        if distant.any() else 0.0
    fab1 = Fabric("moment").compute(config)
    Kc1 = fab1.force_c
    est_d1 = pref_d * (fab1.fabric_d[0, 1] + fab1.force_d[0, 1] + fab1.length_d[0, 1]) \
        if distant.any() else 0.0
    st = Stress().compute(config)
    bond = contact | distant
    length = np.linalg.norm(p.branch, axis=1) if len(p.i) else np.zeros(0)
    gap = np.asarray(p.gap, float)
    z = zc["z"]
    mean_fn = float(np.mean(fn[bond])) if bond.any() else 0.0
    fg_d = float(np.mean(fn[distant] * gap[distant])) if distant.any() else 0.0
    fg_c = float(np.mean(fn[contact] * gap[contact])) if contact.any() else 0.0
    pairs_p = float(np.sum(fn[bond] * length[bond]) / (3.0 * V))
    return {
        "sigma12_Nc_direct": float(0.5 * (sig_nc[0, 1] + sig_nc[1, 0])),
        "sigma12_Nc_estimate": float(pref_c * (Fc[0, 1] + Kc[0, 1])) if contact.any() else 0.0,
        "sigma12_Nc_estimate_moment": float(pref_c * (Fc[0, 1] + Kc1[0, 1]))
        if contact.any() else 0.0,
        "sigma12_d_direct": float(0.5 * (sig_d[0, 1] + sig_d[1, 0])),
        "sigma12_d_estimate_moment": float(est_d1),
        "sigma12_d_estimate": float(est_d),
        "N1_c_direct": float(sig_nc[0, 0] - sig_nc[1, 1]),
        "N1_c_estimate": float(pref_c * ((Fc[0, 0] - Fc[1, 1]) + (Kc[0, 0] - Kc[1, 1])))
        if contact.any() else 0.0,
        "sigma_diag_Nc_direct": np.diag(sig_nc).copy(),
        "sigma_diag_Nc_estimate": pref_c * (1.0 / 3.0 + (np.diag(Fc) - 1.0 / 3.0)
                                            + (np.diag(Kc) - 1.0 / 3.0))
        if contact.any() else np.zeros(3),
        "pressure_direct": st.pressure,
        "pressure_pairs": pairs_p,
        "pressure_identity": float(Phi * z / (np.pi * a**2) * mean_fn
                                   + Phi / (np.pi * a**3) * (zc["z_d"] * fg_d + zc["z_c"] * fg_c)),
        "pressure_T219": float(Phi * z / (np.pi * a**2) * mean_fn
                               + Phi * zc["z_d"] / (np.pi * a**3) * fg_d),
    }
