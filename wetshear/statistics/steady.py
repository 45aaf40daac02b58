"""Steady state of one run: transient detection, time averages, blocking error bars and the
localization flag (SPEC §1.8–1.9). :func:`summarize` produces the ``steady``, ``values``,
``localized`` and ``microstructure`` entries of ``result.json`` (docs/architecture.md).

Transient detection (documented method, stored as ``steady.method``)
---------------------------------------------------------------------
MSER-5 (marginal standard error rule, White 1997; Franklin & White 2008) on each key state
variable (``mu`` — i.e. |sigma_12|/sigma_22 — and ``Phi``, those present): the series is cut
into batches of 5 samples, batch means y_1..y_b; the truncation d minimizes
``MSER(d) = sum_{i>d} (y_i - mean_{>d} y)^2 / (b - d)^2`` over d <= b/2. The transient
ends at the latest truncation over the key variables. When the minimum sits at the b/2
bound, the series has not clearly settled: the cut is kept but ``plateau_reached`` is
False.

Averages and errors
-------------------
Every scalar column except strain and time is averaged over the steady window; ``mu`` is
the average of the instantaneous ratio (T1.45, 2.11), never a ratio of averages. Errors are
Flyvbjerg–Petersen blocking errors (:mod:`wetshear.statistics.blocking`) with a per-column
``plateau`` flag. ``steady.plateau_reached`` = a settled transient and a plateau for every
key variable.

Age statistics: ``contact_age_decay`` / ``bridge_age_decay`` are exponential fits
(:func:`wetshear.measure.ages.fit_exponential_tail`, ages > 0.5 strain) of the mean
steady-state age histograms; their ``plateau`` is None (a fit error, not a blocking one).

Drift (a window that still moves)
----------------------------------
A plateau of the blocking curve does not prove a stationary mean: a slow variable (``Phi``
follows L2) can still trend through the window. :func:`drift_test` compares the mean of
the first third of the steady window with that of the last third, each with its own
blocking error: the column drifts when ``|m_first - m_last| > DRIFT_Z * sqrt(e_first**2 +
e_last**2)`` (``DRIFT_Z = 2``). Thirds rather than halves: the two parts are separated by
the middle third (nearly independent even for a slow variable) and a linear trend moves
their means apart by 2/3 of its span (halves: 1/2), at errors sqrt(3) rather than sqrt(2)
times the window's, a slightly more powerful test. With fewer than ``DRIFT_MIN_SAMPLES``
samples per third the test gives no verdict (None). Measured false-alarm rate on
stationary AR(1) series (tests/statistics/test_steady.py): ~5 % per column when the
thirds' bars reach a blocking plateau (as for a two-sided 2-sigma test); higher (15-35 %)
when the correlation time is a sizeable share of a third, where the thirds' bars are
themselves too small, so a flagged run there may only be too short. The columns tested
are :data:`DRIFT_COLUMNS` present in the time series: ``mu``, ``Phi`` and, for the
suspension engine, ``eta_r``. Stored per column as ``steady.drift`` {column: bool|None}
with the numbers in ``steady.drift_test``; ``drifting`` = any tested column drifts.

Localization (T2.9): ``Delta_mean`` = <Delta>_t over the window, from the ``Delta_loc``
column or else from the ``velocity_profile`` microstructure samples; ``localized`` =
``Delta_mean > 0.05``.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from wetshear.measure.catalog import describe, describe_microstructure
from wetshear.measure.order import ORDERED_Q6
from wetshear.measure.sampling import microstructure_coords
from wetshear.statistics.blocking import blocking, blocking_columns

KEY_COLUMNS = ("mu", "Phi")
#: columns the drift test checks, those present: the key columns and the suspension
#: engine's relative viscosity eta_r = -sigma_12/(eta0 gamma_dot) (its time series has it,
#: the dem engine's does not). At fixed volume (``control: rate``) Phi is imposed and mu*
#: = |sigma_12|/sigma_22 has a near-zero denominator, so eta_r is the observable that can
#: trend; under pressure control it is a separate series too (sigma_12 over the imposed
#: rate, not over the fluctuating sigma_22 of mu*).
DRIFT_COLUMNS = KEY_COLUMNS + ("eta_r",)
MSER_BATCH = 5
LOCALIZATION_THRESHOLD = 0.05
#: drift test (module docstring): significance of first third vs last third of the window
DRIFT_Z = 2.0
#: fewest samples per third for a drift verdict
DRIFT_MIN_SAMPLES = 32
# Bookkeeping columns whose time average means nothing ("Delta" / "image_shift": the
# Lees–Edwards image shift of the DEM engine, not the localization index Delta_loc).
NOT_AVERAGED = ("strain", "time", "step", "steps", "Delta", "image_shift")
METHOD = (f"MSER-{MSER_BATCH} on {'/'.join(KEY_COLUMNS)} (latest cut); "
          "Flyvbjerg-Petersen blocking, plateau: Wolff/Lee optimal block with >= 16 blocks "
          "and no significant rise above it")


def mser_truncation(x: np.ndarray, batch: int = MSER_BATCH) -> tuple[int, bool]:
    """MSER-``batch`` truncation point of a series (module docstring).

    Parameters
    ----------
    x : (n,) float

    Returns
    -------
    (index, settled) : the first sample of the steady part, and False if the minimum lies
    at the allowed bound (half the series) or the series is too short (< 4 batches).
    """
    x = np.asarray(x, float)
    b = len(x) // batch
    if b < 4:
        return 0, False
    y = x[: b * batch].reshape(b, batch).mean(axis=1)
    # Suffix sums give MSER(d) for every d in O(b).
    rs1 = np.cumsum(y[::-1])[::-1]
    rs2 = np.cumsum((y**2)[::-1])[::-1]
    m = b - np.arange(b)
    sse = rs2 - rs1**2 / m
    mser = sse / m**2
    dmax = b // 2
    d = int(np.argmin(mser[: dmax + 1]))
    settled = d < dmax
    return d * batch, settled


def detect_transient(timeseries: dict[str, np.ndarray], *, strain_key: str = "strain",
                     columns=KEY_COLUMNS) -> dict:
    """End of the transient: dict with ``index`` (first steady sample), ``strain``,
    ``settled`` (bool) and ``per_column`` {column: index}."""
    n = len(np.asarray(timeseries[strain_key]))
    per, settled = {}, True
    for c in columns:
        if c in timeseries:
            x = np.asarray(timeseries[c], float)
            ok = np.isfinite(x)
            if not ok.all():  # MSER needs a contiguous series: fill gaps with the mean
                x = np.where(ok, x, np.nanmean(x) if ok.any() else 0.0)
            i, s = mser_truncation(x)
            per[c] = i
            settled &= s
    if not per:
        per = {}
        i = 0
        settled = False
    index = max(per.values(), default=0)
    strain = np.asarray(timeseries[strain_key], float)
    return {"index": int(index), "strain": float(strain[index]) if n else float("nan"),
            "settled": bool(settled and n > 0), "per_column": per}


def drift_test(x: np.ndarray, *, z: float = DRIFT_Z,
               min_samples: int = DRIFT_MIN_SAMPLES) -> dict:
    """First third against last third of a steady-window series (module docstring).

    Parameters
    ----------
    x : (n,) float
        The series over the steady window (NaNs dropped).

    Returns
    -------
    dict (JSON-able) with ``drifting`` (bool, None when a third has fewer than
    ``min_samples`` samples), ``first``, ``last`` (means), ``err`` (their combined blocking
    error sqrt(e1^2 + e2^2)) and ``z`` (|first - last| / err).
    """
    x = np.asarray(x, float)
    x = x[np.isfinite(x)]
    k = len(x) // 3
    if k < min_samples:
        return {"drifting": None, "first": None, "last": None, "err": None, "z": None}
    a, b = blocking(x[:k]), blocking(x[-k:])
    err = math.hypot(a.err, b.err)
    diff = abs(a.mean - b.mean)
    if err > 0:
        score = diff / err
    else:
        score = 0.0 if diff == 0 else math.inf
    return {"drifting": bool(score > z), "first": _num(a.mean), "last": _num(b.mean),
            "err": _num(err), "z": _num(score)}


def window_drift(timeseries: dict[str, np.ndarray], start: int, columns=DRIFT_COLUMNS) -> dict:
    """:func:`drift_test` of each of ``columns`` present (:data:`DRIFT_COLUMNS`: mu, Phi and,
    for the suspension engine, eta_r), over the samples from ``start``."""
    return {c: drift_test(np.asarray(timeseries[c], float)[start:])
            for c in columns if c in timeseries}


def _num(v):
    """JSON-able float (NaN/inf -> None)."""
    v = float(v)
    return v if math.isfinite(v) else None


def _scalar_columns(timeseries, n):
    for k, v in timeseries.items():
        if k in NOT_AVERAGED:
            continue
        a = np.asarray(v)
        if a.ndim == 1 and len(a) == n and np.issubdtype(a.dtype, np.number):
            yield k, a.astype(float)


def summarize(timeseries: dict[str, np.ndarray],
              microstructure: dict[str, np.ndarray] | None = None, *,
              strain_key: str = "strain") -> dict:
    """Steady-state summary of one run (the ``result.json`` entries of docs/architecture.md).

    Parameters
    ----------
    timeseries : {column: (n,) array}
        Scalar samples in strain order; must contain ``strain_key``.
    microstructure : {name: (n_micro, ...) array} or None
        Microstructure samples stacked along a leading sample axis; a ``strain`` (and
        ``time``) entry of shape (n_micro,) selects the samples past the transient (all
        samples are used without it). Coordinates of known arrays come from
        :func:`wetshear.measure.sampling.microstructure_coords`.

    Returns
    -------
    dict (JSON-able: NaN -> None) with keys ``steady``, ``values``, ``localized``,
    ``drifting``, ``microstructure``.
    """
    strain = np.asarray(timeseries.get(strain_key, []), float)
    n = len(strain)
    tr = detect_transient(timeseries, strain_key=strain_key) if n else \
        {"index": 0, "strain": float("nan"), "settled": False, "per_column": {}}
    i0 = tr["index"]
    values = {}
    for k, a in _scalar_columns(timeseries, n):
        r = blocking(a[i0:])
        units, long_name = describe(k)
        values[k] = {"mean": _num(r.mean), "err": _num(r.err), "plateau": bool(r.plateau),
                     "units": units, "long_name": long_name}

    micro_out, delta_series = {}, None
    if "Delta_loc" in timeseries:
        delta_series = np.asarray(timeseries["Delta_loc"], float)[i0:]
    if microstructure:
        micro_out, delta_micro = _summarize_microstructure(microstructure, tr["strain"])
        if delta_series is None:
            delta_series = delta_micro
    if delta_series is not None and np.isfinite(delta_series).any():
        r = blocking(delta_series)
        units, long_name = describe("Delta_mean")
        values["Delta_mean"] = {"mean": _num(r.mean), "err": _num(r.err),
                                "plateau": bool(r.plateau), "units": units,
                                "long_name": long_name}
        from wetshear.measure.localization import band_thickness

        units, long_name = describe("H_over_L2")
        values["H_over_L2"] = {"mean": _num(band_thickness(r.mean)), "err": None,
                               "plateau": bool(r.plateau), "units": units,
                               "long_name": long_name}
        localized = bool(r.mean > LOCALIZATION_THRESHOLD)
    else:
        localized = False

    if microstructure:
        values.update(_age_fits(micro_out))

    drift = window_drift(timeseries, i0) if n else {}
    keys_plateau = all(values[c]["plateau"] for c in KEY_COLUMNS if c in values)
    steady = {
        "transient_strain": _num(tr["strain"]),
        "method": METHOD,
        "n_samples": int(n - i0),
        "window": [_num(strain[i0]) if n else None, _num(strain[-1]) if n else None],
        "plateau_reached": bool(tr["settled"] and keys_plateau and n > 0),
        "transient_per_column": {c: _num(strain[i]) for c, i in tr["per_column"].items()},
        "drift": {c: d["drifting"] for c, d in drift.items()},
        "drift_test": drift,
    }
    q6 = (micro_out.get("Q6") or {}).get("mean")
    ordered = bool(q6 > ORDERED_Q6) if q6 is not None and math.isfinite(q6) else None
    return {"steady": steady, "values": values, "localized": localized,
            "drifting": any(d["drifting"] for d in drift.values()), "ordered": ordered,
            "microstructure": micro_out}


def _summarize_microstructure(micro: dict[str, np.ndarray], transient_strain):
    coords_all = microstructure_coords()
    strain = micro.get("strain")
    arrays = {k: np.asarray(v) for k, v in micro.items() if k not in NOT_AVERAGED}
    n = len(next(iter(arrays.values()))) if arrays else 0
    sel = np.arange(n)
    if strain is not None and transient_strain is not None and np.isfinite(transient_strain):
        s = np.asarray(strain, float)
        keep = np.flatnonzero(s >= transient_strain)
        sel = keep if len(keep) else sel
    out, delta = {}, None
    for k, a in arrays.items():
        if a.ndim == 0 or len(a) != n or not np.issubdtype(a.dtype, np.number):
            continue
        x = a[sel].astype(float)
        shape = x.shape[1:]
        flat = x.reshape(len(x), -1)
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            # all-NaN elements (e.g. the distant-bridge histograms of a dry run) stay NaN
            warnings.simplefilter("ignore", category=RuntimeWarning)
            mean = np.nanmean(flat, axis=0) if len(flat) else np.full(flat.shape[1], np.nan)
        err = None
        if len(flat) >= 2:
            # blocking per element over the samples; elements with NaNs get no error
            e = np.full(flat.shape[1], np.nan)
            ok = np.isfinite(flat).all(axis=0)
            if ok.any():
                e[ok] = blocking_columns(flat[:, ok])[1]
            err = e.reshape(shape)
        mean = mean.reshape(shape)
        units, long_name = describe_microstructure(k)
        out[k] = {"mean": _jsonable(mean), "err": None if err is None else _jsonable(err),
                  "units": units, "long_name": long_name,
                  "coords": {d: _jsonable(np.asarray(c)) for d, c in coords_all.get(k, {}).items()}}
        if k == "velocity_profile":
            from wetshear.measure.localization import localization_index

            delta = np.atleast_1d(localization_index(x))
    return out, delta


def _age_fits(micro_out: dict) -> dict:
    """Exponential decay strains of the steady-state age histograms (SPEC §1.8: fits for
    tau gamma_dot > 0.5, done here on the accumulated histograms, not per sample)."""
    from wetshear.measure.ages import AGE_EDGES, fit_exponential_tail

    out = {}
    for kind in ("contact", "bridge"):
        h = micro_out.get(f"{kind}_age_hist")
        if not h or not isinstance(h.get("mean"), list) or len(h["mean"]) != len(AGE_EDGES) - 1:
            continue
        counts = np.array([0.0 if v is None else v for v in h["mean"]])
        r = fit_exponential_tail(counts)
        out[f"{kind}_age_decay"] = {
            "mean": _num(r["tau"]), "err": _num(r["tau_err"]), "plateau": None, "units": "1",
            "long_name": f"decay strain of the {kind} age distribution (fit for ages > 0.5)"}
    return out


def _jsonable(a: np.ndarray):
    a = np.asarray(a, float)
    if a.ndim == 0:
        return _num(a)
    return [_jsonable(v) for v in a] if a.ndim > 1 else [_num(v) for v in a]


#: ``stop.rel_error`` confirmation: the target must also hold on the window shortened by
#: this factor (the window grown by 25 % since that earlier check).
STOP_CONFIRM_GROWTH = 1.25


def relative_error_reached(timeseries: dict[str, np.ndarray], column: str = "mu",
                           target: float = 0.01, min_strain: float | None = None, *,
                           strain_key: str = "strain",
                           confirm_growth: float | None = STOP_CONFIRM_GROWTH,
                           check_drift: bool = True) -> bool:
    """Campaign ``stop.rel_error``: True when, past the detected transient, the blocking
    error of the average of ``column`` is below ``target * |mean|`` on a plateau, both now
    and on the steady window as it stood ``confirm_growth`` times shorter, and no key
    column drifts.

    Requires a settled transient (MSER minimum inside the allowed range), a blocking
    plateau (an unconverged bar never stops a run) and, if given, a total strain of at least
    ``min_strain``.

    Why the confirmation (issue 27, item 4): the estimated error fluctuates about its
    1/sqrt(strain) trend, and stopping at its *first* dip below the target selects runs
    whose bar happens to be small (a "lucky dip": the reported bar is then too small and
    the run too short). Requiring the target also on the window 1/``confirm_growth`` as
    long (the same transient cut, the samples up to ``t0 + (t - t0)/confirm_growth``; 1.25:
    the window grew by 25 % since) asks for two estimates that share only 80 % of their
    samples, so a dip of one does not stop the run, and the rule stays a function of the
    samples alone (the same verdict after a resume or at another checkpoint grid). With
    ``check_drift`` every :data:`DRIFT_COLUMNS` column present (mu, Phi, the suspension
    engine's eta_r) must also pass :func:`drift_test` (a trending
    window has no honest bar however small it looks); a too-short window (no verdict)
    does not stop. ``confirm_growth=None, check_drift=False`` is the old first-dip rule.
    """
    strain = np.asarray(timeseries.get(strain_key, []), float)
    if len(strain) == 0 or column not in timeseries:
        return False
    if min_strain is not None and strain[-1] < min_strain:
        return False
    tr = detect_transient(timeseries, strain_key=strain_key)
    if not tr["settled"]:
        return False
    i0 = tr["index"]
    x = np.asarray(timeseries[column], float)

    def reached(end: int) -> bool:
        r = blocking(x[i0:end])
        return bool(r.plateau and np.isfinite(r.err) and r.err < target * abs(r.mean))

    if not reached(len(x)):
        return False
    if confirm_growth is not None and confirm_growth > 1.0:
        t0 = strain[i0]
        earlier = t0 + (strain[-1] - t0) / confirm_growth
        end = int(np.searchsorted(strain, earlier, side="right"))
        if end - i0 < 2 or not reached(end):
            return False
    if check_drift:
        drift = window_drift(timeseries, i0)
        if any(d["drifting"] is not False for d in drift.values()):
            return False
    return True
