"""The campaign layer knows no physics: any engine's parameter model drives validation."""

import types

import pytest
from pydantic import BaseModel, ConfigDict, Field, model_validator

from wetshear import engine as engine_registry
from wetshear.campaign.expand import load_campaign
from wetshear.errors import InputError


class WindowParams(BaseModel):
    """A made-up engine whose parameters have a cross-field rule."""

    model_config = ConfigDict(extra="forbid")

    low: float = Field(0.0)
    high: float = Field(1.0)
    shape: str = Field("box")

    @model_validator(mode="after")
    def _ordered(self):
        if self.low >= self.high:
            raise ValueError("low must be smaller than high")
        return self


@pytest.fixture
def window_engine(monkeypatch):
    entry = types.SimpleNamespace(name="window", load_params_model=lambda: WindowParams)
    monkeypatch.setitem(engine_registry._ENGINES, "window", entry)


def test_another_engine_expands_with_its_own_parameters(window_engine, write_campaign):
    c = load_campaign(write_campaign("engine: window\nstop: {strain: 1}\n"
                                     "grid: {high: [2, 3], shape: [box, ball]}\n"))
    assert len(c.runs) == 4
    assert c.runs[0].params == {"low": 0.0, "high": 2.0, "shape": "box"}
    dem_like = load_campaign(write_campaign("engine: window\nstop: {strain: 1}\n", "d.yaml"))
    assert dem_like.runs[0].run_id not in {r.run_id for r in c.runs}


def test_cross_field_rule_of_an_engine_is_reported(window_engine, write_campaign):
    path = write_campaign("engine: window\nstop: {strain: 1}\nbase: {low: 5}\n")
    with pytest.raises(InputError, match="low must be smaller than high") as info:
        load_campaign(path)
    assert info.value.file == str(path) and info.value.key == "base"


def test_misspelled_parameter_of_another_engine(window_engine, write_campaign):
    with pytest.raises(InputError) as info:
        load_campaign(write_campaign("engine: window\nstop: {strain: 1}\nbase: {hihg: 2}\n"))
    assert info.value.key == "base.hihg" and info.value.hint == "did you mean 'high'?"
