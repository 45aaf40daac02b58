"""Expansion of a campaign into runs: products, zip, exclude/include, seeds, chains,
parameter merging and the output folder."""

import math

import pytest

from wetshear.campaign.expand import load_campaign
from wetshear.errors import InputError

HEAD = """\
name: small
engine: dem
base: {N: 100}
stop: {strain: 3}
"""


def _load(write_campaign, body, name="c.yaml"):
    return load_campaign(write_campaign(HEAD + body, name))


def test_grid_is_the_cartesian_product_times_seeds(write_campaign):
    c = _load(write_campaign, "grid: {I: [0.001, 0.01, 0.1], Pstar: [1, .inf]}\nseeds: [1, 2]\n")
    assert len(c.runs) == 3 * 2 * 2
    assert list(c.axes) == ["I", "Pstar", "seed"]
    assert c.axes["Pstar"] == [1.0, math.inf]
    combos = {(r.axes["I"], r.axes["Pstar"], r.seed) for r in c.runs}
    assert len(combos) == 12
    # first axis slowest
    assert [r.axes["I"] for r in c.runs[:4]] == [0.001] * 4
    assert all(r.params["N"] == 100 and r.params["I"] == r.axes["I"] for r in c.runs)


def test_single_seed_is_not_an_axis(write_campaign):
    c = _load(write_campaign, "grid: {I: [0.01, 0.1]}\nseeds: [7]\n")
    assert list(c.axes) == ["I"]
    assert {r.seed for r in c.runs} == {7}
    assert all("seed" not in r.axes for r in c.runs)


def test_no_grid_gives_one_run_per_seed(write_campaign):
    c = _load(write_campaign, "seeds: [1, 2, 3]\n")
    assert len(c.runs) == 3 and c.axes == {"seed": [1, 2, 3]}


def test_zip_varies_axes_together(write_campaign):
    c = _load(write_campaign, "grid: {I: [0.01, 0.1, 0.3]}\n"
                              "zip: {V: [1.0e-3, 1.0e-2], capillary.rupture: [0.1, 0.2]}\n")
    assert len(c.runs) == 3 * 2
    assert list(c.axes) == ["I", "V", "capillary.rupture"]
    pairs = {(r.params["V"], r.params["capillary"]["rupture"]) for r in c.runs}
    assert pairs == {(1e-3, 0.1), (1e-2, 0.2)}


def test_dotted_grid_key_keeps_the_other_nested_parameters(write_campaign):
    c = load_campaign(write_campaign(HEAD.replace("base: {N: 100}", "base: {N: 100, capillary: "
                                                  "{hysteresis: false}}")
                                     + "grid: {capillary.law: [maugis, soulie]}\n"))
    assert [r.params["capillary"]["law"] for r in c.runs] == ["maugis", "soulie"]
    assert all(r.params["capillary"]["hysteresis"] is False for r in c.runs)
    assert all(r.params["capillary"]["rupture"] == "cube_root" for r in c.runs)


def test_exclude_removes_matching_runs_with_float_tolerance(write_campaign):
    body = ("grid: {I: {logspace: [-3, -1, 3]}, Pstar: [1, .inf]}\n"
            "exclude: [{Pstar: .inf, I: 1.0000000000001e-3}, {I: [0.01], Pstar: 1}]\n")
    c = _load(write_campaign, body)
    points = {(r.axes["I"], r.axes["Pstar"]) for r in c.runs}
    assert len(c.runs) == 4
    assert (0.001, math.inf) not in points and (0.01, 1.0) not in points


def test_include_adds_runs_after_exclude(write_campaign):
    body = ("grid: {I: [0.01, 0.1], Pstar: [1, .inf]}\n"
            "exclude: [{Pstar: .inf}]\n"
            "include: [{Pstar: .inf, I: 0.1}, {I: 0.5}]\n")
    c = _load(write_campaign, body)
    points = [(r.axes["I"], r.axes["Pstar"]) for r in c.runs]
    assert len(points) == 2 + 1 + 2
    assert (0.1, math.inf) in points and (0.01, math.inf) not in points
    assert {(0.5, 1.0), (0.5, math.inf)} <= set(points)  # axes not named: every grid value
    assert c.axes["I"] == [0.01, 0.1, 0.5]


def test_exclude_by_seed(write_campaign):
    c = _load(write_campaign, "grid: {I: [0.01, 0.1]}\nseeds: [1, 2]\n"
                              "exclude: [{seed: 2, I: 0.1}]\n")
    assert sorted((r.axes["I"], r.seed) for r in c.runs) == [(0.01, 1), (0.01, 2), (0.1, 1)]


