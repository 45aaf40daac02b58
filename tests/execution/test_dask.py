"""The Dask executor (a LocalCluster) runs a campaign, chaining included, to results that are
bitwise identical to the local process pool's."""

from __future__ import annotations

import pytest

from wetshear.campaign.expand import load_campaign
from wetshear.execution.executors import DaskExecutor, LocalExecutor
from wetshear.execution.runner import run_store
from wetshear.execution.schedule import run_campaign

from .helpers import assert_same_run, write_campaign

BLOCKS = dict(base="N: 32", grid="mean: [0.1, 0.2], relaxation: [4.0, 6.0]",
              stop="{strain: 1.0}", extra="init: {chain: mean}")


def test_dask_local_cluster_matches_local_executor_bitwise(tmp_path, toy_env):
    distributed = pytest.importorskip("dask.distributed")
    local = load_campaign(write_campaign(tmp_path / "local.yaml", output="local", **BLOCKS))
    code = run_campaign(local, local.runs, executor=LocalExecutor(jobs=2, threads=1),
                        tty=False, install_signals=False)
    assert code == 0
    dask = load_campaign(write_campaign(tmp_path / "dask.yaml", output="dask", **BLOCKS))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        code = run_campaign(dask, dask.runs, executor=DaskExecutor(client=client), tty=False,
                            install_signals=False)
        assert code == 0
        # same resume rules: a second pass finds everything done and submits nothing
        assert run_campaign(dask, dask.runs, executor=DaskExecutor(client=client), tty=False,
                            install_signals=False) == 0
    assert any(r.after for r in dask.runs)
    for a, b in zip(local.runs, dask.runs, strict=True):
        assert a.run_id == b.run_id
        assert run_store(dask.output, b.run_id).status()["state"] == "done"
        assert_same_run(run_store(local.output, a.run_id), run_store(dask.output, b.run_id))
