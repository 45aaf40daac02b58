"""Run identity: a stable hash of engine, resolved physics, seed and initial condition —
independent of key order and of stop/sample/checkpoint/executor settings."""

import json
import math
from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field

from wetshear.campaign.expand import load_campaign
from wetshear.campaign.identity import canonical_json, neutral_parameters, run_id

CAMPAIGN = """\
name: ident
engine: dem
base:
  N: 200
  mu: 0.3
  capillary: {law: maugis, rupture: cube_root}
grid:
  I: [0.001, 0.01]
  Pstar: [1, .inf]
seeds: [1]
stop: {strain: 10, rel_error: 0.05}
sample: {every_strain: 0.01}
checkpoint: {every_strain: 1.0}
executor: {kind: local, jobs: 2}
"""

REORDERED = """\
executor: {jobs: 2, kind: local}
checkpoint: {every_strain: 1.0}
stop: {rel_error: 0.05, strain: 10}
seeds: [1]
grid:
  I: [0.001, 0.01]
  Pstar: [1, .inf]
base:
  capillary: {rupture: cube_root, law: maugis}
  mu: 0.3
  N: 200
engine: dem
name: ident
"""


def _ids(write_campaign, text, name="c.yaml"):
    return {tuple(sorted(r.axes.items())): r.run_id
            for r in load_campaign(write_campaign(text, name)).runs}


def test_run_id_is_independent_of_key_order(write_campaign):
    assert _ids(write_campaign, CAMPAIGN, "a.yaml") == _ids(write_campaign, REORDERED, "b.yaml")


def test_run_id_ignores_stop_sample_checkpoint_and_executor(write_campaign):
    edited = (CAMPAIGN.replace("strain: 10, rel_error: 0.05", "strain: 80")
              .replace("every_strain: 0.01", "every_strain: 0.05, microstructure_every_strain: 2")
              .replace("checkpoint: {every_strain: 1.0}",
                       "checkpoint: {every_strain: 5.0, every_seconds: 60}")
              .replace("executor: {kind: local, jobs: 2}",
                       "executor: {kind: dask, scheduler: 'tcp://head:8786'}")
              .replace("name: ident", "name: renamed\noutput: elsewhere"))
    assert edited != CAMPAIGN
    assert _ids(write_campaign, CAMPAIGN, "a.yaml") == _ids(write_campaign, edited, "b.yaml")


def test_writing_a_default_explicitly_keeps_the_run_id(write_campaign):
    # defaults are explicit fields of the engine model, so omitting zeta = writing 0.98
    explicit = CAMPAIGN.replace("  mu: 0.3\n", "  mu: 0.3\n  zeta: 0.98\n")
    assert _ids(write_campaign, CAMPAIGN, "a.yaml") == _ids(write_campaign, explicit, "b.yaml")


def test_run_id_changes_with_physics_and_seed(write_campaign):
    ids = _ids(write_campaign, CAMPAIGN, "a.yaml")
    other_mu = _ids(write_campaign, CAMPAIGN.replace("mu: 0.3", "mu: 0.4"), "b.yaml")
    other_law = _ids(write_campaign, CAMPAIGN.replace("law: maugis", "law: soulie"), "c.yaml")
    other_seed = _ids(write_campaign, CAMPAIGN.replace("seeds: [1]", "seeds: [2]"), "d.yaml")
    for changed in (other_mu, other_law, other_seed):
        assert set(changed) == set(ids)
        assert all(changed[k] != ids[k] for k in ids)
    assert len(set(ids.values())) == len(ids)


def test_logspace_and_explicit_list_give_the_same_runs(write_campaign):
    generated = load_campaign(write_campaign(
        CAMPAIGN.replace("I: [0.001, 0.01]", "I: {logspace: [-3, 0, 4]}"), "a.yaml"))
    written = load_campaign(write_campaign(
        CAMPAIGN.replace("I: [0.001, 0.01]", "I: [1.0e-3, 0.01, 0.1, 1]"), "b.yaml"))
    assert [r.run_id for r in generated.runs] == [r.run_id for r in written.runs]
    assert generated.axes["I"] == [0.001, 0.01, 0.1, 1.0]


def test_linspace_values_are_the_decimals_a_user_writes(write_campaign):
    c = load_campaign(write_campaign(
        CAMPAIGN.replace("I: [0.001, 0.01]", "I: {linspace: [0.1, 0.3, 3]}")))
    assert c.axes["I"] == [0.1, 0.2, 0.3]  # not 0.30000000000000004


def test_canonical_form_rounds_to_twelve_digits_and_spells_inf():
    assert canonical_json({"b": 0.1 + 0.2, "a": math.inf}) == '{"a":"inf","b":0.3}'
    assert run_id("dem", {"x": 1e-3, "y": -0.0}, 1) == run_id("dem", {"y": 0.0,
                                                                     "x": 0.0010000000000001}, 1)
    assert run_id("dem", {"x": 1.0}, 1) != run_id("dem", {"x": 1.001}, 1)


