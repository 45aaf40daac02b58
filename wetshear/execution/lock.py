"""One run is advanced by one process at a time, also across machines sharing a file system.

The lock is the file ``<run_dir>/lock`` holding one JSON record
``{host, pid, start, token, boot_id, pid_start}``. While a run is advanced, a heartbeat
thread refreshes the file's mtime every ``HEARTBEAT_SECONDS``.

Creating it (NFS-safe, the algorithm of ``open(2)``'s O_EXCL note, as flufl.lock uses): the
record is written and fsynced to a unique claim file ``lock.claim.<token>``, which is then
hard-linked to ``lock``; ``link`` never overwrites, is atomic on every NFS version, and a
retransmitted ``link`` that reports EEXIST although it succeeded is recognised by the claim's
link count. So a lock file written by this version is never seen without its record. Where
hard links are not supported, ``O_CREAT | O_EXCL`` is used instead (atomic on NFSv3+).

One rule, :func:`inspect_lock`, decides every state; ``RunLock.acquire``, the scheduler and
``wetshear status`` all use it, so they always agree:

=================================================  ==========  ===============================
what ``lock`` is                                   state       what happens
=================================================  ==========  ===============================
absent                                             ``free``    the run can start
a regular file whose record is unreadable (empty,  ``held``    within ``GRACE_SECONDS`` of its
truncated JSON, not UTF-8, not an object, no              mtime (a writer of an older
token / host / pid): a crash between creating it          wetshear may still be writing it)
and writing the record, or a foreign writer        ``stale``   afterwards
a record whose heartbeat (mtime) is more than      ``stale``   (a dead holder on any host, a
``stale_seconds`` old, or more than                           wrong clock, a foreign writer)
``stale_seconds`` in the future
a record of this host written before the last      ``stale``
boot (``boot_id`` differs)
a record of this host whose pid is dead            ``stale``
a record of this host whose pid is alive but       ``stale``   (the pid was reused)
belongs to a process started after the lock
any other record (a live process here, a fresh     ``held``    left to its holder; re-checked,
heartbeat from another host)                                  taken over once stale
a directory, symlink or other non-regular file,    ``blocked`` never touched; ``run`` reports
or a lock that cannot be read (permissions)                   the run blocked with the reason
=================================================  ==========  ===============================

``stale_seconds`` defaults to ``STALE_SECONDS`` = 600 s (environment
``WETSHEAR_LOCK_STALE_SECONDS``), ``GRACE_SECONDS`` = 10 s (``WETSHEAR_LOCK_GRACE_SECONDS``).
Clocks of machines sharing a file system must agree to well within ``stale_seconds``;
processes on one host must see one pid namespace (containers sharing a run folder need
distinct host names).

A stale lock is taken over atomically: it is renamed to a unique name (only one contender's
rename can succeed), the renamed file is checked to still be the very file judged stale
(same inode, size, mtime and content; a heartbeat in between means its holder is alive, and
it is put back), and the contender then creates the lock like anybody else. Every take-over
is logged with the reason. The holder re-reads its token before every checkpoint
(:meth:`RunLock.still_held`) so that a process that lost its lock (e.g. after a long suspend)
stops instead of writing; its heartbeat never refreshes a lock that is no longer its own.

Why not flufl.lock itself: it refuses to break a lock file whose content it cannot parse
(an empty or foreign file blocks ``lock()`` forever, or until its timeout, with no reason to
report), fails on a directory, judges a heartbeat set in the future as a live holder until
that time, does not detect reused pids, and would change the lock file format under
processes of older wetshear versions sharing the folder. Its NFS-safe creation algorithm
is adopted here.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import socket
import stat
import threading
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

HEARTBEAT_SECONDS = 30.0
STALE_SECONDS = 600.0
GRACE_SECONDS = 10.0
CLAIM_MAX_AGE = 3600.0  # claim files left by a crash between writing and linking are swept

log = logging.getLogger("wetshear.lock")

_NO_LINKS = {errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP, errno.EXDEV, errno.EMLINK,
             errno.ENOSYS}


def _stale_seconds() -> float:
    return float(os.environ.get("WETSHEAR_LOCK_STALE_SECONDS", STALE_SECONDS))


def _grace_seconds() -> float:
    return float(os.environ.get("WETSHEAR_LOCK_GRACE_SECONDS", GRACE_SECONDS))


# -- processes of this host -------------------------------------------------------------
def pid_alive(pid: int) -> bool:
    """Whether a process of this host with ``pid`` exists (zombies count as dead where
    /proc tells)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OverflowError:
        return False
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def pid_start_ticks(pid: int) -> int | None:
    """Start time of process ``pid`` in clock ticks since boot (``/proc/<pid>/stat`` field
    22), ``None`` where /proc does not tell."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return int(fh.read().rsplit(")", 1)[1].split()[19])
    except (OSError, IndexError, ValueError):
        return None


def _boot_time() -> float | None:
    try:
        with open("/proc/stat") as fh:
            for line in fh:
                if line.startswith("btime "):
                    return float(line.split()[1])
    except (OSError, ValueError):
        pass
    return None


def boot_id() -> str | None:
    """This host's boot id (changes at every reboot), ``None`` where unknown."""
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip() or None
    except OSError:
        return None


