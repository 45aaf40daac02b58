"""Names, units and long names of the measured quantities (the dataset vocabulary).

Every scalar column of a time series and every microstructure array is described here so
that ``result.json`` and the merged dataset carry ``units`` and ``long_name``. All values
are in the engine's reduced units (DEM: a = m = P = 1; suspension: a = eta0 = P = 1);
``"1"`` means dimensionless. Unknown names get ``units = ""`` and their own name.
"""

from __future__ import annotations

# name: (units, long_name)
SCALARS: dict[str, tuple[str, str]] = {
    "strain": ("1", "shear strain gamma"),
    "time": ("sqrt(m/(a P))", "simulated time"),
    "mu": ("1", "effective friction |sigma_12|/sigma_22 (T1.45)"),
    "Phi": ("1", "solid fraction"),
    "sigma22_over_P": ("1", "normal stress sigma_22 / P"),
    "sigma11": ("P", "stress sigma_11"),
    "sigma22": ("P", "stress sigma_22"),
    "sigma33": ("P", "stress sigma_33"),
    "sigma12": ("P", "shear stress sigma_12"),
    "pressure": ("P", "mean pressure tr(sigma)/3"),
    "N1": ("P", "first normal stress difference sigma_11 - sigma_22 (T2.16)"),
    "N2": ("P", "second normal stress difference sigma_22 - sigma_33 (T2.16)"),
    "z_c": ("1", "contacts per grain"),
    "z_d": ("1", "distant capillary bridges per grain"),
    "z": ("1", "interacting neighbours per grain z_c + z_d"),
    "z_plus": ("1", "contacts whose elastic repulsion exceeds the capillary force, per grain"),
    "z_minus": ("1", "distant bridges and capillary-dominated contacts, per grain"),
    "rattlers": ("1", "fraction of rattlers (grains carrying no force: no contact, no bridge)"),
    "F12_c": ("1", "contact fabric F_12 (T1.19)"),
    "F11_c": ("1", "contact fabric F_11"),
    "F22_c": ("1", "contact fabric F_22"),
    "F33_c": ("1", "contact fabric F_33"),
    "F12_d": ("1", "distant-bridge fabric F_12"),
    "F11_d": ("1", "distant-bridge fabric F_11"),
    "F22_d": ("1", "distant-bridge fabric F_22"),
    "F33_d": ("1", "distant-bridge fabric F_33"),
    "S_w": ("1", "saturation 3 z Phi V / (pi (1 - Phi) a^3) (T2.2)"),
    # liquid migration (measure/liquid.py)
    "S_w_bridges": ("1", "saturation from the bridge volumes: bridge liquid / pore volume"),
    "S_w_liquid": ("1", "saturation from all liquid (films + bridges) / pore volume"),
    "liquid_total": ("a^3", "total liquid, films + bridges"),
    "bridge_volume_mean": ("1", "mean bridge volume / V_max"),
    "film_mean": ("1", "mean film volume per grain / V_max"),
    "dry_grains": ("1", "fraction of grains without film"),
    "w_spread": ("1", "standard deviation of w/<w> over slices of 0.1 L2"),
    "w_band": ("1", "liquid content w/<w> in the sheared band (slices faster than the mean rate)"),
    "w_outside": ("1", "liquid content w/<w> outside the sheared band"),
    "band_fraction": ("1", "fraction of the 0.1 L2 slices in the sheared band"),
    "Delta_loc": ("1", "localization index Delta (T2.9)"),
    "Delta_mean": ("1", "time-averaged localization index <Delta>_t (T2.9)"),
    "H_over_L2": ("1", "equivalent shear band thickness H/L2 from Delta = (1-H/L2)^2 (T2.10)"),
    "sigma12_contact_share": ("1", "contact share of sigma_12"),
    "sigma12_distant_share": ("1", "distant-bridge share of sigma_12"),
    "sigma12_capillary_share": ("1", "capillary share of sigma_12"),
    "sigma12_tangential_share": ("1", "tangential-force share of sigma_12"),
    "sigma12_kinetic_share": ("1", "kinetic share of sigma_12"),
    "sigma12_normal_elastic_share": ("1", "normal elastic share of sigma_12"),
    "sigma12_normal_viscous_share": ("1", "normal viscous share of sigma_12"),
    "L2": ("a", "cell height L2"),
    "image_shift": ("a", "Lees-Edwards image shift Delta (wrapped to [0, L1))"),
    "sigma_11": ("P", "stress sigma_11"),
    "sigma_22": ("P", "stress sigma_22"),
    "sigma_33": ("P", "stress sigma_33"),
    "sigma_12": ("P", "shear stress sigma_12 (symmetric part)"),
    "contact_age_mean": ("1", "mean contact age in strain units"),
    "bridge_age_mean": ("1", "mean bridge age in strain units"),
    "eta_r": ("1", "relative viscosity -sigma_12/(eta0 gamma_dot) (T1.67; positive, sigma_12 < 0 in forward shear)"),
    "kappa0": ("1", "stiffness number at the capillary force scale kappa P*^(2/3) (T1.39)"),
    "I_a": ("1", "inertial number at the capillary force scale gamma_dot sqrt(m a/F0) (T1.40)"),
}


