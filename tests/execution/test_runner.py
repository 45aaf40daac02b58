"""The trigger loop: determinism under checkpoints, interruptions and extensions; failures;
chaining; the rel_error stop."""

from __future__ import annotations

import dataclasses

import numpy as np

from wetshear.execution.lock import RunLock
from wetshear.execution.runner import execute_run, plan, run_store

from .helpers import assert_same_run, counter_lines, run_interrupted, toy_run


def test_checkpoint_schedule_does_not_change_the_trajectory(tmp_path, toy_env):
    execute_run(tmp_path / "a", toy_run(checkpoint_every=0.5))
    # checkpoints at other strains and after every event (every_seconds tiny)
    execute_run(tmp_path / "b", toy_run(checkpoint_every=0.15, checkpoint_seconds=1e-9))
    assert_same_run(run_store(tmp_path / "a", "toyrun"), run_store(tmp_path / "b", "toyrun"))


def test_many_interruptions_and_resumes_are_bitwise_identical(tmp_path, toy_env):
    run = toy_run(stop=1.0)
    execute_run(tmp_path / "ref", run)
    stop = tmp_path / "stop"
    stop.touch()
    outcomes = run_interrupted(tmp_path / "cut", run, stop, 100)
    assert outcomes[-1] == "done" and outcomes.count("interrupted") > 10
    assert run_store(tmp_path / "cut", "toyrun").status()["state"] == "done"
    assert_same_run(run_store(tmp_path / "ref", "toyrun"), run_store(tmp_path / "cut", "toyrun"))


def test_interrupted_run_is_pending_with_reason(tmp_path, toy_env):
    stop = tmp_path / "stop"
    stop.touch()
    out = execute_run(tmp_path, toy_run(), stop_file=stop)
    status = run_store(tmp_path, "toyrun").status()
    assert out["outcome"] == "interrupted"
    assert status["state"] == "pending" and status["reason"] == "interrupted"
    assert plan(tmp_path, toy_run()) == "resume"


def test_growing_stop_strain_extends_without_redoing_steps(tmp_path, toy_env):
    short, long = toy_run(stop=1.0), toy_run(stop=2.0)
    assert execute_run(tmp_path / "ext", short)["outcome"] == "done"
    assert plan(tmp_path / "ext", short) == "done" and plan(tmp_path / "ext", long) == "extend"
    before = len(counter_lines(toy_env))
    assert execute_run(tmp_path / "ext", long)["outcome"] == "done"
    work = counter_lines(toy_env)[before:]
    assert not [w for w in work if w[0] == "init"]
    steps = [(int(a), int(b)) for kind, _, a, b in work if kind == "advance" and a != b]
    assert steps[0][0] == 100 and steps[-1][1] == 200  # continued from step 100 (strain 1)
    execute_run(tmp_path / "straight", long)
    assert_same_run(run_store(tmp_path / "ext", "toyrun"),
                    run_store(tmp_path / "straight", "toyrun"))


def test_done_run_is_skipped(tmp_path, toy_env):
    execute_run(tmp_path, toy_run(stop=0.5))
    before = len(counter_lines(toy_env))
    assert execute_run(tmp_path, toy_run(stop=0.5))["outcome"] == "skipped"
    assert len(counter_lines(toy_env)) == before


def test_corrupt_newest_checkpoint_resumes_from_previous_with_warning(tmp_path, toy_env):
    run = toy_run(stop=1.5)
    execute_run(tmp_path / "ref", run)
    stop = tmp_path / "stop"
    stop.touch()
    for _ in range(12):
        execute_run(tmp_path / "cut", run, stop_file=stop)
    store = run_store(tmp_path / "cut", "toyrun")
    (seq, newest), (_, previous) = store.checkpoints.paths()[:2]
    newest.write_bytes(newest.read_bytes()[:-100])  # torn write / disk damage
    assert store.latest_checkpoint().path == previous  # readers skip it too
    stop.unlink()
    out = execute_run(tmp_path / "cut", run)
    assert out["outcome"] == "done"
    assert any("corrupt" in w for w in out["warnings"])
    assert "is corrupt" in store.log_path.read_text()
    assert newest.with_name(newest.name + ".corrupt").exists()
    assert_same_run(run_store(tmp_path / "ref", "toyrun"), store)


