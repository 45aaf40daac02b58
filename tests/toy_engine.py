"""A tiny deterministic engine for testing the campaign machinery (never a user engine).

``N`` independent Ornstein–Uhlenbeck variables relax towards ``mean``:

    x_i(t + dt) = x_i + relaxation (mean - x_i) dt + noise sqrt(dt) xi_i,   xi_i ~ N(0, 1)

with one PCG64 stream (its state is part of the engine state). ``mu`` = the sample mean of
x (expectation ``mean`` in steady state), ``Phi`` = ``Phi_mean`` + 0.1 (mean - mu). Strain =
steps * dt * rate. The update runs in a numba ``prange`` kernel and the mean is a serial
fixed-order sum, so the trajectory is independent of the thread count, as the determinism
contract of :mod:`wetshear.engine` requires.

Register it for subprocesses with
``WETSHEAR_EXTRA_ENGINES="toy=tests.toy_engine:ToyParams:ToySimulation"`` and the repository
root on ``PYTHONPATH``. With ``WETSHEAR_TOY_COUNTER=<file>`` every initialization and every
``advance_to`` appends a line ``init <tag> <pid>`` / ``advance <tag> <from_step> <to_step>``
(``tag`` = hash of params and seed), so tests can count the work done on each run.
"""

from __future__ import annotations

import hashlib
import json
import math
import os

import numba
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from wetshear.engine import Simulation
from wetshear.errors import RunFailure


class ToyParams(BaseModel):
    model_config = ConfigDict(extra="forbid")

    N: int = Field(64, ge=1, description="number of OU variables")
    dt: float = Field(0.01, gt=0.0, description="time step")
    rate: float = Field(1.0, gt=0.0, description="shear rate: strain = steps dt rate")
    relaxation: float = Field(5.0, gt=0.0, description="relaxation rate")
    noise: float = Field(0.5, ge=0.0, description="noise amplitude")
    mean: float = Field(0.5, description="steady mean of mu")
    Phi_mean: float = Field(0.6, description="steady mean of Phi")
    fail_at_strain: float = Field(math.inf, description="raise RunFailure past this strain")
    nan_at_strain: float = Field(math.inf, description="produce NaN past this strain")
    sleep: float = Field(0.0, ge=0.0, description="wall seconds slept per step (slow runs)")


@numba.njit(parallel=True, cache=True)
def _ou_step(x, xi, a, b, mean):
    for i in numba.prange(x.shape[0]):
        x[i] = x[i] + a * (mean - x[i]) + b * xi[i]


@numba.njit(cache=True)
def _ordered_mean(x):
    s = 0.0
    for i in range(x.shape[0]):
        s += x[i]
    return s / x.shape[0]


def _pcg_to_arrays(state: dict) -> dict[str, np.ndarray]:
    s, inc = state["state"]["state"], state["state"]["inc"]
    words = [(v >> 64) & (2**64 - 1) for v in (s, inc)] + [v & (2**64 - 1) for v in (s, inc)]
    return {"rng_words": np.array(words, dtype=np.uint64),
            "rng_extra": np.array([state["has_uint32"], state["uinteger"]], dtype=np.uint64)}


def _pcg_from_arrays(words: np.ndarray, extra: np.ndarray) -> dict:
    hi_s, hi_i, lo_s, lo_i = (int(w) for w in words)
    return {"bit_generator": "PCG64",
            "state": {"state": (hi_s << 64) | lo_s, "inc": (hi_i << 64) | lo_i},
            "has_uint32": int(extra[0]), "uinteger": int(extra[1])}


