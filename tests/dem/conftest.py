"""Fixtures of the dem engine tests: one warm-up of the numba kernels per session and small
helpers that drive the pair kernel with prescribed kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.dem import kernel as K
from wetshear.dem.engine import DEMSimulation, placeholder_packing
from wetshear.dem.params import DEMParams


@pytest.fixture(scope="session")
def warm_kernels():
    """Compile (or load from the numba cache) every kernel once per session."""
    p = DEMParams(N=27, I=0.1, Pstar=1.0)
    sim = DEMSimulation(p)
    pos, box = placeholder_packing(27, 0)
    sim.set_configuration(pos, box)
    sim.advance_steps(3)
    sim.sample()
    sim.configuration()
    return True


class PairProbe:
    """One pair (grains 0 and 1) in a large, unsheared-looking cell, driven by hand.

    ``step(r0, r1, v0, v1, w0, w1)`` evaluates the pair kernel once at the given positions
    (length units, inside the box), velocities and angular velocities and returns the force
    exerted by 0 on 1 (3,) and the tangential spring (3,) (history kept between calls).
    """

    def __init__(self, params: DEMParams, box=(20.0, 20.0, 20.0), delta=0.0):
        self.sim = DEMSimulation(params)
        self.box = np.array(box, float)
        self.delta = float(delta)
        self.istart = np.array([0, 1, 1], np.int64)  # grain 0 owns pair 0, grain 1 none
        self.pj = np.array([1], np.int64)
        self.spring = np.zeros((1, 3))
        self.bridge = np.zeros(1, np.bool_)
        self.cbirth = -np.ones(1)
        self.bbirth = -np.ones(1)
        self.hprev = np.zeros(1)
        self.seen = -np.ones(1, np.int64)
        self.k = 0
        self.t = 0.0
        self.dt = self.sim.dt

    def step(self, r0, r1, v0=(0, 0, 0), v1=(0, 0, 0), w0=(0, 0, 0), w1=(0, 0, 0)):
        L = self.box
        s = np.array([r0, r1], float) / L
        sd = np.array([v0, v1], float) / L
        w = np.array([w0, w1], float)
        pfw = np.zeros((1, 6))
        own = np.zeros((2, 6))
        # three tiles in three rows, j's tile two rows after i's: the pair is far
        tiles = np.array([0, 1, 1, 2], np.int64)
        sweeps, sweep_tiles = K.tile_schedule(3, 1, 2)
        shares = K.sweep_shares(sweeps, sweep_tiles, K.tile_work(tiles, np.zeros(1, np.int64)), 1)
        far = K.far_pairs(np.zeros(1, np.int64), self.pj, tiles, 1, 2)
        vir = np.zeros(3)
        maxh = np.zeros(3)
        self.t += self.dt
        K._pair_forces(s, sd, w, self.istart, self.pj, self.spring, self.bridge, self.cbirth,
                       self.bbirth, self.hprev, self.seen, self.k, pfw, own, self.sim.consts,
                       self.sim.flags, L[0], L[1], L[2], 0.0, self.delta, self.t, vir, maxh,
                       np.zeros(1, np.int64), *K.pair_work(1, 1), tiles, sweep_tiles, shares, far,
                       K.no_liquid(2))
        # as run_steps does on return: pairs out of range now have fresh history
        K._reset_stale_history(self.seen, self.k, self.spring, self.bridge, self.cbirth,
                               self.bbirth, self.hprev)
        self.k += 1
        # the action on j: summed into own[j] at once (near pair) or stored in pfw for the
        # corrector's gather (far pair: this one, see the tiles above)
        assert far[0]
        on_j = pfw[0, :3]
        # action on j and reaction on i must balance
        np.testing.assert_array_equal(own[0, :3], -on_j)
        return on_j.copy(), self.spring[0].copy()


@pytest.fixture
def pair_probe(warm_kernels):
    return PairProbe


def two_grain_sim(params: DEMParams, r0, r1, v0, v1, w0=(0, 0, 0), w1=(0, 0, 0), box=(12.0, 12.0, 12.0)):
    """A DEMSimulation of two grains (volume control, tiny shear rate) away from the
    cell boundaries, with the given positions and total velocities."""
    sim = DEMSimulation(params)
    sim.set_configuration(np.array([r0, r1], float), np.array(box, float),
                          velocities=np.array([v0, v1], float),
                          angular_velocities=np.array([w0, w1], float))
    return sim


@pytest.fixture
def make_two_grain_sim(warm_kernels):
    return two_grain_sim
