"""Cluster sizes and <S>_m (T2.28) on hand-made bond graphs with ages; age statistics."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.measure.ages import AGE_EDGES, bond_age, fit_exponential_tail
from wetshear.measure.clusters import LOG_SIZE_EDGES, Clusters, mass_averaged_size, size_histogram

# chain 0-1-2 (strain ages 1 and 3), pair 3-4 (age 0.3), grain 5 alone, chain 6-7 (6.0)
I = np.array([0, 1, 3, 6])
J = np.array([1, 2, 4, 7])
AGE = np.array([1.0, 3.0, 0.3, 6.0])


def test_cluster_sizes_follow_the_minimum_age():
    cl = Clusters(tau_cl=(0.25, 0.5, 2.0, 5.0, 10.0)).compute_graph(8, I, J, AGE)
    sizes = [sorted(s.tolist()) for s in cl.sizes]
    assert sizes[0] == [1, 2, 2, 3]          # every bond lasts >= 0.25
    assert sizes[1] == [1, 1, 1, 2, 3]       # 3-4 is too young
    assert sizes[2] == [1, 1, 1, 1, 2, 2]    # only 1-2 and 6-7
    assert sizes[3] == [1, 1, 1, 1, 1, 1, 2]
    assert sizes[4] == [1] * 8
    np.testing.assert_allclose(cl.mass_averaged_size,
                               [(9 + 4 + 4 + 1) / 8, (9 + 4 + 3) / 8, (4 + 4 + 4) / 8,
                                (4 + 6) / 8, 1.0])


def test_size_histogram_uses_quarter_decades():
    cl = Clusters(tau_cl=(0.25,)).compute_graph(8, I, J, AGE)
    h = cl.size_histogram[0]
    assert h.shape == (20,)
    assert h[0] == 1  # size 1: log10 S = 0 in (-1/4, 0]
    assert h[2] == 3  # sizes 2, 2, 3: log10 S in (1/4, 1/2]
    assert h.sum() == 4


def test_size_bins_are_closed_on_the_right_as_the_study_bins_them():
    # bin n holds n/4 < log10 S <= (n + 1)/4: S = 10, 100, 1000 close their bins
    edges = LOG_SIZE_EDGES
    h = size_histogram(np.array([10, 11, 100, 101, 1000, 1001]))
    where = {float(edges[k + 1]): int(v) for k, v in enumerate(h) if v}
    assert where == {1.0: 1, 1.25: 1, 2.0: 1, 2.25: 1, 3.0: 1, 3.25: 1}


def test_mass_averaged_size_of_one_giant_cluster_is_its_size():
    assert mass_averaged_size(np.array([50])) == 50.0


def test_bond_age_prefers_the_bridge_age():
    class P:
        contact = np.array([True, True, False])
        bridge = np.array([True, False, True])
        contact_age = np.array([1.0, 2.0, np.nan])
        bridge_age = np.array([5.0, np.nan, 4.0])
    np.testing.assert_array_equal(bond_age(P), [5.0, 2.0, 4.0])


def test_exponential_tail_fit_recovers_the_decay_strain():
    x = 0.5 * (AGE_EDGES[1:] + AGE_EDGES[:-1])
    counts = np.random.default_rng(0).poisson(1e4 * np.exp(-x / 1.3))
    r = fit_exponential_tail(counts)
    assert r["tau"] == pytest.approx(1.3, abs=3 * r["tau_err"])
    assert r["tau_err"] < 0.05