def _pid_reused(record: dict) -> str | None:
    """Why the live process ``record['pid']`` is not the one that wrote ``record``."""
    pid = record["pid"]
    now_ticks = pid_start_ticks(pid)
    if now_ticks is None:
        return None
    if isinstance(record.get("pid_start"), int):
        if record["pid_start"] != now_ticks:
            return (f"pid {pid} on {record['host']} now belongs to another process (the pid "
                    "was reused)")
        return None
    # a record of an older wetshear: compare the process's start with the lock's start
    btime, start = _boot_time(), record.get("start")
    if btime is None or not isinstance(start, (int, float)):
        return None
    started = btime + now_ticks / os.sysconf("SC_CLK_TCK")
    if started > start + 2.0:
        return (f"pid {pid} on {record['host']} belongs to a process started "
                f"{started - start:.0f} s after the lock was taken (the pid was reused)")
    return None


# -- the one rule -------------------------------------------------------------------------
@dataclass(frozen=True)
class LockVerdict:
    """What :func:`inspect_lock` found.

    ``state``: ``free`` | ``held`` | ``stale`` | ``blocked``; ``reason``: one sentence (empty
    when free); ``record``: the holder record when readable, else ``{}``; ``readable``:
    whether a valid record was found; ``identity``: what take-over compares (inode, size,
    mtime, content)."""

    state: str
    reason: str = ""
    record: dict = field(default_factory=dict)
    readable: bool = False
    mtime: float | None = None
    identity: tuple | None = None

    @property
    def holder(self) -> str:
        if self.readable:
            return f"pid {self.record['pid']} on {self.record['host']}"
        return "an unknown writer"


def _parse(data: bytes) -> tuple[dict | None, str]:
    """The record in ``data`` and, when there is none, what is wrong with it."""
    if not data.strip():
        return None, "empty"
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return None, f"not text ({data[:16]!r}...)"
    try:
        record = json.loads(text)
    except ValueError:
        return None, f"not valid JSON, truncated or foreign ({text[:40]!r})"
    if not isinstance(record, dict):
        return None, f"not a JSON object ({text[:40]!r})"
    missing = [k for k, kind in (("token", str), ("host", str), ("pid", int))
               if not isinstance(record.get(k), kind) or isinstance(record.get(k), bool)]
    if missing:
        return None, f"without {', '.join(missing)}"
    return record, ""


def _age(seconds: float) -> str:
    return f"{seconds:.0f} s"


