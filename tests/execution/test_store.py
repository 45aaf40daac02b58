"""Run store: atomic files, checksummed checkpoints, crash-consistent sample readers."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.atomic import read_json, write_json
from wetshear.execution.checkpoint import CheckpointSet, CorruptCheckpoint, decode, encode
from wetshear.execution.store import RunStore


def test_atomic_json_write_replaces_whole_file_and_leaves_no_temporaries(tmp_path):
    path = tmp_path / "status.json"
    write_json(path, {"state": "pending", "strain": float("inf")})
    write_json(path, {"state": "done", "strain": 2.0})
    assert read_json(path) == {"state": "done", "strain": 2.0}
    assert [p.name for p in tmp_path.iterdir()] == ["status.json"]


def test_checkpoint_round_trip_is_bitwise():
    state = {"x": np.random.default_rng(0).standard_normal(17), "n": np.array(3, np.int64)}
    back, book = decode(encode(state, {"strain": 0.5}))
    assert book == {"strain": 0.5}
    for k in state:
        assert back[k].dtype == state[k].dtype and back[k].tobytes() == state[k].tobytes()


@pytest.mark.parametrize("damage", ["truncate", "flip", "empty"])
def test_damaged_checkpoint_fails_verification(damage):
    data = bytearray(encode({"x": np.arange(100.0)}, {"strain": 1.0}))
    if damage == "truncate":
        data = data[: len(data) - 7]
    elif damage == "flip":
        data[-50] ^= 0x01
    else:
        data = bytearray()
    with pytest.raises(CorruptCheckpoint):
        decode(bytes(data))


def test_only_newest_and_previous_checkpoints_are_kept(tmp_path):
    cs = CheckpointSet(tmp_path)
    for i in range(4):
        cs.save({"i": np.array(i)}, {"strain": float(i)})
    assert [seq for seq, _ in cs.paths()] == [3, 2]
    assert cs.latest().book["strain"] == 3.0


def test_corrupt_newest_checkpoint_falls_back_to_previous_and_is_kept(tmp_path):
    cs = CheckpointSet(tmp_path)
    cs.save({"i": np.array(1)}, {"strain": 1.0})
    newest = cs.save({"i": np.array(2)}, {"strain": 2.0})
    newest.write_bytes(newest.read_bytes()[:-10])
    reported = []
    ckpt = cs.latest(on_corrupt=lambda p, why: reported.append((p.name, why)), quarantine=True)
    assert ckpt.book["strain"] == 1.0
    assert reported and reported[0][0] == newest.name and "truncated" in reported[0][1]
    assert (tmp_path / (newest.name + ".corrupt")).exists()  # never silently discarded


def test_no_valid_checkpoint_is_an_error_not_a_fresh_start(tmp_path):
    cs = CheckpointSet(tmp_path)
    cs.save({"i": np.array(1)}, {"strain": 1.0}).write_bytes(b"garbage")
    with pytest.raises(CorruptCheckpoint, match="no valid checkpoint"):
        cs.latest()


def test_readers_return_only_samples_covered_by_the_checkpoint(tmp_path):
    store = RunStore(tmp_path / "run")
    seg = {"strain": np.array([0.0, 0.1]), "mu": np.array([0.3, 0.4])}
    store.write_segment("timeseries", 0, seg)
    store.checkpoints.save({"x": np.zeros(1)},
                           {"segments": {"timeseries": 1, "microstructure": 0}})
    # a segment written by a session that crashed before its checkpoint
    store.write_segment("timeseries", 1, {"strain": np.array([0.2]), "mu": np.array([9.0])})
    ts = store.timeseries()
    assert ts["strain"].tolist() == [0.0, 0.1] and ts["mu"].tolist() == [0.3, 0.4]
    assert store.microstructure() == {}


def test_readers_of_a_run_never_checkpointed_are_empty(tmp_path):
    store = RunStore(tmp_path / "run")
    assert store.timeseries() == {} and store.microstructure() == {}
    assert store.status()["state"] == "pending"


def test_segments_with_changed_columns_concatenate_with_nan_fill():
    """A run resumed by a newer wetshear may sample other columns: nothing is lost, the
    missing samples are NaN (also for microstructure arrays with trailing shape)."""
    import numpy as np

    from wetshear.execution.store import concat_samples

    old = {"strain": np.array([0.1, 0.2]), "Delta": np.array([1.0, 2.0]),
           "hist": np.ones((2, 3))}
    new = {"strain": np.array([0.3]), "image_shift": np.array([3.0])}
    out = concat_samples([old, new])
    assert list(out) == ["strain", "Delta", "hist", "image_shift"]
    assert np.array_equal(out["strain"], [0.1, 0.2, 0.3])
    assert np.array_equal(out["Delta"], [1.0, 2.0, np.nan], equal_nan=True)
    assert np.array_equal(out["image_shift"], [np.nan, np.nan, 3.0], equal_nan=True)
    assert out["hist"].shape == (3, 3) and np.isnan(out["hist"][2]).all()
    assert concat_samples([]) == {}
