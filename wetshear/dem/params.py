"""Parameters of the ``dem`` engine (SPEC §1.1), validated with pydantic.

Reduced units a = m = P = 1 (a = grain diameter). Every default is an explicit field, so
the resolved parameter set (and therefore the run id) is complete.
"""

from __future__ import annotations

import math
from typing import Literal, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator


class CapillaryModel(BaseModel):
    """Capillary bridge model (SPEC §1.3)."""

    model_config = ConfigDict(extra="forbid")

    law: Literal["maugis", "maugis_classic", "soulie", "none"] = Field(
        "maugis", description="force law: maugis = T2.1 (default), maugis_classic (radius form), soulie, none (dry)")
    rupture: Union[Literal["cube_root", "lian"], float] = Field(
        "cube_root", description="rupture gap D0: cube_root = V^(1/3), lian = (1+theta/2)(V^(1/3)+0.1 V^(2/3)), or an explicit D0/a >= 0")
    hysteresis: bool = Field(
        True, description="bridges form at contact and break beyond D0 (true) or exist whenever g <= D0 (false)")
    theta: float = Field(0.0, ge=0.0, le=math.pi / 2, description="contact angle (rad); the study uses 0")

    @field_validator("rupture")
    @classmethod
    def _rupture_non_negative(cls, v):
        if isinstance(v, float) and not (v >= 0.0 and math.isfinite(v)):
            raise ValueError("an explicit rupture distance D0 must be a finite number >= 0")
        return v


class DEMParams(BaseModel):
    """Physical and numerical parameters of one DEM run."""

    model_config = ConfigDict(extra="forbid")

    N: int = Field(4000, ge=2, description="number of grains")
    I: float = Field(0.1, gt=0.0, description="inertial number gamma_dot sqrt(m/(a P)) (T1.37)")
    Pstar: float = Field(math.inf, gt=0.0, description="reduced pressure P a^2/F0 (T1.38); inf = dry")
    mu: float = Field(0.3, ge=0.0, description="intergranular Coulomb friction coefficient")
    kappa: float = Field(8400.0, gt=0.0, description="stiffness number (Et/P)^(2/3) (T1.36)")
    zeta: float = Field(0.98, ge=0.0, le=1.0, description="normal damping / critical damping")
    nu: float = Field(0.3, ge=0.0, lt=0.5, description="Poisson ratio in K_T/K_N (T1.12)")
    V: float = Field(1.0e-3, gt=0.0, description="meniscus volume / a^3")
    capillary: CapillaryModel = Field(default_factory=CapillaryModel)

    @field_validator("Pstar")
    @classmethod
    def _pstar(cls, v):
        if math.isnan(v):
            raise ValueError("Pstar must be > 0 or inf, not NaN")
        return v

    @field_validator("I", "mu", "kappa", "V")
    @classmethod
    def _finite(cls, v):
        if not math.isfinite(v):
            raise ValueError("must be a finite number")
        return v
