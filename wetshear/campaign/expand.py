"""Expansion of a campaign file into its runs.

``load_campaign(path)`` reads the YAML file, validates it (:mod:`wetshear.campaign.schema`
for the file's shape, the engine's parameter model for the physics of every run), expands
``grid`` x ``zip`` x ``seeds`` (minus ``exclude``, plus ``include``), links chained runs and
returns a :class:`wetshear.campaign.spec.Campaign`.

Rules (also in PRODUCT.md "Campaign file"):

* ``grid``: axis name -> explicit list, ``{logspace: [start, stop, num]}`` (``num`` values
  10**start ... 10**stop) or ``{linspace: [start, stop, num]}``. Generated values are
  rounded to 12 significant digits so that ``{linspace: [0, 1, 11]}`` gives ``0.3``, not
  ``0.30000000000000004``, and equals the explicit list. Axis names are parameter names
  of the engine, or dotted paths into nested parameter blocks (``capillary.law``).
  The runs are the cartesian product of the axes, in the order written (first axis
  slowest).
* ``zip``: axes varied together, all of equal length; a mapping is one group, a list of
  mappings several groups. Each group is one more factor of the product.
* ``exclude``: list of partial points ``{axis: value or [values]}``; a run is removed when
  every key matches (floats with relative tolerance 1e-9, ``.inf`` matches ``.inf``).
  ``seed`` may be used as a key.
* ``include``: list of partial points added after ``exclude`` (so it can re-add an
  excluded run). Axes not named take every value of the grid; a list value gives several
  values; a zip group is given completely or not at all. Including a run that already
  exists is an error (a duplicate run).
* ``seeds``: list of integer seeds; every point runs once per seed.
* ``init: {chain: AXIS, from: larger|smaller}``: along a grid axis, each run starts from
  the final state of its neighbour (the next larger value for ``from: larger``, the
  default), all other parameters and the seed being equal; the first run of each chain
  starts from a random packing. The chained run's ``after`` is the neighbour's run id.
* ``output``: default ``runs/<name>``; a relative path is resolved against the directory
  of the campaign file (not the current directory), so a campaign gives the same output
  folder wherever ``wetshear`` is started from.
* Axis order (the dataset dimensions): grid axes, then zip axes, then ``seed`` when the
  campaign has more than one seed.

Every problem raises :class:`wetshear.errors.InputError` naming the file, the key path
where the offending value was written (``grid.Pstar[2]``, ``base.zeta``,
``grid.I.logspace``), the value, what is allowed and a did-you-mean for misspelled keys.
"""

from __future__ import annotations

import copy
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import yaml
from pydantic import BaseModel, ValidationError

from wetshear.campaign.identity import canonical, canonical_float, canonical_json, run_id
from wetshear.campaign.schema import (
    CampaignFile,
    did_you_mean,
    format_key,
    input_error_from_validation,
    is_number,
    model_keys,
    parse_campaign_file,
)
from wetshear.campaign.spec import Campaign, RunSpec, StopRule
from wetshear.engine import engines, get_engine
from wetshear.errors import InputError

REL_TOL = 1e-9
"""Relative tolerance when matching float values (exclude/include, --only)."""

GENERATORS = ("logspace", "linspace")


# -- YAML -------------------------------------------------------------------------------

class _Loader(yaml.SafeLoader):
    """Safe YAML loader that rejects duplicate keys (PyYAML silently keeps the last one)
    and reads ``1e-3`` as a number (YAML 1.2; PyYAML's YAML 1.1 wants ``1.0e-3``)."""


def _construct_mapping(loader, node, deep=False):
    loader.flatten_mapping(node)
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (first at line {seen[key] + 1})",
                key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$"),
    list("-+0123456789"))


