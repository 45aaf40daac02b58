"""The engine entry points: fixed shapes, round trip through a saved configuration, and the
steady-state summary of stacked microstructure samples."""

from __future__ import annotations

import json

import numpy as np

from wetshear.measure.configuration import Configuration
from wetshear.measure.sampling import (
    MICROSTRUCTURE_SHAPES,
    microstructure_coords,
    microstructure_measures,
    scalar_measures,
)
from wetshear.statistics.steady import summarize

from .helpers import random_configuration

SCALARS = {"z_c", "z_d", "z_plus", "z_minus", "rattlers", "F12_c", "F12_d", "F11_c", "F22_c",
           "F33_c", "S_w", "Delta_loc", "sigma12_contact_share", "sigma12_distant_share",
           "sigma12_capillary_share", "sigma12_tangential_share"}


def test_scalar_measures_are_floats_with_the_dataset_names():
    s = scalar_measures(random_configuration(N=200, seed=0))
    assert SCALARS <= set(s)
    assert all(isinstance(v, float) for v in s.values())


def test_microstructure_shapes_are_fixed_and_coords_match():
    coords = microstructure_coords()
    for seed, N in ((0, 150), (1, 300)):
        m = microstructure_measures(random_configuration(N=N, seed=seed))
        assert set(m) == set(MICROSTRUCTURE_SHAPES)
        for k, shape in MICROSTRUCTURE_SHAPES.items():
            assert m[k].shape == shape
            for axis, (dim, c) in enumerate(coords.get(k, {}).items()):
                assert len(c) == shape[axis], (k, dim)


def test_measures_of_a_saved_configuration_are_identical(tmp_path):
    cfg = random_configuration(N=200, seed=2)
    np.savez(tmp_path / "c.npz", **cfg.to_arrays())
    back = Configuration.from_arrays(dict(np.load(tmp_path / "c.npz")))
    assert scalar_measures(back) == scalar_measures(cfg)
    a, b = microstructure_measures(cfg), microstructure_measures(back)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


def test_summary_of_stacked_samples_is_json():
    samples = [microstructure_measures(random_configuration(N=150, seed=s)) for s in range(4)]
    micro = {k: np.stack([m[k] for m in samples]) for k in samples[0]}
    micro["strain"] = np.arange(4.0)
    n = 200
    rng = np.random.default_rng(0)
    ts = {"strain": np.arange(n) * 0.02, "mu": 0.4 + 0.01 * rng.standard_normal(n),
          "Phi": 0.6 + 0.001 * rng.standard_normal(n)}
    out = summarize(ts, micro)
    json.dumps(out, allow_nan=False)
    assert np.shape(out["microstructure"]["cluster_size_hist"]["mean"]) == (5, 20)
    assert "Delta_mean" in out["values"]


def test_coordinate_names_have_one_length_each():
    # merge turns coordinate names into dataset dimensions: one name, one length.
    lengths = {}
    for name, coords in microstructure_coords().items():
        for dim, c in coords.items():
            assert lengths.setdefault(dim, len(c)) == len(c), (name, dim)


def test_suspension_measures_count_neighbours_within_g_max():
    from wetshear.measure.coordination import Coordination
    from wetshear.measure.sampling import suspension_scalar_measures

    cfg = random_configuration(N=300, seed=5, F0=0.0)
    s = suspension_scalar_measures(cfg, g_max=0.1)
    zh = Coordination(grid=np.array([0.0, 0.1])).compute(cfg).z_of_h
    assert s["z_c"] == zh[0] and s["z"] == zh[1]
    assert abs(s["F11_near"] + s["F22_near"] + s["F33_near"] - 1.0) < 1e-12
