"""Engine protocol: restart, chaining, sampling, safety checks (SPEC §2.4, engine.py)."""

import numpy as np
import pytest
from pydantic import ValidationError

from wetshear.engine import get_engine
from wetshear.measure.configuration import Configuration
from wetshear.suspension.engine import SuspensionSimulation
from wetshear.suspension.params import SuspensionParams


def _sim(**kw):
    base = dict(N=48, Vi=0.05, Phi=0.56)
    base.update(kw)
    sim = SuspensionSimulation(SuspensionParams(**base))
    sim.initialize(7)
    return sim


def test_restart_is_bitwise_identical(warm_kernels):
    ref = _sim()
    ref.advance_steps(25)
    saved = {k: v.copy() for k, v in ref.state().items()}
    ref.sample()  # sampling between steps must not change the trajectory
    ref.advance_steps(25)
    other = SuspensionSimulation(SuspensionParams(N=48, Vi=0.05, Phi=0.56))
    other.load_state(saved)
    other.advance_steps(25)
    a, b = ref.state(), other.state()
    assert a.keys() == b.keys()
    for k in a:
        if k.startswith("sample_"):  # where the last sample() was: bookkeeping of samples
            continue
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_advance_to_takes_whole_steps_past_the_target(warm_kernels):
    sim = _sim(control="rate")
    sim.advance_to(0.002)
    assert sim.strain >= 0.002 and sim.strain - sim.last_dt * sim.gamma_dot < 0.002


def test_chained_start_resets_strain_and_keeps_the_configuration(warm_kernels):
    first = _sim()
    first.advance_steps(10)
    final = first.state()
    second = SuspensionSimulation(SuspensionParams(N=48, Vi=0.01, Phi=0.56))
    second.initialize(1, start=final)
    assert second.strain == 0.0 and second.steps == 0
    np.testing.assert_array_equal(second.state()["positions"], final["positions"])
    np.testing.assert_array_equal(second.state()["box"], final["box"])


@pytest.mark.parametrize("control", ["pressure", "rate"])
def test_dense_sheared_sample_has_no_pass_through(warm_kernels, control):
    sim = _sim(N=80, Vi=0.02, Phi=0.58, control=control, polydispersity={"size_ratio": 1.4})
    for target in np.linspace(0.005, 0.03, 6):
        sim.advance_to(target)  # raises RunFailure on pass-through or deep overlap
        row = sim.sample()
        assert row["max_overlap"] < 1e-3
    if control == "pressure":
        assert row["sigma22_over_P"] == pytest.approx(1.0, abs=sim.params.solver.constraint_rtol)
        assert 0.0 < row["mu"] < 1.0
    assert row["eta_r"] > 1.0


def test_sample_columns_and_configuration_follow_the_dataset_conventions(warm_kernels):
    sim = _sim()
    sim.advance_steps(3)
    row = sim.sample()
    for name in ("mu", "Phi", "sigma22_over_P", "eta_r", "N1", "N2", "z_c", "z",
                 "sigma12_contact_share", "F12_near", "F12_c"):
        assert name in row and isinstance(row[name], float)
    assert row["mu"] == pytest.approx(row["eta_r"] * sim.gamma_dot / row["sigma22_over_P"])
    conf = sim.configuration()
    assert isinstance(conf, Configuration)
    assert conf.solid_fraction == pytest.approx(row["Phi"])
    back = Configuration.from_arrays(conf.to_arrays())
    np.testing.assert_array_equal(back.pairs.force, conf.pairs.force)


def test_parameters_are_explicit_and_strict():
    model = get_engine("suspension").load_params_model()
    dumped = model().model_dump(mode="json")
    assert dumped["kappa"] == 1e5 and dumped["g_min"] == 1e-4 and dumped["g_max"] == 0.1
    assert dumped["x_obj"] == 0.01 and dumped["stokes_drag"] is True
    with pytest.raises(ValidationError):
        model(Vii=0.1)
    with pytest.raises(ValidationError):
        model(g_min=0.2, g_max=0.1)


def test_tangential_lubrication_and_friction_switch_on_the_rotations():
    # SPEC §2.7: xi_T and friction couple translations and rotations (6 unknowns per grain
    # and a torque balance); the defaults keep the central-force case (3 per grain)
    assert SuspensionParams().tangential_lubrication is False and SuspensionParams().mu == 0.0
    assert not SuspensionParams().rotations
    for kw in ({"tangential_lubrication": True}, {"mu": 0.3}):
        p = SuspensionParams(N=20, **kw)
        assert p.rotations
        assert SuspensionSimulation(p).ndof == 6 * 20 + 1
    assert SuspensionSimulation(SuspensionParams(N=20)).ndof == 3 * 20 + 1
    with pytest.raises(ValidationError):
        SuspensionParams(mu=-0.1)


def test_microstructure_arrays_keep_their_shapes(warm_kernels):
    sim = _sim()
    first = sim.microstructure()
    sim.advance_steps(3)
    second = sim.microstructure()
    assert first.keys() == second.keys() and first
    for k in first:
        assert first[k].shape == second[k].shape, k
