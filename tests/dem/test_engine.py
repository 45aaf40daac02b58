"""The dem engine behind the protocol: restarts, determinism, conservation, limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wetshear.dem.engine import DEMSimulation, placeholder_packing
from wetshear.dem.params import CapillaryModel, DEMParams
from wetshear.errors import RunFailure
from wetshear.measure.configuration import Configuration
from wetshear.space.lees_edwards import nearest_image

N = 125


def _sim(threads=1, **kw):
    p = DEMParams(N=N, I=0.1, **kw)
    sim = DEMSimulation(p, threads=threads)
    pos, box = placeholder_packing(N, 3)
    sim.set_configuration(pos, box)
    return sim


@pytest.fixture(scope="module")
def sheared_wet(warm_kernels):
    """A small wet system sheared long enough to have contacts, bridges and rebuilds."""
    sim = _sim(Pstar=1.0)
    sim.advance_to(0.6)
    return sim


def _same_state(a, b):
    assert a.keys() == b.keys()
    for k in a:
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.parametrize("Pstar,schedule", [(math.inf, "blocks"), (1.0, "blocks"),
                                            (1.0, "tiles")])
def test_restart_is_bitwise_identical_also_with_another_thread_count(sheared_wet, Pstar,
                                                                       schedule):
    ref = _sim(Pstar=Pstar, schedule=schedule)
    ref.load_state(sheared_wet.state()) if Pstar == 1.0 else ref.advance_to(0.05)
    start = ref.state()
    ref.advance_steps(400)
    # resumed in a fresh object with 2 threads, stopping and resuming once more with 1
    other = DEMSimulation(ref.params, threads=2)
    other.load_state(start)
    other.advance_steps(150)
    third = DEMSimulation(ref.params, threads=1)
    third.load_state(other.state())
    third.advance_steps(250)
    _same_state(ref.state(), third.state())
    assert ref.rebuilds >= 1
    assert (ref.state()["tile_grid"][1] > 1) == (schedule == "tiles")


def test_state_without_stored_tiles_loads_and_advances(sheared_wet):
    """A checkpoint written before the tiles were stored (same state version) resumes: the
    tiles are rebuilt from its positions and list."""
    old = {k: v for k, v in sheared_wet.state().items() if not k.startswith("tile_")}
    for schedule in ("blocks", "tiles"):
        sim = DEMSimulation(sheared_wet.params.model_copy(update={"schedule": schedule}))
        sim.load_state(old)
        sim.advance_steps(200)
        assert np.isfinite(sim.sample()["mu"])


def test_dry_limit_pstar_inf_equals_capillary_law_none(warm_kernels):
    a = _sim(Pstar=math.inf, capillary=CapillaryModel(law="maugis"))
    b = _sim(Pstar=math.inf, capillary=CapillaryModel(law="none"))
    c = _sim(Pstar=1.0, capillary=CapillaryModel(law="none"))
    for s in (a, b, c):
        s.advance_steps(300)
    _same_state(a.state(), b.state())
    _same_state(a.state(), c.state())


@pytest.mark.parametrize("control", ["volume", "pressure"])
def test_total_peculiar_momentum_is_conserved(sheared_wet, control):
    """Pair forces cancel and Lees–Edwards crossings keep the peculiar velocity: the total
    momentum relative to the mean flow is conserved at fixed volume. Under pressure control
    the x-component drifts by the dropped Parrinello–Rahman term gamma_dot dL2/dt sum s2
    (SPEC §1.4), so only the 2 and 3 components are checked there."""
    params = sheared_wet.params.model_copy(update={"control": control})
    sim = DEMSimulation(params)
    state = sheared_wet.state()
    if control == "volume":
        state["cell"][3:6] = 0.0
    sim.load_state(state)

    def momentum():
        v = sim.velocities()
        x2 = sim.positions()[:, 1]
        v[:, 0] -= sim.shear_rate * x2
        v[:, 1] -= sim._a["cell"][3] * x2 / sim._a["cell"][1]  # cell dilation (dL2/dt s2)
        return v.sum(axis=0)

    p0 = momentum()
    sim.advance_steps(500)
    p1 = momentum()
    scale = N * sim.shear_rate * sim.positions()[:, 1].max()
    checked = slice(0, 3) if control == "volume" else slice(1, 3)
    np.testing.assert_allclose(p1[checked], p0[checked], atol=1e-10 * scale)


def test_neighbour_list_contains_every_interacting_pair(sheared_wet):
    sim = sheared_wet
    a = sim._a
    L1, L2, L3, _, delta = sim._cellview()
    listed = {frozenset(p) for p in zip(a["pair_i"].tolist(), a["pair_j"].tolist(), strict=True)}
    assert len(listed) == a["pair_i"].shape[0]  # each pair once
    s = a["s"]
    reach = 1.0 + sim.D0
    for i in range(N):
        for j in range(i + 1, N):
            dx, dy, dz, _ = nearest_image(*s[i], *s[j], L1, L2, L3, delta)
            if dx * dx + dy * dy + dz * dz < reach**2:
                assert frozenset((i, j)) in listed


def test_stress_parts_add_up_and_sample_has_the_dataset_columns(sheared_wet):
    st = sheared_wet.stress()
    np.testing.assert_allclose(st["total"], st["kinetic"] + st["contact"] + st["distant"], atol=1e-12)
    np.testing.assert_allclose(st["total"], st["kinetic"] + st["capillary"] + st["normal_elastic"]
                               + st["normal_viscous"] + st["tangential"], atol=1e-10)
    row = sheared_wet.sample()
    for key in ("mu", "Phi", "L2", "sigma22_over_P", "sigma_11", "sigma_22", "sigma_33", "sigma_12",
                "N1", "N2", "pressure", "z_c", "z_d", "sigma12_distant_share",
                "sigma12_capillary_share", "sigma12_tangential_share", "sigma12_kin", "sigma22_cap",
                "pressure_Ne", "image_shift"):
        assert key in row and np.isfinite(row[key]), key
    assert row["mu"] == pytest.approx(abs(row["sigma_12"]) / row["sigma_22"])
    assert row["z_c"] > 0 and row["z_d"] > 0


def test_configuration_snapshot(sheared_wet):
    conf = sheared_wet.configuration()
    assert isinstance(conf, Configuration)
    pairs = conf.pairs
    assert np.all(pairs.gap < max(sheared_wet.D0, 0.1) + 0.02 + 1e-12)
    np.testing.assert_allclose(np.linalg.norm(pairs.branch, axis=1) - 1.0, pairs.gap, atol=1e-12)
    assert np.all(np.isnan(pairs.contact_age[~pairs.contact]))
    assert np.all(pairs.contact_age[pairs.contact] >= 0)
    assert np.all(pairs.bridge_age[pairs.bridge] >= 0)
    # the total force is the sum of its documented parts
    n = pairs.normal
    total = (pairs.force_normal_elastic + pairs.force_normal_viscous + pairs.force_capillary)[:, None] * n \
        + pairs.force_tangential
    np.testing.assert_allclose(pairs.force, total)
    back = Configuration.from_arrays(conf.to_arrays())
    assert back.pairs.i.shape == pairs.i.shape


def test_advance_to_takes_whole_steps(warm_kernels):
    sim = _sim()
    sim.advance_to(0.00123)
    per = sim.dt * sim.shear_rate
    assert sim.strain >= 0.00123 and sim.strain - per < 0.00123
    assert sim.steps == round(sim.strain / per)


def test_blow_up_raises_run_failure(warm_kernels):
    sim = DEMSimulation(DEMParams(N=2, I=1e-9, control="volume"))
    sim.set_configuration(np.array([[5.0, 5, 5], [5.5, 5, 5]]), np.full(3, 12.0),
                          velocities=np.zeros((2, 3)))
    with pytest.raises(RunFailure):
        sim.advance_steps(10)


def test_chaining_resets_progress_and_keeps_the_packing(sheared_wet):
    nxt = DEMSimulation(DEMParams(N=N, I=0.05, Pstar=1.0))
    nxt.initialize(1, start=sheared_wet.state())
    assert nxt.steps == 0 and nxt.strain == 0.0
    np.testing.assert_array_equal(nxt.positions(), sheared_wet.positions())
    nxt.advance_steps(50)


def test_one_and_two_threads_give_the_same_bits_with_near_and_far_pairs(sheared_wet):
    """Pair forces are summed into grains in a schedule fixed by the block structure (near
    pairs in phased sweeps, far pairs gathered in list order), never in thread order: one
    and two threads agree bit for bit, through list rebuilds, and both kinds of pairs
    occur."""
    sims = [DEMSimulation(sheared_wet.params, threads=t) for t in (1, 2)]
    for sim in sims:
        sim.load_state(sheared_wet.state())
        assert 0 < sim._far.sum() < sim._far.size
        sim.advance_steps(600)
    assert sims[0].rebuilds >= 1
    _same_state(sims[0].state(), sims[1].state())


def test_microstructure_has_fixed_shapes_and_sample_carries_measure_scalars(sheared_wet):
    from wetshear.measure.sampling import MICROSTRUCTURE_SHAPES

    first = sheared_wet.microstructure()
    assert {k: v.shape for k, v in first.items()} == MICROSTRUCTURE_SHAPES
    row = sheared_wet.sample()
    for key in ("z_plus", "z_minus", "rattlers", "F12_c", "S_w"):
        assert key in row


def test_normal_clamp_keeps_contact_normal_force_non_tensile(sheared_wet):
    """With the default normal clamp every contact's N_e + N_v >= 0 (N_v = -N_e where the
    bare law would be tensile), in the snapshot and hence in the stress parts; the same
    state evaluated without the clamp shows the tensile viscous forces that were clipped."""
    pairs = sheared_wet.configuration().pairs
    c = pairs.contact
    assert c.any()
    normal = pairs.force_normal_elastic[c] + pairs.force_normal_viscous[c]
    assert np.all(normal >= 0.0)
    bare = DEMSimulation(DEMParams(**{**sheared_wet.params.model_dump(), "normal_clamp": False}))
    bare.load_state(sheared_wet.state())
    bp = bare.configuration().pairs
    np.testing.assert_array_equal(bp.force_normal_elastic, pairs.force_normal_elastic)
    clipped = (bp.force_normal_elastic + bp.force_normal_viscous)[c] < 0.0
    assert clipped.any()  # separating contacts exist in a sheared packing
    np.testing.assert_array_equal(normal[clipped], 0.0)
    np.testing.assert_array_equal(bp.force_normal_viscous[c][~clipped],
                                  pairs.force_normal_viscous[c][~clipped])
    st, st_bare = sheared_wet.stress(), bare.stress()
    assert st["normal_viscous"][1, 1] > st_bare["normal_viscous"][1, 1]


def test_version_1_state_without_grain_ids_still_loads_and_advances(sheared_wet):
    """Checkpoints written before grains were stored in spatial order (state version 1: no
    grain_id, storage order = identity) must resume: the run continues from the same grains."""
    old = {k: v for k, v in sheared_wet.state().items() if k != "grain_id"}
    old["state_version"] = np.array(1)
    sim = DEMSimulation(sheared_wet.params)
    sim.load_state(old)
    assert np.array_equal(sim.state()["grain_id"], np.arange(N))
    sim.advance_steps(300)  # includes a rebuild, hence a re-sort, in most cases
    assert np.isfinite(sim.sample()["mu"])
    # the identity is kept through the re-sort: each id's position moved by less than a grain
    # size (no relabelling), modulo the periodic cell
    box = np.array(sim._cellview()[:3])
    before = old["s"] * box  # version 1: storage order is the identity
    after = sim.positions()
    d = after - before
    d -= np.round(d / box) * box
    assert np.abs(d[:, 1:]).max() < 0.5


def test_coincident_grains_fail_the_run_cleanly(warm_kernels):
    """Two grains at one point (r = 0: the normal is 0/0) give NaN, which the step loop
    reports as a RunFailure, not a Python exception from inside the parallel kernel."""
    sim = DEMSimulation(DEMParams(N=2, I=0.1, control="volume"))
    sim.set_configuration(np.full((2, 3), 5.0), np.full(3, 10.0))
    with pytest.raises(RunFailure, match="failed at step 1"):
        sim.advance_steps(5)


def test_a_failed_list_build_leaves_the_state_as_it_was(sheared_wet, monkeypatch):
    """A list build that fails (here its size check) raises RunFailure before any state
    array is replaced: the grains' order, the list, its history and the list reference."""
    import wetshear.dem.engine as engine

    sim = sheared_wet
    before = sim.state()
    monkeypatch.setattr(engine, "max_pairs", lambda *args: 0)
    with pytest.raises(RunFailure, match="neighbour list too large"):
        sim._rebuild()
    after = sim.state()
    assert before.keys() == after.keys()
    for key in before:
        np.testing.assert_array_equal(after[key], before[key], err_msg=key)
