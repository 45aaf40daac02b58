"""The campaign file (PRODUCT.md "Campaign file") as pydantic models, and the translation
of pydantic validation errors into one :class:`wetshear.errors.InputError` sentence.

The models here check the *shape* of the file (which keys exist, their types and ranges).
The grid/zip axis specifications are checked by :mod:`wetshear.campaign.expand`, and the
physical parameters (``base`` merged with each grid point) by the engine's own parameter
model; both use :func:`input_error_from_validation` so that every message has the same
form: file, dotted key path, offending value, what is allowed, and a did-you-mean hint
for misspelled keys.
"""

from __future__ import annotations

import difflib
import math
import typing
from typing import Any, Iterable, Literal, Sequence

import annotated_types
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    StrictBool,
    StrictInt,
    ValidationError,
    model_validator,
)

from wetshear.errors import InputError


class _Strict(BaseModel):
    """Every block of the campaign file rejects unknown keys (they get a did-you-mean)."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class _Rule(_Strict):
    """A block the runs carry (:class:`wetshear.campaign.spec.RunSpec`): immutable."""

    model_config = ConfigDict(extra="forbid", populate_by_name=True, frozen=True)


class StopRule(_Rule):
    """``stop:`` — when a run is done: ``strain`` reached (required), or (after the
    transient and ``min_strain``) the blocking error bar of mu* below ``rel_error`` * mu*.
    ``None`` = not used."""

    strain: float = Field(gt=0.0, allow_inf_nan=False,
                          description="target shear strain of every run")
    rel_error: float | None = Field(None, gt=0.0, lt=1.0,
                                    description="stop earlier when err(mu*) < rel_error * mu*")
    min_strain: float | None = Field(None, ge=0.0, allow_inf_nan=False,
                                     description="never stop on rel_error before this strain")


class SnapshotRule(_Rule):
    """``sample.snapshots:`` — a frame of the whole cell (grains, pairs, the sheared box)
    appended to the run's ``trajectory.gsd`` at every multiple of ``every_strain``
    (docs/snapshots.md)."""

    every_strain: float = Field(gt=0.0, allow_inf_nan=False,
                                description="strain between two frames of trajectory.gsd")


class SampleRule(_Rule):
    """``sample:`` — scalar time-series and microstructure intervals, in strain units;
    ``snapshots`` (default off) records frames of the cell. None of them is part of a run's
    identity."""

    every_strain: float = Field(0.01, gt=0.0, allow_inf_nan=False)
    microstructure_every_strain: float = Field(0.5, gt=0.0, allow_inf_nan=False)
    snapshots: SnapshotRule | None = None


class CheckpointRule(_Rule):
    """``checkpoint:`` — checkpoint at least every ``every_strain`` of strain and every
    ``every_seconds`` of wall time (whichever comes first), always at the end of a run."""

    every_strain: float = Field(1.0, gt=0.0, allow_inf_nan=False)
    every_seconds: float = Field(300.0, gt=0.0, allow_inf_nan=False)


class InitModel(_Strict):
    """``init:`` — ``{packing: random}`` (default) or ``{chain: AXIS, from: larger|smaller}``.

    Chaining starts each run from the final state of its neighbour along ``AXIS`` (the
    neighbour with the next larger value for ``from: larger``, the default)."""

    packing: Literal["random"] | None = None
    chain: str | None = Field(None, min_length=1)
    from_: Literal["larger", "smaller"] = Field("larger", alias="from")

    @model_validator(mode="after")
    def _one_mode(self):
        if self.packing is not None and self.chain is not None:
            raise ValueError("give either 'packing' or 'chain', not both")
        if self.chain is None:
            self.packing = "random"
        return self


class ExecutorSpec(_Rule):
    """``executor:`` — how runs are executed (overridable on the command line): ``kind`` =
    local | dask; ``jobs`` = concurrent runs (local); ``scheduler`` = Dask scheduler address;
    ``cluster`` = e.g. ``slurm``; ``options`` = extra keyword arguments for the cluster
    object."""

    kind: Literal["local", "dask"] = "local"
    jobs: StrictInt | None = Field(None, ge=1)
    scheduler: str | None = None
    cluster: str | None = None
    options: dict[str, Any] = Field(default_factory=dict)


class CampaignFile(_Strict):
    """The top level of a campaign file. ``base``, ``grid``, ``zip``, ``exclude`` and
    ``include`` are kept as plain data here and checked during expansion."""

    name: str | None = Field(None, min_length=1, pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]*$",
                             description="letters, digits, '.', '_' and '-', starting with a "
                                         "letter or digit (default: the file name without "
                                         ".yaml)")
    engine: str = Field(description="engine name")
    output: str | None = Field(None, min_length=1)
    base: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, Any] = Field(default_factory=dict)
    zip: dict[str, Any] | list[dict[str, Any]] = Field(default_factory=dict)
    exclude: list[dict[str, Any]] = Field(default_factory=list)
    include: list[dict[str, Any]] = Field(default_factory=list)
    seeds: list[StrictInt] = Field(default_factory=lambda: [1], min_length=1)
    stop: StopRule
    sample: SampleRule = Field(default_factory=SampleRule)
    checkpoint: CheckpointRule = Field(default_factory=CheckpointRule)
    init: InitModel = Field(default_factory=InitModel)
    executor: ExecutorSpec = Field(default_factory=ExecutorSpec)
    deterministic: StrictBool = True

    @model_validator(mode="after")
    def _seeds_non_negative(self):
        for i, s in enumerate(self.seeds):
            if s < 0:
                raise _KeyedValueError(("seeds", i), s, "seeds must be integers >= 0")
        return self


class _KeyedValueError(ValueError):
    """A model-level check that knows which key it is about."""

    def __init__(self, loc: tuple, value: Any, message: str):
        super().__init__(message)
        self.loc, self.value = loc, value


# -- turning pydantic errors into one sentence ----------------------------------------------

def format_key(loc: Sequence[Any]) -> str:
    """``("grid", "Pstar", 2)`` -> ``grid.Pstar[2]``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out


