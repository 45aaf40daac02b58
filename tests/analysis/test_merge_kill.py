"""SIGKILL while dataset.nc is written (issue 12 §3): the file on disk is always either
the previous dataset or the new one, complete, never half-written."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import xarray as xr

from wetshear.analysis.merge import open_dataset, write_dataset

WRITER = textwrap.dedent("""
    import sys
    import numpy as np, xarray as xr
    from wetshear.analysis.merge import write_dataset
    path, n = sys.argv[1], int(sys.argv[2])
    big = np.arange(n, dtype=float)
    k = 0
    print("ready", flush=True)
    while True:  # rewrite the dataset as fast as possible until killed
        k += 1
        write_dataset(xr.Dataset({"x": ("i", big + k), "k": ((), float(k))}), path)
""")


def test_a_killed_writer_leaves_a_complete_dataset(tmp_path):
    path = tmp_path / "dataset.nc"
    n = 200_000
    write_dataset(xr.Dataset({"x": ("i", np.arange(n, dtype=float)), "k": ((), 0.0)}), path)
    rng = np.random.default_rng(7)
    for _ in range(5):
        proc = subprocess.Popen([sys.executable, "-c", WRITER, str(path), str(n)],
                                stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(float(rng.uniform(0.2, 1.0)))
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        ds = open_dataset(path)  # never a truncated or half-written file
        k = float(ds["k"])
        np.testing.assert_array_equal(ds["x"].values, np.arange(n, dtype=float) + k)


def test_disk_full_while_writing_the_dataset_keeps_the_previous_one(tmp_path, monkeypatch):
    """ENOSPC in the middle of writing dataset.nc (merge) or fits.nc (analyse): one
    sentence naming the file and the full disk, the previous file intact."""
    import errno

    import pytest

    from wetshear.atomic import WriteError

    path = tmp_path / "dataset.nc"
    old = xr.Dataset({"x": ("i", np.arange(10.0))})
    write_dataset(old, path)

    def full(self, target, *args, **kwargs):
        with open(target, "wb") as fh:
            fh.write(b"CDF\x01partial")  # half a file, then the disk is full
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", full)
    with pytest.raises(WriteError) as info:
        write_dataset(xr.Dataset({"x": ("i", np.arange(20.0))}), path)
    assert info.value.disk_full and str(path) in str(info.value)
    monkeypatch.undo()
    np.testing.assert_array_equal(open_dataset(path)["x"].values, np.arange(10.0))
    assert [p.name for p in tmp_path.iterdir()] == ["dataset.nc"]  # no temporary left
