"""``wetshear run`` / ``wetshear status`` as a user runs them: separate processes, killed
with SIGKILL or SIGTERM, two at once on one campaign, failing runs."""

from __future__ import annotations

import itertools
import json
import os
import signal
from collections import defaultdict

import pytest
from click.testing import CliRunner

from wetshear.campaign.expand import load_campaign
from wetshear.cli import main
from wetshear.execution.commands import run_state
from wetshear.execution.runner import execute_run, run_store

from .helpers import assert_same_run, counter_lines, wait_for, wetshear, write_campaign

FAST = "N: 64"
SLOW = FAST + ", sleep: 0.004"  # ~0.4 s of wall time per unit strain: time to kill it


def _reference(tmp_path, **blocks):
    """The same campaign run straight through in this process (2 threads), without the
    wall-clock ``sleep`` (which does not change the trajectory)."""
    blocks = dict(blocks, base=FAST)
    path = write_campaign(tmp_path / "ref.yaml", output="ref", **blocks)
    campaign = load_campaign(path)
    for run in campaign.runs:
        assert execute_run(campaign.output, run, threads=2)["outcome"] == "done"
    return campaign


def _checkpoints(store):
    return [seq for seq, _ in store.checkpoints.paths()]


def test_sigkill_mid_run_then_resume_with_other_threads_is_bitwise_identical(tmp_path, toy_env):
    blocks = dict(base=SLOW, stop="{strain: 3.0}")
    ref = _reference(tmp_path, **blocks)
    path = write_campaign(tmp_path / "c.yaml", output="out", **blocks)
    campaign = load_campaign(path)
    store = run_store(campaign.output, campaign.runs[0].run_id)
    proc = wetshear("run", path, wait=False, env_extra={"NUMBA_NUM_THREADS": "1"})
    wait_for(lambda: max(_checkpoints(store), default=-1) >= 1, what="two checkpoints")
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert store.status()["state"] == "running"  # as the dead process left it
    assert run_state(campaign.output, campaign.runs[0])["state"] == "pending"  # lock is stale
    done = wetshear("run", path)
    assert done.returncode == 0, done.output
    log = store.log_path.read_text()
    assert "1 threads" in log and "resuming from checkpoint" in log and "2 threads" in log
    assert "took over stale lock" in log
    assert_same_run(run_store(ref.output, ref.runs[0].run_id), store)


def test_sigterm_checkpoints_and_exits_cleanly_then_resumes_identically(tmp_path, toy_env):
    blocks = dict(base=SLOW, stop="{strain: 3.0}", checkpoint="{every_strain: 1.0}")
    ref = _reference(tmp_path, **blocks)
    path = write_campaign(tmp_path / "c.yaml", output="out", **blocks)
    campaign = load_campaign(path)
    store = run_store(campaign.output, campaign.runs[0].run_id)
    proc = wetshear("run", path, wait=False)
    wait_for(lambda: (store.progress() or {}).get("strain", 0) > 0.2, what="progress")
    proc.send_signal(signal.SIGTERM)
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, out
    status = store.status()
    assert status["state"] == "pending" and status["reason"] == "interrupted"
    ckpt = store.latest_checkpoint()
    assert ckpt.book["strain"] == status["strain"] and 0.2 < status["strain"] < 3.0
    assert not store.lock_path.exists()
    assert "interrupted" in out and "Traceback" not in out
    assert wetshear("run", path).returncode == 0
    assert_same_run(run_store(ref.output, ref.runs[0].run_id), store)


