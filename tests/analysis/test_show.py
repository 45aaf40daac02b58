"""``wetshear show``: summary table from result.json, plots written as PNG."""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner

from wetshear.analysis.show import format_value, show_command
from wetshear.cli import main
from wetshear.errors import InputError
from wetshear.plots.run import write_plots
from wetshear.statistics.steady import summarize


def synthetic_series(n=3000, seed=0):
    rng = np.random.default_rng(seed)
    strain = np.arange(n) * 0.01
    return {"strain": strain, "time": strain * 10,
            "mu": 0.35 + 0.2 * np.exp(-strain) + 0.02 * rng.standard_normal(n),
            "Phi": 0.6 + 0.002 * rng.standard_normal(n),
            "sigma22_over_P": 1 + 0.05 * rng.standard_normal(n),
            "z_c": 4.1 + 0.05 * rng.standard_normal(n)}


def run_folder(tmp_path):
    ts = synthetic_series()
    s = (np.arange(100) + 0.5) / 100
    micro = {"strain": np.arange(5.0) * 5, "velocity_profile": np.tile(s, (5, 1)),
             "solid_fraction_profile": np.full((5, 100), 0.6)}
    result = {**summarize(ts, micro), "run_id": "abc123", "engine": "dem", "seed": 1,
              "axes": {"I": 0.1, "Pstar": 1.0}, "params": {"I": 0.1, "Pstar": 1.0},
              "strain": 30.0, "state": "done"}
    run = tmp_path / "abc123"
    run.mkdir()
    (run / "params.json").write_text(json.dumps({"run_id": "abc123", "engine": "dem",
                                                 "seed": 1, "axes": result["axes"],
                                                 "params": result["params"]}))
    (run / "result.json").write_text(json.dumps(result))
    return run, ts, result


def test_format_value_rounds_to_the_error():
    assert format_value(0.352614, 0.0019) == "0.3526 ± 0.0019"
    assert format_value(12.5, 0.33) == "12.50 ± 0.33"
    assert format_value(None, None) == "n/a"


def test_show_prints_the_summary_table(tmp_path):
    run, _, result = run_folder(tmp_path)
    out = CliRunner().invoke(main, ["show", str(run), "--no-plots"])
    assert out.exit_code == 0, out.output
    assert "abc123" in out.output and "I=0.1" in out.output
    mu = result["values"]["mu"]
    assert format_value(mu["mean"], mu["err"]) in out.output
    assert "transient: strain" in out.output and "localized: no" in out.output


def test_show_writes_plots(tmp_path):
    run, ts, result = run_folder(tmp_path)
    show_command(run, plots=True)
    assert (run / "plots" / "profiles.png").stat().st_size > 0
    written = write_plots(tmp_path / "p", ts, result, {})
    assert [p.name for p in written] == ["timeseries.png", "profiles.png"]


def test_show_rejects_a_folder_that_is_not_a_run(tmp_path):
    with pytest.raises(InputError):
        show_command(tmp_path, plots=False)


def test_show_reads_a_real_run_folder(tmp_path, monkeypatch):
    """End to end with the test-only toy engine: the runner writes the run store and
    result.json (via summarize), show reads them back and plots the time series."""
    import sys
    from pathlib import Path

    repo = Path(__file__).resolve().parents[2]
    if str(repo) not in sys.path:
        sys.path.insert(0, str(repo))
    monkeypatch.setenv("WETSHEAR_EXTRA_ENGINES", "toy=tests.toy_engine:ToyParams:ToySimulation")
    from tests.toy_engine import ToyParams
    from wetshear import engine
    from wetshear.campaign.spec import CheckpointRule, RunSpec, SampleRule, StopRule
    from wetshear.execution.runner import execute_run

    run = RunSpec(run_id="toyrun", engine="toy", params=ToyParams().model_dump(), seed=1,
                  axes={"mean": 0.5}, init={"packing": "random"}, stop=StopRule(strain=3.0),
                  sample=SampleRule(every_strain=0.01, microstructure_every_strain=0.5),
                  checkpoint=CheckpointRule(every_strain=1.0, every_seconds=300.0))
    try:
        execute_run(tmp_path, run)
    finally:
        engine._ENGINES.pop("toy", None)
    run_dir = tmp_path / "runs" / "toyrun"
    result = json.loads((run_dir / "result.json").read_text())
    assert "mu" in result["values"] and "steady" in result
    show_command(run_dir, plots=True)
    assert (run_dir / "plots" / "timeseries.png").exists()
