"""A liquid-migration run (docs/migration.md) interrupted at every trigger event and resumed
from its checkpoints is bitwise identical to an uninterrupted one (films and bridge volumes
in the checkpointed state; issue 30 item 1)."""

from __future__ import annotations

from wetshear.campaign.spec import CheckpointRule, RunSpec, SampleRule, StopRule
from wetshear.dem.params import DEMParams
from wetshear.execution.runner import execute_run, run_store

from .helpers import assert_same_run, run_interrupted


def _run(stop: float) -> RunSpec:
    params = DEMParams(N=64, I=0.1, Pstar=1.0, capillary={"migration": {"chi": 0.8}})
    return RunSpec(run_id="migr", engine="dem", params=params.model_dump(), seed=1,
                   axes={"I": 0.1}, init={"packing": "random"},
                   stop=StopRule(strain=stop, rel_error=None, min_strain=None),
                   sample=SampleRule(every_strain=0.02, microstructure_every_strain=0.1),
                   checkpoint=CheckpointRule(every_strain=0.1, every_seconds=300.0))


def test_an_interrupted_migration_run_resumes_bitwise(tmp_path):
    run = _run(0.2)
    execute_run(tmp_path / "ref", run)
    stop = tmp_path / "stop"
    stop.touch()
    outcomes = run_interrupted(tmp_path / "cut", run, stop, 40)
    assert outcomes[-1] == "done" and outcomes.count("interrupted") >= 5
    ref, cut = run_store(tmp_path / "ref", "migr"), run_store(tmp_path / "cut", "migr")
    assert_same_run(ref, cut)
    state = cut.latest_checkpoint().state
    assert {"film_volume", "bridge_volume"} <= set(state)
    ts = ref.timeseries()
    lt = ts["liquid_total"]  # a^3, float sums of the exact quanta
    assert lt.max() - lt.min() <= 1e-14 * lt.max()
