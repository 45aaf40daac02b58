"""Stress tensor and its decompositions (SPEC §1.7: T1.15, 2.14, 2.15).

``sigma = (1/Omega) [ sum_i m_i dv_i ⊗ dv_i + sum_pairs F_ij ⊗ r_ij ]`` with
``dv_i`` the velocity relative to the mean flow in the centre-of-mass frame
(:meth:`Configuration.peculiar_velocities`, T1.15), ``F_ij``
the force exerted by i on j and ``r_ij`` the branch vector from i to j (nearest image).
Soil-mechanics signs: compression (repulsion, F_ij along +r_ij) is positive.

Two decompositions, each exact:
* by pair kind: ``total = kinetic + contact + distant`` (contact: pairs with gap < 0;
  distant: the other pairs, i.e. distant capillary bridges);
* by force kind: ``total = kinetic + capillary + normal_elastic + normal_viscous +
  tangential`` (+ ``other`` = whatever of ``PairData.force`` the four parts do not
  explain, e.g. rolling resistance; zero for the standard DEM model).

All tensors are (3, 3) float64 in stress units (reduced units: P).
"""

from __future__ import annotations

import numpy as np

from wetshear.measure.blocksum import (
    BLOCK,
    PAIR_PARTS,
    outer_sum,
    pair_stress_sums,
    weighted_outer_sum,
)

PARTS = ("kinetic", "contact", "distant", "capillary", "normal_elastic", "normal_viscous",
         "tangential", "other")


def pair_stress(force: np.ndarray, branch: np.ndarray, volume: float) -> np.ndarray:
    """(1/Omega) sum_k F_k ⊗ r_k.

    Parameters
    ----------
    force, branch : (M, 3) — force exerted by i on j, branch vector i -> j
    volume : cell volume Omega

    Returns
    -------
    (3, 3) float64, ``[a, b] = sum F_a r_b / Omega``.
    """
    force = np.ascontiguousarray(np.asarray(force, float).reshape(-1, 3))
    branch = np.ascontiguousarray(np.asarray(branch, float).reshape(-1, 3))
    # fixed blocks of pairs, parallel, partials added in block order: thread-count
    # independent bits (wetshear.measure.blocksum)
    return outer_sum(force, branch, BLOCK) / volume


def kinetic_stress(peculiar: np.ndarray, masses: np.ndarray, volume: float) -> np.ndarray:
    """(1/Omega) sum_i m_i dv_i ⊗ dv_i of peculiar velocities dv (N, 3); (3, 3)."""
    dv = np.ascontiguousarray(np.asarray(peculiar, float).reshape(-1, 3))
    m = np.ascontiguousarray(np.asarray(masses, float))
    return weighted_outer_sum(m, dv, BLOCK) / volume


class Stress:
    """Stress tensor and its parts for one configuration (freud style).

    After :meth:`compute`: ``total`` and each of :data:`PARTS` as (3, 3) arrays (stress
    units), ``N1 = s11 - s22``, ``N2 = s22 - s33`` (T2.16), ``pressure = tr/3``,
    ``mu = |s12|/s22`` and :meth:`shares` (fraction of sigma_12 carried by each part).
    """

    def __init__(self):
        self._parts: dict[str, np.ndarray] | None = None

    def compute(self, config) -> "Stress":
        p = config.pairs
        V = config.volume
        n = p.normal if len(p.i) else np.zeros((0, 3))
        parts = {"kinetic": kinetic_stress(config.peculiar_velocities(), config.masses, V)}
        # every pair part in one parallel pass over fixed blocks of pairs (thread-count
        # independent bits, wetshear.measure.blocksum)
        c = np.ascontiguousarray
        sums = pair_stress_sums(
            c(np.asarray(p.branch, float).reshape(-1, 3)), c(n), c(np.asarray(p.force, float).reshape(-1, 3)),
            c(np.asarray(p.force_normal_elastic, float)), c(np.asarray(p.force_normal_viscous, float)),
            c(np.asarray(p.force_capillary, float)), c(np.asarray(p.force_tangential, float).reshape(-1, 3)),
            c(np.asarray(p.contact, bool)), BLOCK)
        for q, name in enumerate(PAIR_PARTS):
            parts[name] = sums[q] / V
        self._parts = parts
        return self

    def __getattr__(self, name):
        if name in PARTS and self.__dict__.get("_parts") is not None:
            return self._parts[name]
        raise AttributeError(name)

    @property
    def total(self) -> np.ndarray:
        return self._parts["kinetic"] + self._parts["contact"] + self._parts["distant"]

    @property
    def N1(self) -> float:
        s = self.total
        return float(s[0, 0] - s[1, 1])

    @property
    def N2(self) -> float:
        s = self.total
        return float(s[1, 1] - s[2, 2])

    @property
    def pressure(self) -> float:
        return float(np.trace(self.total) / 3.0)

    @property
    def mu(self) -> float:
        s = self.total
        return float(abs(s[0, 1]) / s[1, 1]) if s[1, 1] != 0 else float("nan")

    def shares(self) -> dict[str, float]:
        """``sigma12_<part>_share`` = sigma_12^part / sigma_12 (symmetrized 12 component)."""
        s12 = 0.5 * (self.total[0, 1] + self.total[1, 0])
        out = {}
        for k in PARTS:
            if k == "other":
                continue
            part = self._parts[k]
            v = 0.5 * (part[0, 1] + part[1, 0])
            out[f"sigma12_{k}_share"] = float(v / s12) if s12 != 0 else float("nan")
        return out
