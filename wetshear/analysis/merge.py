"""Merge the runs of a campaign into one labelled :class:`xarray.Dataset` (PRODUCT.md:
"Dataset conventions").

The dataset's dimensions are the campaign axes (``I``, ``Pstar``, ``V``, ``Vi`` ...) plus
``seed``; ``inf`` stays a coordinate value for dry runs. For every averaged scalar found in
a run's ``result.json`` (``values``) there is a variable ``<name>`` and ``<name>_err``
(blocking error) with ``long_name`` and ``units`` ("1" = dimensionless), and a flag
``<name>_plateau`` (1 = blocking plateau reached, 0 = not: the error bar is then a lower
bound). Per run: ``run_id``, ``state``, ``strain``, ``localized``, ``drifting`` (the steady
window still trends in a key column, ``steady.drift`` of result.json: 1 yes, 0 no, NaN for
results written before the drift test), ``ordered`` (the steady window's mean bond order Q6
exceeds 0.15: the packing crystallised; NaN for results without Q6), ``transient_strain``.

With several seeds, ``mu``, ``Phi``, ``eta_r``, ``z_c`` also have replica-combined
variables ``<name>_rep`` (mean over ``seed``), ``<name>_rep_err`` (the larger of the
propagated and the between-replica error) and ``<name>_rep_n`` (the count), localized and
drifting runs left out (:mod:`wetshear.analysis.replicas`).

Missing runs (not started, running, failed) are NaN with their ``state``; grid points that
the campaign excludes have ``state = "excluded"``. Nothing is dropped.

Merging only reads ``status.json`` and ``result.json`` of each run folder, so it is cheap
to redo and safe while a campaign runs: a run without a readable ``result.json`` is simply
NaN (``result.json`` is written atomically by the runner; a half-written file would be
reported and skipped, never fatal).

A campaign axis named like a measured variable (``mu`` = the friction coefficient, while
the variable ``mu`` is mu*; the imposed ``Phi`` of fixed-volume runs) becomes the dimension
``<axis>_param`` (listed in the attribute ``renamed_axes``).

Microstructure arrays (``result.json`` -> ``microstructure``) get their own extra
dimensions named after their ``coords`` (e.g. ``h`` for z(h), ``tau_cl`` for <S>_m);
when two arrays use one coordinate name with different values, or one array's coordinate
differs between runs, the dimension is renamed ``<name>_<coord>`` and, in the second case,
the coordinate is stored per run as the variable ``<name>_<coord>_values`` (NaN-padded).

CF conventions (CF-1.10; :func:`apply_cf` and :func:`write_dataset`, checked by
``tests/analysis/test_cf_compliance.py`` with the IOOS compliance-checker):

* names are letters, digits and underscores: a campaign axis such as ``capillary.rupture``
  becomes the dimension ``capillary_rupture``; every coordinate of a campaign axis carries
  the attribute ``campaign_axis`` (its name in the campaign file), and the global attribute
  ``campaign_axes`` is the JSON mapping ``{dimension: campaign axis}`` (``mu`` ->
  ``mu_param`` renames are in it too, and in ``renamed_axes`` as before);
* ``units`` parse with UDUNITS: quantities in the reduced units of the engine (a = m = P = 1
  for dem, a = eta0 = P = 1 for suspension) have ``units = "1"`` and the reduced unit in the
  attribute ``reduced_units`` (e.g. ``"P"``, ``"P a^2"``, ``"a"``); wall time is in ``"s"``;
* every averaged quantity lists its companions in ``ancillary_variables``
  (``"<name>_err <name>_plateau"``); ``<name>_plateau``, ``localized`` and ``drifting`` are flag
  variables (``flag_values`` 0, 1 and ``flag_meanings``);
* in the file ``state`` is an ``int8`` flag variable (``flag_values`` 0 ... n-1,
  ``flag_meanings`` = :data:`STATE_FLAGS`, missing = -1); :func:`open_dataset` gives the
  state names back as strings, as :func:`merge_campaign` returns them;
* string-valued axes (``capillary_law``, ``normal_clamp``) are written as CF label
  variables ``<dim>_label(<dim>)`` (a CF coordinate variable is numeric);
  :func:`open_dataset` makes them the index of ``<dim>`` again;
* global ``Conventions = "CF-1.10"``, ``title``, ``source``, ``history``; coordinates have no
  ``_FillValue``.
"""

from __future__ import annotations

import json
import logging
import math
import re
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import xarray as xr

from wetshear.analysis.replicas import replica_variables
from wetshear.atomic import atomic_path, dumps_strict
from wetshear.campaign.spec import Campaign, RunSpec
from wetshear.provenance import provenance

log = logging.getLogger(__name__)