def read_yaml(path: Path, *, file: str) -> Any:
    """Parse a YAML file; syntax errors become an :class:`InputError` with the line."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the campaign file: {exc}", file=file) from None
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise InputError(f"invalid YAML{where}: {problem}", file=file) from None


# -- axes -------------------------------------------------------------------------------

@dataclass
class Axis:
    """One campaign axis.

    ``path`` is the key path into the parameters (``("capillary", "law")``), ``values``
    the values as written (or generated), ``locs[i]`` the file key path of value ``i``."""

    name: str
    path: tuple[str, ...]
    values: list[Any]
    locs: list[tuple]


def _number(x: Any) -> float | None:
    """``x`` as a float when it is a number or a numeric string ("inf", "1e-3"), else None."""
    if is_number(x):
        return float(x)
    if isinstance(x, str):
        try:
            return float(x.strip().replace(".inf", "inf"))
        except ValueError:
            return None
    return None


def values_match(a: Any, b: Any) -> bool:
    """Equality for parameter values: numbers with relative tolerance 1e-9 (inf == inf),
    everything else exactly (mappings and lists element-wise)."""
    x, y = _number(a), _number(b)
    if x is not None and y is not None and not isinstance(a, bool) and not isinstance(b, bool):
        if math.isinf(x) or math.isinf(y):
            return x == y
        return math.isclose(x, y, rel_tol=REL_TOL, abs_tol=0.0)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(values_match(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(values_match(u, v) for u, v in zip(a, b, strict=True))
    return a == b


def _parse_axis(name: Any, spec: Any, loc: tuple, *, file: str) -> Axis:
    """An axis from its specification ``spec`` found at file key path ``loc``."""
    key = format_key(loc)
    if not isinstance(name, str) or not name or any(not p for p in name.split(".")):
        raise InputError("an axis name must be a parameter name or a dotted path like "
                         "'capillary.law'", file=file, key=key, value=name)
    if name == "seed":
        raise InputError("'seed' is not a grid axis", file=file, key=key,
                         hint="list the seeds under the top-level key 'seeds'")
    if isinstance(spec, dict):
        if len(spec) != 1 or next(iter(spec)) not in GENERATORS:
            unknown = next((k for k in spec if k not in GENERATORS), None)
            raise InputError("an axis given as a mapping must be a single generator",
                             file=file, key=format_key(loc + ((unknown,) if unknown else ())),
                             allowed="{logspace: [start, stop, num]} or "
                                     "{linspace: [start, stop, num]}",
                             hint=did_you_mean(unknown, GENERATORS) if unknown else None)
        kind, args = next(iter(spec.items()))
        gloc = loc + (kind,)
        shape = "[start, stop, num] with finite numbers start, stop and an integer num >= 1"
        if not isinstance(args, list) or len(args) != 3:
            raise InputError(f"{kind} needs three values", file=file, key=format_key(gloc),
                             value=args, allowed=shape)
        start, stop, num = args
        for i, v in enumerate((start, stop)):
            if not is_number(v) or not math.isfinite(v):
                raise InputError(f"{kind} {('start', 'stop')[i]} must be a finite number",
                                 file=file, key=format_key(gloc + (i,)), value=v, allowed=shape)
        if not isinstance(num, int) or isinstance(num, bool) or num < 1:
            raise InputError(f"{kind} num must be an integer >= 1", file=file,
                             key=format_key(gloc + (2,)), value=num, allowed=shape)
        raw = (np.logspace if kind == "logspace" else np.linspace)(start, stop, num)
        # rounded so that generated values equal the decimals a user would write
        values = [canonical_float(float(v)) for v in raw]
        if kind == "logspace" and any(v == 0.0 or isinstance(v, str) for v in values):
            raise InputError("logspace gives 10**start ... 10**stop; these exponents "
                             "overflow or underflow", file=file, key=format_key(gloc),
                             value=args)
        axis = Axis(name, tuple(name.split(".")), values, [gloc] * len(values))
    elif isinstance(spec, list):
        if not spec:
            raise InputError("an axis needs at least one value", file=file, key=key, value=spec,
                             allowed="a non-empty list, {logspace: [start, stop, num]} or "
                                     "{linspace: [start, stop, num]}")
        axis = Axis(name, tuple(name.split(".")), list(spec),
                    [loc + (i,) for i in range(len(spec))])
    else:
        raise InputError("an axis must be a list of values or a generator", file=file,
                         key=key, value=spec,
                         allowed="a list like [1, 2, 5], {logspace: [start, stop, num]} or "
                                 "{linspace: [start, stop, num]}",
                         hint=f"write [{spec!r}] for a single value, or move it to 'base'")
    for j in range(1, len(axis.values)):
        for i in range(j):
            if values_match(axis.values[i], axis.values[j]):
                loc_j = axis.locs[j]
                same_loc = axis.locs[i] == loc_j
                raise InputError(
                    "the axis produces the same value twice" if same_loc else
                    f"duplicate value (same as {format_key(axis.locs[i])})", file=file,
                    key=format_key(loc_j), value=axis.values[j],
                    hint="every run of a campaign must be different")
    return axis


def _check_axis_name(axis: Axis, model: type[BaseModel], loc: tuple, *, file: str) -> None:
    """The axis must name a parameter (or nested parameter) of the engine model."""
    current: type[BaseModel] | None = model
    for depth, part in enumerate(axis.path):
        keys = model_keys(current)
        if part not in keys:
            raise InputError(f"'{'.'.join(axis.path[:depth + 1])}' is not a parameter of "
                             "this engine", file=file, key=format_key(loc),
                             allowed=", ".join(keys), hint=did_you_mean(part, keys))
        if depth < len(axis.path) - 1:
            from wetshear.campaign.schema import model_at

            sub = model_at(current, [part])
            if sub is None:
                raise InputError(f"'{part}' is a single parameter, not a block of parameters",
                                 file=file, key=format_key(loc))
            current = sub


# -- parameters ---------------------------------------------------------------------------

def _set_path(target: dict, path: Sequence[str], value: Any) -> None:
    for part in path[:-1]:
        if not isinstance(target.get(part), dict):
            target[part] = {}
        target = target[part]
    leaf = path[-1]
    if isinstance(value, dict) and isinstance(target.get(leaf), dict):
        merged = dict(target[leaf])
        merged.update(copy.deepcopy(value))
        target[leaf] = merged
    else:
        target[leaf] = copy.deepcopy(value)


def get_path(params: dict, path: Sequence[str]) -> Any:
    """``params["capillary"]["law"]`` for ``path = ("capillary", "law")``."""
    for part in path:
        params = params[part]
    return params


def _without_path(params: dict, path: Sequence[str]) -> dict:
    out = copy.deepcopy(params)
    target = out
    for part in path[:-1]:
        target = target[part]
    del target[path[-1]]
    return out


@dataclass
class _Point:
    """One point before validation: axis name -> (value as written, file key path)."""

    values: dict[str, tuple[Any, tuple]]
    seed: int
    seed_loc: tuple
    origin: tuple  # ("grid",) or ("include", k)


def _resolve(point: _Point, axes: dict[str, Axis], base: dict, model: type[BaseModel], *,
             file: str) -> dict[str, Any]:
    """Validate ``base`` + the point with the engine model; return ``model_dump``."""
    data = copy.deepcopy(base)
    for name, (value, _) in point.values.items():
        _set_path(data, axes[name].path, value)

    def where(path: tuple) -> tuple:
        # report the error where the user wrote the value: the grid/zip/include entry
        # whose axis covers the parameter, else the base block
        for name, (_, loc) in point.values.items():
            apath = axes[name].path
            if path[:len(apath)] == apath:
                return loc + tuple(path[len(apath):])
            if path and apath[:len(path)] == path:
                return loc
        return ("base",) + tuple(path)

    try:
        resolved = model.model_validate(data)
    except ValidationError as exc:
        raise input_error_from_validation(exc, data, model, file=file, where=where) from None
    return resolved.model_dump(mode="json")


# -- the campaign -----------------------------------------------------------------------

def _axes_from(cf: CampaignFile, model: type[BaseModel], *, file: str):
    grid_axes = [_parse_axis(name, spec, ("grid", name), file=file)
                 for name, spec in cf.grid.items()]
    groups = cf.zip if isinstance(cf.zip, list) else [cf.zip]
    zip_groups: list[list[Axis]] = []
    for g, group in enumerate(groups):
        prefix = ("zip", g) if isinstance(cf.zip, list) else ("zip",)
        members = [_parse_axis(name, spec, prefix + (name,), file=file)
                   for name, spec in group.items()]
        if members:
            lengths = {a.name: len(a.values) for a in members}
            if len(set(lengths.values())) > 1:
                first = members[0]
                odd = next(a for a in members if len(a.values) != len(first.values))
                raise InputError("zipped axes must have equal lengths", file=file,
                                 key=format_key(prefix + (odd.name,)), value=lengths,
                                 allowed=f"{len(first.values)} values like "
                                         f"{format_key(prefix + (first.name,))}")
            zip_groups.append(members)
    all_axes = grid_axes + [a for group in zip_groups for a in group]
    seen: dict[str, tuple] = {}
    for axis in all_axes:
        loc = axis.locs[0][:-1] if isinstance(axis.locs[0][-1], int) else axis.locs[0]
        if axis.locs[0][-1] in GENERATORS:
            loc = axis.locs[0][:-1]
        _check_axis_name(axis, model, loc, file=file)
        for other, oloc in seen.items():
            a, b = axis.path, tuple(other.split("."))
            if a[:len(b)] == b or b[:len(a)] == a:
                raise InputError(f"axis '{axis.name}' overlaps axis '{other}' "
                                 f"({format_key(oloc)})", file=file, key=format_key(loc),
                                 hint="each parameter may be varied by one axis only")
        seen[axis.name] = loc
    return grid_axes, zip_groups


def _check_partial(entry: Any, loc: tuple, names: list[str], *, file: str) -> None:
    if not isinstance(entry, dict) or not entry:
        raise InputError("an entry must be a non-empty mapping of axis values", file=file,
                         key=format_key(loc), value=entry, allowed=f"keys among {', '.join(names)}")
    for key in entry:
        if key not in names:
            raise InputError("not an axis of this campaign", file=file,
                             key=format_key(loc + (key,)), allowed=", ".join(names),
                             hint=did_you_mean(key, names))


def _as_list(v: Any) -> list:
    return list(v) if isinstance(v, list) else [v]


def load_campaign(path: str | Path) -> Campaign:
    """Read, validate and expand a campaign file.

    Parameters
    ----------
    path : str or Path
        The campaign YAML file. Relative ``output`` paths in it are resolved against the
        file's directory; the default output is ``runs/<name>`` there.

    Returns
    -------
    Campaign
        With ``runs`` in expansion order (grid product, first axis slowest, then seeds;
        included runs last) and ``axes`` = axis name -> values in order of appearance.

    Raises
    ------
    InputError
        For any invalid file (one sentence: file, key path, value, allowed, hint).
    """
    path = Path(path)
    file = str(path)
    raw = read_yaml(path, file=file)
    cf = parse_campaign_file(raw, file=file)
    model = _params_model(cf, file=file)
    grid_axes, zip_groups = _axes_from(cf, model, file=file)
    axes = {a.name: a for a in grid_axes}
    axes.update({a.name: a for g in zip_groups for a in g})
    seeds = _check_filters_and_seeds(cf, list(axes) + ["seed"], file=file)

    points = _grid_points(grid_axes, zip_groups, seeds)
    points = [p for p in points if not _excluded(p, cf.exclude)]
    for k, e in enumerate(cf.include):
        points.extend(_included_points(e, ("include", k), grid_axes, zip_groups, seeds,
                                       file=file))
    base = copy.deepcopy(cf.base)
    resolved = [_resolve(p, axes, base, model, file=file) for p in points]
    axis_values = _axis_values(axes, resolved, points)

    ids = _run_ids(cf, points, resolved, axes, axis_values, file=file)
    inits: list[dict[str, Any]] = [{"packing": "random"} for _ in points]
    afters: list[str | None] = [None for _ in points]
    if cf.init.chain is not None:
        _link_chain(cf, axes, grid_axes, resolved, points, ids, inits, afters, file=file)
    stop = _checked_stop(cf, file=file)
    runs = [RunSpec(run_id=rid, engine=cf.engine, params=params, seed=p.seed,
                    axes=_axes_of(params, p.seed, axes, axis_values), init=init, stop=stop,
                    sample=cf.sample, checkpoint=cf.checkpoint, deterministic=cf.deterministic,
                    after=after)
            for p, params, rid, init, after in zip(points, resolved, ids, inits, afters, strict=True)]
    return Campaign(name=cf.name or path.stem, path=path.resolve(),
                    output=_output_folder(cf, path), engine=cf.engine, axes=axis_values,
                    runs=runs, executor=cf.executor, raw=raw)


def _params_model(cf: CampaignFile, *, file: str) -> type[BaseModel]:
    """The parameter model of the campaign's engine (an unknown engine is an input error)."""
    try:
        entry = get_engine(cf.engine)
    except InputError as exc:
        raise InputError("unknown engine", file=file, key="engine", value=cf.engine,
                         allowed=exc.allowed, hint=did_you_mean(cf.engine, engines())) from None
    try:
        return entry.load_params_model()
    except ImportError as exc:  # an engine registered by WETSHEAR_EXTRA_ENGINES, not importable
        raise InputError(f"the parameters of engine '{cf.engine}' cannot be loaded "
                         f"({type(exc).__name__}: {exc})", file=file, key="engine") from None


