"""Liquid measurements under liquid migration (SPEC §1.11, docs/migration.md): bridge- and
film-volume distributions, the liquid content profile w(x2) across the cell, its spread,
w inside and outside the shear band, and the saturation from the actual volumes.

Works on a :class:`wetshear.measure.configuration.Configuration` that carries
``film_volumes`` (N,) and ``pairs.bridge_volume`` (M,) (a^3); a configuration without
them (constant-V runs) gives no liquid measurement (:func:`liquid_scalars` and
:func:`liquid_microstructure` return ``{}``).

Definitions
-----------
* Liquid of a grain: its film plus half of each of its bridges.
* Liquid content of a slice: ``w = liquid volume / solid volume`` in the slice, each grain's
  liquid and solid volume shared between the slices its sphere overlaps in proportion to
  the volume inside each (the weights of the solid-fraction profile, T2.3,
  :func:`wetshear.measure.localization.slice_sums`). ``w_profile`` on the localization
  profiles' slices (0.01 L2), normalised by the cell's mean w (1 where the liquid follows
  the solid).
* ``w_spread``: the standard deviation of w / <w> over ``COARSE_SLICES`` slices of 0.1 L2
  (the 0.01 L2 slices hold a few grains each at N = 4000; their spread would measure the
  grain count noise, not migration). ``w_band`` / ``w_outside``: w / <w> in the coarse
  slices whose local shear rate (centred difference of the coarse velocity profile, the
  Lees–Edwards jump of 1 added across the boundary) exceeds the mean rate, and in the
  others; ``band_fraction`` the fraction of slices in the band (NaN and 0 where no slice
  exceeds it).
* ``S_w_bridges`` = bridge liquid / pore volume, ``S_w_liquid`` = all liquid / pore volume
  (pore volume = Omega - solid volume): the saturation from the actual volumes (the
  ``S_w`` column is T2.2's, from z, Phi and the run's V).
* ``bridge_volume_pdf``: pdf of V_b / V_max over the bridges (bins ``VOLUME_EDGES``);
  ``film_pdf``: pdf of v_i / V_max over the grains (bins ``FILM_EDGES``, films beyond the
  last edge counted in the last bin); ``bridge_volume_mean`` (V_max), ``film_mean``
  (V_max), ``dry_grains`` (fraction of grains without film).
"""

from __future__ import annotations

import numpy as np

from wetshear.measure.localization import N_SLICES, profiles, slice_centres, slice_sums

COARSE_SLICES = 10
VOLUME_EDGES = np.linspace(0.0, 1.0, 21)
FILM_EDGES = np.linspace(0.0, 4.0, 41)

SHAPES = {"w_profile": (N_SLICES,), "bridge_volume_pdf": (len(VOLUME_EDGES) - 1,),
          "film_pdf": (len(FILM_EDGES) - 1,)}


def has_liquid(config) -> bool:
    return getattr(config, "film_volumes", None) is not None \
        and getattr(config.pairs, "bridge_volume", None) is not None


def grain_liquid(config) -> np.ndarray:
    """(N,) liquid of each grain (a^3): its film plus half of each of its bridges."""
    p = config.pairs
    out = np.array(config.film_volumes, float)
    half = 0.5 * np.asarray(p.bridge_volume, float)
    np.add.at(out, np.asarray(p.i), half)
    np.add.at(out, np.asarray(p.j), half)
    return out


def _slice_liquid(config, n_slices):
    """(liquid (n,), solid volume (n,)) per slice along 2."""
    radius = 0.5 * np.asarray(config.diameters, float)
    vol = 4.0 / 3.0 * np.pi * radius**3
    x2 = np.ascontiguousarray(np.asarray(config.positions, float)[:, 1])
    liquid, _, solid = slice_sums(x2, radius, grain_liquid(config) / vol, np.zeros(len(x2)),
                                  0.0, float(config.box[1]), int(n_slices))
    return liquid, solid