def test_two_concurrent_processes_do_every_run_exactly_once(tmp_path, toy_env):
    # two chains of two runs each: the processes divide them and wait for predecessors
    path = write_campaign(tmp_path / "c.yaml", output="out", base="N: 16, sleep: 0.002",
                          grid="mean: [0.1, 0.2, 0.3], relaxation: [4.0, 6.0]",
                          stop="{strain: 1.0}", extra="init: {chain: mean}")
    procs = [wetshear("run", path, "-j", "1", wait=False) for _ in range(2)]
    outs = [p.communicate(timeout=120)[0] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    campaign = load_campaign(path)
    assert all(run_store(campaign.output, r.run_id).status()["state"] == "done"
               for r in campaign.runs)
    inits, advances = defaultdict(int), defaultdict(list)
    for line in counter_lines(toy_env):
        if line[0] == "init":
            inits[line[1]] += 1
        elif line[2] != line[3]:
            advances[line[1]].append((int(line[2]), int(line[3])))
    assert len(inits) == len(campaign.runs) and set(inits.values()) == {1}
    for tag, spans in advances.items():
        assert spans[0][0] == 0 and spans[-1][1] == 100
        assert all(a[1] == b[0] for a, b in itertools.pairwise(spans)), f"{tag}: work redone"


def test_failing_run_is_isolated_and_run_exits_1(tmp_path, toy_env):
    path = write_campaign(tmp_path / "c.yaml", output="out", grid="fail_at_strain: [.inf, 0.3]",
                          stop="{strain: 1.0}")
    res = wetshear("run", path, "-j", "2")
    assert res.returncode == 1, res.output
    status = CliRunner().invoke(main, ["status", str(path), "--json"])  # in-process: fast
    assert status.exit_code == 0, status.output
    assert "Infinity" not in status.output  # standard JSON: inf is the string "inf"
    records = {r["params"]["fail_at_strain"]: r for r in json.loads(status.output)}
    assert records["inf"]["state"] == "done" and records[0.3]["state"] == "failed"
    assert records["inf"]["mu"] is not None and records["inf"]["mu_err"] > 0
    assert "toy failure" in records[0.3]["reason"]
    assert {"run_id", "params", "axes", "state", "strain", "target", "wall_seconds", "mu",
            "mu_err", "Phi", "Phi_err"} <= set(records[0.3])
    # steps per unit strain (planning): the toy takes 100 steps per unit strain
    assert records["inf"]["steps_per_strain"] == pytest.approx(100.0)
    table = CliRunner().invoke(main, ["status", str(path)]).output
    assert "failed" in table and "done" in table and "fail_at_strain" in table
    assert "steps/strain" in table.splitlines()[0] and " 100 " in table


def test_dry_run_runs_nothing(tmp_path, toy_env):
    path = write_campaign(tmp_path / "c.yaml", output="out", grid="mean: [0.1, 0.2]")
    res = wetshear("run", path, "--dry-run")
    assert res.returncode == 0 and res.output.count("start") == 2
    assert not (tmp_path / "out").exists() and not counter_lines(toy_env)


# -- the command line itself (issue 13 §4) -----------------------------------------------------
def _commands():
    return [(name, cmd) for name, cmd in main.commands.items()]


def test_every_option_has_help_and_defaults_are_shown():
    import click

    ctx = click.Context(main)
    missing = [f"{name} {p.opts[0]}" for name, cmd in [("wetshear", main), *_commands()]
               for p in cmd.params if isinstance(p, click.Option) and not p.help]
    assert missing == []
    text = CliRunner().invoke(main, ["bench", "--help"]).output
    assert "[default: dem]" in text and "[default: 1;" in text
    assert "-v, --verbose" in main.get_help(ctx) and "-q, --quiet" in main.get_help(ctx)


def test_bench_rejects_options_of_the_other_engine():
    for args, wrong in ((["bench", "--engine", "dem", "--Vi", "0.1"], "--Vi"),
                        (["bench", "--engine", "suspension", "--Pstar", "1"], "--Pstar")):
        res = CliRunner().invoke(main, args)
        assert res.exit_code == 2, res.output
        assert wrong in res.output and "applies to --engine" in res.output


def test_verbosity_flags_set_the_log_level():
    import logging

    from wetshear.cli import configure_logging

    try:
        assert configure_logging(0, 0) == logging.WARNING
        assert configure_logging(1, 0) == logging.INFO
        assert configure_logging(2, 0) == logging.DEBUG
        assert configure_logging(0, 1) == logging.ERROR
        assert logging.getLogger("wetshear").level == logging.ERROR
        n = sum(getattr(h, "_wetshear_cli", False) for h in logging.getLogger("wetshear").handlers)
        assert n == 1  # one handler, however often it is configured
    finally:
        configure_logging(0, 0)


def test_python_dash_m_wetshear_runs_the_cli():
    import subprocess
    import sys

    from wetshear import __version__

    out = subprocess.run([sys.executable, "-m", "wetshear", "--version"], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"wetshear, version {__version__}"


def test_status_notes_a_drifting_run_and_reads_results_without_the_drift_test(tmp_path, toy_env):
    """Issue 27: a finished run whose window still trends says so in `status`; results
    written before the drift test (no ``steady.drift``) show as before."""
    ref = _reference(tmp_path, stop="{strain: 1.0}")
    run = ref.runs[0]
    store = run_store(ref.output, run.run_id)
    result = store.result()
    result["steady"].pop("drift", None)
    store.write_result(result)
    record = run_state(ref.output, run)
    assert record["state"] == "done" and record["drifting"] == [] and record["note"] is None
    result["steady"]["drift"] = {"mu": False, "Phi": True}
    store.write_result(result)
    record = run_state(ref.output, run)
    assert record["drifting"] == ["Phi"] and record["note"] == "drifting (Phi)"
    table = CliRunner().invoke(main, ["status", str(tmp_path / "ref.yaml")]).output
    assert "drifting (Phi)" in table


def test_status_notes_an_ordered_run(tmp_path, toy_env):
    """A finished run whose packing crystallised (result.json ``ordered``, Q6 above the
    threshold) says so with its Q6; results without the flag show as before."""
    ref = _reference(tmp_path, stop="{strain: 1.0}")
    run = ref.runs[0]
    store = run_store(ref.output, run.run_id)
    result = store.result()
    result["steady"].pop("drift", None)
    result.pop("ordered", None)
    store.write_result(result)
    assert run_state(ref.output, run)["note"] is None
    result["ordered"] = True
    result.setdefault("microstructure", {})["Q6"] = {"mean": 0.41, "err": 0.01}
    store.write_result(result)
    assert run_state(ref.output, run)["note"] == "ordered (Q6 = 0.41)"
    table = CliRunner().invoke(main, ["status", str(tmp_path / "ref.yaml")]).output
    assert "ordered (Q6 = 0.41)" in table


def test_merge_recompute_reanalyses_the_stored_samples_and_leaves_result_json(tmp_path, toy_env):
    """Results written by an older estimator are re-analysed from the run's samples with
    ``--recompute`` (here: a doctored error bar and a missing order flag), never rewritten."""
    from wetshear.analysis.merge import merge_campaign
    from wetshear.statistics.steady import summarize

    ref = _reference(tmp_path, stop="{strain: 1.0}")
    run = ref.runs[0]
    store = run_store(ref.output, run.run_id)
    result = store.result()
    result["values"]["mu"]["err"] = 123.0
    result.pop("ordered", None)
    store.write_result(result)
    before = (store.run_dir / "result.json").read_bytes()
    assert merge_campaign(ref)["mu_err"].values.ravel()[0] == 123.0
    ds = merge_campaign(ref, recompute=True)
    fresh = summarize(store.timeseries(), store.microstructure() or None)
    assert ds["mu_err"].values.ravel()[0] == pytest.approx(fresh["values"]["mu"]["err"])
    assert ds.attrs["results_recomputed"] == 1
    assert (store.run_dir / "result.json").read_bytes() == before
    out = CliRunner().invoke(main, ["merge", "--recompute", str(tmp_path / "ref.yaml")])
    assert out.exit_code == 0, out.output
    bad = CliRunner().invoke(main, ["analyse", "--recompute", str(ref.output / "dataset.nc")])
    assert bad.exit_code != 0 and "campaign file" in bad.output
