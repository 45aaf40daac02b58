"""dataset.nc and fits.nc pass a CF checker (PRODUCT.md "Dataset conventions", issue 13 §2).

A quickstart-size campaign (I x P* x a string-and-number axis ``capillary.rupture``, one
pending and one failed run) is merged from run folders holding a real dem ``result.json``
(``fixtures/dem_result.json``: every averaged quantity, reduced units "P", "P a^2", "a",
the microstructure arrays), fitted, written, and checked with the IOOS compliance-checker
(``cf:1.10``): no check may fail, at any priority. The unit checks are repeated with
cf-units (UDUNITS-2) directly, so that a unit string the checker would let through is still
caught.

The checker's cost grows with the square of the number of variables (~300 in a full dem
dataset: 80 s on a loaded 2-core machine), so the fast suite checks a dataset built from a
subset of the result (every kind of variable and unit: scalars in "1", "P", "P a^2", "a",
microstructure curves, tensors, per-run coordinates, derived parameters); the full result
is checked under the ``slow`` marker.
"""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest

from wetshear.analysis.fits import fit_campaign, open_fits, write_fits
from wetshear.analysis.merge import merge_campaign, open_dataset, write_dataset

from .test_merge_helpers import make_campaign

FIXTURE = Path(__file__).parent / "fixtures" / "dem_result.json"
#: The subset of result.json used by the fast test (values, microstructure).
KEEP_VALUES = {"mu", "Phi", "sigma22_over_P", "N1", "N2", "z_c", "z_d", "sigma_12", "L2",
               "sigma12_capillary_share", "pressure_cap"}
KEEP_MICRO = {"velocity_profile", "z_of_h", "fabric_c", "force_pdf_c_mean", "mean_force_c",
              "mean_length_d", "cluster_size_hist", "cluster_mass_size", "sigma_diag_Nc_direct",
              "bridged_fraction"}
#: Checks that raise inside compliance-checker 6.1 on any file of this shape (not findings).
CHECKER_BUGS = {
    # assumes that a file with two or more groups has a dimension named "time" in each
    "check_invalid_same_named_dimension_across_groups": "'time'",
}
AXES = {"I": [0.02, 0.05, 0.1, 0.2, 0.4], "Pstar": [1.0, 5.0, math.inf],
        "capillary.rupture": ["cube_root", 0.01]}


def _write(tmp: Path, full: bool):
    campaign = make_campaign(tmp, AXES)
    template = json.loads(FIXTURE.read_text())
    if not full:
        template["values"] = {k: v for k, v in template["values"].items() if k in KEEP_VALUES}
        template["microstructure"] = {k: v for k, v in template["microstructure"].items()
                                      if k in KEEP_MICRO}
    rng = np.random.default_rng(3)
    for k, run in enumerate(campaign.runs):
        d = campaign.run_dir(run)
        d.mkdir(parents=True)
        if k == 0:  # pending: no folder content at all
            continue
        state = "failed" if k == 1 else "done"
        (d / "status.json").write_text(json.dumps({"state": state, "strain": 8.0}))
        if state != "done":
            continue
        I, P = run.axes["I"], run.axes["Pstar"]
        result = copy.deepcopy(template)
        s = 0.0 if math.isinf(P) else 1.0 / P
        result["values"]["mu"].update(mean=0.3 + 0.3 * s + 0.9 * I**0.8 + rng.normal(0, 0.002),
                                      err=0.003)
        result["values"]["Phi"].update(mean=1 / (1 / (0.6 - 0.05 * s) + 0.4 * I**0.9), err=5e-4)
        (d / "result.json").write_text(json.dumps(result))
    ds = merge_campaign(campaign)
    path = write_dataset(ds, tmp / "dataset.nc")
    fits = fit_campaign(ds)
    nc, _ = write_fits(fits, tmp, provenance={"wetshear_version": "test",
                                              "time_utc": "2026-01-01T00:00:00+00:00"})
    return ds, path, nc


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("cf"), full=False)


