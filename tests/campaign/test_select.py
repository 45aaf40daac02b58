"""``--only`` selection: comma = and, = != < <= > >=, axis and (dotted) parameter names."""

import math

import pytest

from wetshear.campaign.expand import load_campaign
from wetshear.campaign.select import select_runs
from wetshear.errors import InputError

CAMPAIGN = """\
engine: dem
base: {N: 100}
grid:
  I: {logspace: [-3, -1, 3]}
  Pstar: [1, 10, .inf]
  capillary.law: [maugis, soulie]
seeds: [1, 2]
stop: {strain: 3}
"""


@pytest.fixture
def runs(write_campaign):
    return load_campaign(write_campaign(CAMPAIGN)).runs


def _points(selected):
    return {(r.axes["I"], r.axes["Pstar"], r.axes["capillary.law"], r.seed) for r in selected}


def test_conditions_are_joined_by_and(runs):
    selected = select_runs(runs, "Pstar=1,I<0.1")
    assert _points(selected) == {(i, 1.0, law, s) for i in (0.001, 0.01)
                                 for law in ("maugis", "soulie") for s in (1, 2)}


def test_infinity_and_inequality(runs):
    dry = select_runs(runs, "Pstar=inf")
    assert dry and all(math.isinf(r.params["Pstar"]) for r in dry)
    assert select_runs(runs, "Pstar=.inf") == dry
    wet = select_runs(runs, "Pstar!=inf")
    assert len(wet) + len(dry) == len(runs) and not set(map(id, wet)) & set(map(id, dry))
    assert {r.axes["Pstar"] for r in select_runs(runs, "Pstar>1")} == {10.0, math.inf}


def test_bounds_are_inclusive_within_float_tolerance(runs):
    # I = 10**-2 from logspace; '<=0.01' must include it, '<0.01' must not
    assert {r.axes["I"] for r in select_runs(runs, "I<=0.01")} == {0.001, 0.01}
    assert {r.axes["I"] for r in select_runs(runs, "I<0.01")} == {0.001}
    assert {r.axes["I"] for r in select_runs(runs, "I>=0.01")} == {0.01, 0.1}


def test_strings_dotted_params_seed_and_run_id(runs):
    soulie = select_runs(runs, "capillary.law=soulie, seed=2")
    assert len(soulie) == 9 and all(r.params["capillary"]["law"] == "soulie" and r.seed == 2
                                    for r in soulie)
    assert len(select_runs(runs, "N=100")) == len(runs)  # a parameter that is not an axis
    assert select_runs(runs, f"run_id={runs[5].run_id}") == [runs[5]]
    assert select_runs(runs, "capillary.hysteresis=true") == runs


def test_empty_selection_keeps_everything(runs):
    assert select_runs(runs, None) == runs and select_runs(runs, " ") == runs


def test_unknown_key_names_the_allowed_keys(runs):
    with pytest.raises(InputError) as info:
        select_runs(runs, "Pstr=1")
    assert info.value.key == "--only"
    assert "Pstar" in info.value.allowed and "capillary.law" in info.value.allowed
    assert info.value.hint == "did you mean 'Pstar'?"


@pytest.mark.parametrize("expr", ["Pstar", "Pstar=", "I<<1", "capillary.law<soulie"])
def test_unreadable_selection_is_an_input_error(runs, expr):
    with pytest.raises(InputError):
        select_runs(runs, expr)
