"""Issue 12 §2: upgrading wetshear never orphans finished runs silently.

``fixtures/v0.1.0-toy`` is a run folder written by wetshear 0.1.0 (commit 6c0708e: params,
status, result, its two small checkpoints and sample segments) for the campaign
``fixtures/v0.1.0-toy/campaign.yaml``. A later version that adds a parameter at its neutral
value finds it done, resumes, extends and merges it; a later version that changes a default
(new physics) lists it as an orphan with the parameter that differs, and it can be adopted
or archived, never deleted."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from click.testing import CliRunner

from wetshear.campaign.expand import load_campaign
from wetshear.cli import main
from wetshear.execution.commands import run_state
from wetshear.execution.orphans import find_orphans
from wetshear.execution.runner import execute_run, run_store

from .helpers import assert_same_run, counter_lines, toy_run

FIXTURE = Path(__file__).parent / "fixtures" / "v0.1.0-toy"
OLD_ID = json.loads((FIXTURE / "params.json").read_text())["run_id"]
ADDED = "toy=tests.execution.toy_versions:ToyParamsAdded:ToySimulation"
NEW_DEFAULT = "toy=tests.execution.toy_versions:ToyParamsNewDefault:ToySimulation"


def _install(tmp_path: Path, stop: float = 1.0) -> Path:
    """The 0.1.0 campaign and its output folder as a user has them."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    text = (FIXTURE / "campaign.yaml").read_text().replace("strain: 1.0", f"strain: {stop}")
    path = tmp_path / "campaign.yaml"
    path.write_text(text)
    run_dir = tmp_path / "out" / "runs" / OLD_ID
    shutil.copytree(FIXTURE, run_dir, ignore=shutil.ignore_patterns("campaign.yaml"))
    return path


def _reference(tmp_path, stop):
    """The same run computed straight through by today's toy engine (0.1.0 parameters)."""
    run = toy_run("ref", stop=stop, N=8, mean=0.5)
    assert execute_run(tmp_path / "ref", run)["outcome"] == "done"
    return run_store(tmp_path / "ref", "ref")


def test_version_that_added_a_parameter_keeps_resumes_extends_and_merges(
        tmp_path, toy_env, monkeypatch):
    ref = _reference(tmp_path, 2.0)
    monkeypatch.setenv("WETSHEAR_EXTRA_ENGINES", ADDED)
    path = _install(tmp_path)
    campaign = load_campaign(path)
    assert campaign.runs[0].params["drag"] == 0.0  # the new parameter, resolved
    assert [r.run_id for r in campaign.runs] == [OLD_ID]  # the id did not change
    assert run_state(campaign.output, campaign.runs[0])["state"] == "done"
    assert find_orphans(campaign) == []
    work = len(counter_lines(toy_env))
    res = CliRunner().invoke(main, ["run", str(path)])
    assert res.exit_code == 0, res.output
    assert len(counter_lines(toy_env)) == work  # already done: nothing recomputed

    # extends: a larger stop.strain continues from the 0.1.0 final checkpoint
    path = _install(tmp_path / "ext", stop=2.0)
    campaign = load_campaign(path)
    assert campaign.runs[0].run_id == OLD_ID
    assert run_state(campaign.output, campaign.runs[0])["state"] == "pending"
    res = CliRunner().invoke(main, ["run", str(path)])
    assert res.exit_code == 0, res.output
    store = run_store(campaign.output, OLD_ID)
    assert "extending from checkpoint" in store.log_path.read_text()
    assert store.status()["state"] == "done" and store.status()["strain"] == 2.0
    assert_same_run(ref, store)  # bit for bit as if it had run straight through

    # merges
    from wetshear.analysis.merge import merge_campaign

    ds = merge_campaign(campaign)
    assert str(ds["run_id"].values.ravel()[0]) == OLD_ID
    assert float(ds["mu"].values.ravel()[0]) == store.result()["values"]["mu"]["mean"]


