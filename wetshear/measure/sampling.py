"""The two entry points an engine calls at its sampling triggers.

* :func:`scalar_measures` — cheap per-sample scalars that get blocking error bars in the
  dataset (time-series columns, named as the dataset variables of PRODUCT.md).
* :func:`microstructure_measures` — fixed-shape arrays sampled at the coarser
  microstructure interval; shapes in :data:`MICROSTRUCTURE_SHAPES`, coordinates from
  :func:`microstructure_coords` (used by ``statistics.steady.summarize``).

Both work on a :class:`wetshear.measure.configuration.Configuration` only (a saved one as
well as a live one). The stress tensor itself (mu, N1, N2, sigma22_over_P) is the engine's
``sample()``; here only its shares are added.
"""

from __future__ import annotations

import numpy as np

from wetshear.measure.ages import AGE_EDGES, age_histograms
from wetshear.measure.blocksum import BLOCK, fabric_sums
from wetshear.measure.clusters import LOG_SIZE_EDGES, TAU_CL, Clusters
from wetshear.measure.coordination import Z_OF_H_GRID, Coordination, coordination, saturation
from wetshear.measure.distributions import COORD_NAMES, EDGES, distributions
from wetshear.measure.fabric import Fabric, fabric_tensor
from wetshear.measure.liquid import liquid_coords, liquid_microstructure, liquid_scalars
from wetshear.measure.localization import N_SLICES, Localization, slice_centres
from wetshear.measure.micromechanics import micromechanics
from wetshear.measure.order import bond_order
from wetshear.measure.stress import Stress

_AXES = ("1", "2", "3")


def scalar_measures(config, stress: Stress | None = None) -> dict[str, float]:
    """Per-sample scalars (dimensionless).

    Keys: ``z_c, z_d, z, z_plus, z_minus, rattlers`` (coordination module), fabric
    components ``F11_c, F22_c, F33_c, F12_c`` and ``F11_d, F22_d, F33_d, F12_d``
    (NaN without bonds of that kind), ``S_w`` (T2.2), ``Delta_loc`` (T2.9 from the
    velocity profile), ``sigma12_<part>_share`` for the parts of
    :mod:`wetshear.measure.stress` (from ``stress`` when the caller computed it already).
    """
    out = coordination(config)
    p = config.pairs
    contact = np.asarray(p.contact, bool)
    distant = np.asarray(p.bridge, bool) & ~contact
    n = p.normal if len(p.i) else np.zeros((0, 3))
    # both fabrics in one parallel pass over fixed blocks of pairs (thread-count
    # independent bits, wetshear.measure.blocksum; the blocks run over all pairs, so the
    # last bits may differ from fabric_tensor of the selected normals)
    sums, counts = fabric_sums(np.ascontiguousarray(n, float), contact, distant, BLOCK)
    for q, suffix in enumerate(("c", "d")):
        F = sums[q] / counts[q] if counts[q] else np.full((3, 3), np.nan)
        for a, b in ((0, 0), (1, 1), (2, 2), (0, 1)):
            out[f"F{a + 1}{b + 1}_{suffix}"] = float(F[a, b])
    V = config.parameters.get("V")
    out["S_w"] = saturation(out["z"], config.solid_fraction, None if V is None else float(V),
                            float(np.mean(config.diameters)))
    out["Delta_loc"] = float(Localization().compute(config).delta)
    out.update((stress or Stress().compute(config)).shares())
    out.update(liquid_scalars(config))  # liquid migration only (measure/liquid.py)
    return {k: float(v) for k, v in out.items()}


MICROSTRUCTURE_SHAPES = {
    "velocity_profile": (N_SLICES,),
    "solid_fraction_profile": (N_SLICES,),
    "z_of_h": (len(Z_OF_H_GRID),),
    "bridged_fraction": (),
    **{f"{t}_{s}": (3, 3) for t in ("fabric", "force_anisotropy", "length_anisotropy")
       for s in ("c", "d")},
    "mean_force_c": (), "mean_force_d": (), "mean_length_d": (),
    "sigma12_Nc_direct": (), "sigma12_Nc_estimate": (),
    "sigma12_d_direct": (), "sigma12_d_estimate": (),
    "sigma12_Nc_estimate_moment": (), "sigma12_d_estimate_moment": (),
    "N1_c_direct": (), "N1_c_estimate": (),
    "sigma_diag_Nc_direct": (3,), "sigma_diag_Nc_estimate": (3,),
    "pressure_direct": (), "pressure_pairs": (), "pressure_identity": (), "pressure_T219": (),
    **{k: (len(e) - 1,) for k, e in EDGES.items()},
    "contact_age_hist": (len(AGE_EDGES) - 1,), "bridge_age_hist": (len(AGE_EDGES) - 1,),
    "contact_age_mean": (), "bridge_age_mean": (),
    "cluster_size_hist": (len(TAU_CL), len(LOG_SIZE_EDGES) - 1),
    "cluster_mass_size": (len(TAU_CL),),
    "Q6": (),
}


