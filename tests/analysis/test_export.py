"""``wetshear export`` and ``wetshear show --render`` on real (small, short) dem runs, one
recorded with ``sample.snapshots`` and one without (as made before snapshots existed)."""

from __future__ import annotations

import gsd.hoomd
import numpy as np
import pytest
from click.testing import CliRunner

from wetshear.analysis.export import run_simulation
from wetshear.analysis.render import campaign_snapshots, representative_runs
from wetshear.campaign.expand import load_campaign
from wetshear.cli import main
from wetshear.execution.runner import execute_run, run_store
from wetshear.execution.trajectory import simulation_frame

PNG = b"\x89PNG\r\n\x1a\n"


def _campaign(folder, snapshots: bool):
    extra = ", snapshots: {every_strain: 0.02}" if snapshots else ""
    path = folder / ("snap.yaml" if snapshots else "plain.yaml")
    path.write_text("name: c\nengine: dem\noutput: out\nbase: {N: 64, Pstar: 1.0}\n"
                    "grid: {I: [0.3, 0.2]}\nstop: {strain: 0.05}\n"
                    f"sample: {{every_strain: 0.01, microstructure_every_strain: 0.05{extra}}}\n"
                    "checkpoint: {every_strain: 0.02}\n")
    return load_campaign(path)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(campaign with snapshots, campaign without), every run done."""
    out = []
    for snapshots in (True, False):
        c = _campaign(tmp_path_factory.mktemp("snap" if snapshots else "plain"), snapshots)
        for run in c.runs:
            assert execute_run(c.output, run)["outcome"] == "done"
        out.append(c)
    return out


def _dir(campaign, k=0):
    return run_store(campaign.output, campaign.runs[k].run_id).run_dir


def _read(path):
    with gsd.hoomd.open(str(path), "r") as traj:
        return list(traj)


def test_export_final_state_of_a_run_without_snapshots(runs):
    _, plain = runs
    run_dir = _dir(plain)
    res = CliRunner().invoke(main, ["export", str(run_dir)])
    assert res.exit_code == 0, res.output
    path = run_dir / "export" / "final.gsd"
    assert str(path) in res.output
    (frame,) = _read(path)
    store = run_store(plain.output, plain.runs[0].run_id)
    sim = run_simulation(store)
    sim.load_state(store.latest_checkpoint().state)
    expected = simulation_frame(sim)
    assert frame.configuration.step == sim.steps and float(frame.log["wetshear/strain"][0]) == sim.strain
    np.testing.assert_array_equal(frame.particles.position, expected.particles.position)
    np.testing.assert_array_equal(frame.bonds.group, expected.bonds.group)
    np.testing.assert_array_equal(frame.log["bonds/normal_force"], expected.log["bonds/normal_force"])


def test_export_checkpoints_oldest_first_and_snapshots_as_xyz(runs, tmp_path):
    snap, _ = runs
    run_dir = _dir(snap)
    res = CliRunner().invoke(main, ["export", str(run_dir), "--frames", "checkpoints",
                                    "-o", str(tmp_path / "c.gsd")])
    assert res.exit_code == 0, res.output
    strains = [float(f.log["wetshear/strain"][0]) for f in _read(tmp_path / "c.gsd")]
    assert len(strains) == 2 and strains[0] < strains[1]
    res = CliRunner().invoke(main, ["export", str(run_dir), "--frames", "snapshots",
                                    "--format", "xyz"])
    assert res.exit_code == 0, res.output
    text = (run_dir / "export" / "snapshots.xyz").read_text().splitlines()
    frames = [k for k, line in enumerate(text) if line.startswith("Lattice=") or " Lattice=" in line]
    assert len(frames) == 3 == run_store(snap.output, snap.runs[0].run_id).snapshot_frames()
    assert int(text[0]) == 64 and len(text) == 3 * 66


def test_export_of_missing_snapshots_is_one_sentence(runs):
    _, plain = runs
    res = CliRunner().invoke(main, ["export", str(_dir(plain)), "--frames", "snapshots"])
    assert res.exit_code == 2
    assert "no snapshot frames" in res.stderr and "Traceback" not in res.output


@pytest.mark.parametrize("which", [0, 1])
def test_show_render_writes_the_picture(runs, which):
    campaign = runs[which]  # from the trajectory, and from the final checkpoint
    run_dir = _dir(campaign)
    res = CliRunner().invoke(main, ["show", str(run_dir), "--render", "--no-plots"])
    assert res.exit_code == 0, res.output
    path = run_dir / "plots" / "snapshot.png"
    assert path.read_bytes()[:8] == PNG and str(path) in res.output


def test_campaign_snapshots_draw_the_representative_runs(runs):
    snap, _ = runs
    picked = representative_runs(snap)
    assert sorted(r.axes["I"] for r in picked) == [0.2, 0.3]  # the ends of the I axis
    paths = campaign_snapshots(snap)
    assert len(paths) == 2 and all(p.read_bytes()[:8] == PNG for p in paths)
    assert all(p.parent == snap.output / "figures" / "snapshots" for p in paths)