def did_you_mean(word: str, candidates: Iterable[str]) -> str | None:
    """``"did you mean 'zeta'?"`` for a near miss among ``candidates``, else ``None``."""
    close = difflib.get_close_matches(str(word), [str(c) for c in candidates], n=1, cutoff=0.6)
    if not close:
        # case slips (pstar for Pstar) fall below difflib's ratio for short words
        close = [c for c in candidates if str(c).lower() == str(word).lower()]
    return f"did you mean '{close[0]}'?" if close else None


def model_keys(model: type[BaseModel]) -> list[str]:
    """The keys a model accepts, as written in a file (aliases where defined)."""
    return [f.alias or name for name, f in model.model_fields.items()]


def _submodels(annotation) -> list[type[BaseModel]]:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _submodels(arg)]


def model_at(model: type[BaseModel], path: Sequence[Any]) -> type[BaseModel] | None:
    """The (sub)model that validates the mapping found at ``path`` inside ``model``'s input,
    following nested-model fields; ``None`` when ``path`` leaves the models."""
    for part in path:
        if not isinstance(part, str):
            return None
        field = next((f for n, f in model.model_fields.items()
                      if part in (n, f.alias)), None)
        if field is None:
            return None
        subs = _submodels(field.annotation)
        if not subs:
            return None
        model = subs[0]
    return model


def describe_constraints(model: type[BaseModel] | None, name: str) -> str | None:
    """``"0 <= zeta <= 1"`` from the field's annotated bounds, or ``None``."""
    if model is None or name not in model.model_fields:
        return None
    lower = upper = None
    for m in model.model_fields[name].metadata:
        if isinstance(m, annotated_types.Gt):
            lower = f"{_num(m.gt)} < "
        elif isinstance(m, annotated_types.Ge):
            lower = f"{_num(m.ge)} <= "
        elif isinstance(m, annotated_types.Lt):
            upper = f" < {_num(m.lt)}"
        elif isinstance(m, annotated_types.Le):
            upper = f" <= {_num(m.le)}"
    if lower is None and upper is None:
        return None
    if upper is None:  # "Pstar > 0" reads better than "0 < Pstar"
        bound, op = lower.split(" ")[0], lower.split(" ")[1]
        return f"{name} {'>' if op == '<' else '>='} {bound}"
    return f"{lower or ''}{name}{upper or ''}"


