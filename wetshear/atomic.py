"""Crash-safe file writes: a reader sees the old file or the new one, never a torn one.

Every file wetshear writes (run folders, ``dataset.nc``, ``fits.nc``/``fits.json``, figures)
is written through :func:`write_bytes` (temporary file in the
same directory, ``fsync``, ``os.replace``, ``fsync`` of the directory), so that a SIGKILL or a
power loss at any instant leaves either the previous version or the complete new version.
Writers that need a path of their own (``xarray.Dataset.to_netcdf``, ``savefig``) use
:func:`atomic_path`, the same steps around a temporary path.

A write that fails (disk full, quota, read-only folder, permissions) removes its temporary
file, leaves the previous version in place and raises :class:`WriteError`: an ``OSError``
(same ``errno``) that is also a :class:`wetshear.errors.WetshearError`, whose message is one
sentence naming the file, saying what happened (``the disk is full``) and that the previous
version is intact; :attr:`WriteError.disk_full` tells ENOSPC / EDQUOT apart.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import io
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from wetshear.errors import WetshearError

DISK_FULL = (errno.ENOSPC, errno.EDQUOT)


def describe_oserror(exc: OSError) -> str:
    """A few words for what an ``OSError`` means to a user."""
    if exc.errno in DISK_FULL:
        return "the disk is full" if exc.errno == errno.ENOSPC else "the disk quota is exceeded"
    if exc.errno == errno.EROFS:
        return "the file system is read-only"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    if exc.errno == errno.ENOENT:
        return "its folder does not exist (deleted meanwhile?)"
    return exc.strerror or str(exc)


class WriteError(WetshearError, OSError):
    """Writing ``path`` failed; the previous version of the file (if any) is intact."""

    exit_code = 1

    def __init__(self, path: Path | str, cause: OSError):
        self.path = Path(path)
        self.cause = cause
        self.sentence = (f"cannot write {self.path}: {describe_oserror(cause)} "
                         f"([Errno {cause.errno}]); the file's previous version, if any, is intact")
        OSError.__init__(self, cause.errno, self.sentence)

    @property
    def disk_full(self) -> bool:
        return self.errno in DISK_FULL

    def __str__(self) -> str:
        return self.sentence


def _as_write_error(path: Path, exc: BaseException) -> BaseException:
    if isinstance(exc, OSError) and not isinstance(exc, WriteError):
        return WriteError(path, exc)
    return exc


def fsync_dir(path: Path) -> None:
    """Make a rename inside ``path`` durable (no-op where directories cannot be opened)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@functools.cache
def _new_file_mode() -> int:
    """The mode ``open()`` gives a new file (0o666 less the umask, read once per process):
    ``mkstemp`` makes its temporary files 0o600, which would leave every written file
    unreadable to the group."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def _mkstemp(path: Path) -> tuple[int, str]:
    """A temporary file beside ``path`` with the mode of a newly created file."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, _new_file_mode())
    except OSError:
        pass
    return fd, tmp


