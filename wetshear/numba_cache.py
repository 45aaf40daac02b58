"""Numba's on-disk cache, made to notice edits of the functions a module inlines.

Numba keys the cache of a ``cache=True`` function on its own source file only (path,
modification time and size). A kernel that inlines njit functions from other modules (the
dem step loop inlines the contact law, the capillary laws and the Lees–Edwards helpers) is
therefore loaded from a stale cache after an edit of one of those modules, and silently runs
the old physics. :func:`refresh_if_changed`, called at the end of such a module, keeps a
digest of the dependencies' sources beside the module's cache files and deletes those cache
files when the digest changes, before anything is loaded (numba loads lazily, at the first
call), so the module recompiles against the edited code.
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path


def _cache_dir(module_globals: dict) -> Path | None:
    """The cache folder numba uses for this module's functions (in-tree ``__pycache__``, the
    user-wide folder, or ``NUMBA_CACHE_DIR``), from any cached dispatcher in the module."""
    for obj in module_globals.values():
        cache = getattr(obj, "_cache", None)
        path = getattr(cache, "_cache_path", None)
        if path:
            return Path(path)
    return None


def njit_dependencies(module_globals: dict) -> set[str]:
    """Names of the modules whose njit functions this module's globals hold, followed
    through those modules' own globals (the code numba compiles into this module's cache)."""
    own = module_globals["__name__"]
    found: set[str] = set()
    todo = [module_globals]
    while todo:
        for obj in list(todo.pop().values()):
            mod = getattr(getattr(obj, "py_func", None), "__module__", None)
            if mod and mod != own and mod not in found and mod in sys.modules:
                found.add(mod)
                todo.append(vars(sys.modules[mod]))
    return found


def refresh_if_changed(module_globals: dict, dependencies: list[str] | None = None) -> bool:
    """Delete the module's numba cache files if the sources of ``dependencies`` (module
    names; by default :func:`njit_dependencies`) changed since they were compiled;
    returns True when it deleted anything.

    Safe with concurrent processes: a process that misses a file it was about to load
    recompiles (numba treats an unreadable cache entry as a miss)."""
    cache_dir = _cache_dir(module_globals)
    if cache_dir is None or not cache_dir.is_dir():
        return False
    if dependencies is None:
        dependencies = njit_dependencies(module_globals)
    digest = hashlib.sha256()
    for name in sorted(dependencies):
        src = Path(sys.modules[name].__file__)
        digest.update(name.encode() + b"\0" + src.read_bytes())
    stem = Path(module_globals["__file__"]).stem
    marker = cache_dir / f"{stem}.deps-{digest.hexdigest()[:20]}"
    if marker.exists():
        return False
    removed = False
    for f in list(cache_dir.glob(f"{stem}.*")):
        if f.suffix in (".nbi", ".nbc") or f.name.startswith(f"{stem}.deps-"):
            try:
                f.unlink()
                removed = removed or f.suffix in (".nbi", ".nbc")
            except FileNotFoundError:
                pass
    try:
        marker.touch()
    except OSError:  # read-only cache folder: numba cannot write there either
        pass
    return removed