#: Stable variable names (PRODUCT.md) with their default long names and units. They are
#: always present in a merged dataset (NaN when no run provides them), so scripts can rely
#: on them; the run's own ``long_name``/``units`` take precedence when given.
STABLE_VARIABLES: dict[str, tuple[str, str]] = {
    "mu": ("effective friction coefficient mu* = <|sigma_12|/sigma_22>", "1"),
    "Phi": ("solid fraction", "1"),
    "sigma22_over_P": ("sigma_22 / P", "1"),
    "N1": ("first normal stress difference sigma_11 - sigma_22", "P"),
    "N2": ("second normal stress difference sigma_22 - sigma_33", "P"),
    "z_c": ("contacts per grain", "1"),
    "z_d": ("distant bridges per grain", "1"),
    "z_plus": ("contacts whose elastic repulsion exceeds the capillary force, per grain", "1"),
    "z_minus": ("distant bridges and capillary-dominated contacts, per grain", "1"),
    "rattlers": ("fraction of rattlers (no contact, no bridge)", "1"),
    "F12_c": ("contact fabric component F_12", "1"),
    "F12_d": ("distant-bridge fabric component F_12", "1"),
    "Delta_mean": ("time-averaged velocity-profile deviation <Delta>_t (T2.9)", "1"),
    "S_w": ("saturation S_w (T2.2)", "1"),
    "sigma12_distant_share": ("distant-bridge share of sigma_12", "1"),
    "sigma12_capillary_share": ("capillary share of sigma_12", "1"),
    "sigma12_tangential_share": ("tangential-force share of sigma_12", "1"),
    "sigma12_contact_share": ("contact share of sigma_12", "1"),
    "eta_r": ("relative viscosity eta/eta0 = -sigma_12/(eta0 gamma_dot) = mu*/Vi (T1.67)", "1"),
}

#: Derived control parameters (engine ``params.derived()``, result.json ``derived``): one
#: per-run variable each, no ``_err``.
DERIVED_VARIABLES: dict[str, tuple[str, str]] = {
    "kappa0": ("stiffness number at the capillary force scale kappa P*^(2/3) (T1.39); inf = dry", "1"),
    "I_a": ("inertial number at the capillary force scale gamma_dot sqrt(m a/F0) (T1.40); 0 = dry", "1"),
    "F0": ("maximum capillary force F0 = P a^2/P*", "P a^2"),
    "D0": ("capillary bridge rupture gap D0", "a"),
}

#: Per-run bookkeeping variables (not averages, no ``_err``).
RUN_VARIABLES = ("run_id", "state", "strain", "localized", "drifting", "ordered", "transient_strain",
                 "n_samples",
                 "wall_time")

DATASET_NAME = "dataset.nc"

#: CF version the datasets and fits.nc follow.
CONVENTIONS = "CF-1.10"

#: The run states in the order of their flag values in the file (``state`` = k means
#: ``STATE_FLAGS[k]``); states not listed here are appended in the file's ``flag_meanings``.
STATE_FLAGS = ("pending", "running", "done", "failed", "localized", "excluded", "blocked")

#: Units that UDUNITS parses and wetshear uses as real (not reduced) units.
REAL_UNITS = {"s"}


# -- CF conventions ------------------------------------------------------------------------
_NAME_OK = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def cf_name(name: str) -> str:
    """``name`` as a CF name (letters, digits, underscores, starting with a letter):
    ``capillary.rupture`` -> ``capillary_rupture``, ``1x`` -> ``v_1x``."""
    name = str(name)
    if _NAME_OK.match(name):
        return name
    out = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return out if out[:1].isalpha() else f"v_{out}"


def cf_units(units: str | None) -> tuple[str, str | None]:
    """(CF ``units``, ``reduced_units`` or None) for a unit string of a result: "" and "1"
    are dimensionless, :data:`REAL_UNITS` are kept, any other string is a reduced unit
    ("P", "P a^2", "a", "F0/a^2", "sqrt(m/(a P))": the engine's unit system, which UDUNITS
    cannot know), written as "1" with the reduced unit in ``reduced_units``."""
    u = "" if units is None else str(units).strip()
    if u in ("", "1"):
        return "1", None
    if u in REAL_UNITS:
        return u, None
    return "1", u


def _cf_variable_attrs(da: xr.DataArray) -> None:
    """Units of one variable made CF-parseable (in place)."""
    if da.dtype.kind in "OUS":  # strings have no units
        da.attrs.pop("units", None)
        return
    if "flag_values" in da.attrs:
        da.attrs.pop("units", None)
        return
    if "units" in da.attrs or da.dtype.kind in "fiu":
        units, reduced = cf_units(da.attrs.get("units"))
        da.attrs["units"] = units
        if reduced is not None:
            da.attrs["reduced_units"] = reduced


def _flag(da: xr.DataArray, meanings: str) -> None:
    da.attrs.pop("units", None)
    da.attrs["flag_values"] = np.array([0.0, 1.0], dtype=da.dtype if da.dtype.kind == "f" else float)
    da.attrs["flag_meanings"] = meanings


