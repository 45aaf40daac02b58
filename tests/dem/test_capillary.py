"""Capillary bridges (SPEC §1.3): force laws versus gap, formation and rupture rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wetshear.dem.capillary import capillary_force_py, rupture_distance
from wetshear.dem.params import CapillaryModel, DEMParams

V = 1e-3
F0 = 1.0


def maugis_t21(g):
    return -F0 if g <= 0 else -F0 * (1 - 1 / math.sqrt(1 + 2 * V / (math.pi * 1.0 * g * g)))


def maugis_radius_form(g):
    R = 0.5
    return -F0 if g <= 0 else -F0 * (1 - 1 / math.sqrt(1 + 2 * V / (math.pi * R * g * g)))


def soulie(g):
    R = 0.5
    Vs = V / R**3
    A = -1.1 * Vs**-0.53
    B = -0.0082 * math.log(Vs) + 0.48
    C = 0.0018 * math.log(Vs) + 0.078
    gamma = F0 / (math.pi * 1.0)  # F0 = pi Gamma a
    return -math.pi * gamma * R * (C + math.exp(A * max(g, 0.0) / R + B))


@pytest.mark.parametrize("law,formula", [("maugis", maugis_t21), ("maugis_classic", maugis_radius_form),
                                         ("soulie", soulie)])
def test_capillary_force_versus_gap_equals_the_formula(law, formula):
    for g in (-1e-3, 0.0, 1e-4, 3e-3, 0.01, 0.05, 0.1):
        assert capillary_force_py(law, g, F0, V) == pytest.approx(formula(g), rel=1e-12)
    assert capillary_force_py("none", 0.01, F0, V) == 0.0


def test_rupture_distance_rules():
    assert rupture_distance("cube_root", V) == pytest.approx(0.1)
    assert rupture_distance("lian", V) == pytest.approx(0.1 + 0.1 * 0.01)
    assert rupture_distance(0.01, V) == 0.01


def _wet(hysteresis=True, law="maugis"):
    return DEMParams(N=2, I=1e-9, control="volume", Pstar=1.0, V=V,
                     capillary=CapillaryModel(law=law, hysteresis=hysteresis))


def _approach_and_separate(probe, gaps):
    r0 = np.array([9.5, 10.0, 10.0])
    out = []
    for g in gaps:
        f, _ = probe.step(r0, r0 + np.array([1.0 + g, 0, 0]))
        out.append((bool(probe.bridge[0]), f[0]))
    return out


def test_bridge_forms_at_contact_and_breaks_beyond_rupture_distance(pair_probe):
    probe = pair_probe(_wet(hysteresis=True))
    D0 = 0.1
    approach = [0.2, 0.15, 0.099, 0.05, 0.01, 1e-4]
    states = _approach_and_separate(probe, approach)
    assert not any(b for b, _ in states)  # no bridge before touching
    assert all(f == 0.0 for _, f in states)
    states = _approach_and_separate(probe, [-1e-4, 0.01, 0.05, 0.0999])
    assert all(b for b, _ in states)  # formed at contact, persists up to D0
    for (_, f), g in zip(states[1:], [0.01, 0.05, 0.0999], strict=True):
        assert f == pytest.approx(maugis_t21(g), rel=1e-9)  # force on j, along +x
    states = _approach_and_separate(probe, [D0 + 1e-3, 0.05])
    assert not states[0][0] and not states[1][0]  # broken beyond D0, not re-formed at a gap


def test_bridge_without_hysteresis_exists_whenever_gap_below_rupture_distance(pair_probe):
    probe = pair_probe(_wet(hysteresis=False))
    states = _approach_and_separate(probe, [0.2, 0.11, 0.09, 0.05, 0.11])
    assert [b for b, _ in states] == [False, False, True, True, False]
    assert states[2][1] == pytest.approx(maugis_t21(0.09), rel=1e-9)


def test_distant_bridge_acts_normally_only(pair_probe):
    probe = pair_probe(_wet(hysteresis=False))
    r0 = np.array([9.5, 10.0, 10.0])
    f, spring = probe.step(r0, r0 + np.array([1.05, 0, 0]), v1=(0, 0.3, 0), w1=(1.0, 2.0, 0))
    assert f[1] == 0.0 and f[2] == 0.0 and np.all(spring == 0.0)


@pytest.mark.parametrize("theta", [0.0, 0.3, 0.8])
def test_soulie_law_with_a_contact_angle_uses_the_surface_tension_of_F0(theta):
    """Soulie et al. (T1.26-1.27) with F0 = pi Gamma a cos(theta), the contact force P*
    refers to: F = -pi Gamma R (C + exp(A g/R + B)), evaluated from Gamma directly."""
    V, F0, a = 1e-3, 0.7, 1.0
    R = a / 2
    gamma = F0 / (math.pi * a * math.cos(theta))
    vs = V / R**3
    A = -1.1 * vs ** (-0.53)
    B = (-0.148 * math.log(vs) - 0.96) * theta**2 - 0.0082 * math.log(vs) + 0.48
    C = 0.0018 * math.log(vs) + 0.078
    for g in (0.0, 0.01, 0.05):
        expected = -math.pi * gamma * R * (C + math.exp(A * g / R + B))
        assert capillary_force_py("soulie", g, F0, V, theta) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("law", ["maugis", "maugis_classic", "soulie", "none"])
def test_every_law_is_constant_in_contact_and_every_rule_keeps_the_bridge(law):
    """The step kernel gives a contact (g <= 0) the law's g = 0 force and a live bridge
    (capillary.py): both must hold for every law and rule."""
    from wetshear.dem.capillary import LAWS, RULES, bridge_update, capillary_force, law_constants

    c1, c2, c3 = law_constants(law, 1e-3, 0.3)
    at0 = capillary_force(LAWS[law], 0.0, 1.0, c1, c2, c3)
    for g in (-0.05, -1e-3, -1e-12, -0.0, 0.0):
        assert capillary_force(LAWS[law], g, 1.0, c1, c2, c3) == at0
        for rule in RULES.values():
            for alive in (False, True):
                assert bridge_update(rule, alive, g, 0.1)
    # and the laws do vary out of contact (the test is not vacuous)
    if law != "none":
        assert capillary_force(LAWS[law], 0.05, 1.0, c1, c2, c3) != at0


@pytest.mark.parametrize("rule", ["hysteresis", "no_hysteresis"])
def test_forms_apart_tells_which_rules_form_bridges_between_separated_grains(rule):
    """The pair loop skips a pair in range without contact and without a bridge when the
    rule cannot form one apart (kernel pass 1): forms_apart must say exactly that."""
    from wetshear.dem.capillary import RULES, bridge_update, forms_apart

    D0 = 0.1
    forms = [bridge_update(RULES[rule], False, g, D0) for g in np.linspace(1e-9, D0, 101)]
    assert forms_apart(RULES[rule]) == any(forms)
    assert forms_apart(RULES[rule]) == (rule == "no_hysteresis")