def _check_filters_and_seeds(cf: CampaignFile, names: list[str], *,
                             file: str) -> list[tuple[int, tuple]]:
    """Check ``exclude`` / ``include`` keys and the seeds; returns ``(seed, key path)``."""
    for k, e in enumerate(cf.exclude):
        _check_partial(e, ("exclude", k), names, file=file)
    for k, e in enumerate(cf.include):
        _check_partial(e, ("include", k), names, file=file)
    seeds = [(s, ("seeds", i)) for i, s in enumerate(cf.seeds)]
    for j in range(1, len(seeds)):
        if seeds[j][0] in cf.seeds[:j]:
            raise InputError("duplicate seed", file=file, key=format_key(seeds[j][1]),
                             value=seeds[j][0], hint="every run of a campaign must be different")
    return seeds


def _grid_points(grid_axes: list[Axis], zip_groups: list[list[Axis]],
                 seeds: list[tuple[int, tuple]]) -> list[_Point]:
    """The product of the grid axes and the zip groups (first axis slowest), then seeds."""
    factors: list[list[dict[str, tuple[Any, tuple]]]] = []
    for a in grid_axes:
        factors.append([{a.name: (v, loc)} for v, loc in zip(a.values, a.locs, strict=True)])
    for group in zip_groups:
        factors.append([{a.name: (a.values[i], a.locs[i]) for a in group}
                        for i in range(len(group[0].values))])
    points: list[_Point] = []
    for combo in itertools.product(*factors):
        values = {k: v for part in combo for k, v in part.items()}
        for seed, sloc in seeds:
            points.append(_Point(values, seed, sloc, ("grid",)))
    return points


