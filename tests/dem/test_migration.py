"""Liquid migration (SPEC §1.11, docs/migration.md): the rules, exact conservation, the
constant-V limit to the bit, the off switch, threads and resume."""

from __future__ import annotations

import hashlib
import math

import numba
import numpy as np
import pytest

from wetshear.campaign.identity import engine_neutral_parameters, identity_params
from wetshear.dem import migration as MG
from wetshear.dem.capillary import LAWS, law_constants, rupture_distance
from wetshear.dem.engine import DEMSimulation, placeholder_packing
from wetshear.dem.neighbours import grain_pair_csr
from wetshear.dem.params import DEMParams
from wetshear.errors import RunFailure

Q = 2**MG.QUANTUM_BITS  # quanta of a bridge of volume V_max
LIQUID_KEYS = ("film_volume", "bridge_volume")


def _sim(cfg, threads=1, seed=3, phi=0.55):
    sim = DEMSimulation(cfg, threads=threads)
    pos, box = placeholder_packing(cfg["N"], seed, phi=phi)
    sim.set_configuration(pos, box)
    return sim


def _digest(state, skip=()):
    h = hashlib.sha256()
    for k in sorted(state):
        if k not in skip:
            h.update(k.encode())
            h.update(np.ascontiguousarray(state[k]).tobytes())
    return h.hexdigest()


def _check_invariants(sim):
    a = sim._a
    vol, br = a["bridge_volume"], a["bridge_alive"]
    assert np.array_equal(vol > 0, br)  # a bridge holds liquid, a pair without none
    assert vol.min(initial=0) >= 0 and vol.max(initial=0) <= Q
    assert a["film_volume"].min() >= 0


