"""LAMMPS ``atom_style sphere`` data files (the peer's start states) read into our units."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from wetshear.bench.lammps_io import read_lammps_data, write_lammps_data
from wetshear.peers import peer_path

SHARED = peer_path("lammps")
needs_shared = pytest.mark.skipif(not SHARED.is_dir(),
                                  reason=f"peer files not present at {SHARED} (shared bench folder)")

SYNTHETIC = """LAMMPS data file via write_data, version 29 Sep 2021, timestep = 1234

3 atoms
1 atom types

-1.0 4.0 xlo xhi
0.5 5.5 ylo yhi
0 5 zlo zhi
2.0 0 0 xy xz yz

Atoms # sphere

3 1 1.2 1.909859317102744 2.0 3.0 4.0 0 1 0
1 1 1.0 1.909859317102744 1.0 1.5 1.0 1 0 0
2 1 0.8 1.909859317102744 4.5 5.0 0.2 0 0 -1

Velocities

2 0.2 0.0 0.0 0 0 1.5
3 0.3 0.1 -0.1 0.5 0 0
1 0.1 0.0 0.0 0 0 0
"""


def test_synthetic_file_is_parsed_in_reduced_units(tmp_path):
    f = tmp_path / "three.data"
    f.write_text(SYNTHETIC)
    d = read_lammps_data(f)
    assert d.timestep == 1234 and d.N == 3
    assert list(d.ids) == [1, 2, 3]  # sorted by id
    assert np.allclose(d.box, [5.0, 5.0, 5.0]) and np.allclose(d.tilt, [2.0, 0, 0])
    assert np.allclose(d.positions[0], [2.0, 1.0, 1.0])  # shifted to the origin
    assert np.allclose(d.diameters, [1.0, 0.8, 1.2])
    assert np.allclose(d.masses, d.diameters**3)  # density 6/pi -> m = d^3
    assert np.allclose(d.velocities[1], [0.2, 0, 0]) and np.allclose(d.angular_velocities[1], [0, 0, 1.5])
    assert list(d.images[2]) == [0, 1, 0]
    # unwrapped: + ix Lx + iy xy along x
    assert np.allclose(d.unwrapped_positions()[2], d.positions[2] + [2.0, 5.0, 0.0])
    le = d.lees_edwards_positions()
    assert np.all(le >= 0) and np.all(le < d.box)
    assert np.allclose((le - d.positions) / d.box[0], np.rint((le - d.positions) / d.box[0]))
    assert d.delta == pytest.approx(2.0)


@pytest.mark.parametrize("name", ["roundtrip.data", "roundtrip.data.gz"])
def test_write_then_read_round_trips(tmp_path, name):
    rng = np.random.default_rng(0)
    box = np.array([6.0, 7.0, 8.0])
    pos = rng.random((20, 3)) * box
    vel = rng.normal(size=(20, 3))
    om = rng.normal(size=(20, 3))
    d = rng.uniform(0.9, 1.1, 20)
    write_lammps_data(tmp_path / name, pos, box, diameters=d, velocities=vel,
                      angular_velocities=om, xy=4.5, timestep=7)
    back = read_lammps_data(tmp_path / name)
    assert back.timestep == 7
    assert np.array_equal(back.box, box)
    assert np.array_equal(back.diameters, d)
    assert np.array_equal(back.velocities, vel) and np.array_equal(back.angular_velocities, om)
    # the tilt is written as the equivalent one in [-Lx/2, Lx/2): same lattice, same Delta
    assert back.delta == pytest.approx(4.5)
    assert np.allclose(back.lees_edwards_positions(), pos, atol=1e-12)


def _le_overlaps(d):
    """Overlaps of the pairs that straddle the sheared y boundary, from LE positions."""
    p = d.lees_edwards_positions()
    L = d.box
    low = p[p[:, 1] < 1.2]
    high = p[p[:, 1] > L[1] - 1.2]
    r = low[None, :, :] - high[:, None, :]
    r[..., 1] += L[1]
    r[..., 0] += d.delta  # image of 'low' above the top boundary moves by +Delta
    r[..., 0] -= L[0] * np.rint(r[..., 0] / L[0])
    r[..., 2] -= L[2] * np.rint(r[..., 2] / L[2])
    return 1.0 - np.linalg.norm(r, axis=-1)


@needs_shared
@pytest.mark.parametrize("name,phi", [("packing_phi0.595.data.gz", 0.595),
                                      ("steady_I0.1.data.gz", None),
                                      ("steady_vc_phi0.5766.data.gz", 0.57656)])
def test_shipped_peer_states_are_dense_sheared_packings(name, phi):
    d = read_lammps_data(SHARED / name)
    assert d.N == 4000
    assert np.allclose(d.diameters, 1.0) and np.allclose(d.masses, 1.0)
    if phi is not None:
        assert d.phi == pytest.approx(phi, abs=2e-4)
    else:
        assert 0.57 < d.phi < 0.58
    # across the sheared boundary the Lees-Edwards image gives contact-scale overlaps only
    # (P = 1: h ~ 2.5e-4 a); a wrong shift convention would show overlaps ~ a
    assert _le_overlaps(d).max() < 5e-3


@needs_shared
def test_peer_velocities_carry_the_streaming_profile():
    d = read_lammps_data(SHARED / "steady_vc_phi0.5766.data.gz")
    slope = np.polyfit(d.positions[:, 1], d.velocities[:, 0], 1)[0]
    assert slope == pytest.approx(0.1, rel=0.05)  # gamma_dot = I = 0.1
    # zero at y = ylo: the mean v_x equals gamma_dot <y>
    assert np.mean(d.velocities[:, 0]) == pytest.approx(0.1 * np.mean(d.positions[:, 1]), rel=0.05)


@pytest.mark.skipif(shutil.which("lmp") is None, reason="LAMMPS (lmp) not installed")
def test_lammps_reads_what_we_write(tmp_path):
    from wetshear.dem.packing import random_packing

    pos, box = random_packing(64, 0)
    write_lammps_data(tmp_path / "p.data", pos, box, xy=0.3 * box[0])
    deck = tmp_path / "in.read"
    deck.write_text("units lj\natom_style sphere\nboundary p p p\nread_data p.data\n"
                    "variable phi equal count(all)*PI/6.0/vol\n"
                    "print \"PHI $(v_phi:%.10f) N $(count(all))\"\n")
    out = subprocess.run(["lmp", "-in", "in.read", "-log", "none"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=60).stdout
    line = [x for x in out.splitlines() if x.startswith("PHI")][0].split()
    assert int(line[3]) == 64
    assert float(line[1]) == pytest.approx(64 * np.pi / 6 / np.prod(box), rel=1e-8)
