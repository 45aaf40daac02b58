"""Replica-combined values (issue 27, item 3): mean over seeds, max(propagated,
between-replica) error, count; merged into the dataset and fitted."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from wetshear.analysis.fits import fit_rate_laws
from wetshear.analysis.merge import merge_campaign
from wetshear.analysis.replicas import combine_replicas, combined_for_fits

from .test_fits import I_GRID, PSTAR
from .test_merge_helpers import make_campaign, write_run


def test_error_is_the_larger_of_propagated_and_between_replica():
    x = xr.DataArray([[1.0, 1.2, 0.8], [1.0, 1.001, 0.999]], dims=("I", "seed"))
    e = xr.DataArray([[0.01] * 3, [0.05] * 3], dims=("I", "seed"))
    m, err, n = combine_replicas(x, e)
    np.testing.assert_allclose(m, [1.0, 1.0])
    np.testing.assert_allclose(n, [3, 3])
    assert err[0] == pytest.approx(0.2 / np.sqrt(3))  # scatter wins: bars too small
    assert err[1] == pytest.approx(0.05 / np.sqrt(3))  # propagated wins: lucky scatter


def test_missing_replicas_and_a_single_one():
    x = xr.DataArray([[1.0, np.nan, 3.0], [2.0, np.nan, np.nan], [np.nan] * 3], dims=("I", "seed"))
    e = xr.full_like(x, 0.1)
    m, err, n = combine_replicas(x, e)
    np.testing.assert_allclose(n, [2, 1, 0])
    assert m[0] == 2.0 and m[1] == 2.0 and np.isnan(m[2])
    assert err[0] == pytest.approx(np.sqrt(2) / np.sqrt(2))  # std 1.414 / sqrt 2
    assert err[1] == pytest.approx(0.1) and np.isnan(err[2])


def test_merge_writes_combined_variables_without_localized_runs(tmp_path):
    c = make_campaign(tmp_path, {"I": [0.1], "Pstar": [0.1]}, seeds=(1, 2, 3))
    write_run(c, c.runs[0], {"mu": (0.8, 0.01)})
    write_run(c, c.runs[1], {"mu": (0.7, 0.01)})
    write_run(c, c.runs[2], {"mu": (5.0, 0.01)}, localized=True)
    ds = merge_campaign(c)
    assert ds["mu_rep"].item() == pytest.approx(0.75)
    assert ds["mu_rep_n"].item() == 2
    assert ds["mu_rep_err"].item() == pytest.approx(np.std([0.8, 0.7], ddof=1) / np.sqrt(2))
    assert "seed" not in ds["mu_rep"].dims


def test_combined_variables_keep_values_without_a_plateau_as_the_fits_do(tmp_path):
    from wetshear.statistics.selection import exclusions

    c = make_campaign(tmp_path, {"I": [0.1], "Pstar": [0.1]}, seeds=(1, 2, 3))
    write_run(c, c.runs[0], {"mu": (0.8, 0.01), "Phi": (0.55, 0.001)})
    write_run(c, c.runs[1], {"mu": (0.7, 0.01), "Phi": (0.56, 0.001)})
    write_run(c, c.runs[2], {"mu": (0.75, 0.01), "Phi": (0.57, 0.001)}, no_plateau=("mu",))
    ds = merge_campaign(c)
    assert ds["mu_rep_n"].item() == 3 and ds["mu_rep"].item() == pytest.approx(0.75)
    left_out = exclusions(ds, "mu", include_no_plateau=False)["no_plateau"]
    assert left_out.values.ravel().tolist() == [False, False, True]
    assert "no_plateau" not in exclusions(ds, "mu")
    assert not exclusions(ds, "Phi", include_no_plateau=False)["no_plateau"].any()


def test_fits_with_three_seeds_use_the_combined_points_and_pull_about_one():
    """Each seed's bar is 3x too small: the fit on the combined points (between-replica
    errors) has chi2_red ~ 1 and one point per I."""
    rng = np.random.default_rng(11)
    mu0, c, alpha = 0.4, 0.9, 0.85
    true_sd, bar = 0.009, 0.003
    mu = mu0 + c * I_GRID[:, None, None] ** alpha + rng.normal(0, true_sd, (len(I_GRID), 1, 3))
    mu = np.broadcast_to(mu, (len(I_GRID), len(PSTAR), 3)).copy()
    dims = ("I", "Pstar", "seed")
    ds = xr.Dataset({"mu": (dims, mu), "mu_err": (dims, np.full(mu.shape, bar)),
                     "Phi": (dims, np.full(mu.shape, 0.56)),
                     "Phi_err": (dims, np.full(mu.shape, 0.001))},
                    coords={"I": I_GRID, "Pstar": PSTAR, "seed": [1, 2, 3]})
    comb = combined_for_fits(ds)
    assert comb.sizes["seed"] == 1 and comb.attrs["replicas_combined"] == 3
    fits = fit_rate_laws(ds)
    assert fits["n_points"].sel(param="mu0").values[0] == len(I_GRID)
    chi2 = fits["chi2_red"].sel(param="mu0").values[0]
    assert chi2 < 3, chi2