@contextlib.contextmanager
def atomic_path(path: Path | str, mkdir: bool = True) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; on leaving the block without an
    exception it is fsynced and renamed over ``path`` (then the folder is fsynced). On any
    exception the temporary file is removed, ``path`` is untouched, and an ``OSError`` is
    raised as :class:`WriteError`. ``mkdir``: create the folder when missing."""
    path = Path(path)
    try:
        if mkdir:
            path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = _mkstemp(path)
        os.close(fd)
    except OSError as exc:
        raise WriteError(path, exc) from exc
    tmp = Path(tmp_name)
    try:
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        err = _as_write_error(path, exc)
        if err is exc:
            raise
        raise err from exc
    fsync_dir(path.parent)


def write_bytes(path: Path, data: bytes) -> None:
    """Atomically replace ``path`` by ``data`` (:func:`atomic_path`: tmp file, fsync,
    rename, fsync dir); raises :class:`WriteError` (previous version intact) when that
    fails."""
    with atomic_path(path) as tmp:
        with os.fdopen(os.open(tmp, os.O_WRONLY | os.O_TRUNC), "wb") as fh:
            fh.write(data)


def jsonable(obj: Any) -> Any:
    """``obj`` with every value standard JSON can hold: ``inf`` / ``-inf`` as the strings
    ``"inf"`` / ``"-inf"``, NaN as ``null``, numpy scalars and arrays as numbers and lists,
    tuples as lists, paths as strings (PRODUCT.md: "Every JSON output is standard JSON")."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if v != v:
            return None
        if v in (float("inf"), float("-inf")):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, dict):
        return {str(k) if not isinstance(k, str) else k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, Path):
        return str(obj)
    if hasattr(obj, "model_dump"):  # pydantic models
        return jsonable(obj.model_dump())
    return str(obj)


def dumps_strict(obj: Any, indent: int | None = None) -> str:
    """Standard JSON text of ``obj`` (see :func:`jsonable`); never emits ``Infinity``/``NaN``."""
    return json.dumps(jsonable(obj), indent=indent, allow_nan=False)


def dumps(obj: Any) -> str:
    """JSON text as wetshear writes it: standard JSON, ``inf`` as the string ``"inf"``, NaN
    as ``null`` (:func:`jsonable`), numpy scalars as numbers."""
    return dumps_strict(obj, indent=1)


def write_json(path: Path, obj: Any) -> None:
    """Atomically write ``obj`` as JSON."""
    write_bytes(path, (dumps(obj) + "\n").encode())


_INF_STRINGS = {"inf": float("inf"), "-inf": float("-inf"), "Infinity": float("inf"),
                "-Infinity": float("-inf")}


def decode_inf(obj: Any) -> Any:
    """Inverse of the infinity encoding of :func:`jsonable`: the strings ``"inf"`` and
    ``"-inf"`` back to floats, in nested dicts and lists (what wetshear reads from its own
    files, so that a dry run's ``Pstar`` is ``float("inf")`` again)."""
    if isinstance(obj, str):
        return _INF_STRINGS.get(obj, obj)
    if isinstance(obj, dict):
        return {k: decode_inf(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [decode_inf(v) for v in obj]
    return obj


def read_json(path: Path, default: Any = None) -> Any:
    """Read a JSON file; ``default`` when it does not exist (``ValueError`` when it is not
    JSON). ``"inf"`` strings are read as floats (:func:`decode_inf`); files of older
    versions with the token ``Infinity`` read as before."""
    try:
        return decode_inf(json.loads(Path(path).read_text()))
    except FileNotFoundError:
        return default


class CorruptFile(WetshearError, ValueError):
    """A file wetshear wrote is not readable any more (disk damage, a foreign edit)."""


def read_json_checked(path: Path, default: Any = None) -> Any:
    """:func:`read_json`, but a file that is not valid JSON (or not UTF-8) raises
    :class:`CorruptFile` with one sentence naming the file."""
    try:
        return read_json(path, default)
    except (ValueError, UnicodeDecodeError) as exc:
        raise CorruptFile(f"{path} is corrupt (not valid JSON: {exc}); move it away or "
                          "restore it") from None
    except IsADirectoryError:
        raise CorruptFile(f"{path} is a directory, not a file wetshear writes") from None


def npz_bytes(arrays: dict[str, np.ndarray]) -> bytes:
    """An uncompressed ``.npz`` archive of ``arrays`` in memory (no pickled objects)."""
    buf = io.BytesIO()
    np.savez(buf, **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


def npz_load(data: bytes | Path) -> dict[str, np.ndarray]:
    """Inverse of :func:`npz_bytes` (also reads a file path)."""
    src = io.BytesIO(data) if isinstance(data, (bytes, bytearray)) else data
    with np.load(src, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
