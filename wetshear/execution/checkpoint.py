"""Checksummed, atomically written checkpoints; the newest and the previous one are kept.

File format (``checkpoints/<seq:08d>.ckpt``)::

    b"WETSHEAR-CKPT-1\\n"
    {"sha256": "<hex of payload>", "size": <bytes of payload>}\\n      (one JSON line)
    payload = an uncompressed .npz archive:
        "state/<name>"  the engine state (``Simulation.state()``), one array per entry
        "__book__"      uint8 array: UTF-8 JSON of the runner bookkeeping (strain, steps,
                        segments written, next trigger indices, wall time used, ...)

A checkpoint is only trusted when its payload has the recorded size and SHA-256. A corrupt or
truncated newest checkpoint is never deleted: the runner renames it ``<seq>.ckpt.corrupt``
(kept for inspection), logs a warning and resumes from the previous one.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from wetshear.atomic import npz_bytes, npz_load, write_bytes

MAGIC = b"WETSHEAR-CKPT-1\n"
KEEP = 2  # newest + previous


class CorruptCheckpoint(Exception):
    """A checkpoint file failed verification (truncated, wrong checksum, unreadable)."""


@dataclass
class Checkpoint:
    """A verified checkpoint: ``state`` (engine arrays), ``book`` (runner bookkeeping)."""

    path: Path
    seq: int
    state: dict[str, np.ndarray]
    book: dict[str, Any]


def encode(state: dict[str, np.ndarray], book: dict[str, Any]) -> bytes:
    arrays = {f"state/{k}": np.asarray(v) for k, v in state.items()}
    arrays["__book__"] = np.frombuffer(json.dumps(book).encode(), dtype=np.uint8)
    payload = npz_bytes(arrays)
    header = json.dumps({"sha256": hashlib.sha256(payload).hexdigest(), "size": len(payload)})
    return MAGIC + header.encode() + b"\n" + payload


def decode(data: bytes) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Verify and decode checkpoint bytes; raises :class:`CorruptCheckpoint`."""
    if not data.startswith(MAGIC):
        raise CorruptCheckpoint("bad magic (not a wetshear checkpoint or truncated)")
    end = data.find(b"\n", len(MAGIC))
    if end < 0:
        raise CorruptCheckpoint("truncated header")
    try:
        header = json.loads(data[len(MAGIC):end])
    except ValueError as exc:
        raise CorruptCheckpoint(f"unreadable header ({exc})") from None
    payload = data[end + 1:]
    if len(payload) != header.get("size"):
        raise CorruptCheckpoint(f"truncated: {len(payload)} of {header.get('size')} payload bytes")
    if hashlib.sha256(payload).hexdigest() != header.get("sha256"):
        raise CorruptCheckpoint("checksum mismatch")
    try:
        arrays = npz_load(payload)
        book = json.loads(arrays.pop("__book__").tobytes().decode())
    except Exception as exc:  # a valid checksum over a bad archive: still refuse it
        raise CorruptCheckpoint(f"undecodable payload ({exc})") from None
    state = {k[len("state/"):]: v for k, v in arrays.items() if k.startswith("state/")}
    return state, book


class CheckpointSet:
    """The checkpoints of one run folder (``<run_dir>/checkpoints``)."""

    def __init__(self, directory: Path):
        self.directory = Path(directory)

    def paths(self) -> list[tuple[int, Path]]:
        """Checkpoint files, newest first, as ``(seq, path)``."""
        if not self.directory.is_dir():
            return []
        found = []
        for p in self.directory.glob("*.ckpt"):
            try:
                found.append((int(p.stem), p))
            except ValueError:
                continue
        return sorted(found, reverse=True)

    def save(self, state: dict[str, np.ndarray], book: dict[str, Any]) -> Path:
        """Write a new newest checkpoint atomically, then prune all but the newest ``KEEP``
        (files renamed ``.corrupt`` are never pruned)."""
        existing = self.paths()
        seq = existing[0][0] + 1 if existing else 0
        path = self.directory / f"{seq:08d}.ckpt"
        write_bytes(path, encode(state, book))
        for _, old in self.paths()[KEEP:]:
            try:
                old.unlink()
            except FileNotFoundError:
                pass
        return path

    def latest(self, on_corrupt: Callable[[Path, str], None] | None = None,
               quarantine: bool = False) -> Checkpoint | None:
        """The newest checkpoint that verifies, or ``None`` when there is none at all.

        Every newer checkpoint that fails verification is reported through
        ``on_corrupt(path, reason)``; with ``quarantine`` (only the lock holder may) it is
        renamed ``<name>.corrupt`` so that it is kept but no longer considered.
        Raises :class:`CorruptCheckpoint` when checkpoints exist but none verifies."""
        for _attempt in range(3):
            found, vanished = self._latest(on_corrupt, quarantine)
            if found is not None or not vanished:
                return found
        return found

    def _latest(self, on_corrupt, quarantine):
        problems = []
        vanished = False
        for seq, path in self.paths():
            try:
                state, book = decode(path.read_bytes())
            except FileNotFoundError:  # pruned by the writer while we were listing: relist
                vanished = True
                continue
            except CorruptCheckpoint as exc:
                problems.append(f"{path.name}: {exc}")
                if on_corrupt is not None:
                    on_corrupt(path, str(exc))
                if quarantine:
                    os.replace(path, path.with_name(path.name + ".corrupt"))
                continue
            return Checkpoint(path, seq, state, book), vanished
        if problems:
            raise CorruptCheckpoint("no valid checkpoint: " + "; ".join(problems))
        return None, vanished