@pytest.mark.parametrize("law", ["maugis", "maugis_classic", "soulie"])
@pytest.mark.parametrize("rupture", ["cube_root", "lian", 0.01])
def test_a_bridge_has_the_constants_of_its_own_volume_and_a_full_one_those_of_vmax(law, rupture):
    code = MG.RUPTURES[rupture] if isinstance(rupture, str) else MG.RUPTURES["explicit"]
    D0x = 0.0 if isinstance(rupture, str) else rupture
    for V in (1e-6, 2e-4, 1e-3, 1e-2, 1e-3 * 0.37):
        for theta in (0.0, 0.3):
            got = MG.bridge_constants(LAWS[law], V, theta, 1.0, code, D0x)
            want = (*law_constants(law, V, theta, 1.0), rupture_distance(rupture, V, theta))
            # compiled, multiply-adds may be fused: equal to the last bits
            np.testing.assert_allclose(got, want, rtol=4e-16, atol=0.0)
    # a full bridge: the constants the engine computed in Python for V_max (= V here),
    # exactly those of the constant-V engine
    sim = DEMSimulation(dict(N=2, Pstar=1.0, capillary={"law": law, "rupture": rupture,
                                                         "migration": {}}))
    vol = np.array([0, Q, Q // 2], np.int64)
    bc = MG.all_bridge_constants(vol, LAWS[law], sim.mconsts, 1.0)
    assert tuple(bc[1]) == (*law_constants(law, 1e-3, 0.0, 1.0), rupture_distance(rupture, 1e-3))
    assert tuple(bc[0]) == (0.0,) * 4
    assert bc[2, 3] <= bc[1, 3]  # a smaller bridge breaks no later


def test_formation_draws_min_vmax_from_the_films_in_proportion():
    vmax, vmin = Q, Q // 1000
    assert MG.formation_volume(3 * Q, Q, vmax, vmin) == (Q, 3 * Q // 4, Q // 4)
    assert MG.formation_volume(Q // 4, Q // 8, vmax, vmin) == (3 * Q // 8, Q // 4, Q // 8)
    assert MG.formation_volume(0, vmin - 1, vmax, vmin) == (0, 0, 0)  # below V_min
    v, ti, tj = MG.formation_volume(7, 10**12, vmax, 1)
    assert v == vmax and ti + tj == v and 0 <= ti <= 7


def _three_grains(vol, bridge, film, events, chi=0.8):
    """Grains 0-1-2 in a row, pairs (0, 1) and (1, 2): the serial bookkeeping of one step
    with the given events (2 p + code) on hand-made arrays."""
    pi = np.array([0, 1], np.int64)
    pj = np.array([1, 2], np.int64)
    istart, joff, jent = grain_pair_csr(pi, pj, 3, np.ones(2, np.bool_))
    ps = np.array([[0.1, 0.5, 0.5], [0.2, 0.5, 0.5], [0.3, 0.5, 0.5]])
    mc = np.zeros(MG.N_MCONSTS)
    mc[MG.M_QUANTUM] = 1e-3 / Q
    mc[MG.M_VMAX] = Q
    mc[MG.M_VMIN] = Q // 1000
    mc[MG.M_CHI] = chi
    vol = np.array(vol, np.int64)
    bc = MG.all_bridge_constants(vol, LAWS["soulie"], mc, 1.0)
    film = np.array(film, np.int64)
    bridge = np.array(bridge, np.bool_)
    own = np.zeros((3, 6))
    evbuf = np.array(events + [0] * (2 - len(events)), np.int64)
    nev = np.array([len(events)], np.int64)
    n = MG.liquid_phase(ps, (10.0, 10.0, 10.0, 0.0), pi, pj, istart, joff, jent, bridge,
                        -np.ones(2), np.zeros(2, np.bool_), own, np.zeros((2, 6)), np.zeros(1),
                        film, vol, bc, evbuf, nev, np.array([0, 3], np.int64),
                        np.zeros(2, np.int64), mc, LAWS["soulie"], 1.0, 1.0)
    assert n == len(events) and nev[0] == 0
    return vol, film, bridge, bc, own


def test_rupture_returns_half_to_each_grain_and_chi_of_it_to_the_other_bridges():
    # pair 0 (0-1) ruptured holding Q/2; grain 1 has one other bridge (1-2) holding Q/4
    vol, film, bridge, bc, _ = _three_grains([Q // 2, Q // 4], [False, True], [0, 0, 0],
                                             [2 * 0 + MG.EV_RUPTURE])
    assert vol[0] == 0 and film[0] == Q // 4  # grain 0 has no other bridge: all to its film
    assert vol[1] == Q // 4 + int(0.8 * (Q // 4))  # chi of grain 1's half to bridge 1-2
    assert film[1] == Q // 4 - int(0.8 * (Q // 4))
    assert vol.sum() + film.sum() == Q // 2 + Q // 4
    # the receiving bridge's constants follow its volume
    want = MG.bridge_constants(LAWS["soulie"], vol[1] * 1e-3 / Q, 0.0, 1.0, 0, 0.0)
    assert tuple(bc[1]) == want and tuple(bc[0]) == (0.0, 0.0, 0.0, 0.0)
    # capped at V_max, the excess to the film
    vol, film, _, _, _ = _three_grains([Q, Q - 10], [False, True], [0, 5, 0],
                                       [2 * 0 + MG.EV_RUPTURE], chi=1.0)
    assert vol[1] == Q and film[1] == 5 + Q // 2 - 10 and film[0] == Q // 2


def test_formations_of_one_step_share_a_film_in_pair_order_and_correct_the_force():
    # grain 1's film can fill one bridge only; both contacts flagged a formation with the
    # guess of the films at the start of the step (each sees the whole film of grain 1)
    f1 = Q // 2
    guess0 = MG.formation_volume(0, f1, Q, Q // 1000)[0]
    guess1 = MG.formation_volume(f1, 0, Q, Q // 1000)[0]
    vol, film, bridge, bc, own = _three_grains([guess0, guess1], [True, True], [0, f1, 0],
                                               [2 * 0 + MG.EV_FORM, 2 * 1 + MG.EV_FORM])
    assert vol[0] == f1 and film[1] == 0  # the first pair takes the film
    assert not bridge[1] and vol[1] == 0  # nothing left for the second: no bridge
    assert film.sum() + vol.sum() == f1
    # the second pair's guessed capillary force (soulie contact value) is taken back:
    # force on 1 and on 2 along the centre line, equal and opposite
    assert own[1, 0] != 0.0 and own[1, 0] == -own[2, 0]


def test_liquid_is_conserved_exactly_over_a_long_sheared_run():
    sim = _sim(dict(N=400, I=0.1, Pstar=1.0, capillary={"migration": {"chi": 0.8, "film": 3e-3}}))
    total = sim.liquid_total()
    assert total == 400 * round(3e-3 / sim.mconsts[MG.M_QUANTUM])
    partial = 0
    for _ in range(12):
        sim.advance_steps(2500)
        assert sim.liquid_total() == total  # integer quanta: exact, not to round-off
        _check_invariants(sim)
        vol = sim._a["bridge_volume"]
        partial = max(partial, int(np.count_nonzero((vol > 0) & (vol < Q))))
    assert sim.rebuilds > 40  # across many list builds (and periodic images along 2)
    assert partial > 100  # the liquid really migrated: bridges of their own volumes
    assert sim._a["film_volume"].min() == 0  # films ran dry somewhere


def test_full_films_and_vmax_v_give_the_constant_v_engine_to_the_bit():
    """SPEC §1.11: films that can always fill a bridge and V_max = V are the constant-V
    engine, bit for bit (every law: its force and rupture gap come from the bridge's own
    volume, here V)."""
    for law, rupture in (("maugis_classic", "cube_root"), ("soulie", "cube_root"),
                         ("maugis", "lian")):
        cap = {"law": law, "rupture": rupture}
        ref = _sim(dict(N=300, I=0.1, Pstar=0.5, capillary=cap))
        mig = _sim(dict(N=300, I=0.1, Pstar=0.5, capillary={**cap, "migration": {"film": 1.0}}))
        ref.advance_steps(2500)
        mig.advance_steps(2500)
        assert ref.rebuilds >= 3 and ref._a["bridge_alive"].sum() > 100
        assert _digest(ref.state()) == _digest(mig.state(), LIQUID_KEYS)
        a, b = ref.sample(), mig.sample()
        assert a == {k: b[k] for k in a}  # the same columns to the bit (b adds the liquid's)
        assert b["S_w_bridges"] > 0


def test_no_migration_block_is_the_engine_of_before():
    """No migration block: no liquid arrays in the state (checkpoints as before), the same
    run id (the key is identity-neutral while null); the same bits as before the feature
    were checked when it was added (docs/migration.md)."""
    p = DEMParams(N=27, Pstar=1.0)
    sim = _sim(dict(N=27, I=0.1, Pstar=1.0))
    assert not set(LIQUID_KEYS) & set(sim.state())
    assert sim.flags[-1] == 0
    neutral = engine_neutral_parameters("dem")
    assert neutral["capillary.migration"] is None
    dump = identity_params(p.model_dump(), neutral)
    assert "migration" not in dump["capillary"]
    withm = identity_params(DEMParams(N=27, Pstar=1.0, capillary={"migration": {}}).model_dump(),
                            neutral)
    assert withm["capillary"]["migration"]["chi"] == 0.5


def test_a_migration_run_is_bitwise_identical_on_any_thread_count_and_across_a_resume(monkeypatch):
    cfg = dict(N=400, I=0.1, Pstar=1.0, capillary={"law": "soulie", "migration": {"chi": 0.8, "film": 2e-3}})
    one = _sim(cfg, threads=1)
    one.advance_steps(3000)
    ref = _digest(one.state())
    threads = min(2, numba.config.NUMBA_NUM_THREADS)
    two = _sim(cfg, threads=threads)
    two.advance_steps(1700)
    saved = {k: np.array(v, copy=True) for k, v in two.state().items()}
    two.advance_steps(1300)
    assert _digest(two.state()) == ref
    # resume from the saved state in a new simulation, with 4 planned shares per phase
    real = numba.get_num_threads
    monkeypatch.setattr(numba, "get_num_threads", lambda: 4)
    back = DEMSimulation(cfg, threads=threads)
    back.load_state(saved)
    back.advance_steps(1300)
    monkeypatch.setattr(numba, "get_num_threads", real)
    assert _digest(back.state()) == ref


def test_the_default_liquid_is_v_per_initial_contact_and_configuration_carries_volumes():
    sim = DEMSimulation(dict(N=300, I=0.1, Pstar=1.0, capillary={"migration": {"chi": 0.8}}))
    sim.initialize(2)
    q = sim.mconsts[MG.M_QUANTUM]
    from wetshear.space.neighbours import pairs_within_unit

    c = sim._a["cell"]
    pi, _ = pairs_within_unit(sim._a["s"], c[0], c[1], c[2], c[6], 1.0)
    assert pi.shape[0] > 300
    assert sim.liquid_total() == pi.shape[0] * round(1e-3 / q)
    sim.advance_steps(200)
    for full in (True, False):
        conf = sim.configuration(full=full)
        bv = conf.pairs.bridge_volume
        assert np.array_equal(bv > 0, conf.pairs.bridge)
        assert math.isclose(bv.sum() + conf.film_volumes.sum(), sim.liquid_total() * q,
                            rel_tol=1e-12)
    # snapshots carry the volumes (GSD frame logs)
    from wetshear.measure.snapshot import gsd_frame

    frame = gsd_frame(conf, 1)
    assert np.allclose(frame.log["particles/film_volume"], conf.film_volumes, rtol=1e-6)
    assert frame.log["bonds/bridge_volume"].max() > 0
    # saturation: liquid / pore volume of the initial cell
    sat = _sim(dict(N=200, I=0.1, Pstar=1.0, capillary={"migration": {"saturation": 0.01}}))
    c = sat._a["cell"]
    pores = c[0] * c[1] * c[2] - 200 * math.pi / 6
    assert math.isclose(sat.liquid_total() * sat.mconsts[MG.M_QUANTUM], 0.01 * pores, rel_tol=1e-9)


def test_migration_parameters_are_checked():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="hysteresis"):
        DEMParams(Pstar=1.0, capillary={"hysteresis": False, "migration": {}})
    with pytest.raises(ValidationError, match="not both"):
        DEMParams(Pstar=1.0, capillary={"migration": {"film": 1e-3, "saturation": 0.01}})
    with pytest.raises(ValidationError):
        DEMParams(Pstar=1.0, capillary={"migration": {"chi": 1.5}})
    with pytest.raises(ValidationError):
        DEMParams(Pstar=1.0, capillary={"migration": {"kai": 0.5}})


def test_a_bridge_breaks_at_the_rupture_gap_of_its_own_volume_and_returns_its_liquid(
        make_two_grain_sim):
    """Two grains touch, form a bridge of V/8 from their films (V/16 each), then separate:
    the bridge breaks at D0(V/8) = (V/8)^(1/3) = 0.05 a (not at D0(V) = 0.1 a) and each
    film gets its half back."""
    V = 1e-3
    p = DEMParams(N=2, I=1e-6, Pstar=1e3, V=V, control="volume",
                  capillary={"migration": {"film": V / 16}})
    sim = make_two_grain_sim(p, (5.0, 6.0, 6.0), (5.9999, 6.0, 6.0), (-0.05, 0, 0), (0.05, 0, 0))
    q = sim.mconsts[MG.M_QUANTUM]
    total = sim.liquid_total()
    sim.advance_steps(1)
    assert sim._a["bridge_alive"].sum() == 1
    assert sim._a["bridge_volume"].sum() * q == pytest.approx(V / 8)
    assert sim._a["film_volume"].sum() == 0
    seen = []
    for _ in range(60):
        sim.advance_steps(40)
        x = sim.positions()
        gap = np.linalg.norm(x[1] - x[0]) - 1.0
        seen.append((gap, bool(sim._a["bridge_alive"].any())))
        assert sim.liquid_total() == total
    d0 = (V / 8) ** (1.0 / 3.0)
    assert all(alive for g, alive in seen if g < d0 - 1e-3)
    assert not any(alive for g, alive in seen if g > d0 + 1e-3)
    assert max(g for g, _ in seen) > 0.08  # went on beyond: a V bridge would still hold
    assert sorted(sim._a["film_volume"].tolist()) == [total // 2, total - total // 2]


@pytest.mark.parametrize("cap", [
    {"law": "soulie", "rupture": "lian", "migration": {"chi": 1.0, "V_max": 2e-3, "film": 2e-3}},
    {"law": "maugis", "rupture": 0.05, "migration": {"chi": 0.0, "saturation": 0.002, "V_min": 0.1}},
])
def test_liquid_is_conserved_for_other_laws_rules_and_volumes(cap):
    sim = _sim(dict(N=300, I=0.1, Pstar=0.5, capillary=cap))
    total = sim.liquid_total()
    vmax = round(cap["migration"].get("V_max", 1e-3) / sim.mconsts[MG.M_QUANTUM])
    assert vmax == Q
    for _ in range(4):
        sim.advance_steps(2000)
        assert sim.liquid_total() == total
        _check_invariants(sim)
    vol = sim._a["bridge_volume"]
    assert np.count_nonzero((vol > 0) & (vol < Q)) > 20
    if cap["migration"].get("V_min"):  # no bridge below V_min
        assert vol[vol > 0].min() >= int(sim.mconsts[MG.M_VMIN])


def test_a_migration_run_chained_from_a_constant_v_state_keeps_its_bridges():
    """Chaining from a constant-V state (docs/migration.md): each inherited bridge holds V;
    by default the run's liquid is V per inherited bridge (empty films); with films that
    always fill a bridge and V_max = V the chained run is the constant-V chain to the bit;
    a film / saturation smaller than what the bridges hold is a clear error."""
    cap = {"law": "maugis_classic"}
    ref = _sim(dict(N=300, I=0.1, Pstar=0.5, capillary=cap))
    ref.advance_steps(1500)
    start = {k: np.array(v, copy=True) for k, v in ref.state().items()}
    n_b = int(start["bridge_alive"].sum())
    assert n_b > 100
    nxt = dict(N=300, I=0.05, Pstar=0.5)
    plain = DEMSimulation(dict(nxt, capillary=cap))
    plain.initialize(0, start=start)
    full = DEMSimulation(dict(nxt, capillary={**cap, "migration": {"film": 1.0}}))
    full.initialize(0, start=start)
    vol = full._a["bridge_volume"]
    assert np.array_equal(vol > 0, full._a["bridge_alive"]) and set(np.unique(vol)) == {0, Q}
    total = full.liquid_total()
    plain.advance_steps(1500)
    full.advance_steps(1500)
    assert _digest(plain.state()) == _digest(full.state(), LIQUID_KEYS)
    assert full.liquid_total() == total
    _check_invariants(full)
    default = DEMSimulation(dict(nxt, capillary={**cap, "migration": {"chi": 0.8}}))
    default.initialize(0, start=start)
    assert default.liquid_total() == n_b * Q and default._a["film_volume"].sum() == 0
    default.advance_steps(500)
    assert default.liquid_total() == n_b * Q
    _check_invariants(default)
    short = DEMSimulation(dict(nxt, capillary={**cap, "migration": {"film": 1e-6}}))
    with pytest.raises(RunFailure, match=r"capillary.migration: the start state's \d+ bridges hold"):
        short.initialize(0, start=start)