def apply_cf(ds: xr.Dataset, *, unit_system: str | None = None, history: str | None = None) -> xr.Dataset:
    """``ds`` with CF-1.10 names and attributes (see the module docstring); variables and
    their values are unchanged except for renamed non-CF names (the mapping is kept in
    ``renamed_variables``)."""
    rename = {n: cf_name(n) for n in ds.variables if cf_name(str(n)) != n}
    rename.update({d: cf_name(d) for d in ds.dims if cf_name(str(d)) != d and d not in rename})
    if rename:
        old = json.loads(ds.attrs.get("renamed_variables", "{}"))
        ds = ds.rename(rename)
        ds.attrs["renamed_variables"] = json.dumps({**old, **{v: k for k, v in rename.items()}})
    for name in list(ds.variables):
        da = ds[name]
        if name.endswith("_plateau") and da.dtype.kind == "f":
            _flag(da, "plateau_not_reached plateau_reached")
        elif name == "localized" and da.dtype.kind == "f":
            _flag(da, "not_localized localized")
        elif name == "drifting" and da.dtype.kind == "f":
            _flag(da, "not_drifting drifting")
        elif name == "ordered" and da.dtype.kind == "f":
            _flag(da, "disordered ordered")
        _cf_variable_attrs(da)
        da.attrs.setdefault("long_name", str(name).replace("_", " "))
        companions = [c for c in (f"{name}_err", f"{name}_plateau") if c in ds.variables]
        if companions and not name.endswith(("_err", "_plateau")):
            da.attrs.setdefault("ancillary_variables", " ".join(companions))
    from wetshear import __version__

    ds.attrs["Conventions"] = CONVENTIONS
    ds.attrs.setdefault("source", f"wetshear {__version__} simulation campaign")
    if unit_system:
        ds.attrs["reduced_unit_system"] = unit_system
    if history:
        prior = ds.attrs.get("history")
        ds.attrs["history"] = f"{prior}\n{history}" if prior else history
    return ds


def encode_state(ds: xr.Dataset) -> xr.Dataset:
    """``state`` (strings) as the int8 flag variable written to the file (-1 = unknown)."""
    if "state" not in ds or ds["state"].dtype.kind not in "OUS":
        return ds
    names = [str(s) for s in np.unique(ds["state"].values.astype(str)) if str(s)]
    meanings = list(STATE_FLAGS) + [n for n in names if n not in STATE_FLAGS]
    index = {m: k for k, m in enumerate(meanings)}
    codes = np.vectorize(lambda s: index.get(str(s), -1), otypes=[np.int8])(ds["state"].values)
    attrs = {k: v for k, v in ds["state"].attrs.items() if k not in ("units",)}
    attrs.update({"flag_values": np.arange(len(meanings), dtype=np.int8),
                  "flag_meanings": " ".join(cf_name(m) for m in meanings),
                  "_FillValue": np.int8(-1)})
    ds = ds.copy()
    ds["state"] = xr.DataArray(codes, dims=ds["state"].dims, attrs=attrs)
    return ds


def decode_state(ds: xr.Dataset) -> xr.Dataset:
    """Inverse of :func:`encode_state`: state names (strings) from the flag variable."""
    if "state" not in ds or ds["state"].dtype.kind in "OUS" or "flag_meanings" not in ds["state"].attrs:
        return ds
    meanings = str(ds["state"].attrs["flag_meanings"]).split()
    values = [int(v) for v in np.atleast_1d(ds["state"].attrs["flag_values"])]
    lookup = dict(zip(values, meanings, strict=False))
    raw = ds["state"].values
    codes = np.where(np.isfinite(raw.astype(float)), raw, -1).astype(int)
    names = np.vectorize(lambda c: lookup.get(int(c), "unknown"), otypes=[object])(codes)
    attrs = {k: v for k, v in ds["state"].attrs.items() if k not in ("flag_values", "flag_meanings")}
    ds = ds.copy()
    ds["state"] = xr.DataArray(names.astype(str), dims=ds["state"].dims, attrs=attrs)
    return ds


LABEL_SUFFIX = "_label"


def labels_to_auxiliary(ds: xr.Dataset) -> xr.Dataset:
    """String-valued dimension coordinates (``capillary_rupture``, ``param``) as CF label
    variables (CF 6.1): ``<dim>_label(<dim>)``, referenced by the ``coordinates`` attribute of
    the variables, since a CF coordinate variable must be numeric and monotonic. The dimension
    keeps its name; :func:`auxiliary_to_labels` is the inverse."""
    rename = {}
    for d in list(ds.dims):
        if d in ds.coords and ds[d].dtype.kind in "OUS":
            rename[d] = f"{d}{LABEL_SUFFIX}"
    if not rename:
        return ds
    ds = ds.copy()
    for d, new in rename.items():
        attrs = dict(ds[d].attrs)
        attrs["label_of_dimension"] = d
        values = ds[d].values.astype(str)
        ds = ds.drop_vars(d).assign_coords({new: (d, values, attrs)})
    return ds


def auxiliary_to_labels(ds: xr.Dataset) -> xr.Dataset:
    """Inverse of :func:`labels_to_auxiliary`: ``<dim>_label`` back as the index of ``<dim>``
    (so that ``ds.sel(capillary_rupture="cube_root")`` works as on the merged dataset)."""
    for name in list(ds.coords):
        dim = ds[name].attrs.get("label_of_dimension")
        if dim and ds[name].dims == (dim,) and dim not in ds.coords:
            attrs = {k: v for k, v in ds[name].attrs.items() if k != "label_of_dimension"}
            values = ds[name].values.astype(str)
            ds = ds.drop_vars(name).assign_coords({dim: (dim, values, attrs)})
    return ds


