"""Every shipped campaign file expands without error, and merging it before any run has
finished gives the full grid of NaN with every run pending (safe while a campaign runs)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

CAMPAIGNS = sorted((Path(__file__).resolve().parents[2] / "campaigns").glob("*.yaml"))


def test_the_reference_campaigns_are_shipped():
    names = {p.stem for p in CAMPAIGNS}
    assert {"quickstart", "chapter2", "soulie", "d0_truncated", "volume", "no_hysteresis",
            "n8000", "localization", "suspension", "isotropic_viscosity"} <= names


@pytest.mark.parametrize("path", CAMPAIGNS, ids=lambda p: p.stem)
def test_shipped_campaign_expands_and_merges_empty(path, tmp_path):
    expand = pytest.importorskip("wetshear.campaign.expand", reason="campaign loader absent")
    from dataclasses import replace

    from wetshear.analysis.merge import merge_campaign

    campaign = expand.load_campaign(path)
    assert campaign.runs
    # merge into a scratch output: no run folders there yet
    ds = merge_campaign(replace(campaign, output=tmp_path))
    assert int((ds["state"] == "pending").sum()) == len(campaign.runs)
    assert np.isnan(ds["mu"].values).all()
    # every campaign axis is a dimension, under a CF name (capillary.law -> capillary_law;
    # mu -> mu_param): the mapping dimension -> campaign axis is the attribute campaign_axes
    dim_of = {a: d for d, a in __import__("json").loads(ds.attrs["campaign_axes"]).items()}
    for axis in campaign.axes:
        if axis != "seed":
            assert dim_of[axis] in ds.dims
            assert ds[dim_of[axis]].attrs["campaign_axis"] == axis
