"""Parameters of the ``dem`` engine (SPEC §1.1), validated with pydantic.

Reduced units a = m = P = 1 (a = grain diameter). Every default is an explicit field, so
the resolved parameter set (and therefore the run id) is complete.
"""

from __future__ import annotations

import math
from typing import Literal, Optional, Union

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator


class MigrationModel(BaseModel):
    """Liquid migration (SPEC §1.11, docs/migration.md): each grain carries a film, each
    bridge its own volume; liquid is conserved exactly. Volumes in a^3 unless said
    otherwise; ``V_max`` defaults to the run's ``V``.

    The initial liquid is one of ``film`` (the same film on every grain) or ``saturation``
    (S_w: liquid / pore volume of the initial cell); with neither, the total liquid is
    ``V`` times the number of bridges the constant-V engine forms at the first step (the
    contacts of the initial packing), spread evenly over the grains as films."""

    model_config = ConfigDict(extra="forbid")

    chi: float = Field(
        0.5, ge=0.0, le=1.0,
        description="fraction of a ruptured bridge's liquid that each grain hands at once to its "
                    "other bridges (equal shares, each capped at V_max); the rest goes to its film")
    V_max: Optional[float] = Field(
        None, gt=0.0, description="largest bridge volume / a^3; null = the run's V")
    V_min: float = Field(
        1.0e-3, gt=0.0, le=1.0,
        description="smallest bridge volume, as a fraction of V_max: two films holding less "
                    "form no bridge (default 1e-3: 1e-6 a^3 at V = 1e-3, the smallest volume the "
                    "study tested)")
    film: Optional[float] = Field(
        None, ge=0.0, description="initial film volume / a^3 on every grain (exclusive with saturation)")
    saturation: Optional[float] = Field(
        None, ge=0.0, lt=1.0,
        description="initial liquid as a saturation S_w = liquid volume / pore volume of the "
                    "initial cell, spread evenly as films (exclusive with film)")

    @field_validator("V_max", "film", "saturation")
    @classmethod
    def _finite_volume(cls, v):
        if v is not None and not math.isfinite(v):
            raise ValueError("must be a finite number")
        return v

    @model_validator(mode="after")
    def _one_initial_liquid(self):
        if self.film is not None and self.saturation is not None:
            raise ValueError("give the initial liquid as film or as saturation, not both")
        return self


