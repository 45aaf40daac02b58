"""``wetshear plan`` (wetshear.execution.plan): the replay of the scheduling loop, the
layouts, the plan of fixed campaigns against a stored table, the ETAs of ``status``.

The stored table (fixtures/plan/plan_table.json) holds the plans of two fixed campaigns
under a fixed calibration (fixtures/plan/calibration.json); a change of the cost model or
the scheduling replay shows up here. Regenerate it, after checking the new numbers, with
``WETSHEAR_REGENERATE_PLAN_TABLE=1 pytest tests/execution/test_plan.py``.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from tests.toy_engine import ToySimulation
from wetshear.atomic import read_json
from wetshear.bench.calibration import Calibration
from wetshear.campaign.expand import load_campaign
from wetshear.errors import InputError
from wetshear.execution.plan import (
    Layout,
    Work,
    critical_path,
    duration,
    layout_for,
    plan_runs,
    schedule,
)

from .helpers import write_campaign

FIXTURES = Path(__file__).parent / "fixtures" / "plan"
TABLE = FIXTURES / "plan_table.json"
LAYOUTS = {  # (campaign file, layout name): options of layout_for
    ("dem_chains.yaml", "2 cores"): {"cores": 2},
    ("dem_chains.yaml", "4 cores, 2 jobs x 2 threads"): {"cores": 4},
    ("dem_chains.yaml", "2 nodes of 16, 1 run x 16 threads"): {"cores": 16, "nodes": 2, "jobs": 1},
    ("suspension_chain.yaml", "2 cores"): {"cores": 2},
    ("suspension_chain.yaml", "4 cores, 2 jobs"): {"cores": 4, "jobs": 2},
}
FIELDS = ("steps_per_strain", "cpu_hours", "wall_seconds", "memory_bytes", "start_seconds",
          "end_seconds", "wall_seconds_min")


def fixed_calibration() -> Calibration:
    return Calibration.model_validate(json.loads((FIXTURES / "calibration.json").read_text()))


def table_of(plan: dict) -> dict:
    return {"runs": {r["run_id"]: {k: r[k] for k in FIELDS} for r in plan["runs"]},
            "wall_seconds": plan["wall_seconds"], "cpu_hours": plan["cpu_hours"],
            "critical_path": plan["critical_path"], "wall_seconds_min": plan["wall_seconds_min"],
            "peak_memory_bytes": plan["peak_memory_bytes"]}


def current_tables() -> dict:
    out = {}
    for (name, label), options in LAYOUTS.items():
        campaign = load_campaign(FIXTURES / name)
        layout = layout_for(campaign, len(campaign.runs), **options)
        out[f"{name}: {label}"] = table_of(plan_runs(campaign, campaign.runs, layout,
                                                     fixed_calibration()))
    return out


def test_the_plans_of_the_fixed_campaigns_match_the_stored_table():
    tables = current_tables()
    if os.environ.get("WETSHEAR_REGENERATE_PLAN_TABLE"):
        TABLE.write_text(json.dumps(tables, indent=1, sort_keys=True) + "\n")
    stored = json.loads(TABLE.read_text())
    assert stored.keys() == tables.keys()
    for key, table in tables.items():
        want = stored[key]
        assert table["critical_path"]["runs"] == want["critical_path"]["runs"], key
        assert table["critical_path"]["wall_seconds"] == pytest.approx(
            want["critical_path"]["wall_seconds"], rel=1e-9)
        for name in ("wall_seconds", "cpu_hours", "wall_seconds_min", "peak_memory_bytes"):
            assert table[name] == pytest.approx(want[name], rel=1e-9), (key, name)
        assert table["runs"].keys() == want["runs"].keys()
        for rid, values in table["runs"].items():
            for name in FIELDS:
                assert values[name] == pytest.approx(want["runs"][rid][name], rel=1e-9), \
                    (key, rid, name)


def test_the_stored_plan_obeys_the_chains_and_the_slots():
    campaign = load_campaign(FIXTURES / "dem_chains.yaml")
    layout = layout_for(campaign, len(campaign.runs), cores=2)
    plan = plan_runs(campaign, campaign.runs, layout, fixed_calibration())
    by_id = {r["run_id"]: r for r in plan["runs"]}
    for r in plan["runs"]:
        if r["after"]:
            assert r["start_seconds"] >= by_id[r["after"]]["end_seconds"]
        assert r["end_seconds"] - r["start_seconds"] == pytest.approx(r["wall_seconds"])
        # a chained run starts from its predecessor's state: no packing
        assert r["wall_seconds_min"] < r["wall_seconds"]  # min_strain 5 < strain 20
    for t in sorted({r["start_seconds"] for r in plan["runs"]}):
        active = [r for r in plan["runs"] if r["start_seconds"] <= t < r["end_seconds"]]
        assert len(active) <= layout.slots
    assert plan["wall_seconds"] >= plan["critical_path"]["wall_seconds"]
    assert plan["cpu_hours"] == pytest.approx(
        sum(r["wall_seconds"] for r in plan["runs"]) * layout.threads / 3600)


def test_the_replay_takes_ready_runs_in_campaign_order():
    work = [Work("a1", None, 10.0), Work("a2", "a1", 5.0), Work("b1", None, 3.0),
            Work("b2", "b1", 4.0), Work("c", None, 1.0)]
    placed, _ = schedule(work, slots=2)
    assert placed["a1"][:2] == (0.0, 10.0) and placed["b1"][:2] == (0.0, 3.0)
    assert placed["b2"][:2] == (3.0, 7.0)  # ready first in campaign order at t = 3
    assert placed["c"][:2] == (7.0, 8.0)
    assert placed["a2"][:2] == (10.0, 15.0)
    assert critical_path(work) == (["a1", "a2"], 15.0)
    one, _ = schedule(work, slots=1)
    assert max(end for _, end, _ in one.values()) == pytest.approx(23.0)


def test_running_runs_hold_their_slots_first_and_memory_peaks_per_node():
    work = [Work("p", None, 2.0, memory_bytes=1.0), Work("r", None, 5.0, memory_bytes=2.0,
                                                          running=True)]
    placed, peak = schedule(work, slots=1)
    assert placed["r"][:2] == (0.0, 5.0) and placed["p"][:2] == (5.0, 7.0)
    placed, peak = schedule(work, slots=2, jobs_per_node=2)
    assert peak == 3.0
    placed, peak = schedule(work, slots=2, jobs_per_node=1)  # one run per node
    assert peak == 2.0


def test_the_layout_fills_its_gaps_as_wetshear_run_does(tmp_path):
    campaign = load_campaign(FIXTURES / "dem_chains.yaml")  # executor: local, jobs: 2
    assert layout_for(campaign, 6, cores=8) == Layout(1, 8, 2, 4, "local")
    assert layout_for(campaign, 6, cores=8, threads=1) == Layout(1, 8, 8, 1, "local")
    assert layout_for(campaign, 6, cores=16, nodes=8, jobs=1) == Layout(8, 16, 1, 16, "slurm")
    with pytest.raises(InputError, match="exceeds the cores"):
        layout_for(campaign, 6, cores=4, jobs=4, threads=2)
    slurm = tmp_path / "slurm.yaml"
    slurm.write_text((FIXTURES / "dem_chains.yaml").read_text().replace(
        "executor: {kind: local, jobs: 2}",
        "executor: {kind: dask, cluster: slurm, options: {cores: 16, processes: 4, jobs: 3}}"))
    # a Dask worker's runs take their threads from WETSHEAR_THREADS_PER_RUN (default 1)
    assert layout_for(load_campaign(slurm), 6) == Layout(3, 16, 4, 1, "slurm")
    slurm.write_text(slurm.read_text().replace(
        "jobs: 3}", "jobs: 3, job_script_prologue: ['export WETSHEAR_THREADS_PER_RUN=4']}"))
    assert layout_for(load_campaign(slurm), 6) == Layout(3, 16, 4, 4, "slurm")


def test_plan_prints_a_table_and_the_json_fields(monkeypatch, tmp_path):
    from wetshear.cli import main

    monkeypatch.setenv("WETSHEAR_CACHE_DIR", str(tmp_path))  # the shipped default
    path = FIXTURES / "dem_chains.yaml"
    result = CliRunner().invoke(main, ["plan", str(path), "--cores", "4", "--json"])
    assert result.exit_code == 0, result.output
    plan = json.loads(result.output)
    assert {"runs", "wall_seconds", "cpu_hours", "critical_path"} <= plan.keys()
    assert plan["layout"] == {"kind": "local", "nodes": 1, "cores": 4, "jobs": 2, "threads": 2}
    assert len(plan["runs"]) == 6
    for r in plan["runs"]:
        assert {"run_id", "steps_per_strain", "cpu_hours", "wall_seconds",
                "memory_bytes"} <= r.keys()
    text = CliRunner().invoke(main, ["plan", str(path), "--nodes", "2", "--cores", "16",
                                     "--jobs", "3"])
    assert text.exit_code == 0, text.output
    assert "2 SLURM nodes of 16 cores: 3 concurrent runs x 5 threads per node" in text.output
    assert "critical path" in text.output and "modelled, not measured" in text.output
    bad = CliRunner().invoke(main, ["plan", str(path), "--cores", "2", "--jobs", "2",
                                    "--threads", "2"])
    assert bad.exit_code == 2 and "exceeds the cores" in bad.output


@pytest.mark.parametrize("seconds, text", [(59, "0:00:59"), (3725, "1:02:05"),
                                           (90061, "1d 1:01:01"), (4e7, "1.3 y"),
                                           (None, "-")])
def test_durations_read_as_days_and_clock_time(seconds, text):
    assert duration(seconds) == text


# -- the ETAs of `wetshear status` -------------------------------------------------------
def running_campaign(tmp_path, progress: dict, status: dict | None = None):
    """A copy of the dem fixture with its first run running (its lock held by this
    process) at the given progress."""
    from wetshear.atomic import write_json
    from wetshear.execution.lock import RunLock
    from wetshear.execution.runner import run_store

    path = tmp_path / "c.yaml"
    path.write_text((FIXTURES / "dem_chains.yaml").read_text().replace(
        "output: unused", f"output: {tmp_path / 'out'}"))
    campaign = load_campaign(path)
    run = campaign.runs[-1]  # I = 0.1, P* = inf: the head of its chain
    store = run_store(campaign.output, run.run_id)
    store.run_dir.mkdir(parents=True)
    store.write_status("running", strain=0.0, target=20.0, wall_seconds=0.0,
                       **(status or {}))
    write_json(store.progress_path, {"updated": time.time(), **progress})
    lock = RunLock(store.lock_path)
    lock.acquire()
    return path, campaign, run, lock


def test_a_running_run_shows_its_live_wall_time_and_remaining_time_from_its_rate(
        tmp_path, monkeypatch):
    from wetshear.execution.commands import campaign_eta, run_state, status_table

    monkeypatch.setenv("WETSHEAR_CACHE_DIR", str(tmp_path / "cache"))
    path, campaign, run, lock = running_campaign(tmp_path, {
        "strain": 2.0, "target": 20.0, "wall_seconds": 120.0, "phase": "shearing",
        "strain_per_second": 0.01, "steps_per_strain": 1.96e4})
    try:
        rec = run_state(campaign.output, run)
        assert rec["state"] == "running"
        # status.json says 0 (written at the start): the wall time comes from progress.json
        assert 120.0 <= rec["wall_seconds"] < 130.0 and rec["elapsed_seconds"] == rec["wall_seconds"]
        assert rec["remaining_from"] == "rate"
        assert 1790.0 < rec["remaining_seconds"] <= 1800.0  # 18 strain units at 0.01 / s
        records = [run_state(campaign.output, r) for r in campaign.runs]
        summary = campaign_eta(campaign, campaign.runs, records)
        assert summary["from_rate"] == 1 and summary["from_plan"] == 5
        assert summary["remaining_seconds"] >= rec["remaining_seconds"]
        assert all(r["remaining_from"] == "plan" for r in records if r["run_id"] != run.run_id)
        table = status_table(campaign, records, summary)
        assert "0:02:0" in table and "0:29:5" in table  # wall and left of the running run
        assert "remaining ~" in table and "from the plan (*)" in table
    finally:
        lock.release()


def test_the_packing_phase_of_a_fresh_run_is_shown(tmp_path, monkeypatch):
    from wetshear.execution.commands import run_state

    monkeypatch.setenv("WETSHEAR_CACHE_DIR", str(tmp_path / "cache"))
    path, campaign, run, lock = running_campaign(tmp_path, {
        "strain": 0.0, "target": 20.0, "wall_seconds": 30.0, "phase": "packing",
        "minimisations": 3, "Phi": 0.6391, "strain_per_second": None})
    try:
        rec = run_state(campaign.output, run)
        assert rec["phase"] == "packing" and rec["remaining_seconds"] is None
        assert rec["note"].startswith("packing: minimisation 3, Phi 0.6391")
        result = CliRunner().invoke(__import__("wetshear.cli").cli.main, ["status", str(path)])
        assert result.exit_code == 0, result.output
        assert "packing: minimisation 3" in result.output
        assert "*" in result.output  # its remaining time comes from the plan
    finally:
        lock.release()


def test_status_json_carries_the_eta_fields(tmp_path, monkeypatch):
    from wetshear.cli import main

    monkeypatch.setenv("WETSHEAR_CACHE_DIR", str(tmp_path / "cache"))
    path, campaign, run, lock = running_campaign(tmp_path, {
        "strain": 5.0, "target": 20.0, "wall_seconds": 60.0, "phase": "shearing",
        "strain_per_second": 0.5})
    try:
        result = CliRunner().invoke(main, ["status", str(path), "--json"])
        assert result.exit_code == 0, result.output
        records = {r["run_id"]: r for r in json.loads(result.output)}
        mine = records[run.run_id]
        assert mine["remaining_from"] == "rate" and mine["remaining_seconds"] <= 30.0
        assert mine["phase"] == "shearing"
        others = [r for rid, r in records.items() if rid != run.run_id]
        assert all(r["remaining_from"] == "plan" and r["remaining_seconds"] > 0 for r in others)
    finally:
        lock.release()


def test_the_suspension_engines_idle_threads_neither_help_nor_slow_it():
    campaign = load_campaign(FIXTURES / "suspension_chain.yaml")
    n = len(campaign.runs)
    one = plan_runs(campaign, campaign.runs, layout_for(campaign, n, cores=2, jobs=1, threads=1),
                    fixed_calibration())
    two = plan_runs(campaign, campaign.runs, layout_for(campaign, n, cores=2, jobs=1, threads=2),
                    fixed_calibration())
    assert two["wall_seconds"] == pytest.approx(one["wall_seconds"])
    assert two["cpu_hours"] == pytest.approx(2 * one["cpu_hours"])  # the cores are held
    assert any("single-threaded" in m for m in two["modelled"])


# -- what the runner writes for them ---------------------------------------------------
class PackingToy(ToySimulation):
    """The toy engine with a set-up phase that reports, as the dem engine's packing does;
    records what ``progress.json`` says at that moment."""

    seen: list = []
    progress_path: Path | None = None

    def initialize(self, seed, start=None):
        if self.progress_hook is not None:
            self.progress_hook("packing", minimisations=1, Phi=0.5)
            PackingToy.seen.append(read_json(PackingToy.progress_path))
        super().initialize(seed, start)


def test_the_runner_reports_the_packing_phase_its_rate_and_its_cpu_time(tmp_path, toy_env):
    from wetshear.engine import _ENGINES, register_engine
    from wetshear.execution.commands import run_command
    from wetshear.execution.runner import run_store

    register_engine("packing_toy", "tests.toy_engine:ToyParams", f"{__name__}:PackingToy")
    try:
        path = write_campaign(tmp_path / "c.yaml", output="out")
        path.write_text(path.read_text().replace("engine: toy", "engine: packing_toy"))
        campaign = load_campaign(path)
        store = run_store(campaign.output, campaign.runs[0].run_id)
        PackingToy.progress_path = store.progress_path
        assert run_command(path, jobs=1) == 0  # in-process: the registration is seen
    finally:
        _ENGINES.pop("packing_toy", None)
    assert PackingToy.seen and PackingToy.seen[0]["phase"] == "packing"
    assert PackingToy.seen[0]["minimisations"] == 1 and PackingToy.seen[0]["strain"] == 0.0
    progress, status = store.progress(), store.status()
    assert progress["phase"] == "shearing" and progress["strain"] >= 2.0
    assert status["cpu_seconds"] > 0 and status["wall_seconds"] >= progress["session_seconds"] - 1
    assert store.latest_checkpoint().book["cpu_seconds"] == pytest.approx(status["cpu_seconds"],
                                                                          rel=0.5)


@pytest.mark.parametrize("path", sorted((Path(__file__).parents[2] / "campaigns").glob("*.yaml")),
                         ids=lambda p: p.stem)
def test_every_shipped_campaign_has_a_plan(path):
    from wetshear.bench.calibration import DEFAULT

    campaign = load_campaign(path)
    plan = plan_runs(campaign, campaign.runs, layout_for(campaign, len(campaign.runs), cores=2),
                     DEFAULT)
    assert 0 < plan["wall_seconds"] < float("inf") and plan["cpu_hours"] > 0
    assert all(r["steps_per_strain"] > 0 and r["memory_bytes"] > 1e8 for r in plan["runs"])
