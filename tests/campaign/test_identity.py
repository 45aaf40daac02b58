"""Run identity: a stable hash of engine, resolved physics, seed and initial condition —
independent of key order and of stop/sample/checkpoint/executor settings."""

import math

from wetshear.campaign.expand import load_campaign
from wetshear.campaign.identity import canonical_json, run_id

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
