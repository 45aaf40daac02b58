"""Snapshot frames during a run (``sample.snapshots``): identity-neutral, one frame per grid
strain, and a trajectory consistent with the checkpoints after interruptions, SIGKILL,
uncovered or torn frames, extension and corruption."""

from __future__ import annotations

import os
import signal

import gsd.fl
import gsd.hoomd
import numpy as np
import pytest

from wetshear.campaign.expand import load_campaign
from wetshear.execution.runner import execute_run, run_store
from wetshear.execution.trajectory import Trajectory, simulation_frame

from .helpers import assert_same_run, run_interrupted, toy_run, wait_for, wetshear, write_campaign
from .test_disk_faults import small_tmpfs  # noqa: F401 - the fixture

SAMPLE = "{every_strain: 0.05, microstructure_every_strain: 0.25%s}"
SNAPSHOTS = ", snapshots: {every_strain: 0.1}"


def chunks(path) -> list[dict[str, bytes]]:
    """Every chunk of every frame of a GSD file, as bytes (frame by frame)."""
    with gsd.fl.open(name=str(path), mode="r") as f:
        names = f.find_matching_chunk_names("")
        return [{n: f.read_chunk(frame=k, name=n).tobytes() for n in names
                 if f.chunk_exists(frame=k, name=n)} for k in range(f.nframes)]


def strains(path) -> np.ndarray:
    with gsd.hoomd.open(str(path), "r") as traj:
        return np.array([float(fr.log["wetshear/strain"][0]) for fr in traj])


def test_snapshot_rule_changes_neither_run_identity_nor_trajectory(tmp_path, toy_env):
    plain = load_campaign(write_campaign(tmp_path / "a.yaml", output="a", sample=SAMPLE % ""))
    snap = load_campaign(write_campaign(tmp_path / "b.yaml", output="b",
                                        sample=SAMPLE % SNAPSHOTS))
    assert [r.run_id for r in plain.runs] == [r.run_id for r in snap.runs]
    for c in (plain, snap):
        assert execute_run(c.output, c.runs[0])["outcome"] == "done"
    a, b = run_store(plain.output, plain.runs[0].run_id), run_store(snap.output, snap.runs[0].run_id)
    assert_same_run(a, b)
    assert not a.trajectory_path.exists()
    # one frame at every multiple of 0.1 up to the stop strain 2.0 (the first step at or after it)
    s = strains(b.trajectory_path)
    assert len(s) == 21 == b.snapshot_frames()
    assert np.all(s >= np.arange(21) * 0.1 - 1e-12) and np.all(s - np.arange(21) * 0.1 < 0.01 + 1e-12)


def test_last_frame_is_the_final_state(tmp_path, toy_env):
    from wetshear.engine import get_engine

    run = toy_run(stop=1.0, snapshot_every=0.25)
    execute_run(tmp_path, run)
    store = run_store(tmp_path, "toyrun")
    entry = get_engine("toy")
    sim = entry.load_simulation()(entry.load_params_model().model_validate(run.params))
    sim.load_state(store.latest_checkpoint().state)
    expected = Trajectory(tmp_path / "one.gsd")
    expected.append([simulation_frame(sim)])
    last = chunks(store.trajectory_path)[-1]
    for name, data in chunks(expected.path)[0].items():
        if name in last:  # a chunk equal to frame 0's is not repeated (HOOMD schema)
            assert last[name] == data, name


def test_interruptions_leave_one_frame_per_grid_strain(tmp_path, toy_env):
    run = toy_run(stop=1.0, snapshot_every=0.1)
    execute_run(tmp_path / "ref", run)
    stop = tmp_path / "stop"
    stop.touch()
    outcomes = run_interrupted(tmp_path / "cut", run, stop, 100)
    assert outcomes.count("interrupted") > 10
    ref, cut = (run_store(tmp_path / d, "toyrun").trajectory_path for d in ("ref", "cut"))
    assert len(chunks(ref)) == 11
    assert chunks(cut) == chunks(ref)


def test_frames_beyond_the_checkpoint_and_a_torn_frame_are_cut_on_resume(tmp_path, toy_env):
    run = toy_run(stop=1.0, snapshot_every=0.1, checkpoint_every=0.3)
    execute_run(tmp_path / "ref", run)
    stop = tmp_path / "stop"
    stop.touch()
    for _ in range(3):
        assert execute_run(tmp_path / "cut", run, stop_file=stop)["outcome"] == "interrupted"
    store = run_store(tmp_path / "cut", "toyrun")
    covered = store.snapshot_frames()
    traj = Trajectory(store.trajectory_path)
    assert 0 < covered == len(traj)
    # a session that died after appending frames, before its checkpoint: two whole frames
    # and the first bytes of a third
    extra = traj.read([len(traj) - 1])[0]
    traj.append([extra, extra])
    with open(traj.path, "ab") as fh:
        fh.write(os.urandom(1000))
    assert len(traj) == covered + 2 and store.snapshot_frames() == covered
    stop.unlink()
    assert execute_run(tmp_path / "cut", run)["outcome"] == "done"
    assert chunks(traj.path) == chunks(run_store(tmp_path / "ref", "toyrun").trajectory_path)


