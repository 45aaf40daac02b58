"""Capillary bridge sub-models (SPEC §1.3, T1.22–T1.28, T2.1): force laws and the
formation/rupture rules, one numba function each.

Force laws share one signature ``law(g, F0, c1, c2, c3) -> F_cap`` (signed, <= 0 =
attractive, acting along the centre line), with g the surface gap (g <= 0 in contact) and
law constants c1..c3 prepared once in Python by :func:`law_constants`:

* ``maugis`` (T2.1 as printed): F = -F0 (1 - 1/sqrt(1 + c1/g^2)), c1 = 2V/(pi a), with a
  the diameter exactly as written in the study;
* ``maugis_classic`` (default): the classical Maugis form (Pitois et al.) written with the
  radius R = a/2, c1 = 2V/(pi R) = 4V/(pi a). The default because its results agree with the
  study's own statements where T2.1 as printed does not (SPEC §1.3 (i)-(iii); evidence in
  docs/validation.md "Cohesive model audit"): D0 -> D0/10 lowers mu* by 9 % (study: ~10 %;
  T2.1 as printed: 6 %), and mu* sits as close to or closer to Soulie's than T2.1's does;
* ``soulie`` (T1.26–1.27): F = -pi Gamma R (C + exp(A g/R + B)); with F0 = pi Gamma a cos(theta)
  (the Maugis contact force, which P* = P a^2/F0 measures) pi Gamma R = F0/(2 cos theta), so
  F = -(F0/2)(C/cos theta + exp(A g/R + B - ln cos theta)): c1 = A/R, c2 = B - ln cos theta,
  c3 = C/cos theta (theta = 0: c2 = B, c3 = C); in contact its g = 0 value;
* ``none``: 0 (dry).

In contact (g <= 0) every law takes its g = 0 value and every rule keeps or forms the
bridge: the step kernel relies on this (a contact's bridge force is one constant per run;
``tests/dem/test_capillary.py`` checks it for every law and rule). A new law or rule must
keep that property or change the contact branch of ``kernel._pair_share``.

Bridge rules ``rule(alive, g, D0) -> alive`` (per-pair persistent flag):
``hysteresis`` forms at contact (g <= 0), breaks when g > D0; ``no_hysteresis`` exists
whenever g <= D0.

The pair loop calls :func:`capillary_force` / :func:`bridge_update`, the single place that
maps the integer law/rule code (fixed when the kernel is set up, constant through a run,
so the branch is loop invariant) onto these functions.
"""

from __future__ import annotations

import math

import numba as nb

LAWS = {"none": 0, "maugis": 1, "maugis_classic": 2, "soulie": 3}
RULES = {"hysteresis": 0, "no_hysteresis": 1}


@nb.njit(cache=True, inline="always")
def law_none(g, F0, c1, c2, c3):
    """Dry: no capillary force."""
    return 0.0


@nb.njit(cache=True, inline="always")
def law_maugis(g, F0, c1, c2, c3):
    """Maugis (T2.1): -F0 in contact, -F0 (1 - 1/sqrt(1 + c1/g^2)) for g > 0."""
    if g <= 0.0:
        return -F0
    return -F0 * (1.0 - 1.0 / math.sqrt(1.0 + c1 / (g * g)))


@nb.njit(cache=True, inline="always")
def law_soulie(g, F0, c1, c2, c3):
    """Soulié et al. (T1.26–1.27): -(F0/2)(C + exp(A g/R + B)), g clamped at 0."""
    if g < 0.0:
        g = 0.0
    return -0.5 * F0 * (c3 + math.exp(c1 * g + c2))


@nb.njit(cache=True, inline="always")
def capillary_force(law, g, F0, c1, c2, c3):
    """Dispatch on the law code of :data:`LAWS` (maugis and maugis_classic differ by c1)."""
    if law == 1 or law == 2:
        return law_maugis(g, F0, c1, c2, c3)
    if law == 3:
        return law_soulie(g, F0, c1, c2, c3)
    return law_none(g, F0, c1, c2, c3)