def netcdf_encoding(ds: xr.Dataset) -> dict[str, dict]:
    """Encoding for ``to_netcdf``: no ``_FillValue`` on coordinates (CF 2.5.1)."""
    return {str(k): {"_FillValue": None} for k in ds.coords if ds[k].dtype.kind in "fiu"}


# -- reading run folders ------------------------------------------------------------------
def _read_json(path: Path) -> dict[str, Any] | None:
    """The JSON object in ``path``; ``None`` when missing or unreadable (a run being written
    or a truncated file — logged, never fatal)."""
    try:
        with open(path) as fh:
            return json.load(fh)
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        log.warning("skipping unreadable %s (%s)", path, exc)
        return None


def _as_float(value: Any) -> float:
    """JSON number (or null / 'inf' / 'nan' strings) as a float; NaN when not a number."""
    if value is None:
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def read_run(run_dir: Path) -> dict[str, Any]:
    """State and result of one run folder.

    Returns
    -------
    dict with ``state`` (str), ``strain`` (float), ``wall_time`` (float, s) and ``result``
    (the ``result.json`` object or ``None``).
    """
    status = _read_json(run_dir / "status.json") or {}
    result = _read_json(run_dir / "result.json")
    state = status.get("state")
    if state is None:
        state = (result or {}).get("state") or ("pending" if not run_dir.exists() else "pending")
    strain = _as_float(status.get("strain", (result or {}).get("strain")))
    wall = _as_float(status.get("wall_time", status.get("wall_seconds", status.get("wall"))))
    if result is not None and result.get("state") == "localized":
        state = "localized"
    return {"state": str(state), "strain": strain, "wall_time": wall, "result": result}


# -- coordinates ----------------------------------------------------------------------------
def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def _axis_coordinate(values: Iterable[Any]) -> np.ndarray:
    """Coordinate array of one axis: floats sorted ascending (``inf`` last) when numeric,
    else the string values in campaign order."""
    try:
        values = list(dict.fromkeys(values))  # unique, order kept
    except TypeError:  # mappings (e.g. capillary.migration blocks): unique by their labels
        values = list(values)
    if all(_is_number(v) for v in values):
        return np.array(sorted(float(v) for v in values), dtype=float)
    return np.array(list(dict.fromkeys(_label(v) for v in values)), dtype=object)


def _label(value: Any) -> str:
    """String coordinate value of a mixed axis (e.g. ``capillary.rupture``: ``cube_root``,
    0, 0.01): numbers in one canonical form so that 0 and 0.0 are the same point."""
    if isinstance(value, dict):  # a block as axis value: its canonical JSON
        return json.dumps(value, sort_keys=True, default=str)
    return repr(float(value)) if _is_number(value) else str(value)


def _index_of(coord: np.ndarray, value: Any) -> int:
    """Position of ``value`` in ``coord`` (floats compared with a relative tolerance, since
    a logspace grid written to JSON may lose the last bit)."""
    if coord.dtype.kind == "f":
        v = float(value)
        if math.isinf(v):
            hits = np.flatnonzero(coord == v)
        else:
            hits = np.flatnonzero(np.isclose(coord, v, rtol=1e-9, atol=0.0))
    elif coord.dtype.kind in "iu":
        hits = np.flatnonzero(coord == int(value))
    else:
        hits = np.flatnonzero(coord == _label(value))
    if hits.size == 0:
        raise KeyError(value)
    return int(hits[0])


def _coords_of(campaign: Campaign) -> dict[str, np.ndarray]:
    coords = {axis: _axis_coordinate(values) for axis, values in campaign.axes.items()
              if axis != "seed"}
    # seed: always a dimension (integer), also when the campaign lists a single seed
    coords["seed"] = np.array(sorted({int(r.seed) for r in campaign.runs}) or [0], dtype=int)
    return coords


def _position(coords: dict[str, np.ndarray], run: RunSpec) -> tuple[int, ...]:
    axes = dict(run.axes)
    axes.setdefault("seed", run.seed)
    return tuple(_index_of(coord, axes[axis]) for axis, coord in coords.items())


