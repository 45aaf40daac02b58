"""Issue 12 §3: a write that hits a full disk never corrupts or loses earlier results; the run
stops resumably (state pending with the reason, not failed, no traceback) and, once there is
space again, resumes to the same samples and state, bit for bit, as an uninterrupted run.

Two ways: ENOSPC injected into the atomic writer (always runs: every kind of file), and a
real 1.2 MB tmpfs mounted by the test (root only; skipped with the reason otherwise)."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from wetshear import atomic
from wetshear.atomic import WriteError, read_json, write_json
from wetshear.campaign.expand import load_campaign
from wetshear.execution.commands import run_state
from wetshear.execution.runner import execute_run, plan, run_store

from .helpers import assert_same_run, toy_run, wetshear, write_campaign


class FullDisk:
    """Every atomic write whose file name matches ``match`` fails with ENOSPC from the
    ``after``-th on (half the bytes reach the temporary file first, as on a real disk);
    once full, every later write fails too, until :meth:`free`."""

    def __init__(self, monkeypatch, match: str, after: int = 1):
        self.match, self.after, self.seen, self.full, self.failed = match, after, 0, False, []
        real = os.fdopen

        def fdopen(fd, mode="r", *args, **kw):
            fh = real(fd, mode, *args, **kw)
            try:
                name = os.readlink(f"/proc/self/fd/{fd}")
            except OSError:
                return fh
            if "w" not in mode or not Path(name).name.startswith("."):
                return fh
            # <folder>/.<name>.<random>.tmp -> "<folder>/<name>"
            target = f"{Path(name).parent.name}/{Path(name).name[1:].rsplit('.', 2)[0]}"
            if not self.full and self.match in target:
                self.seen += 1
                self.full = self.seen >= self.after
            if not self.full:
                return fh
            self.failed.append(target)
            return _Failing(fh)

        monkeypatch.setattr(atomic.os, "fdopen", fdopen)

    def free(self, monkeypatch):
        monkeypatch.undo()


class _Failing:
    def __init__(self, fh):
        self.fh = fh

    def write(self, data):
        self.fh.write(data[: len(data) // 2])
        self.fh.flush()
        raise OSError(errno.ENOSPC, "No space left on device")

    def __getattr__(self, name):
        return getattr(self.fh, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.fh.close()


def _valid_files(store):
    """Everything a reader trusts is readable: newest checkpoint verifies, the samples it
    covers load, the JSON files parse."""
    ckpt = store.latest_checkpoint()
    if ckpt is not None:
        store.timeseries(), store.microstructure()
    for path in (store.status_path, store.params_path, store.result_path):
        if path.exists():
            read_json(path)
    assert not list(store.run_dir.rglob(".*.tmp")), "temporary files left behind"
    return ckpt


RUN = dict(stop=2.0, every=0.05, micro_every=0.25, checkpoint_every=0.5, N=16)


@pytest.mark.parametrize("target,after", [("ckpt", 2), ("ckpt", 1), ("timeseries/", 2),
                                          ("microstructure/", 3), ("status.json", 3),
                                          ("result.json", 1)])
def test_disk_full_during_any_run_write_stops_resumably_then_resumes_bitwise(
        target, after, tmp_path, toy_env, monkeypatch):
    run = toy_run(**RUN)
    assert execute_run(tmp_path / "ref", run)["outcome"] == "done"
    out = tmp_path / "cut"
    store = run_store(out, run.run_id)
    with monkeypatch.context() as m:
        disk = FullDisk(m, target, after)
        outcome = execute_run(out, run)
        assert disk.failed and target in disk.failed[0], disk.failed
        before = _valid_files(store)
        assert outcome["outcome"] == "disk_full", outcome
        assert "the disk is full" in outcome["reason"] and "Errno 28" in outcome["reason"]
        assert "rerun `wetshear run` to resume" in outcome["reason"]
        assert not store.lock_path.exists()
        state = run_state(out, run)
        assert state["state"] == "pending", state
        assert plan(out, run) in ("resume", "start")
        assert "Traceback" not in store.log_path.read_text()
    # space is back
    assert execute_run(out, run)["outcome"] == "done"
    assert_same_run(run_store(tmp_path / "ref", run.run_id), store)
    assert store.result()["values"] == run_store(tmp_path / "ref", run.run_id).result()["values"]
    if before is not None:
        assert "resuming from checkpoint" in store.log_path.read_text()


def test_write_error_leaves_the_previous_file_and_names_it(tmp_path, monkeypatch):
    path = tmp_path / "status.json"
    write_json(path, {"state": "running", "strain": 1.0})
    with monkeypatch.context() as m:
        FullDisk(m, "status.json")
        with pytest.raises(WriteError) as info:
            write_json(path, {"state": "done", "strain": 2.0})
    err = info.value
    assert isinstance(err, OSError) and err.errno == errno.ENOSPC and err.disk_full
    assert str(path) in str(err) and "the disk is full" in str(err)
    assert read_json(path) == {"state": "running", "strain": 1.0}
    assert [p.name for p in tmp_path.iterdir()] == ["status.json"]


def test_atomic_path_for_writers_that_need_a_path(tmp_path):
    path = tmp_path / "dataset.nc"
    path.write_bytes(b"old")
    with pytest.raises(WriteError, match="the disk is full"):
        with atomic.atomic_path(path) as tmp:
            tmp.write_bytes(b"half")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert path.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["dataset.nc"]
    with atomic.atomic_path(path) as tmp:
        tmp.write_bytes(b"new")
    assert path.read_bytes() == b"new" and [p.name for p in tmp_path.iterdir()] == ["dataset.nc"]


def test_corrupt_status_and_result_are_repaired_from_the_checkpoint(tmp_path, toy_env):
    run = toy_run(**RUN)
    assert execute_run(tmp_path, run)["outcome"] == "done"
    store = run_store(tmp_path, run.run_id)
    good = store.result()["values"]
    store.result_path.write_text('{"values": {"mu": {"mean": 0.')  # damaged by hand
    record = run_state(tmp_path, run)
    assert record["state"] == "pending" and "result.json" in record["note"]
    assert plan(tmp_path, run) == "resume"
    out = execute_run(tmp_path, run)
    assert out["outcome"] == "done" and any("corrupt" in w for w in out["warnings"])
    assert store.result()["values"] == good
    assert (store.run_dir / "result.json.corrupt").exists()  # kept, never deleted
    store.status_path.write_bytes(b"\x00\x00garbage")
    assert store.status()["state"] == "pending" and "unreadable" in store.status()["reason"]
    assert execute_run(tmp_path, run)["outcome"] == "done"
    assert store.status()["state"] == "done" and store.result()["values"] == good


# -- a real full disk -----------------------------------------------------------------------
@pytest.fixture
def small_tmpfs(tmp_path):
    """A 1.2 MB tmpfs mounted for the test (root only)."""
    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("mounting a tmpfs needs root")
    mnt = tmp_path / "small"
    mnt.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1200k", "tmpfs", str(mnt)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {res.stderr.strip()}")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_real_full_disk_then_resume_with_the_cli(tmp_path, small_tmpfs, toy_env):
    blocks = dict(base="N: 20000", stop="{strain: 2.0}",
                  sample="{every_strain: 0.05, microstructure_every_strain: 0.25}",
                  checkpoint="{every_strain: 0.5}")
    ref = load_campaign(write_campaign(tmp_path / "ref.yaml", output="ref", **blocks))
    assert execute_run(ref.output, ref.runs[0])["outcome"] == "done"
    path = write_campaign(small_tmpfs / "c.yaml", output="out", **blocks)
    campaign = load_campaign(path)
    store = run_store(campaign.output, campaign.runs[0].run_id)
    res = wetshear("run", path, timeout=120)
    assert res.returncode == 1, res.output
    assert "the disk is full" in res.output and "rerun `wetshear run` to resume" in res.output
    assert "Traceback" not in res.output
    assert store.latest_checkpoint() is not None  # the earlier checkpoints stay valid
    _valid_files(store)
    status = wetshear("status", path, timeout=60)
    assert "pending" in status.output and "the disk is full" in status.output
    subprocess.run(["mount", "-o", "remount,size=20m", str(small_tmpfs)], check=True)
    res = wetshear("run", path, timeout=120)
    assert res.returncode == 0, res.output
    assert_same_run(run_store(ref.output, ref.runs[0].run_id), store)


def test_full_disk_before_anything_is_one_sentence(tmp_path, small_tmpfs, toy_env):
    path = write_campaign(small_tmpfs / "c.yaml", output="out")
    filler = small_tmpfs / "filler"
    with open(filler, "wb") as fh:
        try:
            while True:
                fh.write(b"\0" * 65536)
                fh.flush()
        except OSError:
            pass
    res = wetshear("run", path, timeout=60)
    assert res.returncode == 1, res.output
    assert "the disk is full" in res.output and "Traceback" not in res.output
    assert res.output.strip().count("\n") <= 3, res.output


def test_run_folder_deleted_mid_run_restarts_cleanly(tmp_path, toy_env, capfd):
    """A run folder removed by hand while its run is advanced: the process notices at its
    next checkpoint (its lock is gone), says so in one line, writes nothing more, and the
    campaign runs it again, to the same result."""
    import threading
    import time

    from wetshear.execution.executors import InProcessExecutor
    from wetshear.execution.schedule import run_campaign

    from .helpers import wait_for

    blocks = dict(stop="{strain: 2.0}", sample="{every_strain: 0.05}",
                  checkpoint="{every_strain: 0.5}")
    ref = load_campaign(write_campaign(tmp_path / "ref.yaml", output="ref", base="N: 8",
                                       **blocks))
    assert execute_run(ref.output, ref.runs[0])["outcome"] == "done"
    campaign = load_campaign(write_campaign(tmp_path / "c.yaml", output="out",
                                            base="N: 8, sleep: 0.005", **blocks))
    store = run_store(campaign.output, campaign.runs[0].run_id)
    rc = {}
    thread = threading.Thread(target=lambda: rc.update(rc=run_campaign(
        campaign, list(campaign.runs), executor=InProcessExecutor(threads=1), tty=False,
        install_signals=False)), daemon=True)
    thread.start()
    wait_for(lambda: len(store.checkpoints.paths()) >= 1, what="a checkpoint")
    shutil.move(store.run_dir, tmp_path / "moved-away")
    t0 = time.monotonic()
    thread.join(60)
    assert not thread.is_alive() and rc["rc"] == 0
    assert time.monotonic() - t0 < 30
    err = capfd.readouterr().err
    assert "was deleted or moved while the run was running" in err, err
    assert store.status()["state"] == "done"
    assert_same_run(run_store(ref.output, ref.runs[0].run_id), store)
    assert (tmp_path / "moved-away" / "params.json").exists()  # the user's copy untouched