@nb.njit(cache=True, inline="always")
def rule_hysteresis(alive, g, D0):
    """Standard rule: a bridge forms when the grains touch and breaks beyond D0."""
    if g <= 0.0:
        return True
    if g > D0:
        return False
    return alive


@nb.njit(cache=True, inline="always")
def rule_no_hysteresis(alive, g, D0):
    """Variant: a bridge exists whenever g <= D0."""
    return g <= D0


@nb.njit(cache=True, inline="always")
def bridge_update(rule, alive, g, D0):
    """Dispatch on the rule code of :data:`RULES`."""
    if rule == 1:
        return rule_no_hysteresis(alive, g, D0)
    return rule_hysteresis(alive, g, D0)


@nb.njit(cache=True, inline="always")
def forms_apart(rule):
    """Whether rule ``rule`` can form a bridge between grains apart (0 < g <= D0): the pair
    loop skips a pair in range without contact and without a bridge where it cannot
    (``kernel._pair_share`` pass 1); ``tests/dem/test_capillary.py`` checks this against
    :func:`bridge_update` for every rule."""
    return rule == 1


def rupture_distance(rupture, V: float, theta: float = 0.0) -> float:
    """Rupture gap D0 / a (SPEC §1.3): ``cube_root`` V^(1/3), ``lian`` (T1.28)
    (1 + theta/2)(V^(1/3) + 0.1 V^(2/3)), or an explicit number.

    Units of the ``lian`` rule: Lian et al. (1993) give D_rup = (1 + theta/2) V^(1/3); the
    V^(2/3) correction is Willett et al.'s (2000), written in radius units:
    D_rup/R = (1 + theta/2)((V/R^3)^(1/3) + 0.1 (V/R^3)^(2/3)), i.e.
    D_rup = (1 + theta/2)(V^(1/3) + 0.1 V^(2/3)/R) = (1 + theta/2)(V^(1/3) + 0.2 V^(2/3)/a).
    We evaluate T1.28 as SPEC writes it (0.1 V^(2/3) with lengths in units of the diameter
    a); the radius form differs by 0.1 V^(2/3): 1 % of D0 at V = 1e-3 a^3, 2 % at 1e-2 a^3
    (documented in docs/dem.md)."""
    if rupture == "cube_root":
        return V ** (1.0 / 3.0)
    if rupture == "lian":
        return (1.0 + theta / 2.0) * (V ** (1.0 / 3.0) + 0.1 * V ** (2.0 / 3.0))
    return float(rupture)


def law_constants(law: str, V: float, theta: float = 0.0, a: float = 1.0) -> tuple[float, float, float]:
    """Constants (c1, c2, c3) of a force law for meniscus volume V (a^3), diameter a."""
    if law == "maugis":
        return 2.0 * V / (math.pi * a), 0.0, 0.0
    if law == "maugis_classic":
        return 4.0 * V / (math.pi * a), 0.0, 0.0
    if law == "soulie":
        R = a / 2.0
        lnv = math.log(V / R**3)
        A = -1.1 * (V / R**3) ** (-0.53)
        B = (-0.148 * lnv - 0.96) * theta**2 - 0.0082 * lnv + 0.48
        C = 0.0018 * lnv + 0.078
        cos_t = math.cos(theta)  # F0 = pi Gamma a cos(theta): pi Gamma R = F0 / (2 cos theta)
        return A / R, B - math.log(cos_t), C / cos_t
    return 0.0, 0.0, 0.0


def capillary_force_py(law: str, g: float, F0: float, V: float, theta: float = 0.0) -> float:
    """Pure-Python reference of the force laws (for tests and documentation)."""
    c1, c2, c3 = law_constants(law, V, theta)
    return float(capillary_force(LAWS[law], g, F0, c1, c2, c3))