class ToySimulation(Simulation):
    finite_columns = ("mu", "Phi")
    name = "toy"

    def initialize(self, seed, start=None):
        p = self.params
        self._rng = np.random.Generator(np.random.PCG64(seed))
        if start is not None:
            self._x = np.array(start["x"], dtype=np.float64)
        else:
            spread = p.noise / math.sqrt(2 * p.relaxation)
            self._x = p.mean + spread * self._rng.standard_normal(p.N)
        self._steps = 0
        # the tag names the trajectory: every parameter but the wall-clock `sleep`
        physics = p.model_dump(mode="json", exclude={"sleep"})
        self._tag = hashlib.sha1((json.dumps(physics, sort_keys=True) + str(seed)
                                  + ("chained" if start is not None else "")).encode()
                                 ).hexdigest()[:12]
        self._count(f"init {self._tag} {os.getpid()}")

    def _count(self, line):
        path = os.environ.get("WETSHEAR_TOY_COUNTER")
        if path:
            fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                os.write(fd, (line + "\n").encode())
            finally:
                os.close(fd)

    def state(self):
        return {"x": self._x.copy(), "steps": np.array(self._steps, dtype=np.int64),
                "tag": np.frombuffer(self._tag.encode(), dtype=np.uint8).copy(),
                **_pcg_to_arrays(self._rng.bit_generator.state)}

    def load_state(self, state):
        self._x = np.array(state["x"], dtype=np.float64)
        self._steps = int(state["steps"])
        self._tag = bytes(state["tag"]).decode()
        bitgen = np.random.PCG64()
        bitgen.state = _pcg_from_arrays(state["rng_words"], state["rng_extra"])
        self._rng = np.random.Generator(bitgen)

    @property
    def strain(self):
        return self._steps * self.params.dt * self.params.rate

    @property
    def time(self):
        return self._steps * self.params.dt

    @property
    def steps(self):
        return self._steps

    def advance_to(self, strain):
        p = self.params
        first = self._steps
        a, b = p.relaxation * p.dt, p.noise * math.sqrt(p.dt)
        while self.strain < strain:
            if self.strain >= p.fail_at_strain:
                raise RunFailure(f"toy failure requested at strain {p.fail_at_strain}")
            _ou_step(self._x, self._rng.standard_normal(p.N), a, b, p.mean)
            if self.strain >= p.nan_at_strain:
                self._x[:] = np.nan
            if p.sleep:
                import time

                time.sleep(p.sleep)
            self._steps += 1
        self._count(f"advance {self._tag} {first} {self._steps}")

    def sample(self):
        mu = float(_ordered_mean(self._x))
        # a measurement that is undefined at some instants (like the fabric of distant
        # bridges when no bridge exists): NaN on every other sample, which must not fail
        # the run because it is not one of the engine's finite_columns
        sometimes = float(self._x[0]) if self._steps % 2 == 0 else float("nan")
        return {"mu": mu, "Phi": self.params.Phi_mean + 0.1 * (self.params.mean - mu),
                "sometimes_undefined": sometimes}

    def microstructure(self):
        hist, _ = np.histogram(self._x, bins=8, range=(self.params.mean - 2, self.params.mean + 2))
        return {"histogram": hist.astype(np.float64), "x": self._x.copy()}

    def configuration(self):
        """A made-up cell of the N variables (for the snapshot machinery): grain i sits on
        a cubic lattice, displaced along 1 by x_i; pairs (i, i + 1) for even i carry a force
        x_i along their branch; the cell is sheared at ``rate`` (image shift = strain L2)."""
        from wetshear.measure.configuration import Configuration, PairData
        from wetshear.space.lees_edwards import nearest_image_real, wrap_positions

        N = self.params.N
        side = math.ceil(N ** (1 / 3))
        L = 1.5 * side
        grid = np.stack(np.unravel_index(np.arange(N), (side, side, side)), axis=1) * 1.5 + 0.75
        pos = grid.astype(float)
        pos[:, 0] += self._x
        shift = (self.strain * L) % L
        wrap_positions(pos, L, L, L, shift)
        i = np.arange(0, N - 1, 2)
        j = i + 1
        d = pos[j] - pos[i]
        dx, dy, dz = nearest_image_real(d[:, 0].copy(), d[:, 1].copy(), d[:, 2].copy(), L, L, L, shift)
        branch = np.stack([dx, dy, dz], axis=1)
        n = branch / np.linalg.norm(branch, axis=1)[:, None]
        fn = self._x[i]
        M = len(i)
        pairs = PairData(i=i, j=j, branch=branch, gap=np.linalg.norm(branch, axis=1) - 1.0,
                         force=fn[:, None] * n, force_normal_elastic=np.abs(fn),
                         force_normal_viscous=np.zeros(M), force_capillary=np.zeros(M),
                         force_tangential=np.zeros((M, 3)), contact=(i % 4 == 0),
                         bridge=(i % 4 == 2), contact_age=np.full(M, np.nan),
                         bridge_age=np.full(M, np.nan))
        vel = np.zeros((N, 3))
        vel[:, 0] = self.params.rate * pos[:, 1] + self._x
        return Configuration(positions=pos, velocities=vel, diameters=np.ones(N),
                             masses=np.full(N, math.pi / 6), box=np.array([L, L, L]),
                             shear_rate=self.params.rate, image_shift=shift, strain=self.strain,
                             time=self.time, pairs=pairs, parameters={},
                             angular_velocities=np.stack([self._x] * 3, axis=1))