# -- merging -------------------------------------------------------------------------------
class _Builder:
    """Accumulates per-run values into NaN-filled arrays over the campaign grid."""

    def __init__(self, coords: dict[str, np.ndarray]):
        self.coords = coords
        self.dims = tuple(coords)
        self.shape = tuple(len(c) for c in coords.values())
        self.scalars: dict[str, np.ndarray] = {}
        self.attrs: dict[str, dict[str, str]] = {}
        # microstructure: name -> list of (position, mean array, err array, coords dict)
        self.micro: dict[str, list[tuple[tuple[int, ...], np.ndarray, np.ndarray | None,
                                         dict[str, np.ndarray]]]] = {}
        self.micro_attrs: dict[str, dict[str, str]] = {}

    def scalar(self, name: str, pos: tuple[int, ...], value: float, *, long_name: str | None = None,
               units: str | None = None) -> None:
        arr = self.scalars.get(name)
        if arr is None:
            arr = self.scalars[name] = np.full(self.shape, np.nan)
        arr[pos] = value
        attrs = self.attrs.setdefault(name, {})
        if long_name and "long_name" not in attrs:
            attrs["long_name"] = str(long_name)
        if units is not None and "units" not in attrs:
            attrs["units"] = str(units) if str(units) else "1"

    def add_result(self, pos: tuple[int, ...], result: dict[str, Any]) -> None:
        for name, entry in (result.get("values") or {}).items():
            if not isinstance(entry, dict):
                entry = {"mean": entry}
            self.scalar(name, pos, _as_float(entry.get("mean")), long_name=entry.get("long_name"),
                        units=entry.get("units"))
            self.scalar(f"{name}_err", pos, _as_float(entry.get("err")))
            plateau = entry.get("plateau")
            self.scalar(f"{name}_plateau", pos, math.nan if plateau is None else float(bool(plateau)))
        for name, entry in (result.get("microstructure") or {}).items():
            if not isinstance(entry, dict):
                entry = {"mean": entry}
            mean = np.asarray(entry.get("mean"), dtype=float) if entry.get("mean") is not None else None
            if mean is None:
                continue
            err = entry.get("err")
            err = None if err is None else np.asarray(err, dtype=float)
            if mean.ndim == 0:
                # a scalar microstructure measure is an averaged scalar like any other
                self.scalar(name, pos, float(mean), long_name=entry.get("long_name"),
                            units=entry.get("units"))
                self.scalar(f"{name}_err", pos, math.nan if err is None or err.ndim else float(err))
                continue
            coords = {str(k): np.asarray(v) for k, v in (entry.get("coords") or {}).items()}
            self.micro.setdefault(name, []).append((pos, mean, err, coords))
            attrs = self.micro_attrs.setdefault(name, {})
            for key in ("long_name", "units"):
                if entry.get(key) is not None and key not in attrs:
                    attrs[key] = str(entry[key]) or "1"

    # microstructure arrays ----------------------------------------------------------------
    def _micro_dims(self) -> dict[str, list[tuple[str, np.ndarray | None]]]:
        """For each microstructure variable its extra dimensions as (name, shared coord or
        None when the coordinate differs between runs)."""
        plan: dict[str, list[tuple[str, np.ndarray | None]]] = {}
        usage: dict[str, list[np.ndarray]] = {}
        for name, entries in self.micro.items():
            pos0, mean0, _, coords0 = entries[0]
            names = list(coords0) if len(coords0) == mean0.ndim else [f"{name}_dim{k}" for k in range(mean0.ndim)]
            dims = []
            for cname in names:
                values = [e[3].get(cname) for e in entries]
                same = all(v is not None and values[0] is not None and v.shape == values[0].shape
                           and np.array_equal(v, values[0]) for v in values)
                same = same and all(e[1].ndim == mean0.ndim for e in entries)
                shared = values[0] if same and values[0] is not None else None
                dims.append((cname, shared))
                if shared is not None:
                    usage.setdefault(cname, []).append(shared)
            plan[name] = dims
        renamed: dict[str, list[tuple[str, np.ndarray | None]]] = {}
        for name, dims in plan.items():
            out = []
            for cname, shared in dims:
                clash = (shared is None or cname in self.coords
                         or any(u.shape != shared.shape or not np.array_equal(u, shared)
                                for u in usage.get(cname, [])))
                out.append((f"{name}_{cname}" if clash and not cname.startswith(f"{name}_") else cname,
                            shared))
            renamed[name] = out
        return renamed

    def microstructure_variables(self) -> dict[str, xr.DataArray]:
        out: dict[str, xr.DataArray] = {}
        for name, dims in self._micro_dims().items():
            entries = self.micro[name]
            ndim = len(dims)
            # the extra shape is the largest seen (runs with other lengths are NaN-padded)
            extra = tuple(max(e[1].shape[k] if e[1].ndim == ndim else 0 for e in entries)
                          for k in range(ndim))
            mean = np.full(self.shape + extra, np.nan)
            err = np.full(self.shape + extra, np.nan)
            varying = [k for k, (_, shared) in enumerate(dims) if shared is None]
            per_run = {k: np.full(self.shape + (extra[k],), np.nan) for k in varying}
            for pos, m, e, coords in entries:
                if m.ndim != ndim:
                    log.warning("microstructure %r has shape %s in one run, expected %d dims; skipped",
                                name, m.shape, ndim)
                    continue
                sl = pos + tuple(slice(0, s) for s in m.shape)
                mean[sl] = m
                if e is not None and e.shape == m.shape:
                    err[sl] = e
                for k in varying:
                    c = coords.get(dims[k][0].removeprefix(f"{name}_"))
                    if c is not None and c.dtype.kind in "fiu" and c.ndim == 1:
                        per_run[k][pos + (slice(0, c.size),)] = c
            dim_names = self.dims + tuple(d for d, _ in dims)
            coords = {d: shared for d, shared in dims if shared is not None}
            attrs = dict(self.micro_attrs.get(name, {}))
            attrs.setdefault("units", "1")
            attrs.setdefault("long_name", name.replace("_", " "))
            out[name] = xr.DataArray(mean, dims=dim_names, coords=coords, attrs=attrs)
            out[f"{name}_err"] = xr.DataArray(err, dims=dim_names, coords=coords,
                                              attrs={"long_name": f"blocking error of {attrs['long_name']}",
                                                     "units": attrs["units"]})
            for k in varying:
                out[f"{dims[k][0]}_values"] = xr.DataArray(
                    per_run[k], dims=self.dims + (dims[k][0],),
                    attrs={"long_name": f"coordinate {dims[k][0]} of {name} (per run)", "units": "1"})
        return out