def inspect_lock(path: Path | str, stale_seconds: float | None = None,
                 now: float | None = None) -> LockVerdict:
    """Judge the lock file ``path`` (the table in the module docstring)."""
    path = Path(path)
    stale_seconds = _stale_seconds() if stale_seconds is None else stale_seconds
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return LockVerdict("free")
    except OSError as exc:
        return LockVerdict("blocked", f"the lock {path} cannot be examined ({exc.strerror})")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a directory" if stat.S_ISDIR(st.st_mode) else
                "a symbolic link" if stat.S_ISLNK(st.st_mode) else "not a regular file")
        how = "rmdir" if stat.S_ISDIR(st.st_mode) else "rm"
        return LockVerdict("blocked", f"the lock {path} is {kind}, not a lock file wetshear "
                           f"writes; it is left alone: remove it ({how}) to let the run "
                           "proceed", mtime=st.st_mtime)
    try:
        with open(path, "rb") as fh:
            data = fh.read(65536)
            st = os.fstat(fh.fileno())
    except FileNotFoundError:
        return LockVerdict("free")
    except OSError as exc:
        return LockVerdict("blocked", f"the lock {path} cannot be read ({exc.strerror}); "
                           "remove it to let the run proceed", mtime=st.st_mtime)
    identity = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, data)
    now = time.time() if now is None else now
    age = now - st.st_mtime
    record, problem = _parse(data)
    if record is None:
        grace = _grace_seconds()
        if abs(age) <= grace:
            return LockVerdict("held", f"lock record {problem}, written {_age(abs(age))} ago: "
                               f"its writer may still be writing it (stale after "
                               f"{_age(grace)})", mtime=st.st_mtime, identity=identity)
        return LockVerdict("stale", f"lock record {problem}, {_age(abs(age))} old",
                           mtime=st.st_mtime, identity=identity)
    common = dict(record=record, readable=True, mtime=st.st_mtime, identity=identity)
    if age > stale_seconds:
        return LockVerdict("stale", f"no heartbeat from pid {record['pid']} on "
                           f"{record['host']} for {_age(age)} (> {_age(stale_seconds)})",
                           **common)
    if -age > stale_seconds:
        return LockVerdict("stale", f"heartbeat of pid {record['pid']} on {record['host']} "
                           f"is {_age(-age)} in the future (a wrong clock or a foreign "
                           f"writer; > {_age(stale_seconds)})", **common)
    if record["host"] == socket.gethostname():
        ours = boot_id()
        theirs = record.get("boot_id")
        if ours and isinstance(theirs, str) and theirs != ours:
            return LockVerdict("stale", f"{record['host']} has rebooted since pid "
                               f"{record['pid']} took the lock", **common)
        if not pid_alive(record["pid"]):
            return LockVerdict("stale", f"process {record['pid']} on {record['host']} is "
                               "dead", **common)
        reused = _pid_reused(record)
        if reused:
            return LockVerdict("stale", reused, **common)
    return LockVerdict("held", f"held by pid {record['pid']} on {record['host']}, heartbeat "
                       f"{_age(max(age, 0.0))} ago (stale after {_age(stale_seconds)} "
                       "without one)", **common)


def lock_state(path: Path) -> str:
    """``free``, ``held``, ``stale`` or ``blocked`` (:func:`inspect_lock`)."""
    return inspect_lock(path).state


def read_lock(path: Path) -> dict | None:
    """The holder record of a lock file (``mtime`` added; ``{"mtime": ...}`` alone when the
    record is unreadable), ``None`` when there is no lock file."""
    v = inspect_lock(path)
    if v.state == "free":
        return None
    return {**v.record, "mtime": v.mtime}


class LockUnavailable(Exception):
    """The lock cannot be taken now; ``verdict`` says why."""

    def __init__(self, verdict: LockVerdict):
        self.verdict = verdict
        self.holder = {**verdict.record, "mtime": verdict.mtime}
        super().__init__(verdict.reason or verdict.state)


class LockBusy(LockUnavailable):
    """The run is held by another live process (or one that may be alive)."""


class LockBlocked(LockUnavailable):
    """The lock is in a state that wetshear does not resolve by itself (see the table)."""


