"""Helpers (no tests) of the merge/fits/plots tests: hand-written campaign run folders in exactly the format
of docs/architecture.md (params.json, status.json, result.json), so merge/fits/plots are
tested without any engine."""

from __future__ import annotations

import json
import math
from pathlib import Path

from wetshear.campaign.spec import (
    Campaign,
    CheckpointRule,
    ExecutorSpec,
    RunSpec,
    SampleRule,
    StopRule,
)


def make_campaign(tmp_path: Path, axes: dict, *, engine: str = "dem", seeds=(1,), exclude=()) -> Campaign:
    """A Campaign over the cartesian product of ``axes`` (minus ``exclude``, a list of axis
    dicts), one RunSpec per point and seed, run ids ``r<k>``."""
    import itertools

    runs = []
    names = list(axes)
    k = 0
    for combo in itertools.product(*axes.values()):
        point = dict(zip(names, combo, strict=False))
        if any(all(point[a] == v for a, v in ex.items()) for ex in exclude):
            continue
        for seed in seeds:
            runs.append(RunSpec(run_id=f"r{k:03d}", engine=engine, params=dict(point), seed=seed,
                                axes=dict(point), init={"packing": "random"},
                                stop=StopRule(strain=10.0), sample=SampleRule(),
                                checkpoint=CheckpointRule()))
            k += 1
    return Campaign(name="test", path=tmp_path / "test.yaml", output=tmp_path / "out",
                    engine=engine, axes={a: list(v) for a, v in axes.items()}, runs=runs,
                    executor=ExecutorSpec(), raw={"name": "test", "engine": engine})


def write_run(campaign: Campaign, run: RunSpec, values: dict | None, *, state: str = "done",
              strain: float = 10.0, localized: bool = False, microstructure: dict | None = None,
              drift: dict | None = None, no_plateau: tuple[str, ...] = (),
              ordered: bool | None = None) -> Path:
    """Write a run folder; ``values`` = {name: (mean, err)} or None for no result.json;
    ``drift`` = ``steady.drift`` ({column: bool}; None: a result older than the drift test);
    ``ordered``: result.json's bond-order flag (None: a result older than it);
    ``no_plateau``: the values whose blocking curve reached no plateau."""
    d = campaign.run_dir(run)
    d.mkdir(parents=True, exist_ok=True)
    (d / "params.json").write_text(json.dumps({"run_id": run.run_id, "engine": run.engine,
                                               "params": run.params, "seed": run.seed,
                                               "axes": run.axes, "init": run.init}))
    (d / "status.json").write_text(json.dumps({"state": state, "strain": strain, "target": 10.0,
                                               "wall_time": 1.5, "reason": None}))
    if values is not None:
        result = {
            "run_id": run.run_id, "engine": run.engine, "params": run.params, "axes": run.axes,
            "seed": run.seed, "strain": strain, "state": state,
            "steady": {"transient_strain": 1.0, "method": "test", "n_samples": 900,
                       "window": [1.0, strain], "plateau_reached": True},
            "values": {name: {"mean": m, "err": e, "plateau": name not in no_plateau,
                              "units": "1", "long_name": f"test {name}"}
                       for name, (m, e) in values.items()},
            "localized": localized,
            "microstructure": microstructure or {},
            "provenance": {"wetshear_version": "test"},
        }
        if drift is not None:
            result["steady"]["drift"] = drift
        if ordered is not None:
            result["ordered"] = ordered
        (d / "result.json").write_text(json.dumps(result, allow_nan=True))
    return d


DEM_AXES = {"I": [0.3, 0.03, 0.1], "Pstar": [1.0, math.inf]}
