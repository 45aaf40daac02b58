"""Liquid measurements of liquid migration (measure/liquid.py) on hand-made configurations."""

from __future__ import annotations

import numpy as np

from tests.measure.helpers import random_configuration
from wetshear.measure.liquid import grain_liquid, liquid_microstructure, liquid_scalars


def _wet(config, film, bridge_volume):
    config.film_volumes = np.asarray(film, float)
    config.pairs.bridge_volume = np.where(config.pairs.bridge, bridge_volume, 0.0)
    config.parameters["V_max"] = 1e-3
    return config


def test_no_liquid_volumes_no_liquid_measurement():
    c = random_configuration(N=60, seed=1)
    assert liquid_scalars(c) == {} and liquid_microstructure(c) == {}


def test_saturations_pdfs_and_grain_liquid_from_the_actual_volumes():
    c = _wet(random_configuration(N=300, seed=2), np.full(300, 2e-3), 0.5e-3)
    nb = int(c.pairs.bridge.sum())
    pores = c.volume - 300 * np.pi / 6
    out = liquid_scalars(c)
    assert np.isclose(out["S_w_bridges"], nb * 0.5e-3 / pores)
    assert np.isclose(out["S_w_liquid"], (nb * 0.5e-3 + 300 * 2e-3) / pores)
    assert np.isclose(out["bridge_volume_mean"], 0.5) and np.isclose(out["film_mean"], 2.0)
    # each grain: its film and half of each of its bridges; the sum is all the liquid
    g = grain_liquid(c)
    assert np.isclose(g.sum(), 300 * 2e-3 + nb * 0.5e-3)
    m = liquid_microstructure(c)
    pdf = m["bridge_volume_pdf"]
    assert np.isclose(pdf.sum() * 0.05, 1.0) and pdf[10] > 0 and pdf[:9].sum() == 0  # V/V_max = 0.5
    assert np.isclose(m["film_pdf"].sum() * 0.1, 1.0)
    # liquid spread like the solid: w/<w> ~ 1 in every coarse slice
    assert out["w_spread"] < 0.1


def test_liquid_content_profile_sees_liquid_moved_to_one_half_of_the_cell():
    c = random_configuration(N=400, seed=3, F0=0.0)  # no bridges: films only
    upper = c.positions[:, 1] > 0.5 * c.box[1]
    c = _wet(c, np.where(upper, 2e-3, 0.0), 0.0)
    w = liquid_microstructure(c)["w_profile"]
    s = (np.arange(100) + 0.5) / 100
    assert np.nanmean(w[s > 0.6]) > 1.8 and np.nanmean(w[s < 0.4]) < 0.1
    assert liquid_scalars(c)["w_spread"] > 0.8