def _band(config, n_slices):
    """(n_slices,) bool: slices whose local shear rate exceeds the mean one."""
    u = profiles(config.positions, config.velocities, config.diameters, config.masses,
                 config.box, config.shear_rate, n_slices)["velocity_profile"]
    up = np.roll(u, -1)
    up[-1] += 1.0  # the upper image moves by gamma_dot L2: u jumps by 1 across the boundary
    um = np.roll(u, 1)
    um[0] -= 1.0
    rate = (up - um) * n_slices / 2.0  # du/ds, 1 on average
    return rate > 1.0


def liquid_scalars(config) -> dict[str, float]:
    """Per-sample liquid scalars (module docstring); ``{}`` without liquid volumes."""
    if not has_liquid(config):
        return {}
    p = config.pairs
    vmax = float(config.parameters.get("V_max", config.parameters.get("V", 1.0)))
    film = np.asarray(config.film_volumes, float)
    bv = np.asarray(p.bridge_volume, float)
    bv = bv[bv > 0]
    solid_total = float(np.pi / 6.0 * np.sum(np.asarray(config.diameters, float) ** 3))
    pores = config.volume - solid_total
    liquid_total = float(film.sum() + bv.sum())
    liq, solid = _slice_liquid(config, COARSE_SLICES)
    w_mean = liquid_total / solid_total
    with np.errstate(invalid="ignore", divide="ignore"):
        w = liq / solid / w_mean
    band = _band(config, COARSE_SLICES)
    out = {
        "S_w_bridges": float(bv.sum()) / pores,
        "S_w_liquid": liquid_total / pores,
        "liquid_total": liquid_total,
        "bridge_volume_mean": float(bv.mean()) / vmax if len(bv) else np.nan,
        "film_mean": float(film.mean()) / vmax,
        "dry_grains": float(np.mean(film <= 0.0)),
        "w_spread": float(np.std(w)),
        "band_fraction": float(band.mean()),
    }
    with np.errstate(invalid="ignore", divide="ignore"):
        out["w_band"] = float(liq[band].sum() / solid[band].sum() / w_mean) if band.any() else np.nan
        out["w_outside"] = float(liq[~band].sum() / solid[~band].sum() / w_mean) \
            if (~band).any() else np.nan
    return out


def liquid_microstructure(config) -> dict[str, np.ndarray]:
    """Liquid arrays of :data:`SHAPES` (module docstring); ``{}`` without liquid volumes."""
    if not has_liquid(config):
        return {}
    vmax = float(config.parameters.get("V_max", config.parameters.get("V", 1.0)))
    bv = np.asarray(config.pairs.bridge_volume, float)
    bv = bv[bv > 0] / vmax
    film = np.minimum(np.asarray(config.film_volumes, float) / vmax, FILM_EDGES[-1])
    liq, solid = _slice_liquid(config, N_SLICES)
    solid_total = float(np.pi / 6.0 * np.sum(np.asarray(config.diameters, float) ** 3))
    w_mean = float(np.sum(config.film_volumes) + np.sum(config.pairs.bridge_volume)) / solid_total
    with np.errstate(invalid="ignore", divide="ignore"):
        w = liq / solid / w_mean
    out = {
        "w_profile": w,
        "bridge_volume_pdf": np.histogram(bv, VOLUME_EDGES, density=True)[0] if len(bv)
        else np.full(len(VOLUME_EDGES) - 1, np.nan),
        "film_pdf": np.histogram(film, FILM_EDGES, density=True)[0],
    }
    return {k: np.asarray(v, np.float64) for k, v in out.items()}


def liquid_coords() -> dict[str, dict[str, np.ndarray]]:
    """Coordinates (bin centres) of the arrays of :func:`liquid_microstructure`."""
    return {"w_profile": {"x2_over_L2": slice_centres(N_SLICES)},
            "bridge_volume_pdf": {"bridge_volume_over_V_max": 0.5 * (VOLUME_EDGES[1:] + VOLUME_EDGES[:-1])},
            "film_pdf": {"film_over_V_max": 0.5 * (FILM_EDGES[1:] + FILM_EDGES[:-1])}}