def merge_campaign(campaign: Campaign, *, recompute: bool = False) -> xr.Dataset:
    """One Dataset for all runs of ``campaign`` (PRODUCT.md "Dataset conventions").

    Parameters
    ----------
    campaign : Campaign
        An expanded campaign (``wetshear.campaign.expand.load_campaign``).
    recompute : bool
        Re-analyse every finished run's stored samples with this wetshear's
        :func:`wetshear.statistics.steady.summarize` (transient, error bars, drift, order
        flags) instead of taking the values its ``result.json`` was written with (e.g. by an
        older estimator); ``result.json`` itself is not touched. The dataset records it
        (attribute ``results_recomputed``).

    Returns
    -------
    xarray.Dataset
        Dimensions: the campaign axes and ``seed``. Variables: every averaged scalar with
        ``_err`` (and ``_plateau``), the stable names of :data:`STABLE_VARIABLES` (NaN when
        no run provides them), ``run_id``, ``state``, ``strain``, ``localized``,
        ``transient_strain``, microstructure arrays with their own dimensions.
        For suspensions ``eta_r = mu/Vi`` (T1.67) is derived when the engine does not give it.
    """
    coords = _coords_of(campaign)
    b = _Builder(coords)
    runs = _read_runs(campaign, coords, b, recompute)
    _derive_eta_r(b, runs.vi)
    renamed = _rename_measured_axes(b, coords)
    coords = {renamed.get(k, k): v for k, v in coords.items()}
    data = _scalar_variables(b)
    data.update(b.microstructure_variables())
    data.update(runs.variables(b.dims))
    data.update(runs.derived_variables(b.dims, data))
    axis_of = {renamed.get(a, a): a for a in _coords_of(campaign)}
    ds = xr.Dataset(data, coords=_coordinates(coords, renamed, axis_of))
    ds = ds.assign(replica_variables(ds))
    ds = _finish_dataset(ds, campaign, renamed, axis_of, runs)
    ds.attrs["results_recomputed"] = int(recompute)
    return ds


class _RunColumns:
    """The per-run variables (run id, state, strain, flags, derived control parameters)
    over the campaign grid, filled by :func:`_read_runs`."""

    def __init__(self, shape: tuple[int, ...]):
        self.shape = shape
        self.run_id = np.full(shape, "", dtype=object)
        self.state = np.full(shape, "excluded", dtype=object)
        self.strain = np.full(shape, np.nan)
        self.localized = np.full(shape, np.nan)
        self.drifting = np.full(shape, np.nan)
        self.ordered = np.full(shape, np.nan)
        self.transient = np.full(shape, np.nan)
        self.n_samples = np.full(shape, np.nan)
        self.wall = np.full(shape, np.nan)
        self.vi = np.full(shape, np.nan)
        self.derived: dict[str, np.ndarray] = {}
        self.engines: set[str] = set()
        self.n_done = 0

    def variables(self, dims: tuple[str, ...]) -> dict[str, xr.DataArray]:
        return {
            "run_id": xr.DataArray(self.run_id.astype(str), dims=dims,
                                   attrs={"long_name": "run id"}),
            "state": xr.DataArray(self.state.astype(str), dims=dims, attrs={
                "long_name": "run state (pending/running/done/failed/localized/excluded)"}),
            "strain": xr.DataArray(self.strain, dims=dims,
                                   attrs={"long_name": "strain done", "units": "1"}),
            "localized": xr.DataArray(self.localized, dims=dims, attrs={
                "long_name": "flow localized (<Delta>_t > 0.05, SPEC 1.8): 1 yes, 0 no, NaN unknown",
                "units": "1"}),
            "drifting": xr.DataArray(self.drifting, dims=dims, attrs={
                "long_name": "steady window still drifts in mu or Phi (first vs last third, "
                             "issue 27): 1 yes, 0 no, NaN unknown", "units": "1"}),
            "ordered": xr.DataArray(self.ordered, dims=dims, attrs={
                "long_name": "packing ordered: steady-window mean bond order Q6 > 0.15 "
                             "(measure/order.py): 1 yes, 0 no, NaN unknown", "units": "1"}),
            "transient_strain": xr.DataArray(self.transient, dims=dims, attrs={
                "long_name": "strain discarded as transient", "units": "1"}),
            "n_samples": xr.DataArray(self.n_samples, dims=dims, attrs={
                "long_name": "samples in the steady-state average", "units": "1"}),
            "wall_time": xr.DataArray(self.wall, dims=dims,
                                      attrs={"long_name": "wall time", "units": "s"}),
        }

    def derived_variables(self, dims: tuple[str, ...], taken) -> dict[str, xr.DataArray]:
        out = {}
        for name, arr in self.derived.items():
            if name in taken:  # an axis or a measured variable of that name wins
                continue
            long_name, units = DERIVED_VARIABLES.get(name, (name.replace("_", " "), "1"))
            out[name] = xr.DataArray(arr, dims=dims, attrs={"long_name": long_name, "units": units})
        return out


