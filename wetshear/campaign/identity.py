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

Stable across versions (issue 12 §2): the set of parameters hashed is frozen as of wetshear
0.1.0 — every parameter an engine had then always enters the hash. A parameter added
later declares its *neutral* value, the one that reproduces the behaviour from before it
existed, with ``Field(default, json_schema_extra={"identity_neutral": value})`` (or in a
model-level mapping ``__identity_neutral__ = {"dotted.path": value}``); it is left out of
the hash while a run has it at that value, so adding it does not change the id of any run
that leaves it there. Changing the *default* of any parameter to a value that changes the
physics changes the resolved value, hence the id, of every run that relies on the default:
those finished runs are then listed as orphans by ``wetshear status`` and ``wetshear run``
(``wetshear.execution.orphans``), to adopt or archive, never recomputed silently or
deleted. ``tests/campaign/test_identity.py`` keeps the 0.1.0 parameter lists and fails when
a parameter appears without a neutral value.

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


_NEUTRAL_CACHE: dict[Any, dict[str, Any]] = {}


def neutral_parameters(model: Any, prefix: str = "") -> dict[str, Any]:
    """``{dotted path: neutral value}`` declared by a pydantic parameter model (and its
    nested models): the parameters added after 0.1.0 that are left out of the run id while
    at their neutral value."""
    out: dict[str, Any] = {}
    declared = getattr(model, "__identity_neutral__", None) or {}
    for path, value in dict(declared).items():
        out[prefix + path] = value
    for name, info in getattr(model, "model_fields", {}).items():
        extra = info.json_schema_extra if isinstance(info.json_schema_extra, dict) else {}
        if "identity_neutral" in extra:
            out[prefix + name] = extra["identity_neutral"]
        sub = info.annotation
        if isinstance(sub, type) and hasattr(sub, "model_fields"):
            out.update(neutral_parameters(sub, prefix + name + "."))
    return out


def engine_neutral_parameters(engine: str) -> dict[str, Any]:
    """:func:`neutral_parameters` of a registered engine's model (``{}`` when the engine
    is unknown or its model cannot be imported)."""
    try:
        from wetshear.engine import get_engine

        model = get_engine(engine).load_params_model()
    except Exception:
        return {}
    if model not in _NEUTRAL_CACHE:
        _NEUTRAL_CACHE[model] = neutral_parameters(model)
    return _NEUTRAL_CACHE[model]


def identity_params(params: Mapping[str, Any], neutral: Mapping[str, Any]) -> dict[str, Any]:
    """``params`` without the parameters that are at their neutral value."""
    out = json.loads(json.dumps(canonical(params)))
    for path, value in neutral.items():
        keys = path.split(".")
        node = out
        for k in keys[:-1]:
            node = node.get(k) if isinstance(node, dict) else None
            if node is None:
                break
        if isinstance(node, dict) and keys[-1] in node \
                and node[keys[-1]] == canonical(value):
            del node[keys[-1]]
    return out


def run_id(engine: str, params: Mapping[str, Any], seed: int,
           init_mode: str | Mapping[str, Any] = "random",
           neutral: Mapping[str, Any] | None = None) -> str:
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
    neutral : mapping, optional
        Parameters left out while at these values (default: those the engine's model
        declares, :func:`engine_neutral_parameters`).
    """
    if neutral is None:
        neutral = engine_neutral_parameters(str(engine))
    if neutral:
        params = identity_params(params, neutral)
    document = {"engine": str(engine), "params": params, "seed": int(seed),
                "init": normalize_init(init_mode)}
    return hashlib.sha256(canonical_json(document).encode()).hexdigest()[:ID_LENGTH]