def test_failing_run_is_marked_failed_with_reason_and_traceback(tmp_path, toy_env):
    out = execute_run(tmp_path, toy_run(fail_at_strain=0.3))
    store = run_store(tmp_path, "toyrun")
    assert out["outcome"] == "failed" and "RunFailure" in out["reason"]
    status = store.status()
    assert status["state"] == "failed" and "toy failure" in status["reason"]
    assert "Traceback" in store.log_path.read_text()
    assert not store.lock_path.exists()


def test_non_finite_sample_fails_the_run(tmp_path, toy_env):
    out = execute_run(tmp_path, toy_run(nan_at_strain=0.2))
    assert out["outcome"] == "failed" and "non-finite mu" in out["reason"]


def test_undefined_measurement_is_nan_not_a_failure(tmp_path, toy_env):
    out = execute_run(tmp_path, toy_run(every=0.01))
    assert out["outcome"] == "done"
    ts = run_store(tmp_path, "toyrun").timeseries()
    col = ts["sometimes_undefined"]
    assert np.isnan(col).any() and np.isfinite(col).any()
    value = run_store(tmp_path, "toyrun").result()["values"]["sometimes_undefined"]
    # NaN samples are dropped column by column, not propagated into the average
    assert np.nanmin(col) <= value["mean"] <= np.nanmax(col)


def test_run_locked_by_a_live_process_is_not_touched(tmp_path, toy_env):
    run = toy_run()
    store = run_store(tmp_path, run.run_id)
    store.run_dir.mkdir(parents=True)
    with RunLock(store.lock_path):
        assert execute_run(tmp_path, run)["outcome"] == "busy"
    assert not counter_lines(toy_env) and store.status()["state"] == "pending"


def test_chained_run_waits_then_starts_from_predecessor_final_state(tmp_path, toy_env):
    first = toy_run("first", mean=0.5)
    second = toy_run("second", mean=0.2, after="first")
    assert execute_run(tmp_path, second)["outcome"] == "waiting"
    execute_run(tmp_path, first)
    assert execute_run(tmp_path, second)["outcome"] == "done"
    before = run_store(tmp_path, "first").timeseries()
    ts = run_store(tmp_path, "second").timeseries()
    assert before["strain"][-1] == 2.0 and ts["strain"][0] == 0.0
    assert ts["mu"][0] == before["mu"][-1]  # mu = mean of x: the same grains
    assert "final state of first" in run_store(tmp_path, "second").log_path.read_text()


def test_failed_predecessor_fails_the_chained_run(tmp_path, toy_env):
    execute_run(tmp_path, toy_run("first", fail_at_strain=0.1))
    out = execute_run(tmp_path, toy_run("second", after="first"))
    assert out["outcome"] == "failed" and "predecessor" in out["reason"]


def test_rel_error_stops_a_run_early_and_stays_done(tmp_path, toy_env):
    run = toy_run(stop=40.0, every=0.02, checkpoint_every=2.0, rel_error=0.02, min_strain=4.0,
                  N=4, noise=1.0, relaxation=20.0, dt=0.02)
    assert execute_run(tmp_path, run)["outcome"] == "done"
    status = run_store(tmp_path, "toyrun").status()
    assert status["stopped_by"] == "rel_error" and 4.0 <= status["strain"] < 40.0
    assert plan(tmp_path, dataclasses.replace(run, stop=run.stop.model_copy(update={"strain": 80.0}))) == "done"
    result = run_store(tmp_path, "toyrun").result()
    assert result["values"]["mu"]["err"] < 0.02 * abs(result["values"]["mu"]["mean"])


def test_local_workers_get_the_runs_share_of_blas_threads(monkeypatch):
    # numpy's OpenBLAS reads its thread count when it loads (in the worker): each of `jobs`
    # workers gets the run's threads, not one per core, unless the user chose a value
    import os

    from wetshear.execution.executors import LocalExecutor

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")  # a user's choice is kept
    ex = LocalExecutor(jobs=2, threads=1)
    try:
        env = {v: ex._pool.submit(os.getenv, v).result(timeout=120)
               for v in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}
    finally:
        ex.close()
    assert env == {"OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "3"}
