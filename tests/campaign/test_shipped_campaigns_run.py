"""Every shipped campaign file (campaigns/*.yaml) runs as shipped, cut down to seconds.

Each campaign keeps every physics and numerics setting it ships (law, rupture, hysteresis,
mu, kappa, zeta, V, control, dt rules, solver and chain settings, include/exclude) and
changes only what makes it small:

* ``N``: 64 grains (dem) or 50 (suspension); an ``N`` grid axis becomes 64 ... 128 (50 ... 100),
  its values in ``include``/``exclude`` mapped the same way;
* every grid axis keeps its two end values (first and last as written, or of the
  logspace/linspace generator), ``.inf`` included; the seeds keep their first and last;
* the stop strain: at most 0.1, and small enough that the run at the smallest rate (I or Vi)
  of the campaign stays near 50 000 DEM steps / a few thousand suspension steps (never more
  than the shipped strain); ``min_strain`` keeps its shipped fraction of the strain,
  ``rel_error`` is kept;
* the sample, microstructure and checkpoint intervals shrink to fit that strain (40 samples,
  a microstructure sample and a checkpoint half-way);
* the output folder: tmp_path.

The cut-down file runs through the command line (``wetshear run``, with the campaign's own
executor block), then ``wetshear status --json`` must say every run finished, the run
folders must hold their results with finite, physical mu* and Phi, chained runs must start
from their predecessor's final state, ``wetshear merge`` must give one entry per run and
``wetshear analyse --no-figures`` must not fail on the result.

About 1-1.5 minutes on 2 cores with the numba cache warm; a cold cache (after an edit of
the DEM kernel) adds the one-time compilation, ~40-70 s.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from wetshear.analysis.merge import open_dataset
from wetshear.atomic import decode_inf
from wetshear.campaign.expand import GENERATORS, get_path, load_campaign, read_yaml, values_match
from wetshear.cli import main
from wetshear.execution.runner import run_store

CAMPAIGNS = sorted((Path(__file__).resolve().parents[2] / "campaigns").glob("*.yaml"))

#: Grains per run, and the larger value of an ``N`` axis (its last end).
SMALL_N = {"dem": (64, 128), "suspension": (50, 100)}
#: The rate parameter of each engine (the cost of a run grows as it decreases).
RATE = {"dem": "I", "suspension": "Vi"}
#: stop strain = min(MAX_STRAIN, shipped strain, STRAIN_PER_RATE x smallest rate): dem
#: dt ~ 5e-4, so 25 x I_min is ~50 000 steps at I_min; suspension at N = 50 takes
#: ~1e5 steps per unit strain at Vi = 1e-4, so 500 x Vi_min is ~5000 steps there
MAX_STRAIN = 0.1
STRAIN_PER_RATE = {"dem": 25.0, "suspension": 500.0}
#: frictional suspension runs (mu > 0, SPEC §2.7) take ~4x the steps per unit strain at
#: ~4x the cost per step (docs/benchmarks.md, issue 26): a quarter of the strain
FRICTION_STRAIN_FACTOR = 0.25
SAMPLES = 40
#: States of a finished run: a tiny short run may be flagged localized (its velocity
#: profile is noisy), which `status` reports as "localized" (done, flow localized).
FINISHED = ("done", "localized")


def _ends(spec):
    """The two end values of a grid axis, in the form it was written."""
    if isinstance(spec, dict) and len(spec) == 1 and next(iter(spec)) in GENERATORS:
        kind, (start, stop, num) = next(iter(spec.items()))
        return {kind: [start, stop, min(num, 2)]}
    if isinstance(spec, list) and len(spec) > 2:
        return [spec[0], spec[-1]]
    return copy.deepcopy(spec)


def _small_n(values: list, engine: str) -> dict:
    """Original N value -> small N (by rank, from SMALL_N's first to its second value)."""
    lo, hi = SMALL_N[engine]
    ranked = sorted(set(values))
    if len(ranked) == 1:
        return {ranked[0]: lo}
    return {v: int(round(lo + (hi - lo) * k / (len(ranked) - 1))) for k, v in enumerate(ranked)}


def _map_values(value, mapping: dict):
    if isinstance(value, list):
        return [_map_values(v, mapping) for v in value]
    return mapping.get(value, value)


def cut_down(raw: dict, output: Path, strain: float | None = None) -> dict:
    """The shipped campaign ``raw`` made small (module docstring); ``strain`` = the stop
    strain (None: the shipped one, for a first expansion that finds the smallest rate)."""
    data = copy.deepcopy(raw)
    engine = data["engine"]
    data["output"] = str(output)
    data["base"] = dict(data.get("base") or {})
    grid = {name: _ends(spec) for name, spec in (data.get("grid") or {}).items()}
    if "N" in grid:
        mapping = _small_n(raw["grid"]["N"], engine)
        grid["N"] = _map_values(grid["N"], mapping)
        for block in ("include", "exclude"):
            data[block] = [
                {k: _map_values(v, mapping) if k == "N" else v for k, v in e.items()}
                for e in data.get(block) or []
            ]
        data["base"].pop("N", None)
    else:
        data["base"]["N"] = SMALL_N[engine][0]
    assert not data.get("zip"), "zip axes: extend cut_down to shorten them too"
    data["grid"] = grid
    seeds = data.get("seeds") or [1]
    data["seeds"] = [seeds[0], seeds[-1]] if len(seeds) > 1 else list(seeds)
    if strain is not None:
        stop = dict(data["stop"])
        if stop.get("min_strain") is not None:
            stop["min_strain"] = strain * min(1.0, stop["min_strain"] / stop["strain"])
        stop["strain"] = strain
        data["stop"] = stop
        sample = dict(data.get("sample") or {})
        sample["every_strain"] = min(sample.get("every_strain", 0.01), strain / SAMPLES)
        sample["microstructure_every_strain"] = min(
            sample.get("microstructure_every_strain", 0.5), strain / 2
        )
        data["sample"] = sample
        checkpoint = dict(data.get("checkpoint") or {})
        checkpoint["every_strain"] = min(checkpoint.get("every_strain", 1.0), strain / 2)
        data["checkpoint"] = checkpoint
    return data


def _write(data: dict, path: Path) -> Path:
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def small_campaign(path: Path, tmp_path: Path) -> Path:
    """Write the cut-down form of the shipped campaign ``path`` into ``tmp_path``."""
    raw = read_yaml(path, file=str(path))
    first = load_campaign(_write(cut_down(raw, tmp_path / "out"), tmp_path / path.name))
    rate = min(float(r.params[RATE[first.engine]]) for r in first.runs)
    per_rate = STRAIN_PER_RATE[first.engine]
    if first.engine == "suspension" and any(float(r.params.get("mu", 0.0)) > 0 for r in first.runs):
        per_rate *= FRICTION_STRAIN_FACTOR
    strain = min(MAX_STRAIN, float(raw["stop"]["strain"]), per_rate * rate)
    strain = float(f"{strain:.3g}")
    return _write(cut_down(raw, tmp_path / "out", strain), tmp_path / path.name)


def _invoke(*args: str):
    result = CliRunner().invoke(main, list(args))
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result


@pytest.fixture(autouse=True)
def _restore_process_state():
    """`wetshear run` sets the numba thread count, and every command attaches a log handler
    to the CliRunner's (then closed) stderr: leave the process as the test found it."""
    import logging

    import numba

    threads = numba.get_num_threads()
    loggers = [logging.getLogger(name) for name in ("wetshear", "numba")]
    saved = [(lg, list(lg.handlers), lg.level) for lg in loggers]
    yield
    numba.set_num_threads(threads)
    for lg, handlers, level in saved:
        lg.handlers[:] = handlers
        lg.setLevel(level)


@pytest.mark.parametrize("path", CAMPAIGNS, ids=lambda p: p.stem)
def test_cut_down_keeps_the_physics_and_the_axis_ends(path, tmp_path):
    """Every run of the cut-down campaign is a run of the shipped one but for N (same
    physics), and both written ends of every grid axis (and of the seeds) are kept."""
    raw = read_yaml(path, file=str(path))
    small = load_campaign(small_campaign(path, tmp_path))
    shipped = load_campaign(path)
    assert small.engine == shipped.engine and small.raw.get("init") == raw.get("init")
    for axis, spec in (raw.get("grid") or {}).items():
        if axis == "N":
            assert sorted(small.axes["N"]) == list(SMALL_N[shipped.engine])
            continue
        if isinstance(spec, dict):  # {logspace|linspace: [start, stop, num]}
            kind, (first, last, _) = next(iter(spec.items()))
            if kind == "logspace":
                first, last = 10.0**first, 10.0**last
        else:
            first, last = spec[0], spec[-1]
        for end in (first, last):
            assert any(values_match(end, v) for v in small.axes[axis]), (axis, end)
    seeds = raw.get("seeds") or [1]
    assert {r.seed for r in small.runs} == {seeds[0], seeds[-1]}
    shipped_params = [_without_n(r.params) for r in shipped.runs]
    for run in small.runs:
        assert _without_n(run.params) in shipped_params, run.axes
        assert run.params["N"] <= SMALL_N[small.engine][1]
        assert run.init.keys() == ({"packing"} if run.after is None else {"chain", "from_run"})
    assert 0 < small.runs[0].stop.strain <= min(MAX_STRAIN, shipped.runs[0].stop.strain)
    assert small.runs[0].stop.rel_error == shipped.runs[0].stop.rel_error


def _without_n(params: dict) -> dict:
    return {k: v for k, v in params.items() if k != "N"}


@pytest.mark.parametrize("path", CAMPAIGNS, ids=lambda p: p.stem)
def test_shipped_campaign_runs_cut_down(path, tmp_path):
    small = small_campaign(path, tmp_path)
    campaign = load_campaign(small)
    assert campaign.runs

    result = _invoke("run", str(small))
    assert result.exit_code == 0, result.output

    # every run finished (status --json: standard JSON, inf as "inf")
    status = _invoke("status", "--json", str(small))
    assert status.exit_code == 0, status.output
    records = {r["run_id"]: r for r in decode_inf(json.loads(status.stdout))}
    assert set(records) == {r.run_id for r in campaign.runs}
    for run in campaign.runs:
        rec = records[run.run_id]
        assert rec["state"] in FINISHED, (run.axes, rec["state"], rec["note"])
        store = run_store(campaign.output, run.run_id)
        status_file = store.status()
        assert status_file["state"] == "done", (run.axes, status_file)
        assert status_file["stopped_by"] in ("strain", "rel_error"), status_file
        if status_file["stopped_by"] == "strain":
            assert rec["strain"] >= run.stop.strain, (run.axes, rec["strain"])

        # the run folder holds its results
        run_dir = campaign.run_dir(run)
        for name in ("params.json", "status.json", "result.json", "log.txt"):
            assert (run_dir / name).is_file(), (run.axes, name)
        for folder in ("timeseries", "microstructure", "checkpoints"):
            assert any((run_dir / folder).iterdir()), (run.axes, folder)
        res = store.result()
        assert res is not None and res["run_id"] == run.run_id and res["state"] == "done"
        assert "analysis_error" not in res, res.get("analysis_error")
        _check_observables(run, res["values"])
        assert rec["mu"] == pytest.approx(res["values"]["mu"]["mean"])
        assert rec["Phi"] == pytest.approx(res["values"]["Phi"]["mean"])

    _check_chains(campaign)

    merged = _invoke("merge", str(small))
    assert merged.exit_code == 0, merged.output
    ds = open_dataset(campaign.output / "dataset.nc")
    assert ds.attrs["n_runs"] == ds.attrs["n_results"] == len(campaign.runs)
    ids = [str(i) for i in ds["run_id"].values.ravel() if str(i)]
    assert sorted(ids) == sorted(r.run_id for r in campaign.runs)
    states = [str(s) for s in ds["state"].values.ravel() if str(s) != "excluded"]
    assert len(states) == len(campaign.runs) and set(states) <= set(FINISHED)
    for name in ("mu", "Phi"):
        assert int(np.isfinite(ds[name]).sum()) == len(campaign.runs), name

    # the fits of a 2-point grid are mostly undetermined, but must not fail
    analysed = _invoke("analyse", "--no-figures", str(small))
    assert analysed.exit_code == 0, analysed.output
    assert (campaign.output / "fits.json").is_file()


def _finite(values: dict, name: str) -> float:
    mean = (values.get(name) or {}).get("mean")
    assert mean is not None and math.isfinite(mean), (name, mean)
    return mean


def _check_observables(run, values: dict) -> None:
    """mu* finite and >= 0 where sigma_22 = P is imposed, 0 < Phi < 0.75. At fixed volume
    (suspension ``control: rate``, the isotropic-viscosity mode) sigma_22 is not imposed and
    may be ~0 of either sign in a near-isotropic structure, so mu* = |sigma_12|/sigma_22
    says nothing there: the observable is eta_r = -sigma_12/(eta0 gamma_dot) > 0."""
    phi = _finite(values, "Phi")
    assert 0.0 < phi < 0.75, (run.axes, phi)
    mu = _finite(values, "mu")
    if run.params.get("control", "pressure") == "pressure":
        assert mu >= 0.0, (run.axes, mu)
    else:
        if "Phi" in run.params:
            assert phi == pytest.approx(run.params["Phi"], rel=1e-6), run.axes
        if run.engine == "suspension":
            assert _finite(values, "eta_r") > 0.0, run.axes


def _check_chains(campaign) -> None:
    """A chained run starts from its predecessor's final state (same solid fraction at its
    first sample as the predecessor at its last); the first of a chain is a fresh packing."""
    by_id = {r.run_id: r for r in campaign.runs}
    init = campaign.raw.get("init") or {}
    chain = init.get("chain")
    for run in campaign.runs:
        log = (campaign.run_dir(run) / "log.txt").read_text()
        if run.after is None:
            assert run.init == {"packing": "random"}
            assert "{'packing': 'random'}" in log and "starting from" not in log
            continue
        assert chain is not None and run.init == {"chain": chain, "from_run": run.after}
        path = chain.split(".")
        mine, theirs = get_path(run.params, path), get_path(by_id[run.after].params, path)
        assert (theirs > mine) if init.get("from", "larger") == "larger" else (theirs < mine)
        assert f"starting from the final state of {run.after}" in log
        prev = run_store(campaign.output, run.after).timeseries()
        this = run_store(campaign.output, run.run_id).timeseries()
        assert this["strain"][0] == 0.0
        assert this["Phi"][0] == pytest.approx(prev["Phi"][-1], rel=1e-9), run.axes