def _excluded(point: _Point, exclude: list[dict]) -> bool:
    for e in exclude:
        if all(any(values_match(point.seed if k == "seed" else point.values[k][0], v)
                   for v in _as_list(want)) for k, want in e.items()):
            return True
    return False


def _axis_values(axes: dict[str, Axis], resolved: list[dict],
                 points: list[_Point]) -> dict[str, list[Any]]:
    """Axis name -> values in order of appearance (resolved, so "inf" and .inf, 1 and 1.0
    are one value); ``seed`` when there are several seeds."""
    axis_values: dict[str, list[Any]] = {name: [] for name in axes}
    for params in resolved:
        for name, axis in axes.items():
            v = get_path(params, axis.path)
            if not any(values_match(v, u) for u in axis_values[name]):
                axis_values[name].append(v)
    all_seeds = list(dict.fromkeys(p.seed for p in points))
    if len(all_seeds) > 1:
        axis_values["seed"] = all_seeds
    return axis_values


def _axes_of(params: dict, seed: int, axes: dict[str, Axis],
             axis_values: dict[str, list[Any]]) -> dict[str, Any]:
    """The values of the campaign axes of one run."""
    out = {name: get_path(params, axis.path) for name, axis in axes.items()}
    if "seed" in axis_values:
        out["seed"] = seed
    return out


