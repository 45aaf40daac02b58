"""``wetshear expand``: a table, or with --json a list scripts can read back."""

import json
import math

from click.testing import CliRunner

from wetshear.atomic import decode_inf
from wetshear.campaign.expand import load_campaign
from wetshear.cli import main

CAMPAIGN = """\
name: listing
engine: dem
base: {N: 100}
grid:
  I: [0.01, 0.1]
  Pstar: [1, .inf]
stop: {strain: 4, rel_error: 0.05}
init: {chain: I}
"""


def _reject(token):
    raise ValueError(f"non-standard JSON token {token}")


def test_json_lists_every_run_with_id_and_params(write_campaign):
    path = write_campaign(CAMPAIGN)
    result = CliRunner().invoke(main, ["expand", "--json", str(path)])
    assert result.exit_code == 0, result.output
    # standard JSON (issue 13): infinity is the string "inf", never the token Infinity
    records = decode_inf(json.loads(result.stdout, parse_constant=_reject))
    campaign = load_campaign(path)
    assert [r["run_id"] for r in records] == [r.run_id for r in campaign.runs]
    for rec, run in zip(records, campaign.runs, strict=True):
        assert rec["params"] == run.params and rec["engine"] == "dem"
        assert rec["axes"] == run.axes and rec["seed"] == run.seed
        assert rec["init"] == run.init and rec["after"] == run.after
        assert rec["stop"] == {"strain": 4, "rel_error": 0.05, "min_strain": None}
    assert any(math.isinf(r["params"]["Pstar"]) for r in records)
    assert "Infinity" not in result.stdout and '"inf"' in result.stdout


def test_table_shows_ids_axes_and_chain(write_campaign):
    path = write_campaign(CAMPAIGN)
    result = CliRunner().invoke(main, ["expand", str(path)])
    assert result.exit_code == 0, result.output
    campaign = load_campaign(path)
    lines = result.stdout.splitlines()
    assert "4 runs" in lines[0] and lines[1].split() == ["run_id", "I", "Pstar", "seed", "init"]
    for run in campaign.runs:
        row = next(line for line in lines if line.startswith(run.run_id))
        assert ("inf" in row) == math.isinf(run.params["Pstar"])
        assert (run.after in row) if run.after else ("random packing" in row)


def test_expand_writes_nothing(write_campaign, tmp_path):
    path = write_campaign(CAMPAIGN)
    before = sorted(tmp_path.rglob("*"))
    CliRunner().invoke(main, ["expand", str(path)])
    CliRunner().invoke(main, ["expand", "--json", str(path)])
    assert sorted(tmp_path.rglob("*")) == before