def describe(name: str) -> tuple[str, str]:
    """(units, long_name) of a column; stress-like component names ``sigma*`` default to P."""
    if name in SCALARS:
        return SCALARS[name]
    if name.startswith(("sigma", "pressure")) and not name.endswith("share"):
        return "P", name
    return "", name


# Microstructure arrays of wetshear.measure.sampling.microstructure_measures: (units, long_name).
MICROSTRUCTURE: dict[str, tuple[str, str]] = {
    "velocity_profile": ("1", "velocity profile v1/(gamma_dot L2) over slices of 0.01 L2 (T2.3)"),
    "solid_fraction_profile": ("1", "solid-fraction profile over slices of 0.01 L2 (T2.3)"),
    "z_of_h": ("1", "neighbours per grain with gap below h (cumulative)"),
    "bridged_fraction": ("1", "z_d / (z(D0) - z_c)"),
    "fabric_c": ("1", "contact fabric tensor F_ab (T1.19)"),
    "fabric_d": ("1", "distant-bridge fabric tensor F_ab (T1.19)"),
    "force_anisotropy_c": ("1", "contact force anisotropy tensor (Appendix A, binned)"),
    "force_anisotropy_d": ("1", "distant-bridge force anisotropy tensor (Appendix A, binned)"),
    "length_anisotropy_c": ("1", "contact branch-length anisotropy tensor (Appendix A)"),
    "length_anisotropy_d": ("1", "distant-bridge branch-length anisotropy tensor (Appendix A)"),
    "mean_force_c": ("P a^2", "mean normal contact force <F^N_c>"),
    "mean_force_d": ("P a^2", "mean normal distant-bridge force <F^N_d>"),
    "mean_length_d": ("a", "mean branch length of distant bridges"),
    "sigma12_Nc_direct": ("P", "normal contact part of sigma_12 (direct)"),
    "sigma12_Nc_estimate": ("P", "T2.25 estimate of sigma_12^{N,c} (binned anisotropy)"),
    "sigma12_Nc_estimate_moment": ("P", "T2.25 estimate of sigma_12^{N,c} (moment anisotropy)"),
    "sigma12_d_direct": ("P", "distant-bridge part of sigma_12 (direct)"),
    "sigma12_d_estimate": ("P", "T2.26 estimate of sigma_12^d (binned anisotropy)"),
    "sigma12_d_estimate_moment": ("P", "T2.26 estimate of sigma_12^d (moment anisotropy)"),
    "N1_c_direct": ("P", "normal contact part of N1 (direct)"),
    "N1_c_estimate": ("P", "T2.27 estimate of N1^c"),
    "sigma_diag_Nc_direct": ("P", "diagonal of the normal contact stress (direct)"),
    "sigma_diag_Nc_estimate": ("P", "estimated diagonal of the normal contact stress"),
    "pressure_direct": ("P", "pressure tr(sigma)/3"),
    "pressure_pairs": ("P", "pair part of the pressure"),
    "pressure_identity": ("P", "pair pressure from <F^N l> (exact identity)"),
    "pressure_T219": ("P", "pressure estimate T2.19"),
    "force_pdf_c_mean": ("1", "pdf of contact normal forces F/<F^N_c>"),
    "force_pdf_c_F0": ("1", "pdf of contact normal forces F/F0"),
    "force_pdf_d_F0": ("1", "pdf of distant-bridge forces F/F0"),
    "force_pdf_d_mean": ("1", "pdf of distant-bridge forces F/<F^N_d>"),
    "deflection_pdf": ("1", "pdf of log10(h/a) of contact deflections"),
    "gap_pdf": ("1", "pdf of gaps g/a of near pairs"),
    "contact_age_hist": ("1", "contacts per grain by age in strain units"),
    "bridge_age_hist": ("1", "bridges per grain by age in strain units"),
    "contact_age_mean": ("1", "mean contact age in strain units"),
    "bridge_age_mean": ("1", "mean bridge age in strain units"),
    "cluster_size_hist": ("1", "clusters per log10(size) bin of width 1/4, per tau_cl"),
    "cluster_mass_size": ("1", "mass-averaged cluster size <S>_m (T2.28) per tau_cl"),
    "Q6": ("1", "global bond-order parameter Q6 of the bonds with gap < 0.3 a (fcc 0.575, "
                "hcp 0.485, disordered ~0)"),
    # liquid migration (measure/liquid.py)
    "w_profile": ("1", "liquid content w/<w> (liquid / solid volume) over slices of 0.01 L2"),
    "bridge_volume_pdf": ("1", "pdf of bridge volumes V_b/V_max"),
    "film_pdf": ("1", "pdf of film volumes v/V_max (last bin: all beyond)"),
}


def describe_microstructure(name: str) -> tuple[str, str]:
    """(units, long_name) of a microstructure array ("" and the name when unknown)."""
    return MICROSTRUCTURE.get(name, ("", name))
