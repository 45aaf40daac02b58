"""Stress from pair data (T1.15) and its decompositions on hand-made configurations."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.measure.configuration import Configuration, PairData
from wetshear.measure.stress import Stress

from .helpers import random_configuration


def three_grains():
    """Three unit grains in a 4 x 5 x 6 cell; pair (0,1) in contact, pair (1,2) a distant
    bridge; peculiar velocities chosen by hand."""
    box = np.array([4.0, 5.0, 6.0])
    x = np.array([[1.0, 1.0, 1.0], [1.9, 1.2, 1.0], [1.9, 2.3, 1.05]])
    gd = 0.5
    dv = np.array([[0.1, 0.0, 0.0], [0.0, -0.2, 0.1], [0.0, 0.0, 0.3]])
    v = dv.copy()
    v[:, 0] += gd * x[:, 1]
    br = np.array([x[1] - x[0], x[2] - x[1]])
    dist = np.linalg.norm(br, axis=1)
    n = br / dist[:, None]
    ne = np.array([2.0, 0.0])
    nv = np.array([0.3, 0.0])
    cap = np.array([-0.5, -0.2])
    t = np.array([[0.0, 0.0, 0.4], [0.0, 0.0, 0.0]])
    force = (ne + nv + cap)[:, None] * n + t
    pairs = PairData(i=np.array([0, 1]), j=np.array([1, 2]), branch=br, gap=dist - 1.0,
                     force=force, force_normal_elastic=ne, force_normal_viscous=nv,
                     force_capillary=cap, force_tangential=t,
                     contact=np.array([True, False]), bridge=np.array([True, True]),
                     contact_age=np.array([1.0, np.nan]), bridge_age=np.array([2.0, 3.0]))
    cfg = Configuration(positions=x, velocities=v, diameters=np.ones(3), masses=np.full(3, 2.0),
                        box=box, shear_rate=gd, image_shift=0.0, strain=0.0, time=0.0,
                        pairs=pairs, parameters={})
    return cfg, dv, force, br


def test_stress_equals_sum_of_force_times_branch_over_volume():
    cfg, dv, force, br = three_grains()
    st = Stress().compute(cfg)
    omega = 4.0 * 5.0 * 6.0
    expected_pairs = sum(np.outer(force[k], br[k]) for k in range(2)) / omega
    dv = dv - dv.mean(axis=0)  # centre-of-mass frame (T1.15), equal masses
    expected_kin = sum(2.0 * np.outer(dv[i], dv[i]) for i in range(3)) / omega
    np.testing.assert_allclose(st.kinetic, expected_kin, atol=1e-15)
    np.testing.assert_allclose(st.contact + st.distant, expected_pairs, atol=1e-15)
    np.testing.assert_allclose(st.total, expected_kin + expected_pairs, atol=1e-15)
    np.testing.assert_allclose(st.contact, np.outer(force[0], br[0]) / omega, atol=1e-15)


def test_decompositions_add_up_and_tangential_forces_leave_the_trace():
    cfg = random_configuration(N=300, seed=3)
    st = Stress().compute(cfg)
    by_force = st.kinetic + st.capillary + st.normal_elastic + st.normal_viscous + st.tangential
    np.testing.assert_allclose(by_force, st.total, rtol=1e-12, atol=1e-12)
    assert np.abs(st.other).max() < 1e-12 * np.abs(st.total).max()
    assert np.trace(st.tangential) == pytest.approx(0.0, abs=1e-12 * np.abs(st.total).max())
    assert st.N1 == pytest.approx(st.total[0, 0] - st.total[1, 1])
    assert st.N2 == pytest.approx(st.total[1, 1] - st.total[2, 2])
    assert st.pressure == pytest.approx(np.trace(st.total) / 3)


def test_shares_of_each_decomposition_sum_to_one():
    cfg, *_ = three_grains()
    sh = Stress().compute(cfg).shares()
    assert sh["sigma12_kinetic_share"] + sh["sigma12_contact_share"] + \
        sh["sigma12_distant_share"] == pytest.approx(1.0)
    assert sum(sh[f"sigma12_{k}_share"] for k in
               ("kinetic", "capillary", "normal_elastic", "normal_viscous", "tangential")) \
        == pytest.approx(1.0)


def test_saved_configuration_gives_the_same_stress(tmp_path):
    cfg = random_configuration(N=200, seed=4)
    np.savez(tmp_path / "c.npz", **cfg.to_arrays())
    back = Configuration.from_arrays(dict(np.load(tmp_path / "c.npz")))
    np.testing.assert_array_equal(Stress().compute(back).total, Stress().compute(cfg).total)


def test_kinetic_stress_is_measured_in_the_centre_of_mass_frame():
    """A uniform drift of the grains (what pressure control leaves along 1) and the affine
    dilation of the cell along 2 do not enter the kinetic stress; the peculiar field has
    zero mean (T1.15)."""
    cfg, dv, _, _ = three_grains()
    base = Stress().compute(cfg).kinetic
    drifted = Configuration(**{**cfg.__dict__, "velocities": cfg.velocities + [0.37, -0.05, 0.02]})
    np.testing.assert_allclose(Stress().compute(drifted).kinetic, base, atol=1e-15)
    dilating = Configuration(**{**cfg.__dict__, "dilation_rate": 0.03,
                                "velocities": cfg.velocities + np.outer(0.03 * cfg.positions[:, 1], [0, 1, 0])})
    np.testing.assert_allclose(Stress().compute(dilating).kinetic, base, atol=1e-15)
    np.testing.assert_allclose(drifted.peculiar_velocities().mean(axis=0), 0.0, atol=1e-15)
    assert not np.allclose(base, 2.0 * dv.T @ dv / cfg.volume)  # the hand-made dv has a mean
