"""Run locks: exclusive, stale ones (dead pid, no heartbeat) taken over, live ones kept."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

import pytest

from wetshear.execution.lock import LockBusy, RunLock, lock_state


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def _foreign_lock(path, host, pid, age=0.0):
    path.write_text(json.dumps({"host": host, "pid": pid, "start": time.time() - age,
                                "token": "someone-else"}))
    os.utime(path, (time.time() - age, time.time() - age))


def test_second_holder_is_refused(tmp_path):
    with RunLock(tmp_path / "lock"):
        with pytest.raises(LockBusy):
            RunLock(tmp_path / "lock").acquire()
        assert lock_state(tmp_path / "lock") == "held"
    assert lock_state(tmp_path / "lock") == "free"


def test_stale_lock_of_dead_pid_is_taken_over(tmp_path, caplog):
    import socket

    _foreign_lock(tmp_path / "lock", socket.gethostname(), _dead_pid())
    assert lock_state(tmp_path / "lock") == "stale"
    lock = RunLock(tmp_path / "lock")
    with caplog.at_level("WARNING", logger="wetshear.lock"):
        lock.acquire()
    assert lock.still_held() and "took over stale lock" in caplog.text
    lock.release()
    assert not (tmp_path / "lock").exists()
    assert not list(tmp_path.glob("lock.stale.*"))


def test_lock_without_heartbeat_from_another_host_is_taken_over(tmp_path, monkeypatch):
    monkeypatch.setenv("WETSHEAR_LOCK_STALE_SECONDS", "60")
    _foreign_lock(tmp_path / "lock", "another-node", 12345, age=120)
    with RunLock(tmp_path / "lock") as lock:
        assert lock.still_held()


def test_live_lock_from_another_host_is_respected(tmp_path):
    _foreign_lock(tmp_path / "lock", "another-node", 12345, age=1.0)
    with pytest.raises(LockBusy):
        RunLock(tmp_path / "lock").acquire()
    assert json.loads((tmp_path / "lock").read_text())["token"] == "someone-else"


def test_heartbeat_refreshes_the_lock(tmp_path):
    lock = RunLock(tmp_path / "lock", heartbeat_seconds=0.05)
    lock.acquire()
    os.utime(tmp_path / "lock", (0, 0))
    time.sleep(0.3)
    assert time.time() - os.stat(tmp_path / "lock").st_mtime < 5
    lock.release()
