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
    renamed = __import__("json").loads(ds.attrs["renamed_axes"])
    for axis in campaign.axes:
        assert renamed.get(axis, axis) in ds.dims