def _recomputed(run_dir: Path, result: dict) -> dict:
    """``result`` with the parts :func:`~wetshear.statistics.steady.summarize` writes redone
    from the run's stored samples (unchanged when it has none)."""
    from wetshear.execution.store import RunStore
    from wetshear.statistics.steady import summarize

    store = RunStore(run_dir)
    ts = store.timeseries()
    if not ts or len(ts.get("strain", ())) == 0:
        return result
    return {**result, **summarize(ts, store.microstructure() or None)}


def _read_runs(campaign: Campaign, coords: dict[str, np.ndarray], b: _Builder,
               recompute: bool = False) -> _RunColumns:
    """Read every run folder into ``b`` (its averaged values) and the per-run columns
    (``recompute``: the results re-analysed from the stored samples, :func:`merge_campaign`)."""
    cols = _RunColumns(b.shape)
    for run in campaign.runs:
        try:
            pos = _position(coords, run)
        except KeyError as exc:
            log.warning("run %s has axis value %r outside the campaign axes; skipped",
                        run.run_id, exc.args[0])
            continue
        cols.engines.add(run.engine)
        info = read_run(campaign.run_dir(run))
        cols.run_id[pos] = run.run_id
        cols.state[pos] = info["state"]
        cols.strain[pos] = info["strain"]
        cols.wall[pos] = info["wall_time"]
        # eta/eta0 = mu*/Vi holds only when sigma_22 = P is imposed (pressure control)
        if run.params.get("control", "pressure") == "pressure":
            cols.vi[pos] = _as_float(run.params.get("Vi", run.axes.get("Vi")))
        result = info["result"]
        if recompute and result is not None:
            result = _recomputed(campaign.run_dir(run), result)
        for name, value in _derived_of(run, result).items():
            cols.derived.setdefault(name, np.full(b.shape, np.nan))[pos] = _as_float(value)
        if result is None:
            continue
        cols.n_done += 1
        if not math.isfinite(cols.strain[pos]):
            cols.strain[pos] = _as_float(result.get("strain"))
        loc = bool(result.get("localized", False)) or info["state"] == "localized"
        cols.localized[pos] = float(loc)
        steady = result.get("steady") or {}
        drift = [v for v in (steady.get("drift") or {}).values() if v is not None]
        if drift:  # older results (no drift test) stay NaN
            cols.drifting[pos] = float(any(drift))
        if result.get("ordered") is not None:  # older results (no Q6) stay NaN
            cols.ordered[pos] = float(bool(result["ordered"]))
        cols.transient[pos] = _as_float(steady.get("transient_strain"))
        cols.n_samples[pos] = _as_float(steady.get("n_samples"))
        b.add_result(pos, result)
    return cols


def _derive_eta_r(b: _Builder, vi: np.ndarray) -> None:
    """Suspensions: eta/eta0 = sigma_12/(eta0 gamma_dot) = mu*/Vi in units eta0 = P = 1
    (T1.67), when the engine does not give it."""
    if "eta_r" not in b.scalars and "mu" in b.scalars and np.isfinite(vi).any():
        b.scalars["eta_r"] = b.scalars["mu"] / vi
        b.scalars["eta_r_err"] = b.scalars.get("mu_err", np.full(b.shape, np.nan)) / vi
        b.attrs["eta_r"] = {"long_name": STABLE_VARIABLES["eta_r"][0] + " (derived at merge)",
                            "units": "1"}


def _rename_measured_axes(b: _Builder, coords: dict[str, np.ndarray]) -> dict[str, str]:
    """An axis named like a measured variable (the friction coefficient `mu` versus mu*,
    the imposed `Phi` of fixed-volume runs versus the measured Phi) becomes the dimension
    `<axis>_param`: the stable variable names always mean the measured quantities."""
    measured = set(b.scalars) | set(STABLE_VARIABLES) | set(b.micro) | set(RUN_VARIABLES)
    renamed = {a: f"{a}_param" for a in coords if a in measured}
    b.dims = tuple(renamed.get(d, d) for d in b.dims)
    return renamed


