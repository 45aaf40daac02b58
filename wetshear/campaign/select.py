"""Run selection for ``wetshear run --only 'Pstar=1,I<0.1'``.

Grammar: comma-separated conditions, all of which must hold (comma = and). A condition is
``KEY OP VALUE`` with ``OP`` one of ``=`` (or ``==``), ``!=``, ``<``, ``<=``, ``>``, ``>=``.
``KEY`` is an axis name, a parameter name (dotted for nested parameters,
``capillary.law``), ``seed`` or ``run_id``. ``VALUE`` is read as a number when it parses
as one (``inf``, ``.inf`` and ``1e-3`` included), as ``true``/``false`` for boolean
parameters, else as a string. Numbers compare with relative tolerance 1e-9 for ``=`` and
``!=``; ordering operators need numbers on both sides.
"""

from __future__ import annotations

import math
import operator
import re
from typing import Any, Iterable

from wetshear.campaign.expand import REL_TOL, values_match
from wetshear.campaign.schema import did_you_mean
from wetshear.campaign.spec import RunSpec
from wetshear.errors import InputError

_CONDITION = re.compile(r"^\s*([A-Za-z_][\w.]*)\s*(==|!=|<=|>=|=|<|>)\s*(.*?)\s*$")
_ORDER = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}


def _flatten(params: dict, prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in params.items():
        name = f"{prefix}{k}"
        out[name] = v
        if isinstance(v, dict):
            out.update(_flatten(v, name + "."))
    return out


def _keys_of(run: RunSpec) -> dict[str, Any]:
    keys = _flatten(run.params)
    keys.update(run.axes)
    keys["seed"] = run.seed
    keys["run_id"] = run.run_id
    return keys


def _parse_value(text: str) -> Any:
    try:
        return float(text.replace(".inf", "inf"))
    except ValueError:
        return text


def _matches(actual: Any, op: str, wanted: Any, text: str, *, key: str, expr: str) -> bool:
    if isinstance(actual, str) and op in ("=", "==", "!="):
        # string parameters and run ids compare as written ("1e10" is a valid run id)
        equal = actual == text
        return equal if op != "!=" else not equal
    if isinstance(actual, bool):
        wanted_bool = str(wanted).lower()
        if wanted_bool not in ("true", "false") or op not in ("=", "==", "!="):
            raise InputError("a boolean parameter is compared with = or != to true or false",
                             key="--only", value=expr)
        equal = actual == (wanted_bool == "true")
        return equal if op != "!=" else not equal
    if op in ("=", "==", "!="):
        equal = values_match(actual, wanted)
        return equal if op != "!=" else not equal
    if not isinstance(wanted, float) or isinstance(actual, (str, dict, list)) or actual is None:
        raise InputError(f"'{op}' needs numbers on both sides", key="--only",
                         value=f"{key}{op}{wanted}")
    a = float(actual)
    if math.isfinite(a) and math.isfinite(wanted) and math.isclose(a, wanted, rel_tol=REL_TOL):
        return op in ("<=", ">=")
    return _ORDER[op](a, wanted)


def parse_only(expr: str) -> list[tuple[str, str, Any, str]]:
    """``"Pstar=1,I<0.1"`` -> ``[("Pstar", "=", 1.0, "1"), ("I", "<", 0.1, "0.1")]``
    (key, operator, parsed value, value as written)."""
    conditions = []
    for part in (p for p in expr.split(",") if p.strip()):
        m = _CONDITION.match(part)
        if not m or not m.group(3):
            raise InputError("cannot read the selection", key="--only", value=part.strip(),
                             allowed="conditions KEY OP VALUE joined by commas, OP one of "
                                     "= != < <= > >=, e.g. 'Pstar=1,I<0.1'")
        key, op, value = m.groups()
        conditions.append((key, op, _parse_value(value), value))
    return conditions


def select_runs(runs: Iterable[RunSpec], expr: str | None) -> list[RunSpec]:
    """The runs satisfying every condition of ``expr`` (all runs for ``None`` or "").

    Raises :class:`InputError` for an unreadable expression or an unknown key (the
    message lists the keys allowed)."""
    runs = list(runs)
    if not expr or not expr.strip():
        return runs
    conditions = parse_only(expr)
    known: dict[str, None] = {}
    for run in runs:
        known.update(dict.fromkeys(_keys_of(run)))
    for key, _, _, _ in conditions:
        if runs and key not in known:
            names = list(known)
            raise InputError("unknown key in the selection", key="--only", value=key,
                             allowed=", ".join(names), hint=did_you_mean(key, names))
    selected = []
    for run in runs:
        keys = _keys_of(run)
        if all(key in keys and _matches(keys[key], op, value, text, key=key, expr=expr)
               for key, op, value, text in conditions):
            selected.append(run)
    return selected
