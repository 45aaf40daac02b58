"""Parameters of the ``suspension`` engine (SPEC §2.5), validated with pydantic.

Reduced units eta0 = 1, a = 1 (diameter of the small / only grain species), P = 1.
Pressure control: ``gamma_dot = Vi`` (T1.66) and L2 adjusts so that sigma_22 = P.
Rate control (fixed volume at ``Phi``, the mode of LF-DEM): the imposed shear rate is also
``gamma_dot = Vi`` in units where the stress unit is P (so ``kappa`` keeps its meaning as
K_N / (a P)); there is no epsdot unknown. Every default is an explicit field.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator


class Polydispersity(BaseModel):
    """Bidisperse size distribution (``size_ratio = 1``: monodisperse, diameter a = 1).

    The LF-DEM comparison uses ``size_ratio = 1.4`` with equal volume fractions."""

    model_config = ConfigDict(extra="forbid")

    size_ratio: float = Field(1.0, ge=1.0, le=4.0, description="large / small diameter")
    large_volume_fraction: float = Field(
        0.5, ge=0.0, le=1.0, description="share of the solid volume in the large species")


class SolverOptions(BaseModel):
    """Linear-solver and neighbour-list settings (SPEC §2.4)."""

    model_config = ConfigDict(extra="forbid")

    backend: Literal["auto", "cholmod", "splu", "direct"] = Field(
        "auto", description="auto = cholmod (CHOLMOD from the cvxopt wheel, METIS ordering from pymetis) when importable, else splu")
    rtol: float = Field(1e-4, gt=0.0, lt=1e-2,
                        description="CG stop: relative error of the velocities in the energy "
                                    "norm (1e-7 before issue 11's second round; 1e-4 leaves "
                                    "mu*, Phi, eta_r unchanged and costs ~20 % less, "
                                    "docs/benchmarks.md)")
    refactor_iterations: int = Field(
        0, ge=0,
        description="refactorize once a preconditioned CG solve needs more iterations; "
                    "0 = automatic, round(8 (N/500)^(1/3)) (factor / iteration cost grows ~N^(2/3)); "
                    "with friction round(20 (N/500)^(1/3)) (stick -> slide switches make the "
                    "iterations grow faster)")
    max_iterations: int = Field(200, ge=5, description="CG iterations before a forced refactor")
    constraint_rtol: float = Field(
        1e-5, gt=0.0, lt=1e-2, json_schema_extra={"identity_neutral": 1e-5},
        description="CG stop, pressure control: the residual of the cell balance "
                    "(sigma_22 = P row) relative to its right-hand side, i.e. sigma_22/P "
                    "to this precision (the energy-norm stop alone does not bound it; "
                    "neutral for run ids: at the former rtol = 1e-7 the row already met it)")
    skin: float = Field(0.1, gt=0.0, le=1.0,
                        description="pair-list skin beyond g_max (units of the pair mean diameter)")
    contact_stability: float = Field(
        0.5, gt=0.0, le=2.0,
        description="dt <= contact_stability * xi_N(g)/K_N for contacts (explicit-predictor stability)")


class SuspensionParams(BaseModel):
    """Physical and numerical parameters of one suspension run (SPEC §2)."""

    model_config = ConfigDict(extra="forbid")

    N: int = Field(1372, ge=2, description="number of grains")
    Vi: float = Field(0.01, gt=0.0, description="viscous number eta0 gamma_dot / P (T1.66) = gamma_dot")
    control: Literal["pressure", "rate"] = Field(
        "pressure", description="pressure: L2 free, sigma_22 = P; rate: fixed volume at Phi")
    Phi: float = Field(0.58, gt=0.0, lt=0.7,
                       description="solid fraction of the initial packing (and of the fixed volume under rate control)")
    kappa: float = Field(1.0e5, gt=0.0, description="stiffness number K_N / (a P)")
    g_min: float = Field(1.0e-4, gt=0.0, description="lubrication regularisation gap / a")
    g_max: float = Field(0.1, gt=0.0, description="lubrication cutoff gap / a")
    tangential_lubrication: bool = Field(
        False, description="tangential log term xi_T = (pi eta0 a/2) ln(a/(2g)) of the pair drag "
                           "(SPEC §2.1, §2.7); switches on the rotations (6 unknowns per grain, "
                           "torque balance)")
    lubrication_model: Literal["pair", "jeffrey_onishi"] = Field(
        "pair", json_schema_extra={"identity_neutral": "pair"},
        description="form of the tangential lubrication (with tangential_lubrication: true): "
                    "pair = the study's pair drag T1.62, xi_T on the relative velocity at the "
                    "mid-gap point (no resistance to rolling without sliding); jeffrey_onishi = "
                    "the complete Jeffrey-Onishi leading log terms Y^A, Y^B, Y^C of two spheres "
                    "(LF-DEM's model, SPEC §2.7): the same xi_T with the Y^B lever arms and a "
                    "rolling resistance from Y^C (docs/suspension.md)")
    contact_lubrication: Literal["tangent_line", "held"] = Field(
        "tangent_line", json_schema_extra={"identity_neutral": "tangent_line"},
        description="lubrication of overlapping pairs (g < 0): tangent_line = SPEC §2.1, the "
                    "tangent line of xi_N (and of xi_T's log) at g_min continued into the "
                    "overlap, growing with it; held = the value at g = 0 for every overlap "
                    "(LF-DEM's at-contact resistance, for side-by-side runs); general case only")
    stokes_drag: bool = Field(True, description="one-body drag 3 pi eta0 a_i per grain (SPEC §2.3); "
                                                "with rotations also the rotational drag pi eta0 a_i^3 "
                                                "(SPEC §2.7)")
    mu: float = Field(0.0, ge=0.0, le=10.0, json_schema_extra={"identity_neutral": 0.0},
                      description="Coulomb friction coefficient of the contacts (SPEC §2.7); "
                                  "mu > 0 switches on the rotations and the tangential contact spring")
    tangential_stiffness: float = Field(
        0.5, gt=0.0, le=10.0, json_schema_extra={"identity_neutral": 0.5},
        description="K_T / K_N of the tangential contact spring (LF-DEM's 0.5); used when mu > 0")
    contact_relaxation: float = Field(
        1.0e-3, gt=0.0, le=0.1, json_schema_extra={"identity_neutral": 1.0e-3},
        description="relaxation time of the tangential contact spring, in strain units: a "
                    "sticking contact has the dashpot K_T * contact_relaxation / gamma_dot in the "
                    "resistance matrix, so that the stiff spring does not make dt collapse "
                    "(LF-DEM's model, SPEC §2.7); used when mu > 0")
    x_obj: float = Field(0.01, gt=0.0, le=0.2, description="adaptive-dt target (SPEC §2.4)")
    dt_rule: Literal["error", "rate"] = Field(
        "error",
        description="error (default): x_obj bounds the relative change of xi_N and of n_ij "
                    "over a step that the Euler predictor misses (the predictor-corrector "
                    "discrepancy; a step above x_obj is repeated shorter), with the strain "
                    "cap, the contact cap and an a priori pass-through guard; 7-15x fewer "
                    "steps than rate (docs/suspension.md). rate (SPEC §2.4 read literally): "
                    "x_obj bounds the first-order change of xi_N and n_ij over the step from "
                    "their rates at t, and the strain per step")
    min_gap: float = Field(0.01, ge=0.0, le=0.2, description="smallest gap of the initial packing / a")
    equilibrate_collisions: float = Field(
        0.0, ge=0.0, le=1000.0,
        description="hard-sphere EDMD collisions per grain applied to a fresh packing "
                    "(50 for the isotropic-viscosity protocol, SPEC 2.6; 0 = none)")
    aspect: tuple[float, float, float] = Field(
        (1.0, 1.0, 1.0), description="initial cell edge ratios L1 : L2 : L3")
    polydispersity: Polydispersity = Field(default_factory=Polydispersity)
    solver: SolverOptions = Field(default_factory=SolverOptions)

    @field_validator("Vi", "kappa", "g_min", "g_max", "Phi")
    @classmethod
    def _finite(cls, v):
        if not math.isfinite(v):
            raise ValueError("must be a finite number")
        return v

    @field_validator("aspect")
    @classmethod
    def _aspect(cls, v):
        if any(not (x > 0 and math.isfinite(x)) for x in v):
            raise ValueError("cell aspect ratios must be finite and > 0")
        return v

    @model_validator(mode="after")
    def _gaps(self):
        if not self.g_min < self.g_max:
            raise ValueError("g_min must be smaller than g_max")
        if self.lubrication_model == "jeffrey_onishi" and not self.tangential_lubrication:
            raise ValueError(
                "lubrication_model: jeffrey_onishi is a form of the tangential lubrication: it "
                "needs tangential_lubrication: true (allowed: lubrication_model pair | "
                "jeffrey_onishi)")
        if self.contact_lubrication == "held" and not self.rotations:
            raise ValueError(
                "contact_lubrication: held is implemented for the general case only "
                "(tangential_lubrication: true or mu > 0); allowed otherwise: tangent_line")
        if self.rotations and not self.stokes_drag:
            raise ValueError(
                "stokes_drag: false is allowed only for the central-force case: with rotations "
                "(tangential_lubrication: true or mu > 0) the pair-only resistance matrix is "
                "singular (rolling without sliding), and the one-body rotational drag that makes "
                "it definite comes with stokes_drag (SPEC §2.7)")
        return self

    @property
    def rotations(self) -> bool:
        """The general case of SPEC §2.7 (6 unknowns per grain): xi_T or friction on."""
        return bool(self.tangential_lubrication or self.mu > 0.0)
