"""Snapshot frames as a viewer reads them: files opened with gsd's own reader
(``gsd.hoomd.open``, what HOOMD, freud and OVITO's GSD support build on) carry the engine's
positions, box and per-grain fields to float32 rounding, and the triclinic box wraps and
replicates the Lees–Edwards cell the way the engine does."""

from __future__ import annotations

import gsd.hoomd
import numpy as np
import pytest

from wetshear.execution.trajectory import Trajectory, simulation_frame, snapshot_configuration
from wetshear.measure.configuration import Configuration
from wetshear.measure.snapshot import PAIR_TYPES, extxyz_frame, gsd_frame, view_of_frame

from .helpers import le_separation, make_pairs

F32 = np.float32


def hoomd_minimum_image(d, box):
    """HOOMD-blue's ``BoxDim::minImage`` (z, then y with the tilts, then x) of (M, 3) vectors
    ``d`` in the box ``(Lx, Ly, Lz, xy, xz, yz)``: the viewer's convention, written from
    HOOMD's documentation, not from wetshear's Lees–Edwards code."""
    Lx, Ly, Lz, xy, xz, yz = (float(x) for x in box)
    d = np.array(d, float)
    k = np.round(d[:, 2] / Lz)
    d -= k[:, None] * np.array([xz * Lz, yz * Lz, Lz])
    k = np.round(d[:, 1] / Ly)
    d -= k[:, None] * np.array([xy * Ly, Ly, 0.0])
    d[:, 0] -= np.round(d[:, 0] / Lx) * Lx
    return d


def hoomd_fractional(p, box):
    """Fractional coordinates of positions in a HOOMD box (inside: all in [-1/2, 1/2))."""
    Lx, Ly, Lz, xy, xz, yz = (float(x) for x in box)
    f = np.empty_like(np.asarray(p, float))
    f[:, 2] = p[:, 2] / Lz
    f[:, 1] = (p[:, 1] - yz * p[:, 2]) / Ly
    f[:, 0] = (p[:, 0] - xy * p[:, 1] - (xz - xy * yz) * p[:, 2]) / Lx
    return f