@pytest.mark.parametrize("direction,first", [("larger", 0.3), ("smaller", 0.01)])
def test_chain_links_neighbours_along_the_axis(write_campaign, direction, first):
    body = (f"grid: {{I: [0.01, 0.1, 0.3], Pstar: [1, .inf]}}\nseeds: [1, 2]\n"
            f"init: {{chain: I, from: {direction}}}\n")
    c = _load(write_campaign, body)
    by_id = {r.run_id: r for r in c.runs}
    assert len(by_id) == len(c.runs) == 12
    starts = [r for r in c.runs if r.after is None]
    assert len(starts) == 4 and all(r.axes["I"] == first for r in starts)
    assert all(r.init == {"packing": "random"} for r in starts)
    order = sorted(c.axes["I"], reverse=direction == "larger")
    for r in c.runs:
        if r.after is None:
            continue
        prev = by_id[r.after]
        assert r.init == {"chain": "I", "from_run": prev.run_id}
        assert order.index(prev.axes["I"]) == order.index(r.axes["I"]) - 1
        assert (prev.axes["Pstar"], prev.seed) == (r.axes["Pstar"], r.seed)


def test_chain_skips_excluded_points(write_campaign):
    body = ("grid: {I: [0.01, 0.1, 0.3]}\nexclude: [{I: 0.1}]\ninit: {chain: I}\n")
    c = _load(write_campaign, body)
    by_i = {r.axes["I"]: r for r in c.runs}
    assert by_i[0.01].after == by_i[0.3].run_id and by_i[0.3].after is None


def test_chained_ids_follow_their_predecessors(write_campaign):
    chained = _load(write_campaign, "grid: {I: [0.01, 0.1]}\ninit: {chain: I}\n", "a.yaml")
    random = _load(write_campaign, "grid: {I: [0.01, 0.1]}\n", "b.yaml")
    c_ids = {r.axes["I"]: r.run_id for r in chained.runs}
    r_ids = {r.axes["I"]: r.run_id for r in random.runs}
    assert c_ids[0.1] == r_ids[0.1]  # chain start: a random packing, the same run
    assert c_ids[0.01] != r_ids[0.01]  # started from another run's state: another run
    longer = _load(write_campaign, "grid: {I: [0.01, 0.1, 0.3]}\ninit: {chain: I}\n", "c.yaml")
    l_ids = {r.axes["I"]: r.run_id for r in longer.runs}
    assert l_ids[0.1] != c_ids[0.1] and l_ids[0.01] != c_ids[0.01]


def test_yaml_numbers_and_infinity(write_campaign):
    # PyYAML alone reads 1e-3 as a string; the campaign loader reads it as YAML 1.2 does
    c = load_campaign(write_campaign(HEAD.replace("{N: 100}", "{N: 100, Pstar: .inf}")
                                     + "grid: {V: [1e-3, 2.5E-2]}\n"))
    assert [r.axes["V"] for r in c.runs] == [0.001, 0.025]
    assert all(math.isinf(r.params["Pstar"]) for r in c.runs)


def test_inf_spellings_are_one_value(write_campaign):
    with pytest.raises(InputError, match=r"grid\.Pstar\[1\]"):
        _load(write_campaign, "grid: {Pstar: [.inf, inf]}\n")


def test_output_defaults_to_runs_name_next_to_the_file(write_campaign, tmp_path,
                                                      monkeypatch):
    monkeypatch.chdir("/")
    c = _load(write_campaign, "")
    assert c.output == tmp_path / "runs" / "small"
    assert c.run_dir(c.runs[0]) == tmp_path / "runs" / "small" / "runs" / c.runs[0].run_id
    c2 = load_campaign(write_campaign(HEAD + "output: out/x\n", "d.yaml"))
    assert c2.output == tmp_path / "out" / "x"
    c3 = load_campaign(write_campaign(HEAD.replace("name: small\n", ""), "quick.yaml"))
    assert c3.name == "quick"


def test_rules_and_executor_are_carried(write_campaign):
    body = ("stop: {strain: 20, rel_error: 0.02, min_strain: 5}\n"
            "sample: {every_strain: 0.02}\ncheckpoint: {every_seconds: 30}\n"
            "executor: {kind: dask, scheduler: 'tcp://x:1', options: {cores: 4}}\n"
            "deterministic: false\n")
    c = load_campaign(write_campaign(HEAD.replace("stop: {strain: 3}\n", "") + body))
    r = c.runs[0]
    assert (r.stop.strain, r.stop.rel_error, r.stop.min_strain) == (20, 0.02, 5)
    assert (r.sample.every_strain, r.sample.microstructure_every_strain) == (0.02, 0.5)
    assert (r.checkpoint.every_strain, r.checkpoint.every_seconds) == (1.0, 30)
    assert r.deterministic is False
    assert (c.executor.kind, c.executor.scheduler, c.executor.options) == (
        "dask", "tcp://x:1", {"cores": 4})


def test_min_strain_beyond_target_is_an_error(write_campaign):
    with pytest.raises(InputError, match="stop.min_strain"):
        load_campaign(write_campaign(HEAD.replace("{strain: 3}", "{strain: 3, min_strain: 5}")))