def test_version_that_added_a_parameter_resumes_an_interrupted_0_1_0_run(
        tmp_path, toy_env, monkeypatch):
    monkeypatch.setenv("WETSHEAR_EXTRA_ENGINES", ADDED)
    path = _install(tmp_path)
    campaign = load_campaign(path)
    store = run_store(campaign.output, OLD_ID)
    # as if 0.1.0 had been killed after its first checkpoint
    (store.run_dir / "checkpoints" / "00000001.ckpt").unlink()
    store.result_path.unlink()
    status = json.loads(store.status_path.read_text())
    store.status_path.write_text(json.dumps({**status, "state": "running", "strain": 0.5}))
    assert run_state(campaign.output, campaign.runs[0])["state"] == "pending"
    assert execute_run(campaign.output, campaign.runs[0])["outcome"] == "done"
    assert "resuming from checkpoint 00000000.ckpt" in store.log_path.read_text()
    original = run_store(FIXTURE.parent / "unused", "x")
    original.run_dir = FIXTURE  # read the committed fixture in place
    original.checkpoints.directory = FIXTURE / "checkpoints"
    assert_same_run(original, store)


def orphans_main(args: list[str]) -> int:
    """``wetshear orphans ARGS`` through the command line; its exit status."""
    return CliRunner().invoke(main, ["orphans", *args]).exit_code


def test_changed_default_lists_the_old_run_then_archive_or_adopt(tmp_path, toy_env,
                                                                 monkeypatch):
    monkeypatch.setenv("WETSHEAR_EXTRA_ENGINES", NEW_DEFAULT)
    path = _install(tmp_path)
    campaign = load_campaign(path)
    new_id = campaign.runs[0].run_id
    assert new_id != OLD_ID  # new physics, new id
    out = CliRunner().invoke(main, ["status", str(path)]).output
    assert f"{OLD_ID} (done, strain 1)" in out and f"closest {new_id}" in out
    assert "relaxation: 5.0 -> 6.0" in out and "adopt" in out and "archive" in out
    js = CliRunner().invoke(main, ["status", str(path), "--json"])
    assert [r["run_id"] for r in json.loads(js.stdout)] == [new_id]  # stdout stays JSON
    assert OLD_ID in js.stderr

    # archive: moved aside, kept, no longer listed
    assert orphans_main(["archive", str(path), OLD_ID]) == 0
    assert (tmp_path / "out" / "archive" / OLD_ID / "result.json").exists()
    assert find_orphans(campaign) == []

    # adopt (the user decides the difference does not matter for this run)
    path = _install(tmp_path / "adopt")
    campaign = load_campaign(path)
    assert orphans_main(["adopt", str(path), OLD_ID]) == 0
    store = run_store(campaign.output, new_id)
    assert not (campaign.output / "runs" / OLD_ID).exists()
    record = store.params()
    assert record["run_id"] == new_id and record["adopted_from"]["run_id"] == OLD_ID
    assert record["adopted_from"]["differences"] == [
        {"param": "relaxation", "old": 5.0, "new": 6.0}]
    assert (store.run_dir / f"params.adopted-from-{OLD_ID}.json").exists()
    assert store.result()["run_id"] == new_id
    state = run_state(campaign.output, campaign.runs[0])
    assert state["state"] == "done" and state["mu"] is not None
    assert find_orphans(campaign) == []
    assert orphans_main(["adopt", str(path), OLD_ID]) == 2  # one sentence, nothing moved


def test_run_lists_orphans_before_starting(tmp_path, toy_env, monkeypatch, capsys):
    monkeypatch.setenv("WETSHEAR_EXTRA_ENGINES", NEW_DEFAULT)
    path = _install(tmp_path)
    res = CliRunner().invoke(main, ["run", str(path)])
    assert res.exit_code == 0
    assert "not named by this campaign" in res.stderr and OLD_ID in res.stderr
    assert (tmp_path / "out" / "runs" / OLD_ID / "result.json").exists()  # untouched