def _num(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _existing_path(data: Any, loc: Sequence[Any]) -> tuple:
    """The longest prefix of ``loc`` that is an actual key path in ``data``: pydantic adds
    union-branch labels (``"float"``, ``"literal[...]"``) that the user never wrote."""
    out = []
    for part in loc:
        if isinstance(data, dict) and part in data:
            data = data[part]
        elif isinstance(data, list) and isinstance(part, int) and 0 <= part < len(data):
            data = data[part]
        else:
            break
        out.append(part)
    return tuple(out)


_EXPECT = {
    "float_parsing": "a number", "float_type": "a number", "finite_number": "a finite number",
    "int_parsing": "an integer", "int_type": "an integer", "int_from_float": "an integer",
    "bool_parsing": "true or false", "bool_type": "true or false",
    "string_type": "a string", "dict_type": "a mapping (key: value)",
    "list_type": "a list", "model_type": "a mapping (key: value)",
    "model_attributes_type": "a mapping (key: value)",
}


def input_error_from_validation(exc: ValidationError, data: Any, model: type[BaseModel], *,
                                file: str | None, where=None) -> InputError:
    """One :class:`InputError` for a pydantic ``ValidationError``.

    Parameters
    ----------
    exc : ValidationError
        Raised by ``model.model_validate(data)``.
    data : object
        The validated input, to find the key path the user actually wrote.
    model : pydantic model class
        To list allowed keys (did-you-mean) and bounds.
    file : str
        Campaign file, named in the message.
    where : callable, optional
        Maps the key path inside ``data`` to the key path inside the file (e.g. a
        parameter ``zeta`` to ``base.zeta`` or ``grid.zeta[1]``). Default: identity.
    """
    where = where or (lambda path: path)
    errors = exc.errors()
    # a misspelled key is the most useful thing to report; then the first other error
    errors.sort(key=lambda e: e["type"] != "extra_forbidden")
    first = errors[0]
    path = _existing_path(data, first["loc"])
    if first["type"] == "missing":
        path = tuple(first["loc"])
    # all union branches that failed for the same key say together what is allowed
    same = [e for e in errors if _existing_path(data, e["loc"]) == path
            and e["type"] != "extra_forbidden"] if first["type"] != "extra_forbidden" else [first]
    key = format_key(where(path))
    value = first.get("input")
    parent = model_at(model, [p for p in path[:-1]]) if path else None
    leaf = path[-1] if path else None

    if first["type"] == "extra_forbidden":
        allowed_keys = model_keys(parent) if parent is not None else []
        return InputError("unknown key", file=file, key=key,
                          allowed=", ".join(allowed_keys) or None,
                          hint=did_you_mean(leaf, allowed_keys))
    if first["type"] == "missing":
        return InputError("required key is missing", file=file, key=key)

    if isinstance(exc_ctx := first.get("ctx"), dict) and "error" in exc_ctx \
            and isinstance(exc_ctx["error"], _KeyedValueError):
        err = exc_ctx["error"]
        return InputError(str(err), file=file, key=format_key(where(err.loc)), value=err.value)

    allowed = []
    for e in same:
        if e["type"] == "literal_error":
            allowed.append(e["ctx"]["expected"])
        elif e["type"] in _EXPECT:
            allowed.append(_EXPECT[e["type"]])
    if first["type"] == "string_pattern_mismatch" and parent is not None \
            and leaf in parent.model_fields:
        allowed.append(parent.model_fields[leaf].description)
    bounds = describe_constraints(parent, leaf) if isinstance(leaf, str) else None
    kinds = " or ".join(dict.fromkeys(allowed))
    allowed_text = (f"{kinds} with {bounds}" if kinds and bounds else kinds or bounds) or None
    message = first["msg"]
    if message.startswith("Value error, "):
        message = message[len("Value error, "):]
    if message and message[0].isupper() and not message[:2].isupper():
        message = message[0].lower() + message[1:]
    if len(same) > 1:
        message = "invalid value"
    elif first["type"] == "literal_error":
        message = "not one of the allowed choices"
    elif first["type"] == "string_pattern_mismatch":
        message = "not a valid name"
    if isinstance(value, dict) and first["type"] not in _EXPECT:
        value = None  # a whole block: the message says what is wrong in it
    return InputError(message, file=file, key=key or None, value=value,
                      allowed=allowed_text)


def parse_campaign_file(data: Any, *, file: str) -> CampaignFile:
    """Validate the top level of a parsed campaign file (a mapping)."""
    if not isinstance(data, dict):
        raise InputError("a campaign file must be a mapping of keys (name, engine, base, grid, "
                         "stop, ...)", file=file,
                         value=None if data is None else type(data).__name__,
                         allowed="a YAML mapping")
    bad = [k for k in data if not isinstance(k, str)]
    if bad:
        raise InputError("keys must be strings", file=file, value=bad[0])
    try:
        return CampaignFile.model_validate(data)
    except ValidationError as exc:
        raise input_error_from_validation(exc, data, CampaignFile, file=file) from None


def is_number(x: Any) -> bool:
    """True for int and float values (bools excluded)."""
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def is_inf(x: Any) -> bool:
    return isinstance(x, float) and math.isinf(x)