def test_run_id_depends_on_engine_and_init_mode():
    params = {"I": 0.1}
    random_id = run_id("dem", params, 1)
    assert run_id("dem", params, 1, {"packing": "random"}) == random_id
    assert run_id("suspension", params, 1) != random_id
    chained = run_id("dem", params, 1, {"chain": "I", "from_run": "abc"})
    assert chained != random_id
    assert chained != run_id("dem", params, 1, {"chain": "I", "from_run": "abd"})
    assert len(random_id) == 12 and int(random_id, 16) >= 0


# -- stable across versions (issue 12 §2) ------------------------------------------------------
FIXTURES = Path(__file__).parent / "fixtures"

# The parameters every engine had in wetshear 0.1.0: they always enter the run id. A
# parameter added later must declare the value that reproduces the behaviour from before it
# existed (json_schema_extra={"identity_neutral": value}), so that adding it keeps the ids of
# every run that leaves it there (see wetshear/campaign/identity.py).
PARAMETERS_0_1_0 = {
    "dem": ["N", "I", "Pstar", "mu", "kappa", "zeta", "nu", "normal_clamp", "V",
            "capillary.law", "capillary.rupture", "capillary.hysteresis", "capillary.theta",
            "integrator", "control", "dt", "dt_fraction", "cell_mass", "skin", "max_overlap"],
    "suspension": ["N", "Vi", "control", "Phi", "kappa", "g_min", "g_max",
                   "tangential_lubrication", "stokes_drag", "x_obj", "dt_rule", "min_gap",
                   "equilibrate_collisions", "aspect", "polydispersity.size_ratio",
                   "polydispersity.large_volume_fraction", "solver.backend", "solver.rtol",
                   "solver.refactor_iterations", "solver.max_iterations", "solver.skin",
                   "solver.contact_stability"],
}


def _field_names(model, prefix=""):
    out = []
    for name, info in model.model_fields.items():
        sub = info.annotation
        if isinstance(sub, type) and hasattr(sub, "model_fields"):
            out += _field_names(sub, prefix + name + ".")
        else:
            out.append(prefix + name)
    return out


def test_engine_parameters_added_after_0_1_0_declare_a_neutral_value():
    from wetshear.engine import get_engine

    for engine, before in PARAMETERS_0_1_0.items():
        model = get_engine(engine).load_params_model()
        added = [n for n in _field_names(model) if n not in before]
        neutral = neutral_parameters(model)
        undeclared = [n for n in added if n not in neutral]
        assert not undeclared, (
            f"{engine}: parameter(s) {undeclared} added without identity_neutral: this "
            "changes the id of every run (declare the value that reproduces the old "
            "behaviour, see wetshear/campaign/identity.py)")
        removed = [n for n in before if n not in _field_names(model)]
        assert not removed, f"{engine}: parameter(s) {removed} removed: ids would change"


def test_a_quickstart_run_recorded_by_0_1_0_keeps_its_id():
    """params.json of the quickstart run I = 0.02, P* = 1 as wetshear 0.1.0 wrote it: the
    recorded parameters, resolved by today's model (new parameters at their defaults),
    hash to the recorded id."""
    from wetshear.engine import get_engine

    record = json.loads((FIXTURES / "dem-quickstart-v0.1.0-params.json").read_text())
    model = get_engine("dem").load_params_model()
    params = model.model_validate(record["params"]).model_dump()
    assert run_id("dem", params, record["seed"], record["init"]) == record["run_id"]


class _Capillary(BaseModel):
    model_config = ConfigDict(extra="forbid")
    law: str = "maugis"


class _Old(BaseModel):
    model_config = ConfigDict(extra="forbid")
    I: float = 0.1
    mu: float = 0.3
    capillary: _Capillary = Field(default_factory=_Capillary)


class _CapillaryLater(_Capillary):
    theta: float = Field(0.0, json_schema_extra={"identity_neutral": 0.0})


class _Later(_Old):
    """A later version: two parameters added whose defaults reproduce the old physics."""

    normal_clamp: bool = Field(False, json_schema_extra={"identity_neutral": False})
    capillary: _CapillaryLater = Field(default_factory=_CapillaryLater)


class _NewDefault(_Old):
    mu: float = 0.4  # a default changed: the physics of every run relying on it changes


def _id(model, **values):
    return run_id("x", model(**values).model_dump(), 1, neutral=neutral_parameters(model))


def test_a_parameter_added_at_its_neutral_value_keeps_the_run_id():
    assert neutral_parameters(_Later) == {"normal_clamp": False, "capillary.theta": 0.0}
    assert _id(_Later) == _id(_Old)
    assert _id(_Later, I=0.02) == _id(_Old, I=0.02)
    # used away from its neutral value, it is new physics: a new id
    assert _id(_Later, normal_clamp=True) != _id(_Old)
    assert _id(_Later, capillary={"theta": 0.1}) != _id(_Old)


def test_a_changed_default_changes_the_id_of_runs_that_rely_on_it():
    assert _id(_NewDefault) != _id(_Old)
    assert _id(_NewDefault, mu=0.3) == _id(_Old)  # written explicitly: same physics, same id
