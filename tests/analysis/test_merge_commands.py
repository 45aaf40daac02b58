"""`wetshear merge` / `wetshear analyse` on a real campaign file whose run folders hold
hand-written results: dataset.nc, fits.nc, fits.json and the printed table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from wetshear.analysis.fits import open_fits

CAMPAIGN = """
name: cmdtest
engine: dem
output: out
base: {N: 100}
grid:
  I: [0.01, 0.03, 0.1, 0.3]
  Pstar: [1, 5, .inf]
stop: {strain: 5}
"""


def test_merge_and_analyse_commands_write_the_campaign_files(tmp_path, capsys):
    expand = pytest.importorskip("wetshear.campaign.expand", reason="campaign loader absent")
    from wetshear.analysis.commands import analyse_command, merge_command

    from .test_merge_helpers import write_run

    path = tmp_path / "cmd.yaml"
    path.write_text(CAMPAIGN)
    campaign = expand.load_campaign(path)
    rng = np.random.default_rng(0)
    for run in campaign.runs[:-1]:  # the last run is still pending
        I, P = run.axes["I"], run.axes["Pstar"]
        s = 0.0 if math.isinf(P) else 1 / P
        write_run(campaign, run, {"mu": (0.34 + 0.3 * s + 0.9 * I**0.85 + rng.normal(0, 0.003), 0.003),
                                  "Phi": (1 / (1 / (0.6 - 0.05 * s) + 0.4 * I**0.9), 0.0005)})
    nc = merge_command(path)
    assert nc == campaign.output / "dataset.nc"
    assert "merged 11 of 12 runs" in capsys.readouterr().out

    fits = analyse_command(path, figures=False)
    out = capsys.readouterr().out
    assert "mu0" in out and "±" in out and "1 pending" in out
    assert (campaign.output / "fits.nc").exists()
    data = json.loads((campaign.output / "fits.json").read_text())
    assert {"rate", "quasistatic", "yield_locus", "provenance"} <= set(data)
    assert fits["rate"]["n_points"].sel(Pstar=math.inf, param="mu0").item() == 3  # pending run left out

    # analyse also takes the dataset itself
    analyse_command(nc, figures=False)
    root = open_fits(campaign.output / "fits.nc")
    assert root["value"].sel(param="mu0").notnull().all()


def test_analyse_rejects_other_files_with_one_sentence(tmp_path):
    from wetshear.analysis.commands import analyse_command
    from wetshear.errors import InputError

    bad = tmp_path / "x.txt"
    bad.write_text("")
    with pytest.raises(InputError, match="expected a campaign file or a merged dataset"):
        analyse_command(bad)