def _cf_failures(path: Path) -> list[str]:
    """Every failed cf:1.10 check of the IOOS compliance-checker, as 'name: message'."""
    pytest.importorskip("compliance_checker", reason="compliance-checker (test extra) not installed")
    from compliance_checker.runner import CheckSuite

    suite = CheckSuite()
    suite.load_all_available_checkers()
    nc = suite.load_dataset(str(path))
    try:
        groups = suite.run_all(nc, ["cf:1.10"], skip_checks=[])
    finally:
        nc.close()
    results, errors = groups["cf:1.10"]
    out = []

    def walk(res):
        value = res.value
        if isinstance(value, tuple):
            ok = value[0] >= value[1]
        else:
            ok = bool(value)
        if not ok:
            out.append(f"{res.name}: {'; '.join(map(str, res.msgs))}")
        for child in res.children or []:
            walk(child)

    for r in results:
        walk(r)
    # a check that raised is no finding about the file, but is not ignored either, except
    # the known checker bugs of CHECKER_BUGS
    out += [f"checker exception in {name}: {exc}" for name, (exc, _tb) in errors.items()
            if not (name in CHECKER_BUGS and str(exc) == CHECKER_BUGS[name])]
    return out


def test_dataset_passes_the_cf_checker(written):
    _, path, _ = written
    assert _cf_failures(path) == []


def test_fits_pass_the_cf_checker(written):
    _, _, nc = written
    assert _cf_failures(nc) == []


@pytest.mark.slow
def test_full_dem_dataset_passes_the_cf_checker(tmp_path):
    _, path, nc = _write(tmp_path, full=True)
    assert _cf_failures(path) == []


def test_units_parse_with_udunits_or_are_one_with_the_reduced_unit(written):
    cf_units = pytest.importorskip("cf_units")
    ds, path, nc = written
    back = open_dataset(path)
    seen_reduced = set()
    for obj in (back, open_fits(nc), open_fits(nc, "quasistatic"), open_fits(nc, "yield_locus")):
        for name, var in obj.variables.items():
            if var.dtype.kind in "OUS" or "flag_values" in var.attrs:
                continue
            units = var.attrs.get("units")
            assert units is not None, f"{name} has no units"
            cf_units.Unit(units)  # raises for what UDUNITS cannot parse
            if "reduced_units" in var.attrs:
                assert units == "1", name
                seen_reduced.add(var.attrs["reduced_units"])
    # the fixture's reduced units really were met (and "a" is not the are, 100 m^2)
    assert {"P", "P a^2", "a", "F0/a^2"} <= seen_reduced
    assert back["sigma_12"].attrs["reduced_units"] == "P"
    assert "reduced_unit_system" in back.attrs


def test_names_ancillary_variables_flags_and_global_attributes(written):
    import re

    import netCDF4

    ds, path, nc = written
    with netCDF4.Dataset(path) as f:
        names = list(f.variables) + list(f.dimensions)
        assert all(re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", n) for n in names), names
        assert "capillary_rupture" in f.dimensions and "capillary.rupture" not in f.dimensions
        assert f.Conventions == "CF-1.10" and f.history and f.source
        assert json.loads(f.campaign_axes)["capillary_rupture"] == "capillary.rupture"
        assert f["capillary_rupture_label"].campaign_axis == "capillary.rupture"
        assert f["mu"].ancillary_variables == "mu_err mu_plateau"
        state = f["state"]
        assert state.dtype == np.int8
        meanings = state.flag_meanings.split()
        assert list(state.flag_values) == list(range(len(meanings)))
        assert {"pending", "done", "failed"} <= set(meanings)
        assert f["mu_plateau"].flag_meanings == "plateau_not_reached plateau_reached"
        assert "_FillValue" not in f["Pstar"].ncattrs()
    with netCDF4.Dataset(nc) as f:
        assert f.Conventions == "CF-1.10"
        for v in ("value", "value_err", "cov"):
            assert f[v].units == "1"
    # wetshear reads the states and string axes back as the merge made them
    back = open_dataset(path)
    assert back["state"].dtype.kind == "U"
    assert sorted(set(back["state"].values.ravel())) == sorted(set(ds["state"].values.ravel()))
    assert list(back["capillary_rupture"].values) == list(ds["capillary_rupture"].values)
    assert "Infinity" not in json.dumps(back.attrs["campaign_json"])
