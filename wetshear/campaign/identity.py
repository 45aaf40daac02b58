"""Run identity: a stable hash of what determines a run's trajectory.

A run id is the first 12 hex digits of the SHA-256 of a canonical JSON document holding

* the engine name,
* the resolved parameters (the engine model's ``model_dump``: every default explicit),
* the seed,
* the initial condition: ``{"packing": "random"}``, or for a chained run
  ``{"chain": axis, "from_run": <run id of the predecessor>}``.

A chained run starts from another run's final state, so its trajectory differs from a
random-packing run with the same parameters; its id differs too, and since the
predecessor's id is part of it, inserting or changing a run upstream in a chain changes
the ids of every run downstream (their start states changed). The predecessor's *stop*
target is not part of the id: like the run's own stop/sample/checkpoint/executor settings
it does not change the physics being measured, and re-expanding after such an edit must
re-use finished runs.

Canonical form: mapping keys sorted; floats rounded to 12 significant digits (so that
``{logspace: [-3, 0, 4]}`` and ``[0.001, 0.01, 0.1, 1]`` give the same ids although the
floats differ in the last bits); ``-0.0`` as ``0.0``; infinities and NaN as the strings
``"inf"``, ``"-inf"``, ``"nan"``; tuples as lists. The readable part (parameter values) is
in the status tables, not in the id.
"""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any, Mapping

ID_LENGTH = 12
SIGNIFICANT_DIGITS = 12


def canonical_float(x: float) -> float | str:
    """``x`` rounded to 12 significant digits, or ``"inf"``/``"-inf"``/``"nan"``."""
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return float(f"{x:.{SIGNIFICANT_DIGITS}g}") + 0.0  # + 0.0 turns -0.0 into 0.0


def canonical(obj: Any) -> Any:
    """A JSON-ready copy of ``obj`` in canonical form (see the module docstring)."""
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return canonical_float(obj)
    if isinstance(obj, Mapping):
        return {str(k): canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    if hasattr(obj, "item"):  # numpy scalar
        return canonical(obj.item())
    raise TypeError(f"cannot put {type(obj).__name__} into a run identity")


def canonical_json(obj: Any) -> str:
    """Canonical JSON text of ``obj``: sorted keys, no whitespace."""
    return json.dumps(canonical(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def normalize_init(init_mode: str | Mapping[str, Any]) -> dict[str, Any]:
    """``"random"`` or ``{"packing": "random"}`` -> ``{"packing": "random"}``;
    ``{"chain": axis, "from_run": id}`` unchanged (other keys dropped)."""
    if init_mode == "random" or (isinstance(init_mode, Mapping)
                                 and init_mode.get("packing") == "random"
                                 and "chain" not in init_mode):
        return {"packing": "random"}
    if isinstance(init_mode, Mapping) and "chain" in init_mode and "from_run" in init_mode:
        return {"chain": str(init_mode["chain"]), "from_run": str(init_mode["from_run"])}
    raise ValueError(f"unknown init mode {init_mode!r}: use 'random' or "
                     "{'chain': axis, 'from_run': run_id}")


def run_id(engine: str, params: Mapping[str, Any], seed: int,
           init_mode: str | Mapping[str, Any] = "random") -> str:
    """The run id (12 lowercase hex digits).

    Parameters
    ----------
    engine : str
        Engine name.
    params : mapping
        Resolved parameters (``model_dump`` of the engine model; nested mappings allowed).
    seed : int
        Random seed of the initial packing / noise.
    init_mode : str or mapping
        ``"random"`` (or ``{"packing": "random"}``) or ``{"chain": axis, "from_run": id}``.
    """
    document = {"engine": str(engine), "params": params, "seed": int(seed),
                "init": normalize_init(init_mode)}
    return hashlib.sha256(canonical_json(document).encode()).hexdigest()[:ID_LENGTH]