def microstructure_measures(config) -> dict[str, np.ndarray]:
    """Fixed-shape microstructure arrays of one configuration (float64).

    Shapes: :data:`MICROSTRUCTURE_SHAPES`; coordinates: :func:`microstructure_coords`.
    Contents: profiles u = v1/(gamma_dot L2) and Phi(x2/L2) (T2.3); z(h) on gaps h/a;
    ``bridged_fraction`` = z_d/(z(D0) - z_c); fabric and anisotropy tensors (contacts
    ``_c``, distant bridges ``_d``); mean normal force and distant branch length; the
    micro-mechanical estimates with their direct values (stress units, T2.19, T2.25–2.27);
    force/deflection/gap pdfs; age histograms (counts per grain) and mean ages (strain
    units); cluster-size histograms (per tau_cl, counts) and <S>_m (T2.28); the global
    bond-order parameter Q6 (:mod:`wetshear.measure.order`: ordering under shear).
    """
    loc = Localization().compute(config)
    coord = Coordination().compute(config)
    fab = Fabric().compute(config)
    out: dict[str, np.ndarray] = {
        "velocity_profile": loc.velocity_profile,
        "solid_fraction_profile": loc.solid_fraction_profile,
        "z_of_h": coord.z_of_h,
        "bridged_fraction": coord.bridged_fraction,
    }
    for s in ("c", "d"):
        out[f"fabric_{s}"] = getattr(fab, f"fabric_{s}")
        out[f"force_anisotropy_{s}"] = getattr(fab, f"force_{s}")
        out[f"length_anisotropy_{s}"] = getattr(fab, f"length_{s}")
    out["mean_force_c"] = fab.mean_force_c
    out["mean_force_d"] = fab.mean_force_d
    out["mean_length_d"] = fab.mean_length_d
    out.update(micromechanics(config))
    out.update(distributions(config))
    ages = age_histograms(config)
    out.update(ages)
    cl = Clusters().compute(config)
    out["cluster_size_hist"] = cl.size_histogram
    out["cluster_mass_size"] = cl.mass_averaged_size
    out["Q6"] = bond_order(config)
    res = {k: np.asarray(v, dtype=np.float64) for k, v in out.items()}
    for k, shape in MICROSTRUCTURE_SHAPES.items():
        assert res[k].shape == shape, (k, res[k].shape, shape)
    # liquid migration only: bridge/film volume pdfs, w(x2) (measure/liquid.py)
    res.update(liquid_microstructure(config))
    return res


def microstructure_coords() -> dict[str, dict[str, np.ndarray]]:
    """{name: {dimension: coordinate values}} for the arrays of
    :func:`microstructure_measures` (bin centres; tensors get ``a``/``b`` axis labels)."""
    s = slice_centres(N_SLICES)
    age = 0.5 * (AGE_EDGES[1:] + AGE_EDGES[:-1])
    logs = 0.5 * (LOG_SIZE_EDGES[1:] + LOG_SIZE_EDGES[:-1])
    out = {"velocity_profile": {"x2_over_L2": s}, "solid_fraction_profile": {"x2_over_L2": s},
           "z_of_h": {"h_over_a": Z_OF_H_GRID},
           "contact_age_hist": {"age_strain": age}, "bridge_age_hist": {"age_strain": age},
           "cluster_size_hist": {"tau_cl": np.array(TAU_CL), "log10_size": logs},
           "cluster_mass_size": {"tau_cl": np.array(TAU_CL)},
           "sigma_diag_Nc_direct": {"a": np.array([1, 2, 3])},
           "sigma_diag_Nc_estimate": {"a": np.array([1, 2, 3])}}
    for k, e in EDGES.items():
        out[k] = {COORD_NAMES[k]: 0.5 * (e[1:] + e[:-1])}
    out.update(liquid_coords())
    for k, shape in MICROSTRUCTURE_SHAPES.items():
        if shape == (3, 3):
            out[k] = {"a": np.array([1, 2, 3]), "b": np.array([1, 2, 3])}
    return out


def suspension_scalar_measures(config, g_max: float = 0.1) -> dict[str, float]:
    """Per-sample scalars of SPEC §2.6 for the suspension engine (dimensionless).

    ``z_c`` (contacts per grain), ``z`` (neighbours with gap below ``g_max`` a, from the
    positions), fabric components ``F11/F22/F33/F12`` over contacts (``_c``) and over all
    pairs within ``g_max`` (``_near``), and ``sigma12_contact_share`` = the share of the
    contact springs (``force_normal_elastic``) in sigma_12.
    """
    from wetshear.measure.coordination import neighbour_gaps

    a = float(np.mean(config.diameters))
    N = len(config.diameters)
    p = config.pairs
    contact = np.asarray(p.contact, bool)
    i, j, gap = neighbour_gaps(config, g_max * a)
    out = {"z_c": 2.0 * contact.sum() / N, "z": 2.0 * len(gap) / N}
    n = p.normal if len(p.i) else np.zeros((0, 3))
    near = np.asarray(p.gap, float) < g_max * a
    for suffix, sel in (("c", contact), ("near", near)):
        F = fabric_tensor(n[sel])
        for x, y in ((0, 0), (1, 1), (2, 2), (0, 1)):
            out[f"F{x + 1}{y + 1}_{suffix}"] = float(F[x, y])
    out["sigma12_contact_share"] = Stress().compute(config).shares()["sigma12_normal_elastic_share"]
    return {k: float(v) for k, v in out.items()}
