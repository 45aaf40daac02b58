"""Issue 12 §1: a lock file in any state a crash or a foreign writer can leave is resolved in
bounded time by one rule (``inspect_lock``) that ``wetshear run`` (scheduler and
``RunLock.acquire``) and ``wetshear status`` share; status says what it found."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest
from click.testing import CliRunner

from wetshear.campaign.expand import load_campaign
from wetshear.cli import main
from wetshear.execution.commands import run_state
from wetshear.execution.executors import InProcessExecutor
from wetshear.execution.lock import RunLock, inspect_lock
from wetshear.execution.runner import run_store
from wetshear.execution.schedule import run_campaign

from .helpers import counter_lines, wetshear, write_campaign

HOUR = 3600.0


def _record(host, pid, token="someone-else", **extra):
    return json.dumps({"host": host, "pid": pid, "start": time.time() - 2 * HOUR,
                       "token": token, **extra})


def _age(path, seconds):
    t = time.time() - seconds
    os.utime(path, (t, t))


@pytest.fixture
def sleeper():
    """A live process of this host (started now, after the locks the tests fake)."""
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    yield proc
    proc.kill()
    proc.wait()


def _campaign(tmp_path):
    path = write_campaign(tmp_path / "c.yaml", output="out", base="N: 8",
                          stop="{strain: 0.5}", sample="{every_strain: 0.05}",
                          checkpoint="{every_strain: 0.25}")
    campaign = load_campaign(path)
    return campaign, campaign.runs[0]


def _run_bounded(campaign, seconds=30.0):
    """``wetshear run`` in-process (one run at a time, in a thread of this process) that
    must finish within ``seconds``."""
    result = {}

    def target():
        result["rc"] = run_campaign(campaign, list(campaign.runs),
                                    executor=InProcessExecutor(threads=1), tty=False,
                                    install_signals=False)

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"wetshear run did not finish within {seconds} s"
    return result["rc"]


# content of `lock`, age of its mtime (negative: in the future), expected verdict before the
# run, what status shows, a word of the reason, and whether the run then runs
CASES = {
    "empty": (b"", 2 * HOUR, "stale", "pending", "empty", True),
    "truncated-json": (b'{"host": "n1", "pid": 12', 2 * HOUR, "stale", "pending", "JSON", True),
    "garbage-bytes": (b"\xff\xfe\x00\x9c garbage", 2 * HOUR, "stale", "pending", "not text",
                      True),
    "not-an-object": (b"[1, 2, 3]", 2 * HOUR, "stale", "pending", "not a JSON object", True),
    "no-token": (json.dumps({"host": "n1", "pid": 12}).encode(), 2 * HOUR, "stale", "pending",
                 "without token", True),
    "heartbeat-in-future": (_record("other-node", 4242).encode(), -2 * HOUR, "stale",
                            "pending", "in the future", True),
    "other-host-dead": (_record("other-node", 4242).encode(), 2 * HOUR, "stale", "pending",
                        "no heartbeat", True),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_stale_lock_contents_are_taken_over_and_the_run_runs(case, tmp_path, toy_env):
    content, age, verdict, shown, word, runs = CASES[case]
    campaign, run = _campaign(tmp_path)
    store = run_store(campaign.output, run.run_id)
    store.run_dir.mkdir(parents=True)
    store.lock_path.write_bytes(content)
    _age(store.lock_path, age)
    v = inspect_lock(store.lock_path)
    assert v.state == verdict and word in v.reason, v
    record = run_state(campaign.output, run)
    assert record["state"] == shown and record["lock"]["state"] == verdict
    assert word in record["note"] and "takes it over" in record["note"]
    assert _run_bounded(campaign) == 0
    assert store.status()["state"] == "done"
    assert "took over stale lock" in store.log_path.read_text()
    assert not store.lock_path.exists() and not list(store.run_dir.glob("lock.*"))
    after = run_state(campaign.output, run)
    assert after["state"] == "done" and after["lock"]["state"] == "free"


def test_reused_pid_is_detected(tmp_path, toy_env, sleeper):
    """A record of this host whose pid now belongs to a process started after the lock
    was taken (pid reuse after a reboot-free crash), with a fresh heartbeat."""
    campaign, run = _campaign(tmp_path)
    store = run_store(campaign.output, run.run_id)
    store.run_dir.mkdir(parents=True)
    store.lock_path.write_text(_record(socket.gethostname(), sleeper.pid))  # older wetshear
    v = inspect_lock(store.lock_path)
    assert v.state == "stale" and "reused" in v.reason, v
    store.lock_path.write_text(_record(socket.gethostname(), sleeper.pid, pid_start=1))
    v = inspect_lock(store.lock_path)
    assert v.state == "stale" and "reused" in v.reason, v
    assert "reused" in run_state(campaign.output, run)["note"]
    assert _run_bounded(campaign) == 0 and store.status()["state"] == "done"


def test_record_of_a_previous_boot_is_stale(tmp_path, sleeper):
    lock = tmp_path / "lock"
    lock.write_text(_record(socket.gethostname(), sleeper.pid, boot_id="0-previous-boot"))
    v = inspect_lock(lock)
    if not os.path.exists("/proc/sys/kernel/random/boot_id"):
        pytest.skip("no boot id on this system")
    assert v.state == "stale" and "rebooted" in v.reason


def test_live_holder_on_this_host_is_left_alone(tmp_path, toy_env):
    campaign, run = _campaign(tmp_path)
    store = run_store(campaign.output, run.run_id)
    with RunLock(store.lock_path):
        v = inspect_lock(store.lock_path)
        assert v.state == "held" and f"pid {os.getpid()}" in v.reason
        record = run_state(campaign.output, run)
        assert record["state"] == "running" and "held by" in record["note"]


def test_fresh_lock_of_another_host_waits_until_stale_then_runs(tmp_path, toy_env,
                                                                 monkeypatch):
    """A live-looking lock of another machine is respected while its heartbeat is fresh;
    once it has none for stale_seconds the run is taken back: bounded time either way."""
    monkeypatch.setenv("WETSHEAR_LOCK_STALE_SECONDS", "2")
    campaign, run = _campaign(tmp_path)
    store = run_store(campaign.output, run.run_id)
    store.run_dir.mkdir(parents=True)
    store.lock_path.write_text(_record("other-node", 4242))
    record = run_state(campaign.output, run)
    assert record["state"] == "running" and "other-node" in record["note"]
    t0 = time.monotonic()
    assert _run_bounded(campaign) == 0
    assert time.monotonic() - t0 >= 1.0  # it did wait for the heartbeat to age
    assert store.status()["state"] == "done"
    assert "no heartbeat from pid 4242 on other-node" in store.log_path.read_text()


def test_fresh_unreadable_record_gets_a_grace_period_only(tmp_path, toy_env, monkeypatch):
    """An empty lock file just created may be an older wetshear between creating the file
    and writing its record: held for GRACE_SECONDS, then taken over."""
    monkeypatch.setenv("WETSHEAR_LOCK_GRACE_SECONDS", "1.5")
    campaign, run = _campaign(tmp_path)
    store = run_store(campaign.output, run.run_id)
    store.run_dir.mkdir(parents=True)
    store.lock_path.write_bytes(b"")
    v = inspect_lock(store.lock_path)
    assert v.state == "held" and "may still be writing" in v.reason
    record = run_state(campaign.output, run)
    assert record["state"] == "pending" and "may still be writing" in record["note"]
    assert _run_bounded(campaign) == 0 and store.status()["state"] == "done"


@pytest.mark.parametrize("kind", ["directory", "symlink"])
def test_lock_that_is_not_a_file_blocks_the_run_with_the_reason(kind, tmp_path, toy_env):
    campaign, run = _campaign(tmp_path)
    store = run_store(campaign.output, run.run_id)
    store.run_dir.mkdir(parents=True)
    if kind == "directory":
        store.lock_path.mkdir()
        (store.lock_path / "something").write_text("x")
    else:
        store.lock_path.symlink_to(tmp_path / "elsewhere")
    v = inspect_lock(store.lock_path)
    assert v.state == "blocked" and kind.replace("symlink", "symbolic link") in v.reason
    record = run_state(campaign.output, run)
    assert record["state"] == "blocked" and "remove it" in record["note"]
    assert _run_bounded(campaign) == 1
    assert not counter_lines(toy_env)  # nothing ran
    assert os.path.lexists(store.lock_path)  # and it was left alone
    if kind == "directory":
        assert (store.lock_path / "something").read_text() == "x"


def test_acquire_resolves_every_state_in_bounded_time(tmp_path, sleeper):
    """RunLock.acquire returns or raises at once for every content (never waits)."""
    from wetshear.execution.lock import LockBlocked, LockBusy

    contents = [b"", b"{", b"\xff\x00", b"null", b'{"pid": 1}',
                _record("other-node", 1).encode(), _record(socket.gethostname(), sleeper.pid,
                                                           pid_start=1).encode()]
    for i, content in enumerate(contents):
        lock = tmp_path / f"lock{i}"
        for age in (-2 * HOUR, 0.0, 2 * HOUR):
            lock.write_bytes(content)
            _age(lock, age)
            expected = inspect_lock(lock).state
            t0 = time.monotonic()
            rl = RunLock(lock)
            try:
                rl.acquire()
                got = "taken"
                rl.release()
            except LockBusy:
                got = "busy"
            except LockBlocked:
                got = "blocked"
            assert time.monotonic() - t0 < 2.0
            assert got == {"stale": "taken", "held": "busy", "free": "taken"}[expected], \
                (content, age, expected)
            if lock.exists():
                lock.unlink()


def test_issue_12_empty_lock_two_hours_old_with_the_cli(tmp_path, toy_env):
    """The reproduction of issue 12 §1 as a user runs it: it used to spin forever."""
    campaign, run = _campaign(tmp_path)
    store = run_store(campaign.output, run.run_id)
    store.run_dir.mkdir(parents=True)
    store.lock_path.write_bytes(b"")
    _age(store.lock_path, 2 * HOUR)
    status = CliRunner().invoke(main, ["status", str(tmp_path / "c.yaml")])
    assert status.exit_code == 0 and "stale lock (lock record empty" in status.output
    res = wetshear("run", tmp_path / "c.yaml", timeout=60)
    assert res.returncode == 0, res.output
    assert store.status()["state"] == "done"
    assert "took over stale lock" in store.log_path.read_text()
