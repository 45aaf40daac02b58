"""merge_campaign follows PRODUCT.md "Dataset conventions" on hand-written run folders."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from wetshear.analysis.merge import STABLE_VARIABLES, merge_campaign, open_dataset, write_dataset

from .test_merge_helpers import DEM_AXES, make_campaign, write_run


@pytest.fixture
def dem_campaign(tmp_path):
    return make_campaign(tmp_path, DEM_AXES)


def _fill(campaign, skip=()):
    for k, run in enumerate(campaign.runs):
        if run.run_id in skip:
            continue
        mu = 0.3 + 0.1 * run.axes["I"] + (0.0 if math.isinf(run.axes["Pstar"]) else 0.2)
        write_run(campaign, run, {"mu": (mu, 0.01), "Phi": (0.6, 0.002), "custom_thing": (k, 0.1)})


def test_dimensions_are_the_campaign_axes_with_inf_kept(dem_campaign):
    _fill(dem_campaign)
    ds = merge_campaign(dem_campaign)
    assert set(ds.mu.dims) == {"I", "Pstar", "seed"}
    assert np.isinf(ds.Pstar.values).sum() == 1
    assert list(ds.I.values) == sorted(ds.I.values)
    # the value lands at its own grid point (no axis mix-up)
    v = ds.mu.sel(I=0.1, Pstar=1.0, seed=1).item()
    assert v == pytest.approx(0.3 + 0.01 + 0.2)
    assert ds.mu.sel(I=0.1, Pstar=math.inf, seed=1).item() == pytest.approx(0.31)


def test_every_average_has_err_units_and_long_name(dem_campaign):
    _fill(dem_campaign)
    ds = merge_campaign(dem_campaign)
    for name in ["mu", "Phi", "custom_thing", *STABLE_VARIABLES]:
        assert name in ds and f"{name}_err" in ds, name
        for v in (name, f"{name}_err"):
            assert ds[v].attrs.get("units"), v
            assert ds[v].attrs.get("long_name"), v
    for name in ["run_id", "state", "strain", "localized"]:
        assert name in ds
    assert ds.attrs["provenance_wetshear_version"]
    assert ds.attrs["engine"] == "dem"


def test_missing_runs_are_nan_with_their_state_never_dropped(dem_campaign):
    runs = dem_campaign.runs
    _fill(dem_campaign, skip={runs[0].run_id, runs[1].run_id})
    # runs[1] is running (status, no result); runs[0] has no folder at all
    write_run(dem_campaign, runs[1], None, state="running", strain=3.0)
    ds = merge_campaign(dem_campaign)
    assert ds.mu.size == len(runs)
    assert int(np.isnan(ds.mu.values).sum()) == 2
    sel0 = {k: v for k, v in runs[0].axes.items()} | {"seed": runs[0].seed}
    sel1 = {k: v for k, v in runs[1].axes.items()} | {"seed": runs[1].seed}
    assert ds.state.sel(sel0).item() == "pending"
    assert ds.state.sel(sel1).item() == "running"
    assert ds.strain.sel(sel1).item() == 3.0
    assert ds.run_id.sel(sel1).item() == runs[1].run_id


def test_excluded_grid_points_are_marked(tmp_path):
    c = make_campaign(tmp_path, {"I": [0.1, 0.3], "Pstar": [1.0, math.inf]},
                      exclude=[{"I": 0.1, "Pstar": math.inf}])
    _fill(c)
    ds = merge_campaign(c)
    assert ds.state.sel(I=0.1, Pstar=math.inf, seed=1).item() == "excluded"
    assert np.isnan(ds.mu.sel(I=0.1, Pstar=math.inf, seed=1).item())


def test_corrupt_result_is_skipped_not_fatal(dem_campaign):
    _fill(dem_campaign)
    run = dem_campaign.runs[2]
    (dem_campaign.run_dir(run) / "result.json").write_text('{"values": {"mu": ')
    ds = merge_campaign(dem_campaign)
    assert np.isnan(ds.mu.sel(run.axes | {"seed": run.seed}).item())
    assert np.isfinite(ds.mu.values).sum() == len(dem_campaign.runs) - 1


def test_localized_flag_and_seed_dimension(tmp_path):
    c = make_campaign(tmp_path, {"I": [0.1], "Pstar": [0.1]}, seeds=(1, 2))
    write_run(c, c.runs[0], {"mu": (0.8, 0.05)}, localized=True)
    write_run(c, c.runs[1], {"mu": (0.7, 0.05)}, localized=False)
    ds = merge_campaign(c)
    assert list(ds.seed.values) == [1, 2]
    assert ds.localized.sel(seed=1).item() == 1.0
    assert ds.localized.sel(seed=2).item() == 0.0


def test_drifting_flag_per_run_and_older_results_without_it(tmp_path):
    c = make_campaign(tmp_path, {"I": [0.1], "Pstar": [0.1]}, seeds=(1, 2, 3))
    write_run(c, c.runs[0], {"mu": (0.8, 0.05)}, drift={"mu": False, "Phi": True})
    write_run(c, c.runs[1], {"mu": (0.7, 0.05)}, drift={"mu": False, "Phi": False})
    write_run(c, c.runs[2], {"mu": (0.7, 0.05)})  # written before the drift test
    ds = merge_campaign(c)
    assert list(ds.drifting.sel(I=0.1, Pstar=0.1).values[:2]) == [1.0, 0.0]
    assert np.isnan(ds.drifting.sel(seed=3).item())
    assert np.isfinite(ds.mu.values).all()

def test_ordered_flag_per_run_and_older_results_without_it(tmp_path):
    c = make_campaign(tmp_path, {"Vi": [0.01]}, seeds=(1, 2, 3), engine="suspension")
    write_run(c, c.runs[0], {"mu": (0.4, 0.01)}, ordered=True)
    write_run(c, c.runs[1], {"mu": (0.5, 0.01)}, ordered=False)
    write_run(c, c.runs[2], {"mu": (0.5, 0.01)})  # written before the bond-order flag
    ds = merge_campaign(c)
    assert list(ds.ordered.sel(Vi=0.01).values[:2]) == [1.0, 0.0]
    assert np.isnan(ds.ordered.sel(seed=3).item())
    assert ds.ordered.attrs["flag_meanings"] == "disordered ordered"


def test_suspension_eta_r_is_mu_over_Vi(tmp_path):
    c = make_campaign(tmp_path, {"Vi": [0.1, 0.01]}, engine="suspension")
    for run in c.runs:
        write_run(c, run, {"mu": (0.3, 0.01), "Phi": (0.58, 0.001)})
    ds = merge_campaign(c)
    np.testing.assert_allclose(ds.eta_r.sel(seed=1).values, 0.3 / ds.Vi.values)
    np.testing.assert_allclose(ds.eta_r_err.sel(seed=1).values, 0.01 / ds.Vi.values)


def test_microstructure_arrays_get_their_own_dimensions(dem_campaign):
    h = [0.0, 0.05, 0.1]
    for k, run in enumerate(dem_campaign.runs):
        micro = {"z_of_h": {"mean": [k, k + 1, k + 2], "err": [0.1, 0.1, 0.1], "coords": {"h": h}},
                 "fabric_c": {"mean": np.eye(3).tolist(), "err": None,
                              "coords": {"alpha": [1, 2, 3], "beta": [1, 2, 3]}},
                 # bins that differ per run: the coordinate is kept per run
                 "force_pdf": {"mean": [1.0, 2.0], "coords": {"f": [k, k + 1.0]}},
                 "S_m_scalar": {"mean": 2.5, "err": 0.5}}
        write_run(dem_campaign, run, {"mu": (0.3, 0.01)}, microstructure=micro)
    ds = merge_campaign(dem_campaign)
    assert ds.z_of_h.dims[-1] == "h" and list(ds.h.values) == h
    assert ds.fabric_c.shape[-2:] == (3, 3)
    assert "force_pdf_f" in ds.force_pdf.dims and "force_pdf_f_values" in ds
    assert ds.S_m_scalar_err.sel(I=0.3, Pstar=1.0, seed=1).item() == 0.5


def test_netcdf_round_trip_is_atomic_and_lossless(dem_campaign, tmp_path):
    _fill(dem_campaign)
    ds = merge_campaign(dem_campaign)
    path = write_dataset(ds, tmp_path / "out" / "dataset.nc")
    back = open_dataset(path)
    xr.testing.assert_allclose(back[["mu", "mu_err", "Phi"]], ds[["mu", "mu_err", "Phi"]])
    assert back.state.sel(I=0.1, Pstar=1.0, seed=1).item() == "done"
    assert np.isinf(back.Pstar.values).any()
    assert [p.name for p in path.parent.iterdir() if p.name.endswith(".tmp")] == []
    # re-merging over an existing file (a campaign still running) replaces it
    write_dataset(ds, path)


def test_derived_control_parameters_kappa0_and_I_a_are_dataset_variables(dem_campaign):
    """SPEC 1.1 "to be reported": kappa0 = kappa P*^(2/3) (T1.39), I_a = gamma_dot
    sqrt(m a/F0) (T1.40), from the run's parameters (result.json ``derived`` or, for results
    written without it, the engine's ``DEMParams.derived()``)."""
    _fill(dem_campaign)
    ds = merge_campaign(dem_campaign)
    wet = ds.sel(I=0.1, Pstar=1.0, seed=1)
    assert wet.kappa0.item() == pytest.approx(8400.0)  # the default kappa, P* = 1
    assert wet.I_a.item() == pytest.approx(0.1)
    assert wet.D0.item() == pytest.approx(0.1)
    dry = ds.sel(I=0.1, Pstar=math.inf, seed=1)
    assert np.isinf(dry.kappa0.item()) and dry.I_a.item() == 0.0
    assert ds.kappa0.attrs["long_name"].startswith("stiffness number")