def _scalar_variables(b: _Builder) -> dict[str, xr.DataArray]:
    """Every averaged scalar with ``_err`` / ``_plateau``, and the stable names
    (:data:`STABLE_VARIABLES`, NaN when no run provides them)."""
    data: dict[str, xr.DataArray] = {}
    names = list(b.scalars)
    for name in STABLE_VARIABLES:
        if name not in b.scalars:
            names.append(name)
            names.append(f"{name}_err")
    for name in names:
        arr = b.scalars.get(name, np.full(b.shape, np.nan))
        attrs = dict(b.attrs.get(name, {}))
        base = name.removesuffix("_err").removesuffix("_plateau")
        default_long, default_units = STABLE_VARIABLES.get(base, (base.replace("_", " "), "1"))
        base_attrs = b.attrs.get(base, {})
        if name.endswith("_err"):
            attrs = {"long_name": f"blocking error of {base_attrs.get('long_name', default_long)}",
                     "units": base_attrs.get("units", default_units)}
        elif name.endswith("_plateau") and base in b.scalars:
            attrs = {"long_name": f"blocking plateau reached for {base} (1 yes, 0 no)", "units": "1"}
        else:
            attrs.setdefault("long_name", default_long)
            attrs.setdefault("units", default_units)
        data[name] = xr.DataArray(arr, dims=b.dims, attrs=attrs)
    return data


COORD_ATTRS = {
    "I": {"long_name": "inertial number I (T1.37)", "units": "1"},
    "Pstar": {"long_name": "reduced pressure P* = P a^2/F0 (T1.38); inf = dry", "units": "1"},
    "V": {"long_name": "meniscus volume V/a^3", "units": "1"},
    "Vi": {"long_name": "viscous number eta0 gamma_dot / P (T1.66)", "units": "1"},
    "seed": {"long_name": "random seed of the initial packing", "units": "1"},
}


def _coordinates(coords: dict[str, np.ndarray], renamed: dict[str, str],
                 axis_of: dict[str, str]) -> dict[str, xr.DataArray]:
    """The axis coordinates with their attributes (``campaign_axis`` on each)."""
    coord_attrs = {k: dict(v) for k, v in COORD_ATTRS.items()}
    for axis, dim in renamed.items():
        coord_attrs[dim] = {"long_name": f"campaign axis '{axis}' (engine parameter {axis})", "units": "1"}
    for dim, axis in axis_of.items():
        attrs = coord_attrs.setdefault(dim, {"long_name": f"campaign axis '{axis}'"})
        if coords[dim].dtype.kind in "fiu":
            attrs.setdefault("units", "1")
        if dim != "seed":
            attrs["campaign_axis"] = axis
    return {k: xr.DataArray(v, dims=(k,), attrs=coord_attrs.get(k, {"units": "1"}))
            for k, v in coords.items()}


def _finish_dataset(ds: xr.Dataset, campaign: Campaign, renamed: dict[str, str],
                    axis_of: dict[str, str], runs: _RunColumns) -> xr.Dataset:
    """Global attributes, provenance and the CF layout."""
    ds.attrs["renamed_axes"] = json.dumps(renamed)
    ds.attrs["campaign_axes"] = json.dumps({cf_name(d): a for d, a in axis_of.items() if d != "seed"})
    engine = campaign.engine or (sorted(runs.engines)[0] if runs.engines else "")
    ds.attrs.update({
        "title": f"wetshear campaign {campaign.name}",
        "campaign": campaign.name,
        "campaign_file": str(campaign.path),
        "engine": engine,

        "sign_convention": "compressive stresses positive; 1 = flow, 2 = gradient, 3 = vorticity",
        "n_runs": len(campaign.runs),
        "n_results": runs.n_done,
        "campaign_json": dumps_strict(campaign.raw),
    })
    prov = provenance()
    ds.attrs.update({f"provenance_{k}": str(v) for k, v in prov.items()})
    unit_system = ("a = m = P = 1 (grain diameter, grain mass, imposed sigma_22)"
                   if engine == "dem" else "a = eta0 = P = 1 (grain diameter, fluid viscosity, "
                   "imposed sigma_22)")
    ds.attrs["source"] = f"wetshear {prov.get('wetshear_version', '')} ({engine} engine)"
    return apply_cf(ds, unit_system=unit_system,
                    history=f"{prov.get('time_utc', '')} wetshear merge {campaign.path}")


def _derived_of(run: RunSpec, result: dict | None) -> dict[str, Any]:
    """The run's derived control parameters: result.json's ``derived`` or, for results
    written before it existed and for unfinished runs, the engine's ``params.derived()``."""
    if result and result.get("derived"):
        return result["derived"]
    try:
        from wetshear.engine import get_engine

        params = get_engine(run.engine).load_params_model().model_validate(run.params)
    except Exception:  # an unknown engine or parameters this version cannot read
        return {}
    derived = getattr(params, "derived", None)
    return derived() if callable(derived) else {}


def write_dataset(ds: xr.Dataset, path: Path) -> Path:
    """Write ``ds`` to ``path`` (netCDF4) atomically (:func:`wetshear.atomic.atomic_path`:
    temporary file in the same folder, fsync, ``os.replace``, fsync of the folder) — a
    reader never sees a half-written dataset."""
    path = Path(path)
    out = labels_to_auxiliary(encode_state(ds))
    with atomic_path(path) as tmp:
        out.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=netcdf_encoding(out))
    return path


def open_dataset(path: Path) -> xr.Dataset:
    """Read a merged dataset fully into memory (the file is closed afterwards, so a later
    merge may replace it)."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        return auxiliary_to_labels(decode_state(ds.load()))
