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
    "z_plus": ("1", "bonds with repulsive normal force per grain"),
    "z_minus": ("1", "bonds with attractive normal force per grain"),
    "rattlers": ("1", "fraction of rattlers (grains without any contact)"),
    "F12_c": ("1", "contact fabric F_12 (T1.19)"),
    "F11_c": ("1", "contact fabric F_11"),
    "F22_c": ("1", "contact fabric F_22"),
    "F33_c": ("1", "contact fabric F_33"),
    "F12_d": ("1", "distant-bridge fabric F_12"),
    "F11_d": ("1", "distant-bridge fabric F_11"),
    "F22_d": ("1", "distant-bridge fabric F_22"),
    "F33_d": ("1", "distant-bridge fabric F_33"),
    "S_w": ("1", "saturation 3 z Phi V / (pi (1 - Phi) a^3) (T2.2)"),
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
    "Delta": ("a", "Lees-Edwards image shift (wrapped to [0, L1))"),
    "sigma_11": ("P", "stress sigma_11"),
    "sigma_22": ("P", "stress sigma_22"),
    "sigma_33": ("P", "stress sigma_33"),
    "sigma_12": ("P", "shear stress sigma_12 (symmetric part)"),
    "contact_age_mean": ("1", "mean contact age in strain units"),
    "bridge_age_mean": ("1", "mean bridge age in strain units"),
    "eta_r": ("1", "relative viscosity sigma_12/(eta0 gamma_dot) (T1.67)"),
}


def describe(name: str) -> tuple[str, str]:
    """(units, long_name) of a column; stress-like component names ``sigma*`` default to P."""
    if name in SCALARS:
        return SCALARS[name]
    if name.startswith(("sigma", "pressure")) and not name.endswith("share"):
        return "P", name
    return "", name