class CapillaryModel(BaseModel):
    """Capillary bridge model (SPEC §1.3)."""

    model_config = ConfigDict(extra="forbid")

    law: Literal["maugis", "maugis_classic", "soulie", "none"] = Field(
        "maugis_classic",
        description=("force law: maugis_classic = Maugis with the radius, 1 + 2V/(pi R g^2) (default: "
                     "the form whose results match the study's statements, docs/validation.md), "
                     "maugis = T2.1 as printed, with the diameter (half the volume term), soulie, none (dry)"))
    rupture: Union[Literal["cube_root", "lian"], float] = Field(
        "cube_root", description="rupture gap D0: cube_root = V^(1/3), lian = (1+theta/2)(V^(1/3)+0.1 V^(2/3)), or an explicit D0/a >= 0")
    hysteresis: bool = Field(
        True, description="bridges form at contact and break beyond D0 (true) or exist whenever g <= D0 (false)")
    theta: float = Field(0.0, ge=0.0, lt=math.pi / 2, description="contact angle (rad) < pi/2; the study uses 0. F0 = pi Gamma a cos(theta) is the contact force P* refers to")
    migration: Optional[MigrationModel] = Field(
        None, json_schema_extra={"identity_neutral": None},
        description="liquid migration (SPEC §1.11): films and per-bridge volumes, liquid "
                    "conserved; null (default) = every bridge holds V (the study's model)")

    @model_validator(mode="after")
    def _migration_needs_hysteresis(self):
        if self.migration is not None and not self.hysteresis:
            raise ValueError("migration forms bridges at contact (SPEC §1.11): it needs "
                             "hysteresis: true")
        return self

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
    normal_clamp: bool = Field(
        True,
        description=(
            "clamp the contact's elastic + viscous normal force N_e + N_v at 0 (N_v := -N_e when "
            "it would be tensile; capillary force unaffected, Coulomb cone stays mu N_e). "
            "Default true: the standard choice (LAMMPS limit_damping), giving a well-defined, "
            "velocity-independent restitution (0.12 at zeta = 0.98). false = the bare law "
            "N_v = alpha_N(h) dh/dt (T1.9), whose viscous tension outlasts N_e on unloading: at "
            "zeta = 0.98 colliding grains creep towards h = 0 and never separate (e = 0)"))
    V: float = Field(1.0e-3, gt=0.0, description="meniscus volume / a^3")
    capillary: CapillaryModel = Field(default_factory=CapillaryModel)

    # -- numerics (SPEC §1.4–1.5); documented defaults, all explicit ------------------------
    integrator: Literal["gear3", "verlet"] = Field(
        "gear3", description="Gear predictor-corrector of order 3 (default, Allen & Tildesley) or velocity Verlet")
    control: Literal["pressure", "volume"] = Field(
        "pressure", description="normal-stress control of L2 (sigma_22 = P) or fixed volume (L2 constant)")
    dt: Optional[float] = Field(
        None, gt=0.0, description="time step; null = dt_fraction x Hertz contact time at force scale max(P a^2, F0)")
    dt_fraction: float = Field(
        0.014, gt=0.0, le=0.2,
        description="default time step as a fraction of the undamped Hertz binary contact time whose peak force is max(P a^2, F0) (0.014 gives dt = 5.1e-4 for kappa = 8400, dry)")
    cell_mass: float = Field(
        0.01, gt=0.0, description="generalized mass M of the L2 degree of freedom, as a fraction of the total grain mass N m (0.01: steady within ~2 strain units from a fresh packing at I = 0.562, N = 4000; docs/dem.md)")
    skin: float = Field(0.2, gt=0.0, description="Verlet-list skin / a (the list reaches max(0, D0) + skin)")
    max_overlap: float = Field(0.1, gt=0.0, description="overlap h/a above which the run fails (blow-up detection)")
    schedule: Literal["blocks", "tiles"] = Field(
        "blocks", json_schema_extra={"identity_neutral": "blocks"},
        description="decomposition of the pair loop over threads (docs/dem.md): blocks = slabs "
                    "along 2 in equal-work blocks (default; fastest up to ~16 threads), tiles = "
                    "2-D tiles of slabs x columns along 3 (for more threads on one large run: "
                    "~3x more parallel width at N = 32000, 10-20 % more work per step). Results "
                    "are bitwise identical on any thread count for either; the two differ by "
                    "rounding")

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


    # -- derived quantities (reduced units a = m = P = 1) ----------------------------------
    @property
    def Et(self) -> float:
        """Et = E/(1 - nu^2) = kappa^(3/2) P (T1.36)."""
        return self.kappa**1.5

    @property
    def shear_rate(self) -> float:
        """gamma_dot = I sqrt(a P/m) = I (T1.37)."""
        return self.I

    @property
    def F0(self) -> float:
        """Maximum capillary force F0 = P a^2 / P* (T1.38); 0 when dry (P* = inf)."""
        return 0.0 if math.isinf(self.Pstar) else 1.0 / self.Pstar

    @property
    def dry(self) -> bool:
        """No capillary force (P* = inf or law ``none``)."""
        return self.F0 == 0.0 or self.capillary.law == "none"

    @property
    def kappa0(self) -> float:
        """kappa0 = kappa P*^(2/3) (T1.39), inf when dry."""
        return math.inf if math.isinf(self.Pstar) else self.kappa * self.Pstar ** (2.0 / 3.0)

    @property
    def I_a(self) -> float:
        """I_a = gamma_dot sqrt(m a / F0) (T1.40), 0 when dry."""
        return 0.0 if self.F0 == 0.0 else self.I / math.sqrt(self.F0)

    def derived(self) -> dict[str, float]:
        """Derived control parameters reported per run (SPEC §1.1 "to be reported"):
        ``kappa0`` = kappa P*^(2/3) (T1.39; inf when dry), ``I_a`` (T1.40; 0 when dry),
        ``F0`` (P a^2) and the rupture gap ``D0`` (a; 0 when dry). Written to result.json
        and, one variable each, to the merged dataset."""
        from wetshear.dem.capillary import rupture_distance

        mig = self.capillary.migration
        V = self.V if mig is None or mig.V_max is None else mig.V_max  # migration: the largest bridge's
        D0 = 0.0 if self.dry else rupture_distance(self.capillary.rupture, V, self.capillary.theta)
        return {"kappa0": self.kappa0, "I_a": self.I_a, "F0": self.F0, "D0": D0}
