"""The fits recover known parameters from synthetic data within their reported error bars:
over many noise realizations the pulls (fit - true)/err have unit scatter and chi2_red ~ 1."""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest
import xarray as xr

from wetshear.analysis.fits import (
    fit_campaign,
    fit_mu_pstar,
    fit_mu_rate,
    fit_phi_pstar,
    fit_phi_rate,
    fit_quasistatic,
    fit_rate_laws,
    fit_viscosity_divergence,
    format_table,
    open_fits,
    write_fits,
    yield_locus,
)

I_GRID = np.logspace(-3, -0.25, 8)
PSTAR = np.array([0.436, 1.0, 2.0, 5.0, 10.0, math.inf])
N_REALIZATIONS = 200


def _pull_statistics(fit, truth, make_data, n=N_REALIZATIONS):
    rng = np.random.default_rng(12345)
    pulls, chi2 = [], []
    for _ in range(n):
        r = fit(*make_data(rng))
        assert r.ok, r.message
        pulls.append((r.value - truth) / r.err)
        chi2.append(r.chi2_red)
    return np.array(pulls), np.array(chi2)


def _assert_honest(pulls, chi2):
    # unit scatter of the pulls: 200 samples give the std to ~5%; allow 20% (nonlinearity)
    std = pulls.std(axis=0)
    mean = pulls.mean(axis=0)
    assert np.all((std > 0.8) & (std < 1.2)), std
    assert np.all(np.abs(mean) < 0.3), mean
    # the coverage of the 1-sigma interval is ~68%
    cover = (np.abs(pulls) < 1).mean(axis=0)
    assert np.all((cover > 0.58) & (cover < 0.78)), cover
    assert 0.85 < np.nanmean(chi2) < 1.15


def test_mu_of_I_parameters_recovered_within_error_bars():
    truth = np.array([0.34, 0.9, 0.85])  # mu0, c, alpha
    err = 0.004 * np.ones_like(I_GRID)

    def data(rng):
        return I_GRID, truth[0] + truth[1] * I_GRID ** truth[2] + rng.normal(0, err), err

    _assert_honest(*_pull_statistics(fit_mu_rate, truth, data))


def test_inverse_Phi_of_I_parameters_recovered_within_error_bars():
    truth = np.array([0.60, 0.4, 0.9])  # Phi0, e, nu
    Phi_err = 0.0008 * np.ones_like(I_GRID)

    def data(rng):
        Phi = 1.0 / (1.0 / truth[0] + truth[1] * I_GRID ** truth[2])
        return I_GRID, Phi + rng.normal(0, Phi_err), Phi_err

    _assert_honest(*_pull_statistics(fit_phi_rate, truth, data))


def test_quasistatic_Pstar_laws_use_the_dry_point_as_asymptote():
    truth_mu = np.array([0.34, 0.3, 0.8])  # mu_inf, B, beta
    truth_phi = np.array([0.60, 0.05, 0.6])  # Phi_inf, C, lambda
    err = 0.004 * np.ones_like(PSTAR)

    def data_mu(rng):
        return PSTAR, truth_mu[0] + truth_mu[1] * PSTAR ** -truth_mu[2] + rng.normal(0, err), err

    def data_phi(rng):
        return PSTAR, truth_phi[0] - truth_phi[1] * PSTAR ** -truth_phi[2] + rng.normal(0, err / 4), err / 4

    _assert_honest(*_pull_statistics(fit_mu_pstar, truth_mu, data_mu))
    _assert_honest(*_pull_statistics(fit_phi_pstar, truth_phi, data_phi))


def test_viscosity_divergence_recovered_within_error_bars():
    truth = np.array([1.2, 0.62, 2.0])  # A, Phi_star, alpha_eta
    Phi = np.linspace(0.50, 0.59, 7)
    eta = truth[0] * (1 - Phi / truth[1]) ** -truth[2]

    def data(rng):
        rel = 0.03
        return Phi, np.zeros_like(Phi), eta * np.exp(rng.normal(0, rel, Phi.size)), rel * eta

    _assert_honest(*_pull_statistics(fit_viscosity_divergence, truth, data, n=150))


