"""Later "versions" of the toy engine's parameters, for the upgrade tests (issue 12 §2)."""

from __future__ import annotations

from pydantic import Field

from tests.toy_engine import ToyParams, ToySimulation

__all__ = ["ToyParamsAdded", "ToyParamsNewDefault", "ToySimulation"]


class ToyParamsAdded(ToyParams):
    """A version that added ``drag`` (not used by the toy: 0 reproduces the old physics)."""

    drag: float = Field(0.0, ge=0.0, description="a parameter added later",
                        json_schema_extra={"identity_neutral": 0.0})


class ToyParamsNewDefault(ToyParams):
    """A version that changed the default relaxation rate: new physics."""

    relaxation: float = Field(6.0, gt=0.0, description="relaxation rate")
