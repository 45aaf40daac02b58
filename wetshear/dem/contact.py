"""Contact-law sub-models (SPEC §1.2, T1.6–T1.13): one small numba function each.

Hertz normal elasticity, zeta-based normal damping, incremental Mindlin tangential spring
with objectivity, Elata–Berryman unloading and the Coulomb projection. The pair loop in
:mod:`wetshear.dem.kernel` composes them; nothing here knows about the cell or the list.

Units: reduced (a = m = P = 1); ``Et = E/(1-nu^2) = kappa^(3/2)``.

Documented modelling choices
----------------------------
* Coulomb cone on the **elastic** normal force N_e (SPEC §1.2): |T| <= mu N_e. LAMMPS'
  ``pair_style granular`` caps with |N_e + N_v| instead.
* Normal clamp (``DEMParams.normal_clamp``, default on, as LAMMPS' ``limit_damping``): when
  N_e + N_v < 0 the viscous force is set to N_v = -N_e, so a contact never pulls through
  its dashpot (the capillary force is separate and unaffected). Without it the tensile
  N_v ~ h^(1/4) dh/dt outlasts N_e ~ h^(3/2) on unloading: at zeta = 0.98 two colliding
  grains creep towards h = 0 and never separate (restitution 0). With it the restitution
  is a function of zeta only (0.123 at zeta = 0.98), velocity independent.
* Objectivity: the stored spring is first rotated with the contact normal (its component
  along the new normal removed, magnitude kept), then spun about the normal by the mean of
  the two grains' spin angles over the step, then rescaled on unloading (Elata–Berryman),
  then incremented by -K_T v_t dt, then projected onto the Coulomb disc. The rotation
  (:func:`objective_rotation`) lives in :mod:`wetshear.pairs`, shared with the frictional
  contacts of the suspension engine, and is re-exported here.
"""

from __future__ import annotations

import math

import numba as nb

from wetshear.pairs import objective_rotation, objective_rotation_series

__all__ = ["objective_rotation", "objective_rotation_series"]


@nb.njit(cache=True, inline="always")
def hertz_normal(h, sqrt_aeff, Et):
    """Hertz elastic normal force and stiffness (T1.7, T1.8).

    h : overlap (> 0 in contact), sqrt_aeff : sqrt(a_eff), Et = E/(1-nu^2).
    Returns (N_e, K_N, sqrt(h)) = ((Et/3) sqrt(a_eff) h^(3/2), (Et/2) sqrt(a_eff) h^(1/2), h^(1/2)).
    """
    sh = math.sqrt(h)
    return (Et / 3.0) * sqrt_aeff * h * sh, 0.5 * Et * sqrt_aeff * sh, sh


@nb.njit(cache=True, inline="always")
def zeta_damping(sqrt_h, hdot, damping_prefactor, sqrt_aeff):
    """Normal viscous force N_v = alpha_N(h) dh/dt (T1.9–1.10), > 0 when approaching.

    ``damping_prefactor = zeta sqrt(2 m* Et)``, so alpha_N = prefactor (a_eff h)^(1/4),
    i.e. 2 zeta sqrt(m* K_N): the restitution coefficient is velocity independent.
    Takes sqrt(h) and sqrt(a_eff) (already known to the caller: one square root less).
    """
    return damping_prefactor * math.sqrt(sqrt_aeff * sqrt_h) * hdot


@nb.njit(cache=True, inline="always")
def clamp_viscous(Ne, Nv, clamp):
    """Viscous normal force after the optional normal clamp: -N_e when ``clamp`` and
    N_e + N_v < 0 (the contact's normal repulsive part N_e + N_v is then 0), else N_v."""
    if clamp and Ne + Nv < 0.0:
        return -Ne
    return Nv


@nb.njit(cache=True, inline="always")
def elata_berryman_factor(sqrt_h_new, sqrt_h_old):
    """Unloading rescale K_T(h_new)/K_T(h_old) = sqrt(h_new/h_old) when h decreases, else 1.

    Takes square roots of the overlaps (the pair history stores sqrt(h_old)). K_T is
    proportional to K_N ~ h^(1/2) (T1.11–1.12), so scaling |T| by this ratio on unloading
    never creates elastic tangential energy T^2/(2 K_T)."""
    if sqrt_h_old > 0.0 and sqrt_h_new < sqrt_h_old:
        return sqrt_h_new / sqrt_h_old
    return 1.0


@nb.njit(cache=True, inline="always")
def mindlin_increment(tx, ty, tz, KT, vtx, vty, vtz, dt):
    """Incremental Mindlin spring: T += -K_T v_t dt (T1.11). v_t: tangential velocity of
    j's contact point relative to i's; T: force exerted by i on j."""
    f = KT * dt
    return tx - f * vtx, ty - f * vty, tz - f * vtz


@nb.njit(cache=True, inline="always")
def coulomb_projection(tx, ty, tz, limit):
    """Project T onto the disc |T| <= limit = mu N_e (T1.13); returns (tx, ty, tz, sliding)."""
    t2 = tx * tx + ty * ty + tz * tz
    if t2 > limit * limit:
        if t2 == 0.0:
            return 0.0, 0.0, 0.0, True
        f = limit / math.sqrt(t2)
        return tx * f, ty * f, tz * f, True
    return tx, ty, tz, False


def tangential_stiffness_ratio(nu: float) -> float:
    """K_T / K_N = (2 - 2 nu)/(2 - nu) (T1.12)."""
    return (2.0 - 2.0 * nu) / (2.0 - nu)


def hertz_contact_time(force_scale: float, Et: float, aeff: float = 1.0, mstar: float = 0.5) -> float:
    """Duration of an undamped Hertz binary collision whose peak force is ``force_scale``.

    With N_e = k h^(3/2), k = (Et/3) sqrt(a_eff), a head-on collision at relative speed v
    reaches h_max = (5 m* v^2/(4 k))^(2/5) and lasts t_c = 2.9432 h_max / v
    (= 2.87 (m*^2/(R* E*^2 v))^(1/5) with E* = Et/2, R* = a_eff/2 up to rounding of the
    constant). Here v is the impact speed that makes the peak force equal ``force_scale``.
    """
    k = Et / 3.0 * math.sqrt(aeff)
    h_max = (force_scale / k) ** (2.0 / 3.0)
    v = math.sqrt(4.0 * k * h_max**2.5 / (5.0 * mstar))
    return HERTZ_DURATION_CONSTANT * h_max / v


# t_c v / h_max for the undamped Hertz collision: 2 * sqrt(pi) Gamma(2/5) / (5/2 Gamma(9/10))
HERTZ_DURATION_CONSTANT = 2.0 * math.sqrt(math.pi) * math.gamma(0.4) / (2.5 * math.gamma(0.9))