def _verdict(state: str, reason: str) -> LockVerdict:
    return LockVerdict(state, reason)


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
    def _record(self) -> bytes:
        pid = os.getpid()
        record = {"host": socket.gethostname(), "pid": pid, "start": time.time(),
                  "token": self.token, "boot_id": boot_id(), "pid_start": pid_start_ticks(pid)}
        return json.dumps(record).encode()

    def _create_exclusive(self, data: bytes) -> bool:
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        try:
            os.write(fd, data)
            os.fsync(fd)
        except BaseException:
            os.close(fd)
            os.unlink(self.path)  # never leave a lock without its record
            raise
        os.close(fd)
        return True

    def _create(self) -> bool:
        """Create the lock with our record; ``False`` when a lock file exists."""
        data = self._record()
        claim = self.path.with_name(f"{self.path.name}.claim.{self.token}")
        fd = os.open(claim, os.O_CREAT | os.O_TRUNC | os.O_WRONLY, 0o644)
        try:
            try:
                os.write(fd, data)
                os.fsync(fd)
            finally:
                os.close(fd)
            try:
                os.link(claim, self.path)
                return True
            except FileExistsError:
                # NFS: a retransmitted link() reports EEXIST although the first one worked
                return os.stat(claim).st_nlink == 2
            except OSError as exc:
                if exc.errno in _NO_LINKS:
                    return self._create_exclusive(data)
                raise
        finally:
            try:
                os.unlink(claim)
            except FileNotFoundError:
                pass

    def _sweep_claims(self) -> None:
        """Remove claim files that crashed processes left (older than an hour)."""
        try:
            for p in self.path.parent.glob(f"{self.path.name}.claim.*"):
                try:
                    if time.time() - p.stat().st_mtime > CLAIM_MAX_AGE:
                        p.unlink()
                except OSError:
                    pass
        except OSError:
            pass

    def _take_over(self, verdict: LockVerdict) -> None:
        aside = self.path.with_name(f"{self.path.name}.stale.{self.token}")
        try:
            os.rename(self.path, aside)
        except FileNotFoundError:
            return  # somebody else removed or took it over first; just retry creating
        try:
            with open(aside, "rb") as fh:
                data = fh.read(65536)
                st = os.fstat(fh.fileno())
            same = (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, data) == verdict.identity
        except OSError:
            same = False
        if not same:
            # We renamed a lock that replaced the stale one meanwhile, or its holder beat
            # its heartbeat: put it back (link never overwrites) and let its owner keep it.
            try:
                os.link(aside, self.path)
            except FileExistsError:
                pass
            except OSError as exc:
                if exc.errno not in _NO_LINKS:
                    raise
                if not os.path.lexists(self.path):
                    os.rename(aside, self.path)
                    return
            os.unlink(aside)
            return
        os.unlink(aside)
        self.log.warning("took over stale lock %s (%s)", self.path, verdict.reason)
        if self.log is not log:
            log.warning("took over stale lock %s (%s)", self.path, verdict.reason)

    def acquire(self) -> None:
        """Take the lock; stale locks are taken over.

        Raises :class:`LockBusy` (a live holder, see :func:`inspect_lock`),
        :class:`LockBlocked` (a lock wetshear does not resolve by itself) or ``OSError``
        (the run folder cannot be written)."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._sweep_claims()
        verdict = LockVerdict("free")
        for _attempt in range(5):
            if self._create():
                self.held = True
                self._start_heartbeat()
                return
            verdict = inspect_lock(self.path)
            if verdict.state == "free":
                continue
            if verdict.state == "held":
                raise LockBusy(verdict)
            if verdict.state == "blocked":
                raise LockBlocked(verdict)
            self._take_over(verdict)
        raise LockBusy(_verdict("held", f"{verdict.reason}; lost the race to take it over "
                                "five times, another process is taking it"))

    # -- holding --------------------------------------------------------------------------
    def _start_heartbeat(self) -> None:
        self._stop.clear()
        self._thread = threading.Thread(target=self._beat, name="wetshear-lock-heartbeat",
                                        daemon=True)
        self._thread.start()

    def _beat(self) -> None:
        while not self._stop.wait(self.heartbeat_seconds):
            if not self.touch():
                return

    def touch(self) -> bool:
        """Refresh the heartbeat (mtime) if the lock is still ours; whether it is."""
        if not self.still_held():
            return False
        try:
            os.utime(self.path)
        except OSError:
            pass
        return True

    def still_held(self) -> bool:
        """Whether the lock file still carries our token."""
        try:
            with open(self.path, "rb") as fh:
                record, _ = _parse(fh.read(65536))
        except OSError:
            return False
        return bool(record) and record.get("token") == self.token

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