def hand_made(shift: float, seed: int = 0, N: int = 300) -> Configuration:
    """Random grains in a 7 x 5 x 6 cell with image shift ``shift``; pairs of close
    grains, many of them across the sheared boundary."""
    rng = np.random.default_rng(seed)
    box = np.array([7.0, 5.0, 6.0])
    pos = rng.uniform(0, 1, (N, 3)) * box
    pos[: N // 3, 1] = rng.uniform(0, 0.4, N // 3)  # near the bottom: pairs with the top row
    d = le_separation(pos[:, None].repeat(N, 1).reshape(-1, 3), np.tile(pos, (N, 1)), box, shift)
    dist = np.linalg.norm(d, axis=1).reshape(N, N)
    i, j = np.nonzero(np.triu(dist < 1.05, 1))
    diam = np.ones(N)
    pairs = make_pairs(i, j, le_separation(pos[i], pos[j], box, shift), diam, F0=1.0, D0=0.1)
    vel = rng.standard_normal((N, 3))
    return Configuration(positions=pos, velocities=vel, diameters=diam, masses=np.full(N, 0.5),
                         box=box, shear_rate=0.1, image_shift=shift, strain=1.0, time=10.0,
                         pairs=pairs, parameters={}, angular_velocities=rng.standard_normal((N, 3)))


def write_and_read(path, frames):
    traj = Trajectory(path)
    traj.append(frames)
    with gsd.hoomd.open(str(path), "r") as t:  # the reader of the format's own package
        return list(t)


def periodic_difference(a, b, box, shift):
    return le_separation(np.asarray(a, float), np.asarray(b, float), box, shift)


@pytest.mark.parametrize("shift", [0.0, 1.3, 3.4, 3.6, 6.9])
def test_triclinic_box_wraps_and_replicates_like_the_lees_edwards_cell(tmp_path, shift):
    config = hand_made(shift)
    (frame,) = write_and_read(tmp_path / "t.gsd", [gsd_frame(config, step=7)])
    box = np.asarray(frame.configuration.box, float)
    L1, L2 = config.box[:2]
    # the tilt is the image shift (mod L1), the smallest one
    np.testing.assert_allclose(box[:3], config.box, rtol=1e-7)
    assert abs(box[3]) <= 0.5 * L1 / L2 + 1e-7 and box[4] == box[5] == 0.0
    k = (box[3] * L2 - shift) / L1
    assert abs(k - round(k)) < 1e-6
    # every grain inside the HOOMD box
    p = np.asarray(frame.particles.position, float)
    f = hoomd_fractional(p, box)
    assert np.all(f >= -0.5 - 1e-6) and np.all(f < 0.5 + 1e-6)
    # the same grains: back in the cell, within float32 rounding of the engine's positions
    back = p + config.box / 2
    assert np.max(np.abs(periodic_difference(config.positions, back, config.box, shift))) < 1e-5
    # the viewer's minimum image of each bond is the engine's nearest Lees-Edwards image
    group = np.asarray(frame.bonds.group, np.int64)
    assert len(group) > 50
    across = np.abs(config.pairs.branch[:, 1] - (config.positions[config.pairs.j, 1]
                                                 - config.positions[config.pairs.i, 1])) > 1
    assert across.sum() > 10  # pairs that cross the sheared boundary are tested
    keep = config.pairs.contact | config.pairs.bridge
    np.testing.assert_array_equal(group, np.stack([config.pairs.i, config.pairs.j], 1)[keep])
    image = hoomd_minimum_image(p[group[:, 1]] - p[group[:, 0]], box)
    np.testing.assert_allclose(image, config.pairs.branch[keep], atol=2e-5)


def test_per_grain_and_pair_fields(tmp_path):
    config = hand_made(2.2, seed=1)
    (frame,) = write_and_read(tmp_path / "t.gsd", [gsd_frame(config, step=7)])
    p, N = config.pairs, len(config.diameters)
    assert frame.configuration.step == 7 and frame.particles.N == N
    assert frame.particles.types == ["grain"] and list(frame.bonds.types) == list(PAIR_TYPES)
    np.testing.assert_array_equal(frame.particles.diameter, config.diameters.astype(F32))
    com = config.velocities - config.velocities.mean(axis=0)  # equal masses
    np.testing.assert_allclose(frame.particles.velocity, com, rtol=1e-6, atol=1e-6)
    log = frame.log
    np.testing.assert_allclose(log["particles/peculiar_velocity"], config.peculiar_velocities(),
                               rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(log["particles/angular_velocity"],
                                  config.angular_velocities.astype(F32))
    force = np.zeros((N, 3))
    contacts, bridges = np.zeros(N, int), np.zeros(N, int)
    for k in range(len(p.i)):
        force[p.j[k]] += p.force[k]
        force[p.i[k]] -= p.force[k]
        contacts[[p.i[k], p.j[k]]] += p.contact[k]
        bridges[[p.i[k], p.j[k]]] += p.bridge[k]
    np.testing.assert_allclose(log["particles/force"], force, rtol=1e-5, atol=1e-4)
    np.testing.assert_array_equal(log["particles/contact_count"], contacts)
    np.testing.assert_array_equal(log["particles/bridge_count"], bridges)
    keep = p.contact | p.bridge
    n = p.branch[keep] / np.linalg.norm(p.branch[keep], axis=1)[:, None]
    np.testing.assert_allclose(log["bonds/normal_force"], np.sum(p.force[keep] * n, 1),
                               rtol=1e-5, atol=1e-4)
    np.testing.assert_array_equal(frame.bonds.typeid, np.where(p.contact[keep], 0, 1))
    np.testing.assert_array_equal(log["bonds/bridge"], p.bridge[keep])
    assert float(log["wetshear/strain"][0]) == 1.0 and float(log["wetshear/image_shift"][0]) == 2.2
    view = view_of_frame(frame)
    np.testing.assert_allclose(view.branch, p.branch[keep], atol=2e-5)


def test_extended_xyz_holds_the_same_cell(tmp_path):
    config = hand_made(4.1, seed=2)
    (frame,) = write_and_read(tmp_path / "t.gsd", [gsd_frame(config, step=3)])
    lines = extxyz_frame(frame).splitlines()
    assert int(lines[0]) == len(config.diameters) == len(lines) - 2
    header = lines[1]
    lattice = np.array(header.split('Lattice="')[1].split('"')[0].split(), float).reshape(3, 3)
    np.testing.assert_allclose(lattice[1], [frame.configuration.box[3] * 5.0, 5.0, 0], rtol=1e-6)
    assert "Properties=species:S:1:pos:R:3:velo:R:3:radius:R:1:peculiar_velocity:R:3" in header
    rows = np.array([line.split()[1:] for line in lines[2:]], float)
    pos = rows[:, :3]
    frac = np.linalg.solve(lattice.T, pos.T).T  # inside the cell spanned from the origin
    assert np.all(frac > -1e-6) and np.all(frac < 1 + 1e-6)
    origin = lattice.sum(axis=0) / 2
    back = pos - origin + config.box / 2
    assert np.max(np.abs(periodic_difference(config.positions, back, config.box, 4.1))) < 1e-5
    np.testing.assert_allclose(rows[:, 6], 0.5)  # radius


# -- the engines ---------------------------------------------------------------------------
def _dem():
    from wetshear.dem.engine import DEMSimulation
    from wetshear.dem.params import DEMParams

    sim = DEMSimulation(DEMParams(N=64, I=0.3, Pstar=1.0))
    sim.initialize(seed=3)
    sim.advance_to(0.05)
    return sim


def _suspension():
    from wetshear.suspension.engine import SuspensionSimulation
    from wetshear.suspension.params import SuspensionParams

    sim = SuspensionSimulation(SuspensionParams(N=64, Vi=0.05, Phi=0.5))
    sim.initialize(3)
    sim.advance_to(0.7)  # image shift past L1/2: the smallest tilt is negative
    return sim


@pytest.fixture(scope="module", params=["dem", "suspension"])
def engine_frame(request, tmp_path_factory):
    sim = {"dem": _dem, "suspension": _suspension}[request.param]()
    path = tmp_path_factory.mktemp(request.param) / "trajectory.gsd"
    (frame,) = write_and_read(path, [simulation_frame(sim)])
    return request.param, sim, frame


def test_gsd_reader_gets_the_engine_state(engine_frame):
    name, sim, frame = engine_frame
    config = snapshot_configuration(sim)
    box = np.asarray(frame.configuration.box, float)
    np.testing.assert_array_equal(box[:3], config.box.astype(F32))
    k = (float(F32(box[3] * box[1])) - config.image_shift) / config.box[0]
    assert abs(k - round(k)) < 1e-5 and config.image_shift > 0
    assert frame.configuration.step == sim.steps
    p = np.asarray(frame.particles.position, float)
    f = hoomd_fractional(p, box)
    assert np.all(np.abs(f) <= 0.5 + 1e-6)
    if name == "dem":  # the engine's own state: unit-cube positions times the cell edges
        L = sim.state()["cell"][:3]
        engine_positions = sim.positions()
        np.testing.assert_allclose(L, config.box)
    else:
        engine_positions = sim.state()["positions"]
    diff = periodic_difference(engine_positions, p + config.box / 2, config.box, config.image_shift)
    assert np.max(np.abs(diff)) < 4 * np.finfo(F32).eps * config.box.max()
    view = view_of_frame(frame)
    np.testing.assert_allclose(view.positions, engine_positions, atol=1e-5 * config.box.max())
    np.testing.assert_array_equal(frame.particles.diameter, config.diameters.astype(F32))
    np.testing.assert_array_equal(frame.log["particles/peculiar_velocity"],
                                  config.peculiar_velocities().astype(F32))
    if name == "dem":
        omega = np.empty((sim.params.N, 3))
        omega[sim.state()["grain_id"]] = sim.state()["omega"]
        np.testing.assert_array_equal(frame.log["particles/angular_velocity"], omega.astype(F32))
    pairs = config.pairs
    counts = np.bincount(pairs.i[pairs.contact], minlength=len(p)) + np.bincount(
        pairs.j[pairs.contact], minlength=len(p))
    np.testing.assert_array_equal(frame.log["particles/contact_count"], counts)
    assert counts.sum() > 0
    group = np.asarray(frame.bonds.group, np.int64)
    image = hoomd_minimum_image(p[group[:, 1]] - p[group[:, 0]], box)
    branch = {(a, b): r for a, b, r in zip(pairs.i, pairs.j, pairs.branch, strict=True)}
    np.testing.assert_allclose(image, [branch[(a, b)] for a, b in group], atol=1e-4)
    contact = np.asarray(frame.bonds.typeid) == 0
    assert np.all(np.asarray(frame.log["bonds/gap"])[contact] < 0)
    assert np.all(np.asarray(frame.log["bonds/elastic_normal_force"])[contact] > 0)
    fn = np.array([np.dot(f, r) / np.linalg.norm(r) for f, r in zip(pairs.force, pairs.branch,
                                                                   strict=True)])
    by_pair = dict(zip(zip(pairs.i, pairs.j, strict=True), fn, strict=True))
    np.testing.assert_allclose(frame.log["bonds/normal_force"],
                               np.array([by_pair[(a, b)] for a, b in group]), rtol=1e-6, atol=1e-6)
