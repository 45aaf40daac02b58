"""Measurements on real DEM configurations: the T2.19 pressure identity, the T2.25
micro-mechanical estimate of sigma_12^{N,c}, and agreement with the engine's own stress."""

from __future__ import annotations

import numpy as np
import pytest

dem_engine = pytest.importorskip("wetshear.dem.engine", reason="the DEM engine is not in the tree yet")

from wetshear.measure.micromechanics import micromechanics  # noqa: E402
from wetshear.measure.sampling import microstructure_measures, scalar_measures  # noqa: E402
from wetshear.measure.stress import Stress  # noqa: E402


@pytest.fixture(scope="module")
def sheared():
    """A small cohesive packing (N = 500, I = 0.1, P* = 1) sheared to strain 1, then
    4 snapshots 0.25 strain apart: (simulation samples, configurations)."""
    from wetshear.dem.params import DEMParams

    sim = dem_engine.DEMSimulation(DEMParams(N=500, I=0.1, Pstar=1.0))
    sim.initialize(seed=2)
    sim.advance_to(1.0)
    out = []
    for k in range(4):
        sim.advance_to(1.25 + 0.25 * k)
        out.append((sim.sample(), sim.stress(), sim.configuration()))
    return out


def test_pair_pressure_identity_holds_to_rounding(sheared):
    for _, _, cfg in sheared:
        m = micromechanics(cfg)
        assert m["pressure_identity"] == pytest.approx(m["pressure_pairs"], rel=1e-12)
        # T2.19 as printed drops the contact deflections (~1e-3 a) and the kinetic part
        assert m["pressure_T219"] == pytest.approx(m["pressure_direct"], rel=1e-2)


def test_micromechanical_shear_stress_estimate(sheared):
    ms = [micromechanics(c) for _, _, c in sheared]
    direct = np.mean([m["sigma12_Nc_direct"] for m in ms])
    moment = np.mean([m["sigma12_Nc_estimate_moment"] for m in ms])
    binned = np.mean([m["sigma12_Nc_estimate"] for m in ms])
    # Moment estimator: F_12 + 𝓕_12 = <F n1 n2>/<F>, exact up to l = a.
    assert moment == pytest.approx(direct, rel=0.01)
    # Binned 𝓕 (its definition): the first-order formula misses products of anisotropies,
    # ~10 % on this small, strongly sheared packing.
    assert binned == pytest.approx(direct, rel=0.25)


def test_stress_from_the_configuration_matches_the_engine(sheared):
    for sample, engine_stress, cfg in sheared:
        st = Stress().compute(cfg)
        for part in ("kinetic", "contact", "distant", "capillary", "tangential"):
            np.testing.assert_allclose(getattr(st, part), engine_stress[part], rtol=1e-9,
                                       atol=1e-12)
        s = scalar_measures(cfg)
        assert s["z_c"] == pytest.approx(sample["z_c"])
        assert s["z_d"] == pytest.approx(sample["z_d"])
        assert s["sigma12_contact_share"] == pytest.approx(sample["sigma12_contact_share"])


def test_microstructure_of_a_real_configuration_is_finite_where_defined(sheared):
    m = microstructure_measures(sheared[-1][2])
    assert np.isfinite(m["velocity_profile"]).all()
    assert np.isfinite(m["fabric_c"]).all() and np.isfinite(m["fabric_d"]).all()
    assert m["cluster_mass_size"][0] >= m["cluster_mass_size"][-1] >= 1.0
