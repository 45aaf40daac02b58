"""Provenance recorded in every file wetshear writes (PRODUCT.md: Files)."""

from __future__ import annotations

import datetime as _dt
import functools
import platform
import socket
import subprocess
from pathlib import Path

from wetshear import __version__


@functools.lru_cache(maxsize=1)
def git_commit() -> str:
    """Commit of the wetshear source tree ('unknown' outside a git checkout; '+dirty' when
    tracked files differ)."""
    src = Path(__file__).resolve().parent.parent
    try:
        sha = subprocess.run(["git", "-C", str(src), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(src), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5).stdout.strip()
        return sha + ("+dirty" if dirty else "")
    except Exception:
        return "unknown"


def provenance() -> dict[str, str]:
    """wetshear version, git commit, numpy/numba/scipy versions, host, platform, UTC time."""
    import numba
    import numpy
    import scipy

    return {
        "wetshear_version": __version__,
        "git_commit": git_commit(),
        "numpy_version": numpy.__version__,
        "numba_version": numba.__version__,
        "scipy_version": scipy.__version__,
        "python_version": platform.python_version(),
        "host": socket.gethostname(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "time_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }
