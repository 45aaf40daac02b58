"""Base of the freud-style compute objects: parameters at construction, ``compute(config)``
fills the results dict ``self._r`` and returns ``self``; results read as attributes."""

from __future__ import annotations


class Compute:
    _r: dict | None = None

    def __getattr__(self, name):
        # only called when normal lookup fails: expose the computed results read-only
        r = self.__dict__.get("_r")
        if r is not None and name in r:
            return r[name]
        raise AttributeError(name)
