"""``stop.rel_error`` without the first-dip bias (issue 27, item 4): the target must hold
on the window now and on the window 1/1.25 as long, and no key column may drift."""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from wetshear.statistics.blocking import blocking
from wetshear.statistics.steady import detect_transient, relative_error_reached

OLD = {"confirm_growth": None, "check_drift": False}  # the first-dip rule
PHI_AR, SD, TARGET = 0.95, 0.05, 0.01  # mu = 0.5: the target bar is 0.005


def ar1(n, phi, sd, rng):
    e = sd * np.sqrt(1 - phi**2) * rng.standard_normal(n)
    e[0] = sd * rng.standard_normal()
    return lfilter([1.0], [1.0, -phi], e)


def series(seed, n=12000):
    """mu and Phi relaxing (strain 0.5) onto stationary AR(1) noise, a sample every 0.01;
    mu's true error of the mean over n samples is SD sqrt((1 + a)/(1 - a)/n)."""
    rng = np.random.default_rng(seed)
    strain = np.arange(n) * 0.01
    mu = 0.5 + 0.2 * np.exp(-strain / 0.5) + ar1(n, PHI_AR, SD, rng)
    phi = 0.56 - 0.02 * np.exp(-strain / 0.5) + ar1(n, PHI_AR, 0.002, rng)
    return {"strain": strain, "mu": mu, "Phi": phi}


def first_stop(ts, **rule):
    """Checkpoints every unit strain from stop.min_strain = 5: the first one that stops."""
    for s in range(5, 121):
        sub = {c: v[: s * 100 + 1] for c, v in ts.items()}
        if relative_error_reached(sub, "mu", TARGET, 5.0, **rule):
            i0 = detect_transient(sub)["index"]
            r = blocking(sub["mu"][i0:])
            return s, r.mean, r.err, len(sub["mu"]) - i0
    return None


def true_error(n):
    return SD * np.sqrt((1 + PHI_AR) / (1 - PHI_AR) / n)


def test_old_rule_stops_on_a_lucky_dip_and_the_new_one_does_not():
    ts = series(9)
    s, _, err, n = first_stop(ts, **OLD)
    # the bar that stopped the old rule is below the target while the true one is above it
    assert err < TARGET * 0.5 < true_error(n), (err, true_error(n))
    sub = {c: v[: s * 100 + 1] for c, v in ts.items()}
    assert not relative_error_reached(sub, "mu", TARGET, 5.0)
    later = first_stop(ts)
    assert later is None or later[0] > s


def test_the_new_rule_covers_better_than_the_first_dip_rule():
    """Over 80 replicas: the share of stopped runs whose bar covers the true mean 0.5 (the
    first-dip rule selects small bars), measured 200 replicas: old 0.57, new 0.67, fixed
    length 0.71 (docs/measurements.md)."""
    old, new = [], []
    for seed in range(80):
        ts = series(seed)
        for rule, out in ((OLD, old), ({}, new)):
            stop = first_stop(ts, **rule)
            if stop:
                out.append((stop[0], abs(stop[1] - 0.5) < stop[2]))
    old, new = np.array(old, float), np.array(new, float)
    assert new[:, 1].mean() > old[:, 1].mean() + 0.05, (old[:, 1].mean(), new[:, 1].mean())
    assert new[:, 0].mean() > 1.2 * old[:, 0].mean()


def test_a_drifting_window_never_stops():
    ts = series(3)
    ts["Phi"] = ts["Phi"] - 0.0005 * ts["strain"]  # Phi still moving: a steady trend
    assert first_stop(ts, **OLD) is not None
    assert first_stop(ts) is None
