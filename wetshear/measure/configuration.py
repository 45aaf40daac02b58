"""The engine-independent snapshot every measurement works on.

Engines build a :class:`Configuration` (``Simulation.configuration()``); measurements never
look inside an engine. Saved configurations (``np.savez`` of :meth:`Configuration.to_arrays`)
load back with :meth:`Configuration.from_arrays`, so every quantity can be recomputed
without re-simulating.

Conventions (SPEC): soil-mechanics signs (compression positive); direction 1 = flow (x),
2 = gradient (y), 3 = vorticity (z); reduced units of the engine (DEM: a = m = P = 1).
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, fields
from functools import cached_property

import numpy as np


@dataclass
class PairData:
    """Interacting or near pairs (each unordered pair once, i < j not required).

    Attributes (M = number of pairs)
    ----------
    i, j : (M,) int64
        Grain indices.
    branch : (M, 3) float64
        Branch vector r_ij = r_j - r_i (nearest Lees-Edwards image), length units.
    gap : (M,) float64
        Surface gap g = |r_ij| - (a_i + a_j)/2; negative = overlap h = -g.
    force : (M, 3) float64
        Total force exerted by i on j (repulsion points along +r_ij).
    force_normal_elastic : (M,) float64
        Elastic normal force N_e (>= 0, repulsive), 0 when not in contact.
    force_normal_viscous : (M,) float64
        Normal viscous (damping or lubrication) force, signed, >0 repulsive.
    force_capillary : (M,) float64
        Capillary force, signed (<= 0: attractive), 0 when no bridge.
    force_tangential : (M, 3) float64
        Tangential force exerted by i on j (perpendicular to r_ij).
    contact : (M,) bool
        In contact (gap < 0).
    bridge : (M,) bool
        A capillary bridge exists (per-pair state, SPEC §1.3).
    contact_age : (M,) float64
        Time since the contact formed (time units; NaN when not in contact).
    bridge_age : (M,) float64
        Time since the bridge formed (time units; NaN when no bridge).
    bridge_volume : (M,) float64 or None
        Liquid volume of each pair's bridge (a^3; 0 when no bridge) under liquid migration
        (SPEC §1.11); ``None`` where every bridge holds the run's V.
    """

    i: np.ndarray
    j: np.ndarray
    branch: np.ndarray
    gap: np.ndarray
    force: np.ndarray
    force_normal_elastic: np.ndarray
    force_normal_viscous: np.ndarray
    force_capillary: np.ndarray
    force_tangential: np.ndarray
    contact: np.ndarray
    bridge: np.ndarray
    contact_age: np.ndarray
    bridge_age: np.ndarray
    bridge_volume: np.ndarray | None = None

    @property
    def interacting(self) -> np.ndarray:
        """(M,) bool: pairs that carry a force (contacts and bridges)."""
        return self.contact | self.bridge

    @cached_property
    def normal(self) -> np.ndarray:
        """(M, 3) unit vectors n_ij along the branch vector (computed once per snapshot: a
        sample reads it several times)."""
        return self.branch / np.linalg.norm(self.branch, axis=1)[:, None]


@dataclass
class Configuration:
    """A snapshot of a sheared periodic (Lees-Edwards) cell.

    Attributes (N grains)
    ----------
    positions : (N, 3) float64
        Positions wrapped into the cell [0, L1) x [0, L2) x [0, L3).
    velocities : (N, 3) float64
        Total velocities (streaming part gamma_dot x_2 e_1 included).
    diameters : (N,) float64
    masses : (N,) float64
    box : (3,) float64
        Cell edges (L1, L2, L3).
    shear_rate : float
        gamma_dot.
    image_shift : float
        Lees-Edwards shift Delta of the upper image along 1 (wrapped to [0, L1)).
    strain, time : float
    pairs : PairData
    parameters : dict
        Physical parameters measurements may need (e.g. ``F0``, ``D0``, ``Pstar``, ``P``).
    dilation_rate : float
        Relative rate of the cell edge along 2, dL2/dt / L2 (0 at fixed volume): the mean
        flow is ``gamma_dot x_2 e_1 + (dL2/dt / L2) x_2 e_2``.
    angular_velocities : (N, 3) float64 or None
        Grain angular velocities (rad per time unit); ``None`` where the engine gives none
        (left out of :meth:`to_arrays` then).
    film_volumes : (N,) float64 or None
        Free liquid film of each grain (a^3) under liquid migration (SPEC §1.11); ``None``
        without.
    """

    positions: np.ndarray
    velocities: np.ndarray
    diameters: np.ndarray
    masses: np.ndarray
    box: np.ndarray
    shear_rate: float
    image_shift: float
    strain: float
    time: float
    pairs: PairData
    parameters: dict
    dilation_rate: float = 0.0
    angular_velocities: np.ndarray | None = None
    film_volumes: np.ndarray | None = None

    @property
    def volume(self) -> float:
        return float(np.prod(self.box))

    @property
    def solid_fraction(self) -> float:
        """Phi = sum pi a_i^3 / 6 / Omega."""
        return float(np.pi * np.sum(self.diameters**3) / 6.0 / self.volume)

    def peculiar_velocities(self) -> np.ndarray:
        """(N, 3) velocities relative to the mean flow, in the centre-of-mass frame (T1.15).

        ``dv_i = v_i - gamma_dot x2_i e1 - (dL2/dt / L2) x2_i e2 - <.>_m``, the last term
        the mass-weighted mean of the first three. Under pressure control the grains' mean
        velocity along 1 drifts by about -gamma_dot (L2 - L2_start)/2 (the streaming
        velocity of a grain does not follow the cell's dilation, and pair forces and
        Lees–Edwards wraps conserve the momentum); chained runs inherit the drift. It is a
        uniform translation, physically immaterial, and removed here so that kinetic
        stresses and profiles are measured in the centre-of-mass frame. Subtracting the
        mean also makes ``dv`` independent of the (arbitrary) origin of x2."""
        from wetshear.measure.blocksum import BLOCK, peculiar

        # compiled, parallel over fixed blocks of grains: the same bits on any number of
        # threads (measure/blocksum.py)
        c = np.ascontiguousarray
        return peculiar(c(np.asarray(self.positions, float).reshape(-1, 3)),
                        c(np.asarray(self.velocities, float).reshape(-1, 3)),
                        c(np.asarray(self.masses, float)), float(self.shear_rate),
                        float(self.dilation_rate), BLOCK)

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Flat dict for ``np.savez``."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "pairs":
                for g in fields(PairData):
                    if getattr(value, g.name) is not None:  # optional fields: left out
                        out["pairs." + g.name] = np.asarray(getattr(value, g.name))
            elif f.name == "parameters":
                for k, v in value.items():
                    out["parameters." + k] = np.asarray(v)
            elif value is not None:  # an optional field the engine does not give is left out
                out[f.name] = np.asarray(value)
        return out

    @classmethod
    def from_arrays(cls, arrays) -> "Configuration":
        pairs = PairData(**{g.name: np.asarray(arrays["pairs." + g.name]) for g in fields(PairData)
                            if "pairs." + g.name in arrays or g.default is MISSING})
        params = {k.split(".", 1)[1]: arrays[k].item() if np.ndim(arrays[k]) == 0 else np.asarray(arrays[k])
                  for k in arrays if k.startswith("parameters.")}
        kw = {}
        for f in fields(cls):
            if f.name in ("pairs", "parameters"):
                continue
            if f.name not in arrays and f.default is not MISSING:
                continue  # saved before the field existed: its default
            a = np.asarray(arrays[f.name])
            kw[f.name] = a.item() if a.ndim == 0 else a
        return cls(pairs=pairs, parameters=params, **kw)