def _run_ids(cf: CampaignFile, points: list[_Point], resolved: list[dict],
             axes: dict[str, Axis], axis_values: dict[str, list[Any]], *,
             file: str) -> list[str]:
    """The run ids (identity of a random-packing run); two equal runs are an input error."""
    ids = [run_id(cf.engine, params, p.seed, "random") for p, params in zip(points, resolved, strict=True)]
    first_of: dict[str, int] = {}
    for i, rid in enumerate(ids):
        if rid in first_of:
            j = first_of[rid]
            origin = points[i].origin
            raise InputError(f"two runs have the same parameters and seed (run {j + 1} and "
                             f"run {i + 1} of the expansion)", file=file,
                             key=format_key(origin) if origin != ("grid",) else "grid",
                             value=_axes_of(resolved[i], points[i].seed, axes, axis_values),
                             hint="every run of a campaign must be different")
        first_of[rid] = i
    return ids


def _checked_stop(cf: CampaignFile, *, file: str) -> StopRule:
    stop = cf.stop
    if stop.min_strain is not None and stop.min_strain > stop.strain:
        raise InputError("min_strain must not exceed the target strain", file=file,
                         key="stop.min_strain", value=stop.min_strain,
                         allowed=f"0 <= min_strain <= stop.strain = {stop.strain:g}")
    return stop