# -- fit quality: pulls per point, errors scaled by sqrt(chi2_red) (issue 27, item 5) ---------
I_DENSE = np.logspace(-3, -0.25, 16)
MU_TRUTH = np.array([0.34, 0.9, 0.85])


@functools.lru_cache(maxsize=None)
def _mu_fits(scatter_over_bar: float, n=N_REALIZATIONS):
    """Fits of mu(I) on I_DENSE whose points scatter ``scatter_over_bar`` times their bars."""
    rng = np.random.default_rng(2027)
    err = 0.004 * np.ones_like(I_DENSE)
    truth_y = MU_TRUTH[0] + MU_TRUTH[1] * I_DENSE ** MU_TRUTH[2]
    out = []
    for _ in range(n):
        y = truth_y + rng.normal(0, scatter_over_bar * err)
        r = fit_mu_rate(I_DENSE, y, err)
        assert r.ok, r.message
        out.append((y, err, r))
    return out


def test_pulls_are_the_normalized_residuals_with_the_rms_chi2_implies():
    fits = _mu_fits(1.0)
    n, p = I_DENSE.size, 3
    for y, err, r in fits[:5]:  # (y - law(x))/err at the fitted parameters, point by point
        law = r.value[0] + r.value[1] * r.x ** r.value[2]
        np.testing.assert_allclose(r.pull, (y - law) / err, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(r.x, I_DENSE)
        assert r.chi2_red == pytest.approx(r.pull @ r.pull / (n - p))
    pulls = np.concatenate([r.pull for _, _, r in fits])
    rms = math.sqrt(np.mean(pulls**2))
    # residuals of a p-parameter fit: sum of squares ~ chi2(n - p), rms sqrt((n-p)/n) = 0.90;
    # 3200 pulls give the rms to ~1.5 %
    assert rms * math.sqrt(n / (n - p)) == pytest.approx(1.0, abs=0.05), rms
    assert abs(pulls.mean()) < 0.05


def test_errors_are_scaled_by_sqrt_chi2_when_the_bars_are_underestimated_by_2x():
    """Points scattering twice their bars: chi2_red ~ 4, the raw errors cover the truth far
    too rarely; the scaled errors restore the 68 % coverage."""
    fits = _mu_fits(2.0)
    chi2 = np.array([r.chi2_red for _, _, r in fits])
    assert 3.4 < chi2.mean() < 4.6, chi2.mean()
    for _, _, r in fits:
        expected = math.sqrt(r.chi2_red) if r.chi2_red > 1 else 1.0
        assert r.err_scale == pytest.approx(expected)
        np.testing.assert_allclose(r.err, r.err_raw * expected)
        np.testing.assert_allclose(np.diag(r.cov), r.err**2, rtol=1e-10)
    raw = np.array([(r.value - MU_TRUTH) / r.err_raw for _, _, r in fits])
    scaled = np.array([(r.value - MU_TRUTH) / r.err for _, _, r in fits])
    assert np.all(raw.std(axis=0) > 1.6), raw.std(axis=0)  # what the unscaled errors give
    assert np.all((scaled.std(axis=0) > 0.8) & (scaled.std(axis=0) < 1.2)), scaled.std(axis=0)
    cover = (np.abs(scaled) < 1).mean(axis=0)
    assert np.all((cover > 0.58) & (cover < 0.78)), cover
    assert np.all((np.abs(raw) < 1).mean(axis=0) < 0.5)
    pulls = np.concatenate([r.pull for _, _, r in fits])
    n, p = I_DENSE.size, 3
    assert math.sqrt(np.mean(pulls**2) * n / (n - p)) == pytest.approx(2.0, rel=0.05)


def test_errors_are_never_scaled_down_and_stay_near_honest_with_right_bars():
    fits = _mu_fits(1.0)
    scales = np.array([r.err_scale for _, _, r in fits])
    assert np.all(scales >= 1.0) and np.any(scales == 1.0) and np.any(scales > 1.0)
    for _, _, r in fits:
        if r.chi2_red <= 1:
            np.testing.assert_array_equal(r.err, r.err_raw)
    raw = np.array([(r.value - MU_TRUTH) / r.err_raw for _, _, r in fits])
    scaled = np.array([(r.value - MU_TRUTH) / r.err for _, _, r in fits])
    cover_raw = (np.abs(raw) < 1).mean(axis=0)
    cover = (np.abs(scaled) < 1).mean(axis=0)
    # the price of the scale factor with honest bars: slightly conservative errors
    assert np.all((cover_raw > 0.58) & (cover_raw < 0.78)), cover_raw
    assert np.all(cover >= cover_raw) and np.all(cover < 0.85), cover


def test_too_few_points_give_nan_and_a_message_not_an_exception():
    r = fit_mu_rate([0.1, 0.3], [0.4, 0.5], [0.01, 0.01])
    assert not r.ok and "2 usable point" in r.message and np.isnan(r.value).all()
    # points without an error bar cannot be weighted and are not used
    r = fit_phi_rate([0.1, 0.2, 0.3], [0.6, 0.59, 0.58], [0.001, np.nan, 0.0])
    assert r.n_points == 1 and not r.ok
    # exactly determined: parameters and errors, but no chi2_red
    r = fit_mu_rate([0.03, 0.1, 0.3], [0.36, 0.4, 0.5], [0.01, 0.01, 0.01])
    assert r.n_points == 3 and math.isnan(r.chi2_red) and np.isfinite(r.value).all()


def _synthetic_dataset(rng, truth, localized_point=None):
    """A merged-like dataset over (I, Pstar, seed) from mu0(P*), Phi0(P*) laws."""
    mu_inf, B, beta = 0.34, 0.3, 0.8
    Phi_inf, C, lam = 0.60, 0.05, 0.6
    I = I_GRID
    mu0 = mu_inf + B * PSTAR ** -beta
    Phi0 = Phi_inf - C * PSTAR ** -lam
    c, alpha, e, nu = truth
    mu = mu0[None, :] + c * I[:, None] ** alpha
    Phi = 1 / (1 / Phi0[None, :] + e * I[:, None] ** nu)
    mue, phie = 0.003, 0.0005
    shape = mu.shape + (1,)
    ds = xr.Dataset(
        {"mu": (("I", "Pstar", "seed"), (mu + rng.normal(0, mue, mu.shape))[..., None]),
         "mu_err": (("I", "Pstar", "seed"), np.full(shape, mue)),
         "Phi": (("I", "Pstar", "seed"), (Phi + rng.normal(0, phie, mu.shape))[..., None]),
         "Phi_err": (("I", "Pstar", "seed"), np.full(shape, phie)),
         "localized": (("I", "Pstar", "seed"), np.zeros(shape))},
        coords={"I": I, "Pstar": PSTAR, "seed": [1]})
    if localized_point is not None:
        ds["mu"].loc[localized_point] = 5.0  # nonsense value of a localized flow
        ds["localized"].loc[localized_point] = 1.0
    return ds, mu0, Phi0


def test_rate_fits_per_Pstar_on_a_dataset_and_localized_runs_excluded():
    rng = np.random.default_rng(7)
    ds, mu0, Phi0 = _synthetic_dataset(rng, (0.9, 0.85, 0.4, 0.9),
                                       localized_point={"I": I_GRID[3], "Pstar": 0.436, "seed": 1})
    fits = fit_rate_laws(ds)
    assert fits["value"].dims == ("Pstar", "param")
    assert list(fits["param"].values) == ["mu0", "c", "alpha", "Phi0", "e", "nu"]
    pull = (fits["value"].sel(param="mu0") - mu0) / fits["value_err"].sel(param="mu0")
    assert np.all(np.abs(pull) < 4), pull.values
    pull = (fits["value"].sel(param="Phi0") - Phi0) / fits["value_err"].sel(param="Phi0")
    assert np.all(np.abs(pull) < 4), pull.values
    assert fits["n_points"].sel(Pstar=0.436, param="mu0").item() == len(I_GRID) - 1
    with_loc = fit_rate_laws(ds, include_localized=True)
    assert with_loc["n_points"].sel(Pstar=0.436, param="mu0").item() == len(I_GRID)
    assert with_loc["chi2_red"].sel(Pstar=0.436, param="mu0").item() > 100


def _flag_one_run(ds, flag, point, older):
    """A per-run flag variable ``flag``: 1 at ``point``, NaN (a result older than the flag) at
    ``older``, 0 elsewhere."""
    ds[flag] = xr.zeros_like(ds["mu"])
    ds[flag].loc[point] = 1.0
    ds[flag].loc[older] = np.nan


def test_drifting_runs_are_excluded_unless_asked():
    rng = np.random.default_rng(7)
    ds, _, _ = _synthetic_dataset(rng, (0.9, 0.85, 0.4, 0.9))
    point = {"I": I_GRID[2], "Pstar": 0.436, "seed": 1}
    _flag_one_run(ds, "drifting", point, {"I": I_GRID[0], "Pstar": 0.436, "seed": 1})
    ds["Phi"].loc[point] = 0.3  # a window still on its way
    fits = fit_rate_laws(ds)
    assert fits["n_points"].sel(Pstar=0.436, param="Phi0").item() == len(I_GRID) - 1
    assert fits.attrs["include_drifting"] == 0
    with_drift = fit_rate_laws(ds, include_drifting=True)
    assert with_drift["n_points"].sel(Pstar=0.436, param="Phi0").item() == len(I_GRID)
    assert with_drift["chi2_red"].sel(Pstar=0.436, param="Phi0").item() > 100

def test_ordered_runs_are_excluded_unless_asked():
    """A run whose packing crystallised (Q6 above the threshold: ``ordered`` = 1) is another
    phase: left out of every fit unless ``include_ordered``; a NaN flag (older result) stays in."""
    rng = np.random.default_rng(8)
    ds, _, _ = _synthetic_dataset(rng, (0.9, 0.85, 0.4, 0.9))
    point = {"I": I_GRID[1], "Pstar": 1.0, "seed": 1}
    _flag_one_run(ds, "ordered", point, {"I": I_GRID[0], "Pstar": 1.0, "seed": 1})
    ds["mu"].loc[point] = 0.05  # an ordered packing slides on its planes
    fits = fit_rate_laws(ds)
    assert fits["n_points"].sel(Pstar=1.0, param="mu0").item() == len(I_GRID) - 1
    assert fits.attrs["include_ordered"] == 0
    with_ordered = fit_rate_laws(ds, include_ordered=True)
    assert with_ordered["n_points"].sel(Pstar=1.0, param="mu0").item() == len(I_GRID)
    assert with_ordered["chi2_red"].sel(Pstar=1.0, param="mu0").item() > 100
    assert fit_campaign(ds, include_ordered=True)["quasistatic"].attrs["include_ordered"] == 1


def test_values_without_a_blocking_plateau_are_fitted_unless_left_out_per_variable():
    """A Phi without plateau (its bar extrapolated) is fitted by default (the pulls name it
    when it is off); include_no_plateau=False leaves it out of the Phi fit, not the mu fit."""
    rng = np.random.default_rng(7)
    ds, _, _ = _synthetic_dataset(rng, (0.9, 0.85, 0.4, 0.9))
    point = {"I": I_GRID[4], "Pstar": 1.0, "seed": 1}
    ds["mu_plateau"] = xr.ones_like(ds["mu"])
    ds["Phi_plateau"] = xr.ones_like(ds["Phi"])
    ds["Phi_plateau"].loc[point] = 0.0
    ds["Phi_plateau"].loc[{"I": I_GRID[0], "Pstar": 1.0, "seed": 1}] = np.nan  # no flag: fitted
    ds["Phi"].loc[point] = 0.4  # far off, with its too-small bar
    fits = fit_rate_laws(ds)
    at = fits.sel(Pstar=1.0)
    assert fits.attrs["include_no_plateau"] == 1
    assert at["n_points"].sel(param="Phi0").item() == len(I_GRID)
    pulls, x = at["pull"].sel(fit_law="Phi_I"), at["pull_x"].sel(fit_law="Phi_I")
    assert x.values[int(np.nanargmax(np.abs(pulls.values)))] == I_GRID[4]
    left_out = fit_rate_laws(ds, include_no_plateau=False).sel(Pstar=1.0)
    assert left_out["n_points"].sel(param="Phi0").item() == len(I_GRID) - 1
    assert left_out["n_points"].sel(param="mu0").item() == len(I_GRID)
    assert I_GRID[4] not in left_out["pull_x"].sel(fit_law="Phi_I").values
    assert fit_campaign(ds, include_no_plateau=False)["quasistatic"].attrs["include_no_plateau"] == 0


def test_quasistatic_fit_and_yield_locus_on_a_dataset(tmp_path):
    rng = np.random.default_rng(3)
    ds, mu0, Phi0 = _synthetic_dataset(rng, (0.9, 0.85, 0.4, 0.9))
    qs = fit_quasistatic(ds)
    np.testing.assert_allclose(qs["I_used"].values, I_GRID[0])
    mu_inf = qs["value"].sel(param="mu_inf").item()
    # at I = 1e-3 mu* = mu0 + 0.9e-3^0.85 ~ mu0 + 0.0025
    assert abs(mu_inf - (0.34 + 0.9 * I_GRID[0] ** 0.85)) < 4 * qs["value_err"].sel(param="mu_inf").item()
    yl = yield_locus(qs, sigma=[1.0, 2.0, 4.0])
    # the secant through sigma and 2 sigma: tau(sigma) = c + f sigma, tau(2 sigma) = c + 2 f sigma
    tau = yl["tau"].values
    c, f = yl["cohesion"].values, yl["friction_secant"].values
    np.testing.assert_allclose(tau[:2], c[0] + f[0] * np.array([1.0, 2.0]), rtol=1e-12)
    assert np.all(yl["cohesion_err"].values > 0)
    # the full pipeline: groups, files, table
    fits = fit_campaign(ds)
    assert set(fits) == {"rate", "quasistatic", "yield_locus"}
    nc, js = write_fits(fits, tmp_path, provenance={"wetshear_version": "test"})
    root = open_fits(nc)
    assert "value" in root and "param" in root.dims
    q = open_fits(nc, group="quasistatic")
    assert "mu_inf" in q["param"].values
    with xr.open_dataset(nc, group="quasistatic") as plain:  # CF labels (CF 6.1)
        assert "mu_inf" in plain["param_label"].values and "param" not in plain.coords

    data = json.loads(js.read_text())
    assert data["rate"]["fits"][0]["coords"]["Pstar"] == 0.436
    assert any(row["coords"]["Pstar"] == "inf" for row in data["rate"]["fits"])
    table = format_table(fits)
    assert "mu0" in table and "±" in table and "Phi_inf" in table
    # pulls and the raw (unscaled) errors: dataset, fits.nc, fits.json and table
    rate = fits["rate"]
    sub = rate.sel(Pstar=1.0)
    x = sub["pull_x"].sel(fit_law="mu_I").values
    np.testing.assert_allclose(x, I_GRID)
    mu0, c, alpha = (sub["value"].sel(param=k).item() for k in ("mu0", "c", "alpha"))
    y = ds["mu"].sel(Pstar=1.0, seed=1).values
    np.testing.assert_allclose(sub["pull"].sel(fit_law="mu_I").values,
                               (y - mu0 - c * I_GRID**alpha) / 0.003, rtol=1e-6)
    np.testing.assert_allclose(rate["value_err"], rate["value_err_raw"] * rate["err_scale"])
    assert np.all(rate["err_scale"] >= 1)
    assert np.isinf(q["pull_x"].sel(fit_law="mu_Pstar").values).sum() == 1  # the dry point
    np.testing.assert_allclose(root["pull"], rate["pull"])
    np.testing.assert_allclose(root["value_err_raw"], rate["value_err_raw"])
    row = next(r for r in data["rate"]["fits"] if r["coords"]["Pstar"] == 1.0 and r["law"] == "mu_I")
    np.testing.assert_allclose(row["pulls"]["x"], I_GRID)
    np.testing.assert_allclose(row["pulls"]["pull"], sub["pull"].sel(fit_law="mu_I").values)
    assert row["err_scale"] >= 1 and row["params"]["mu0"]["err"] == pytest.approx(
        row["params"]["mu0"]["err_raw"] * row["err_scale"])
    qrow = data["quasistatic"]["fits"][0]
    assert qrow["pulls"]["x"][-1] == "inf"
    assert "pulls (y - law)/err at I = 0.001 " in table and "at P* = 0.436 " in table
    assert "scale" in table


def test_fit_campaign_on_a_suspension_dataset_fits_Vi_laws_and_divergence():
    rng = np.random.default_rng(5)
    Vi = np.array([0.0005, 0.001, 0.005, 0.01, 0.05, 0.1])
    mu = 0.1 + 1.5 * Vi ** 0.5
    Phi = 1 / (1 / 0.64 + 0.5 * Vi ** 0.5)
    mue, phie = 0.002, 0.0005
    ds = xr.Dataset(
        {"mu": (("Vi", "seed"), (mu + rng.normal(0, mue, Vi.size))[:, None]),
         "mu_err": (("Vi", "seed"), np.full((Vi.size, 1), mue)),
         "Phi": (("Vi", "seed"), (Phi + rng.normal(0, phie, Vi.size))[:, None]),
         "Phi_err": (("Vi", "seed"), np.full((Vi.size, 1), phie))},
        coords={"Vi": Vi, "seed": [1]})
    ds["eta_r"] = ds["mu"] / ds["Vi"]
    ds["eta_r_err"] = ds["mu_err"] / ds["Vi"]
    fits = fit_campaign(ds)
    assert set(fits) == {"rate", "divergence"}
    assert list(fits["rate"]["law"].values[:1]) == ["mu_Vi"]
    mu0 = fits["rate"]["value"].sel(param="mu0").item()
    assert abs(mu0 - 0.1) < 4 * fits["rate"]["value_err"].sel(param="mu0").item()
    assert fits["divergence"]["value"].sel(param="Phi_star").item() > Phi.max()


@pytest.mark.parametrize("value,err,text", [(0.3412, 0.0034, "0.3412 ± 0.0034"),
                                            (12.0, 1.5, "12.0 ± 1.5"),
                                            (float("nan"), 1.0, "nan")])
def test_value_plus_minus_error_formatting(value, err, text):
    from wetshear.analysis.fits import pm

    assert pm(value, err) == text


def test_analyse_exclude_no_plateau_on_the_command_line(tmp_path):
    """`wetshear analyse dataset.nc --exclude-no-plateau` leaves the no-plateau Phi out; the
    default fits it and says so; the table prints the pulls."""
    from click.testing import CliRunner

    from wetshear.analysis.merge import merge_campaign, write_dataset
    from wetshear.cli import main

    from .test_merge_helpers import make_campaign, write_run

    I = [0.01, 0.03, 0.1, 0.2, 0.4]
    c = make_campaign(tmp_path, {"I": I})
    rng = np.random.default_rng(2)
    for run in c.runs:
        i = run.axes["I"]
        write_run(c, run, {"mu": (0.34 + 0.9 * i**0.85 + rng.normal(0, 0.003), 0.003),
                           "Phi": (1 / (1 / 0.6 + 0.4 * i**0.9) + rng.normal(0, 0.0005), 0.0005)},
                  no_plateau=("Phi",) if i == 0.1 else ())
    nc = write_dataset(merge_campaign(c), tmp_path / "dataset.nc")
    runner = CliRunner()
    default = runner.invoke(main, ["analyse", "--no-figures", str(nc)])
    assert default.exit_code == 0, default.output
    assert "without a blocking plateau (bars extrapolated, not converged) fitted: 1 of Phi" in default.output
    assert "pulls (y - law)/err at I = 0.01 " in default.output
    data = json.loads((tmp_path / "fits.json").read_text())
    rows = {r["law"]: r for r in data["rate"]["fits"]}
    assert rows["Phi_I"]["n_points"] == 5 and len(rows["Phi_I"]["pulls"]["pull"]) == 5
    left_out = runner.invoke(main, ["analyse", "--no-figures", "--exclude-no-plateau", str(nc)])
    assert left_out.exit_code == 0, left_out.output
    assert "excluded from the fits: 1 of Phi" in left_out.output
    rows = {r["law"]: r for r in json.loads((tmp_path / "fits.json").read_text())["rate"]["fits"]}
    assert rows["Phi_I"]["n_points"] == 4 and rows["mu_I"]["n_points"] == 5
    assert 0.1 not in rows["Phi_I"]["pulls"]["x"]