def test_extension_continues_the_trajectory(tmp_path, toy_env):
    execute_run(tmp_path / "ext", toy_run(stop=1.0, snapshot_every=0.1))
    execute_run(tmp_path / "ext", toy_run(stop=2.0, snapshot_every=0.1))
    execute_run(tmp_path / "straight", toy_run(stop=2.0, snapshot_every=0.1))
    ext, straight = (run_store(tmp_path / d, "toyrun").trajectory_path for d in ("ext", "straight"))
    assert len(chunks(ext)) == 21
    assert chunks(ext) == chunks(straight)


def test_unreadable_trajectory_is_kept_aside_with_a_warning(tmp_path, toy_env):
    run = toy_run(stop=1.0, snapshot_every=0.1)
    stop = tmp_path / "stop"
    stop.touch()
    execute_run(tmp_path, run, stop_file=stop)
    store = run_store(tmp_path, "toyrun")
    store.trajectory_path.write_bytes(b"not a gsd file")
    stop.unlink()
    out = execute_run(tmp_path, run)
    assert out["outcome"] == "done"
    assert any("unreadable" in w for w in out["warnings"])
    assert store.trajectory_path.with_name("trajectory.gsd.corrupt").read_bytes() == b"not a gsd file"
    s = strains(store.trajectory_path)  # the frames from the resume on
    assert len(s) == store.snapshot_frames() and s[0] > 0 and s[-1] >= 1.0


@pytest.mark.parametrize("kill_after", [1])
def test_sigkill_then_resume_leaves_no_duplicated_or_missing_frame(tmp_path, toy_env, kill_after):
    blocks = dict(stop="{strain: 3.0}", sample=SAMPLE % SNAPSHOTS,
                  checkpoint="{every_strain: 0.5, every_seconds: 300}")
    ref = load_campaign(write_campaign(tmp_path / "ref.yaml", output="ref", base="N: 64", **blocks))
    assert execute_run(ref.output, ref.runs[0])["outcome"] == "done"
    path = write_campaign(tmp_path / "c.yaml", output="out", base="N: 64, sleep: 0.004", **blocks)
    campaign = load_campaign(path)
    store = run_store(campaign.output, campaign.runs[0].run_id)
    proc = wetshear("run", path, wait=False)
    wait_for(lambda: max((s for s, _ in store.checkpoints.paths()), default=-1) >= kill_after,
             what="checkpoints")
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert 0 < store.snapshot_frames() < 31
    done = wetshear("run", path)
    assert done.returncode == 0, done.output
    reference = chunks(run_store(ref.output, ref.runs[0].run_id).trajectory_path)
    assert len(reference) == 31
    assert chunks(store.trajectory_path) == reference


@pytest.mark.parametrize("engine, base, grid", [
    ("dem", "{N: 64, Pstar: 1.0}", "{I: [0.3]}"),
    ("suspension", "{N: 32, Phi: 0.5}", "{Vi: [0.05]}"),
])
def test_both_engines_record_frames_without_changing_their_run(tmp_path, engine, base, grid):
    from wetshear.measure.snapshot import view_of_frame

    stores = []
    for name, extra in (("plain", ""), ("snap", ", snapshots: {every_strain: 0.02}")):
        path = tmp_path / f"{name}.yaml"
        path.write_text(f"name: {name}\nengine: {engine}\noutput: {name}\nbase: {base}\n"
                        f"grid: {grid}\nstop: {{strain: 0.04}}\n"
                        f"sample: {{every_strain: 0.01, microstructure_every_strain: 0.02{extra}}}\n"
                        "checkpoint: {every_strain: 0.02}\n")
        c = load_campaign(path)
        assert execute_run(c.output, c.runs[0])["outcome"] == "done"
        stores.append(run_store(c.output, c.runs[0].run_id))
    assert stores[0].run_dir.name == stores[1].run_dir.name  # the same run id
    assert_same_run(*stores)
    frames = Trajectory(stores[1].trajectory_path).read()
    assert len(frames) == 3 == stores[1].snapshot_frames()
    last = view_of_frame(frames[-1])
    assert last.strain == stores[1].status()["strain"] and len(last.positions) in (32, 64)
    assert last.step == stores[1].latest_checkpoint().book["steps"]


def test_full_disk_while_appending_frames_stops_resumably(tmp_path, small_tmpfs, toy_env):  # noqa: F811
    """A real 1.2 MB file system fills up while frames are appended: the run stops at its
    last checkpoint (disk_full, resumable) and, with space again, finishes with the
    trajectory of an uninterrupted run."""
    import subprocess

    run = toy_run(stop=2.0, snapshot_every=0.1, checkpoint_every=0.5, N=2000)
    execute_run(tmp_path / "ref", run)
    out = execute_run(small_tmpfs / "out", run)
    assert out["outcome"] == "disk_full", out
    assert "trajectory.gsd" in out["reason"] and "the disk is full" in out["reason"]
    store = run_store(small_tmpfs / "out", "toyrun")
    assert store.snapshot_frames() < 21
    subprocess.run(["mount", "-o", "remount,size=20m", str(small_tmpfs)], check=True)
    assert execute_run(small_tmpfs / "out", run)["outcome"] == "done"
    assert chunks(store.trajectory_path) == chunks(run_store(tmp_path / "ref", "toyrun").trajectory_path)
    assert_same_run(run_store(tmp_path / "ref", "toyrun"), store)