def _output_folder(cf: CampaignFile, path: Path) -> Path:
    """``output`` resolved against the campaign file's folder; default ``runs/<name>``."""
    output = Path(cf.output) if cf.output else Path("runs") / (cf.name or path.stem)
    if not output.is_absolute():
        output = (path.resolve().parent / output).resolve()
    return output


def _included_points(entry: dict, loc: tuple, grid_axes: list[Axis],
                     zip_groups: list[list[Axis]], seeds, *, file: str) -> list[_Point]:
    """The sub-grid an ``include`` entry adds (axes not named take all grid values)."""
    factors = []
    for a in grid_axes:
        if a.name in entry:
            factors.append([{a.name: (v, loc + (a.name,))} for v in _as_list(entry[a.name])])
        else:
            factors.append([{a.name: (v, l)} for v, l in zip(a.values, a.locs, strict=True)])
    for group in zip_groups:
        given = [a.name for a in group if a.name in entry]
        if not given:
            factors.append([{a.name: (a.values[i], a.locs[i]) for a in group}
                            for i in range(len(group[0].values))])
        elif len(given) == len(group):
            for a in group:
                if isinstance(entry[a.name], list):
                    raise InputError("a zipped axis takes one value in an include entry",
                                     file=file, key=format_key(loc + (a.name,)),
                                     value=entry[a.name])
            factors.append([{a.name: (entry[a.name], loc + (a.name,)) for a in group}])
        else:
            missing = [a.name for a in group if a.name not in entry]
            raise InputError("give every axis of a zip group or none", file=file,
                             key=format_key(loc), value=sorted(entry),
                             allowed=f"also {', '.join(missing)}")
    if "seed" in entry:
        seed_values = []
        for s in _as_list(entry["seed"]):
            if not isinstance(s, int) or isinstance(s, bool) or s < 0:
                raise InputError("seeds must be integers >= 0", file=file,
                                 key=format_key(loc + ("seed",)), value=s)
            seed_values.append((s, loc + ("seed",)))
    else:
        seed_values = seeds
    out = []
    for combo in itertools.product(*factors):
        values = {k: v for part in combo for k, v in part.items()}
        out.extend(_Point(values, s, sloc, loc) for s, sloc in seed_values)
    return out


def _link_chain(cf: CampaignFile, axes: dict[str, Axis], grid_axes: list[Axis],
                resolved: list[dict], points: list[_Point], ids: list[str],
                inits: list[dict], afters: list[str | None], *, file: str) -> None:
    """Set ``init``/``after`` and recompute the ids of chained runs (in place)."""
    chain = cf.init.chain
    grid_names = [a.name for a in grid_axes]
    if chain not in grid_names:
        raise InputError("the chain axis must be an axis of the grid", file=file,
                         key="init.chain", value=chain,
                         allowed=", ".join(grid_names) or "no grid axes are defined",
                         hint=did_you_mean(chain, grid_names))
    path = axes[chain].path
    groups: dict[str, list[int]] = {}
    for i, params in enumerate(resolved):
        v = get_path(params, path)
        if not is_number(v):
            raise InputError("runs can be chained only along a numerical axis", file=file,
                             key="init.chain", value=chain)
        rest = canonical_json({"params": _without_path(params, path), "seed": points[i].seed})
        groups.setdefault(rest, []).append(i)
    descending = cf.init.from_ == "larger"
    for members in groups.values():
        members.sort(key=lambda i: get_path(resolved[i], path), reverse=descending)
        for prev, i in itertools.pairwise(members):
            # ids are recomputed in chain order: a run's id includes its predecessor's id
            inits[i] = {"chain": chain, "from_run": ids[prev]}
            afters[i] = ids[prev]
            ids[i] = run_id(cf.engine, resolved[i], points[i].seed, inits[i])


__all__ = ["load_campaign", "read_yaml", "values_match", "get_path", "REL_TOL", "canonical"]
