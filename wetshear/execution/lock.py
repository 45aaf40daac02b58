"""One run is advanced by one process at a time, also across machines sharing a file system.

The lock is the file ``<run_dir>/lock``, created with ``O_CREAT | O_EXCL`` (atomic on local
file systems and on NFSv3+) and holding JSON ``{host, pid, start, token}``. While a run is
advanced, a heartbeat thread refreshes the file's mtime every ``HEARTBEAT_SECONDS``.

A lock is **stale** when

* it was written on this host and its pid is no longer alive, or
* its heartbeat (mtime) is older than ``stale_seconds`` (default ``STALE_SECONDS`` = 600 s,
  environment ``WETSHEAR_LOCK_STALE_SECONDS``): a process on another machine that died, or a
  machine that lost power. Clocks of machines sharing a file system must agree to well
  within this timeout.

A stale lock is taken over atomically: it is renamed to a unique name (only one contender's
rename can succeed), the renamed file is checked to still be the one judged stale, and the
contender then creates the lock with ``O_EXCL`` like anybody else. Every take-over is logged.
The holder re-reads its token before every checkpoint (:meth:`RunLock.still_held`) so that a
process that lost its lock (e.g. after a long suspend) stops instead of writing.
"""

from __future__ import annotations

import json
import logging
import os
import socket
import threading
import time
import uuid
from pathlib import Path

HEARTBEAT_SECONDS = 30.0
STALE_SECONDS = 600.0

log = logging.getLogger("wetshear.lock")


def _stale_seconds() -> float:
    return float(os.environ.get("WETSHEAR_LOCK_STALE_SECONDS", STALE_SECONDS))


def pid_alive(pid: int) -> bool:
    """Whether a process of this host with ``pid`` exists (zombies count as dead where
    /proc tells)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def read_lock(path: Path) -> dict | None:
    """The holder record of a lock file (``mtime`` added), ``None`` when there is no lock."""
    try:
        text = Path(path).read_text()
        mtime = os.stat(path).st_mtime
    except FileNotFoundError:
        return None
    try:
        info = json.loads(text)
    except ValueError:  # being written right now, or torn by a crash during creation
        info = {}
    info["mtime"] = mtime
    return info


def stale_reason(info: dict, stale_seconds: float | None = None) -> str | None:
    """Why the lock described by ``info`` is stale, or ``None`` when its holder may be alive."""
    stale_seconds = _stale_seconds() if stale_seconds is None else stale_seconds
    if info.get("host") == socket.gethostname() and "pid" in info and not pid_alive(int(info["pid"])):
        return f"process {info['pid']} on {info['host']} is dead"
    age = time.time() - info["mtime"]
    if age > stale_seconds:
        return f"no heartbeat for {age:.0f} s (> {stale_seconds:.0f} s)"
    return None


class LockBusy(Exception):
    """The run is held by another live process."""

    def __init__(self, holder: dict):
        self.holder = holder
        super().__init__(f"held by pid {holder.get('pid')} on {holder.get('host')}")


class RunLock:
    """Exclusive lock of one run folder; use :meth:`acquire` / :meth:`release` or ``with``."""

    def __init__(self, path: Path, heartbeat_seconds: float = HEARTBEAT_SECONDS,
                 logger: logging.Logger | None = None):
        self.path = Path(path)
        self.heartbeat_seconds = heartbeat_seconds
        self.token = uuid.uuid4().hex
        self.log = logger or log
        self.held = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- acquiring ------------------------------------------------------------------------
    def _create(self) -> bool:
        record = {"host": socket.gethostname(), "pid": os.getpid(), "start": time.time(),
                  "token": self.token}
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(fd, "w") as fh:
            fh.write(json.dumps(record))
            fh.flush()
            os.fsync(fh.fileno())
        return True

    def _take_over(self, info: dict, reason: str) -> None:
        aside = self.path.with_name(f"{self.path.name}.stale.{self.token}")
        try:
            os.rename(self.path, aside)
        except FileNotFoundError:
            return  # somebody else removed or took it over first; just retry creating
        moved = read_lock(aside) or {}
        if moved.get("token") != info.get("token") or moved.get("pid") != info.get("pid"):
            # We renamed a fresh lock that replaced the stale one meanwhile: put it back
            # (link never overwrites) and let its owner keep it.
            try:
                os.link(aside, self.path)
            except FileExistsError:
                pass
            os.unlink(aside)
            return
        os.unlink(aside)
        self.log.warning("took over stale lock %s (%s; holder pid %s on %s)", self.path, reason,
                         info.get("pid"), info.get("host"))

    def acquire(self) -> None:
        """Take the lock or raise :class:`LockBusy`; stale locks are taken over."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _attempt in range(5):
            if self._create():
                self.held = True
                self._start_heartbeat()
                return
            info = read_lock(self.path)
            if info is None:
                continue
            if "token" not in info and time.time() - info["mtime"] < 5.0:
                time.sleep(0.05)  # the creator has not written its record yet
                continue
            reason = stale_reason(info) if "token" in info else "unreadable lock record"
            if reason is None:
                raise LockBusy(info)
            self._take_over(info, reason)
        info = read_lock(self.path) or {}
        raise LockBusy(info)

    # -- holding --------------------------------------------------------------------------
    def _start_heartbeat(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._beat, name="wetshear-lock-heartbeat",
                                        daemon=True)
        self._thread.start()

    def _beat(self) -> None:
        while not self._stop.wait(self.heartbeat_seconds):
            self.touch()

    def touch(self) -> None:
        """Refresh the heartbeat (mtime)."""
        try:
            os.utime(self.path)
        except FileNotFoundError:
            pass

    def still_held(self) -> bool:
        """Whether the lock file still carries our token."""
        info = read_lock(self.path)
        return bool(info) and info.get("token") == self.token

    def release(self) -> None:
        """Stop the heartbeat and remove the lock if it is still ours."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None
        if self.held and self.still_held():
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
        self.held = False

    def __enter__(self):
        self.acquire()
        return self

    def __exit__(self, *exc):
        self.release()


def lock_state(path: Path) -> str:
    """``free``, ``held`` (by a live holder) or ``stale``."""
    info = read_lock(path)
    if info is None:
        return "free"
    if "token" not in info:
        return "held"
    return "stale" if stale_reason(info) else "held"
