"""``DEMSimulation``: the ``dem`` engine behind the protocol of :mod:`wetshear.engine`.

Sheared wet frictional spheres (SPEC §1.1–1.7) in reduced units a = m = P = 1
(Et = kappa^(3/2), gamma_dot = I, F0 = 1/P*). The Python layer only prepares constants,
owns the state arrays and calls the compiled step loop :func:`wetshear.dem.kernel.run_steps`,
which advances many steps per call and returns for neighbour-list rebuilds.

Documented choices
------------------
* Monodisperse grains (a = 1, m = 1, I_rot = m a^2/10); a_eff = a, m* = m/2.
* Default time step ``dt = dt_fraction * t_c`` with t_c the undamped Hertz binary contact
  time at peak force max(P a^2, F0) (:func:`contact.hertz_contact_time`); dt_fraction = 0.014
  gives dt = 5.1e-4 for kappa = 8400 when dry (t_c = 0.0366).
* Cell mass for the L2 control: ``cell_mass`` x N m (default 0.01 N m, docs/dem.md "Cell
  mass" for the measurements behind it): light enough that a fresh packing sheared at
  I = 0.562 reaches its steady Phi within ~2 strain units at N = 4000 (with 0.1 N m the cell
  coasted out to Phi = 0.23 and needed > 10 strain units to come back), heavy enough that
  the cell mode stays slower than a binary contact.
* Coulomb cone on N_e (SPEC §1.2; LAMMPS differs, see ``contact.py``).
* Stress ``sigma_12`` reported as the symmetric part (sigma_12 + sigma_21)/2 of
  sum F_a r_b / Omega; with our conventions it is negative in forward shear, ``mu`` uses
  its absolute value.
* Chaining (``initialize(seed, start=state)``): positions, velocities (peculiar part kept,
  streaming part re-scaled to the new gamma_dot), springs and bridges are kept; strain,
  time and steps restart at 0 and the ages of existing contacts/bridges restart at 0.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from wetshear.dem import kernel as K
from wetshear.dem import migration as MG
from wetshear.dem import snapshot_kernels as SK
from wetshear.dem.capillary import LAWS, RULES, law_constants, rupture_distance
from wetshear.dem.contact import hertz_contact_time, tangential_stiffness_ratio
from wetshear.dem.neighbours import (
    carry_history,
    cell_order,
    grain_pair_csr,
    orient_pairs,
    take_rows,
)
from wetshear.dem.params import DEMParams
from wetshear.engine import Simulation, State
from wetshear.errors import RunFailure
from wetshear.space.lees_edwards import streaming_rate
from wetshear.space.neighbours import pairs_within_unit

STATE_VERSION = 2
MASS = 1.0
DIAMETER = 1.0
INERTIA = MASS * DIAMETER**2 / 10.0

# Bounds of the solid fraction outside which a run fails as a runaway cell (see
# DEMSimulation._check_cell): far below any dense flow the study sheared (Phi >= 0.45 at
# I = 0.562) and above any packing with overlaps up to the max_overlap bound.
MIN_PHI = 0.05
MAX_PHI = 1.0


def max_pairs(N: int, r_list: float, max_overlap: float) -> int:
    """Largest possible number of pairs closer than ``r_list`` among N spheres whose
    overlaps are below ``max_overlap``: a grain's neighbours within r_list have their
    centres in a shell whose volume, at the densest packing of spheres of the smallest
    possible centre distance d = a - max_overlap, holds at most
    0.7405 ((2 r_list + d)^3 - d^3) / d^3 of them (half of each pair counted)."""
    d = DIAMETER - max_overlap
    per_grain = 0.7405 * ((2.0 * r_list + d) ** 3 - d**3) / d**3
    return int(math.ceil(0.5 * N * per_grain)) + 16


_GRAIN_KEYS = ("s", "s_dot", "s_ddot", "s_dddot", "omega", "omega_dot", "omega_ddot", "nl_disp",
               "grain_id")
_PAIR_KEYS = ("pair_i", "pair_j", "tangential_spring", "bridge_alive", "contact_birth",
              "bridge_birth", "sqrt_overlap_prev")


def default_time_step(params: DEMParams) -> float:
    """dt_fraction x Hertz contact time at force scale max(P a^2, F0) (SPEC §1.5)."""
    if params.dt is not None:
        return float(params.dt)
    return params.dt_fraction * hertz_contact_time(max(1.0, params.F0), params.Et)


def placeholder_packing(N: int, seed: int, phi: float = 0.45) -> tuple[np.ndarray, np.ndarray]:
    """Simple-cubic lattice with small random displacements: a cheap start for unit tests
    (fresh runs use :func:`wetshear.dem.packing.random_packing`). Returns positions (N, 3)
    in [0, L)^3 and box (3,)."""
    rng = np.random.default_rng(seed)
    n = int(math.ceil(N ** (1.0 / 3.0) - 1e-9))
    # at most Phi, and never closer than 1.05 a on the lattice (no initial overlaps)
    L = max((N * math.pi / 6.0 / phi) ** (1.0 / 3.0), 1.05 * DIAMETER * n)
    spacing = L / n
    grid = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 3)
    sites = grid[rng.permutation(len(grid))[:N]]
    jitter = 0.5 * max(0.0, spacing - DIAMETER) * (rng.random((N, 3)) - 0.5)
    pos = ((sites + 0.5) * spacing + jitter) % L
    return pos.astype(np.float64), np.full(3, L)


def _packing(N: int, seed: int, progress=None):
    from wetshear.dem.packing import random_packing  # SPEC §1.6: dense random packing

    return random_packing(N, seed, progress=progress)


def _stress_parts(st) -> dict[str, np.ndarray]:
    """The (3, 3) parts of a computed :class:`wetshear.measure.stress.Stress` and ``total``
    (the model has no ``other`` part)."""
    from wetshear.measure.stress import PARTS

    parts = {k: getattr(st, k) for k in PARTS if k != "other"}
    parts["total"] = st.total
    return parts


class DEMSimulation(Simulation):
    """Pressure- (or volume-) controlled simple shear of N spheres in a Lees–Edwards cell.

    Parameters
    ----------
    params : DEMParams
    threads : int
        Numba threads (clamped to the number available).
    deterministic : bool
        Accepted for the protocol; the reductions are always fixed-order, bitwise
        identical on any thread count, at no measurable cost (see
        :func:`wetshear.dem.kernel._pair_share`).
    """

    name = "dem"
    # state-health columns; measurement columns may be NaN when undefined (no bridges ...)
    finite_columns = ("mu", "Phi", "L2", "sigma_11", "sigma_22", "sigma_33", "sigma_12", "pressure")

    def __init__(self, params: DEMParams | dict, *, threads: int = 1, deterministic: bool = True):
        if not isinstance(params, DEMParams):
            params = DEMParams.model_validate(params)
        super().__init__(params, threads=threads, deterministic=deterministic)
        p = self.params
        self.dt = default_time_step(p)
        self.shear_rate = p.shear_rate
        law = "none" if p.dry else p.capillary.law
        self.law = law
        self.D0 = 0.0 if law == "none" else rupture_distance(p.capillary.rupture, p.V, p.capillary.theta)
        # liquid migration (SPEC §1.11, docs/migration.md); inert when dry
        self.migration = None if law == "none" else p.capillary.migration
        self.mconsts = np.zeros(MG.N_MCONSTS)
        if self.migration is not None:
            mig = self.migration
            self.V_max = float(mig.V_max if mig.V_max is not None else p.V)
            rup = p.capillary.rupture
            mc = self.mconsts
            mc[MG.M_QUANTUM] = self.V_max / 2.0**MG.QUANTUM_BITS
            mc[MG.M_VMAX] = 2.0**MG.QUANTUM_BITS
            mc[MG.M_VMIN] = max(1.0, math.ceil(mig.V_min * 2.0**MG.QUANTUM_BITS))
            mc[MG.M_CHI] = mig.chi
            mc[MG.M_THETA] = p.capillary.theta
            mc[MG.M_RUPTURE] = MG.RUPTURES[rup] if isinstance(rup, str) else MG.RUPTURES["explicit"]
            mc[MG.M_D0X] = 0.0 if isinstance(rup, str) else float(rup)
            mc[MG.M_FULL_C1], mc[MG.M_FULL_C2], mc[MG.M_FULL_C3] = law_constants(
                law, self.V_max, p.capillary.theta, DIAMETER)
            # the list reaches the rupture gap of the largest bridge
            self.D0 = rupture_distance(rup, self.V_max, p.capillary.theta)
            mc[MG.M_FULL_D0] = self.D0
        self.reach = self.D0
        self.r_list = DIAMETER + self.reach + p.skin
        c1, c2, c3 = law_constants(law, p.V, p.capillary.theta, DIAMETER)
        consts = np.zeros(K.N_CONSTS)
        consts[K.C_A] = DIAMETER
        consts[K.C_SQRT_AEFF] = math.sqrt(DIAMETER)
        consts[K.C_ET] = p.Et
        mstar = MASS / 2.0
        consts[K.C_DAMP] = p.zeta * math.sqrt(2.0 * mstar * p.Et)
        consts[K.C_KT_RATIO] = tangential_stiffness_ratio(p.nu)
        consts[K.C_MU] = p.mu
        consts[K.C_F0] = p.F0
        consts[K.C_D0] = self.D0
        consts[K.C_CAP1], consts[K.C_CAP2], consts[K.C_CAP3] = c1, c2, c3
        consts[K.C_DT] = self.dt
        consts[K.C_GAMMA_DOT] = self.shear_rate
        consts[K.C_MASS] = MASS
        consts[K.C_INERTIA] = INERTIA
        consts[K.C_P] = 1.0
        consts[K.C_CELL_MASS] = p.cell_mass * p.N * MASS
        consts[K.C_SKIN] = p.skin
        consts[K.C_RLIST] = self.r_list
        consts[K.C_OVERLAP_BOUND] = p.max_overlap
        consts[K.C_REACH] = self.reach
        self.consts = consts
        flags = np.zeros(K.N_FLAGS, np.int64)
        flags[K.F_LAW] = LAWS[law]
        flags[K.F_RULE] = RULES["hysteresis" if p.capillary.hysteresis else "no_hysteresis"]
        flags[K.F_INTEGRATOR] = 0 if p.integrator == "gear3" else 1
        flags[K.F_CONTROL] = 0 if p.control == "pressure" else 1
        flags[K.F_CLAMP] = 1 if p.normal_clamp else 0
        flags[K.F_MIGRATION] = 0 if self.migration is None else 1
        self.flags = flags
        self._bc = np.zeros((0, 4))  # the bridges' own law constants (migration; derived)
        self._a: dict[str, np.ndarray] = {}
        self._steps = 0
        self.rebuilds = 0

    # -- creation -------------------------------------------------------------------------
    def initialize(self, seed: int, start: State | None = None) -> None:
        if start is not None:
            self._chain_from(start)
            return
        hook = self.progress_hook
        positions, box = _packing(self.params.N, seed, progress=None if hook is None else
                                  lambda **info: hook("packing", **info))
        self.set_configuration(positions, box)

    def set_configuration(self, positions: np.ndarray, box: np.ndarray,
                          velocities: np.ndarray | None = None,
                          angular_velocities: np.ndarray | None = None) -> None:
        """Start from given grains: positions (N, 3) in [0, L)^3 (length units), box (3,).

        ``velocities`` (N, 3) are total velocities (streaming part included, zero at
        x2 = 0); default: the affine profile gamma_dot x2 e1. ``angular_velocities`` (N, 3)
        default to the mean-flow spin -gamma_dot/2 e3. Strain, time, steps, Delta = 0."""
        positions = np.asarray(positions, np.float64)
        box = np.asarray(box, np.float64).reshape(3)
        N = positions.shape[0]
        if N != self.params.N:
            raise ValueError(f"got {N} positions for N = {self.params.N}")
        gd = self.shear_rate
        s = (positions / box) % 1.0
        s[s >= 1.0] = 0.0
        sd = np.zeros((N, 3))
        if velocities is None:
            sd[:, 0] = streaming_rate(s[:, 1], gd, box[0], box[1])
        else:
            sd[:] = np.asarray(velocities, np.float64) / box
        w = np.zeros((N, 3))
        if angular_velocities is None:
            w[:, 2] = -0.5 * gd
        else:
            w[:] = angular_velocities
        a = self._a = {}
        a["s"] = s
        a["s_dot"] = sd
        a["s_ddot"] = np.zeros((N, 3))
        a["s_dddot"] = np.zeros((N, 3))
        a["omega"] = w
        a["omega_dot"] = np.zeros((N, 3))
        a["omega_ddot"] = np.zeros((N, 3))
        a["nl_disp"] = np.zeros((N, 3))
        a["grain_id"] = np.arange(N, dtype=np.int64)
        cell = np.zeros(K.N_CELL)
        cell[K.K_L1], cell[K.K_L2], cell[K.K_L3] = box
        a["cell"] = cell
        a["nl_ref"] = np.zeros(2)
        for key, shape, dtype in (("pair_i", (0,), np.int64), ("pair_j", (0,), np.int64),
                                  ("tangential_spring", (0, 3), np.float64),
                                  ("bridge_alive", (0,), np.bool_),
                                  ("contact_birth", (0,), np.float64),
                                  ("bridge_birth", (0,), np.float64),
                                  ("sqrt_overlap_prev", (0,), np.float64)):
            a[key] = np.zeros(shape, dtype)
        if self.migration is not None:
            a["film_volume"] = np.zeros(N, np.int64)
            a["bridge_volume"] = np.zeros(0, np.int64)
        self._steps = 0
        self._rebuild()
        if self.migration is not None:
            a["film_volume"] = MG.even_films(self._initial_liquid(a["cell"]), a["grain_id"])

    def _initial_liquid(self, c: np.ndarray, bridges: int | None = None) -> int:
        """Total liquid of a migration run at its start, in quanta (docs/migration.md):
        ``film`` on every grain, or ``saturation`` x the pore volume of the initial
        cell ``c``, or (the default) V times the bridges the constant-V engine has at the
        start: ``bridges`` when given (a chain from a constant-V state), else those it
        forms at the first step (the contacts of the initial packing)."""
        mig, a = self.migration, self._a
        q = self.mconsts[MG.M_QUANTUM]
        N = self.params.N
        if mig.film is not None:
            total = N * int(round(mig.film / q))
        elif mig.saturation is not None:
            pores = c[K.K_L1] * c[K.K_L2] * c[K.K_L3] - N * math.pi * DIAMETER**3 / 6.0
            total = int(round(mig.saturation * pores / q))
        else:
            if bridges is None:
                pi, _ = pairs_within_unit(a["s"], c[K.K_L1], c[K.K_L2], c[K.K_L3], c[K.K_DELTA],
                                          DIAMETER)
                bridges = int(pi.shape[0])
            total = bridges * int(round(self.params.V / q))
        if total >= 2**62:
            raise RunFailure(f"initial liquid {total * q:.4g} a^3 is too large for the "
                             f"volume counts (at most {2**62 * q:.4g} a^3 with V_max = {self.V_max})")
        return total

    def liquid_total(self) -> int:
        """Total liquid (films + bridges) in quanta of ``mconsts[M_QUANTUM]`` a^3: an
        integer that migration conserves exactly (0 without migration)."""
        if self.migration is None:
            return 0
        return int(self._a["film_volume"].sum()) + int(self._a["bridge_volume"].sum())

    def _liquid_from_constant_v(self, start: State) -> State:
        """``start`` (a constant-V state: bridges without volumes) with the liquid of a
        migration run (docs/migration.md, chaining): every bridge of the state holds V
        (capped at V_max), so the capillary forces are those of the state; the run's
        liquid (``film``, ``saturation`` or, by default, V per inherited bridge) less what
        the bridges hold goes evenly to the films."""
        mc = self.mconsts
        alive = np.asarray(start["bridge_alive"]).astype(np.bool_)
        per = min(int(round(self.params.V / mc[MG.M_QUANTUM])), int(mc[MG.M_VMAX]))
        n_b = int(np.count_nonzero(alive))
        total = self._initial_liquid(np.asarray(start["cell"]), bridges=n_b)
        rest = total - n_b * per
        if rest < 0:
            q = mc[MG.M_QUANTUM]
            raise RunFailure(
                f"capillary.migration: the start state's {n_b} bridges hold {n_b * per * q:.4g} a^3 "
                f"(V = {min(self.params.V, self.V_max):.4g} each), more than the {total * q:.4g} a^3 "
                "of liquid that 'film' / 'saturation' give this run: raise them or leave both out "
                "(then the run's liquid is V per inherited bridge)")
        N = self.params.N
        gid = np.asarray(start["grain_id"]) if "grain_id" in start else np.arange(N, dtype=np.int64)
        out = dict(start)
        out["bridge_volume"] = np.where(alive, per, 0).astype(np.int64)
        out["film_volume"] = MG.even_films(rest, gid)
        return out

    def _chain_from(self, start: State) -> None:
        if self.migration is not None and "film_volume" not in start:
            start = self._liquid_from_constant_v(start)
        self.load_state(start, _check_params=False)
        a = self._a
        old_gd = float(start["shear_rate"])
        L1, L2 = a["cell"][K.K_L1], a["cell"][K.K_L2]
        # the streaming rate is linear in gamma_dot: add that of the rate difference
        a["s_dot"][:, 0] += streaming_rate(a["s"][:, 1], self.shear_rate - old_gd, L1, L2)
        for key in ("contact_birth", "bridge_birth"):
            a[key][a[key] >= 0.0] = 0.0
        self._steps = 0
        self._rebuild()

    # -- neighbour list -------------------------------------------------------------------
    def _check_cell(self) -> None:
        """Fail cleanly (RunFailure with the reason) when the cell left the range where a
        dense sheared packing can be, before any allocation sized by it: the neighbour
        search allocates cells ~ Omega / r_list^3 and pairs ~ N Phi r_list^3, so a cell that
        ran away (dilated without bound, collapsed, NaN) would otherwise end as a
        MemoryError deep inside a compiled kernel. Bounds: Phi <= MAX_PHI always and, under
        pressure control (where L2 moves), Phi >= MIN_PHI; a fixed cell may be as dilute as
        a test wants (two grains in a large box)."""
        c = self._a["cell"]
        L1, L2, L3 = c[K.K_L1], c[K.K_L2], c[K.K_L3]
        phi = self.params.N * math.pi * DIAMETER**3 / 6.0 / (L1 * L2 * L3)
        low = MIN_PHI if self.params.control == "pressure" else 0.0
        if not (low <= phi <= MAX_PHI):
            raise RunFailure(
                f"dem cell ran away at step {self._steps} (strain {self.strain:.4g}): L2 = "
                f"{L2:.4g} a, solid fraction {phi:.4g} outside [{MIN_PHI}, {MAX_PHI}] "
                f"(pressure control lost: the packing dilated or collapsed without bound)")

    def _check_pairs(self, M: int) -> None:
        """Fail cleanly when the neighbour list is larger than any packing of hard spheres
        with overlaps below ``max_overlap`` allows (:func:`max_pairs`)."""
        N = self.params.N
        bound = max_pairs(N, self.r_list, self.params.max_overlap)
        if M > bound:
            raise RunFailure(
                f"dem neighbour list too large at step {self._steps} (strain {self.strain:.4g}): "
                f"{M} pairs for N = {N} (bound {bound} for list reach {self.r_list:.3g} a)")

    def _rebuild(self) -> None:
        """Neighbour-list build: the grains stored in spatial cell order (slabs along 2
        major, then 3, then 1), so that the pair loop reads neighbours from nearby memory;
        the new list of the sorted grains; the pair history carried from the old list; the
        tiles and index structures of the step loop. The state arrays are replaced only once
        everything is computed (a build that fails leaves the state as it was). Pairs across
        the periodic boundary along 2 are stored from their upper grain
        (:func:`neighbours.orient_pairs`).

        Measured (N = 4000, I = 0.1, idle 2-core machine): grains in random order ran at
        2.5e6 (1 thread) / 3.7e6 (2 threads) particle-steps/s, in cell order at 3.0e6 / 5.8e6.
        Order along the flow direction decays with shear but slab membership (the major key)
        only changes by non-affine diffusion. The permutation is a function of the state
        alone (deterministic); ``grain_id`` keeps each grain's identity and the public
        accessors (positions, velocities, configuration) return grains in id order.

        The sort and the history carry are compiled (:func:`neighbours.cell_order`,
        :func:`neighbours.take_rows`, :func:`neighbours.carry_history`, parallel where the
        work is per grain or per pair): measured 1.9 -> 0.5 ms of serial work per build on 2
        threads (docs/benchmarks.md, session 10), the same arrays bit for bit."""
        a = self._a
        cell = a["cell"]
        self._check_cell()
        order, new_index = cell_order(a["s"], *(int(n) for n in self._cell_counts(cell[K.K_L2])))
        grains = {k: take_rows(a[k], order) for k in _GRAIN_KEYS if k != "grain_id"}
        grains["grain_id"] = a["grain_id"][order]
        if self.migration is not None:
            grains["film_volume"] = a["film_volume"][order]
        pi, pj = orient_pairs(*pairs_within_unit(grains["s"], cell[K.K_L1], cell[K.K_L2],
                                                 cell[K.K_L3], cell[K.K_DELTA], self.r_list),
                              grains["s"])
        self._check_pairs(pi.shape[0])
        history = carry_history(a["pair_i"], a["pair_j"], new_index, pi, pj,
                                *(a[k] for k in _PAIR_KEYS[2:]))
        if self.migration is not None:
            vol, lost = MG.carry_pair_values(a["pair_i"], a["pair_j"], new_index, pi, pj,
                                             a["bridge_volume"])
            if lost:
                raise RunFailure(f"dem list build at step {self._steps} dropped a pair holding "
                                 f"liquid ({lost} quanta): a bridge beyond the list reach")
            a["bridge_volume"] = vol
        a.update(grains)
        a.update(zip(_PAIR_KEYS, (pi, pj, *history), strict=True))
        a["nl_disp"][:] = 0.0
        a["nl_ref"][K.R_STEP] = self._steps
        a["nl_ref"][K.R_L2] = cell[K.K_L2]
        self._set_tiles()
        self._csr()
        self.rebuilds += 1

    def _cell_counts(self, L2: float | None = None) -> np.ndarray:
        """Cell counts (3,) of the spatial sort: edges >= r_list, with ``L2`` (default: L2
        of the last list build, ``nl_ref``)."""
        cell = self._a["cell"]
        L2 = self._a["nl_ref"][K.R_L2] if L2 is None else L2
        edges = np.array([cell[K.K_L1], L2, cell[K.K_L3]])
        return np.maximum(1, (edges / self.r_list).astype(np.int64))

    def _list_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """Cells of the spatial sort: their counts (3,) (:meth:`_cell_counts`) and each
        grain's cell (N, 3), from the current positions."""
        ncell = self._cell_counts()
        return ncell, np.minimum((self._a["s"] * ncell).astype(np.int64), ncell - 1)

    def _set_tiles(self) -> None:
        """Tiles of the pair loop (:func:`kernel.tile_grid`) from the current positions and
        list. Blocks: equal-work runs of grains (:func:`kernel.pair_blocks`); 2-D tiles: row
        = slab along 2, column = a range of cells along 3. Called at each list build (after
        the sort, so the tiles follow the storage order); stored in the state
        (``tile_grid``, ``tile_bounds``) so that a restart runs the same schedule."""
        grid = K.pair_grid(self.params.N, self._cell_counts(), self.params.schedule)
        self._a["tile_grid"] = np.array(grid, np.int64)
        self._a["tile_bounds"] = self._tile_bounds(grid)

    def _tile_bounds(self, grid: tuple[int, int, int]) -> np.ndarray:
        """Grain boundaries of the tiles of ``grid`` (n_rows, n_cols, R) for the current
        positions and list (also used by scripts/dem_thread_scaling.py for either grid)."""
        n_rows, n_cols, _ = grid
        if n_cols == 1:
            return K.pair_blocks(self._a["pair_i"], self.params.N, n_rows)
        ncell, c = self._list_cells()
        return K.tile_bounds(c[:, 1] * n_cols + (c[:, 2] * n_cols) // ncell[2], n_rows * n_cols)

    def _in_id_order(self, x: np.ndarray) -> np.ndarray:
        """Per-grain array (internal storage order) -> grain-id order."""
        out = np.empty_like(x)
        out[self._a["grain_id"]] = x
        return out

    def _csr(self) -> None:
        """Per-build index of the step kernel: the sweeps of the deterministic schedule (from
        the tiles of the last build, stored in the state, so a restart gets the same
        schedule), the far-pair mask and the CSR lists of the pair loop and the far-pair
        gather."""
        a = self._a
        pi, pj, N = a["pair_i"], a["pair_j"], self.params.N
        n_rows, n_cols, R = (int(x) for x in a["tile_grid"])
        self._sweeps, self._sweep_tiles = K.tile_schedule(n_rows, n_cols, R)
        self._far = K.far_pairs(pi, pj, a["tile_bounds"], n_cols, R)
        self._tile_load = K.tile_work(a["tile_bounds"], pi)
        self._istart, self._joffsets, self._jentries = grain_pair_csr(pi, pj, N, self._far)
        if self.migration is not None:
            # every pair by its second member: a grain's bridges in the liquid bookkeeping
            _, self._joff_all, self._jent_all = grain_pair_csr(
                pi, pj, N, np.ones(pi.shape[0], np.bool_))
            self._bc = MG.all_bridge_constants(a["bridge_volume"], LAWS[self.law],
                                               self.mconsts, DIAMETER)
        else:
            self._joff_all = np.zeros(N + 1, np.int64)
            self._jent_all = np.zeros(0, np.int64)

    # -- state ----------------------------------------------------------------------------
    def state(self) -> State:
        out = {k: v.copy() for k, v in self._a.items()}
        out["steps"] = np.array(self._steps, np.int64)
        out["dt"] = np.array(self.dt)
        out["shear_rate"] = np.array(self.shear_rate)
        out["state_version"] = np.array(STATE_VERSION)
        return out

    def load_state(self, state: State, _check_params: bool = True) -> None:
        version = int(state["state_version"])
        if version == 1:
            # version 1 (before grains were kept in spatial order) had no grain_id: the
            # storage order was the identity. Migrate, so that checkpoints of runs started
            # with an older wetshear resume and extend (the sort starts at the next rebuild).
            state = dict(state)
            state["grain_id"] = np.arange(state["s"].shape[0], dtype=np.int64)
        elif version != STATE_VERSION:
            raise RunFailure(f"dem state version {version} is not supported (this wetshear "
                             f"reads versions 1 and {STATE_VERSION})")
        if state["s"].shape[0] != self.params.N:
            raise RunFailure(f"state has {state['s'].shape[0]} grains, parameters say N = {self.params.N}")
        if _check_params and float(state["dt"]) != self.dt:
            raise RunFailure("state was produced with another time step")
        a = {}
        for k in _GRAIN_KEYS + _PAIR_KEYS + ("cell", "nl_ref"):
            a[k] = np.array(state[k], copy=True)
        a["bridge_alive"] = a["bridge_alive"].astype(np.bool_)
        a["pair_i"] = a["pair_i"].astype(np.int64)
        a["pair_j"] = a["pair_j"].astype(np.int64)
        if self.migration is not None:
            if "film_volume" not in state or "bridge_volume" not in state:
                raise RunFailure("state has no liquid volumes, parameters ask for liquid migration")
            a["film_volume"] = np.array(state["film_volume"], np.int64)
            a["bridge_volume"] = np.array(state["bridge_volume"], np.int64)
        self._a = a
        self._steps = int(state["steps"])
        self._sanitize()
        if "tile_bounds" in state:
            a["tile_grid"] = np.array(state["tile_grid"], np.int64)
            a["tile_bounds"] = np.array(state["tile_bounds"], np.int64)
        else:
            # a state written before the tiles were stored: tiles from the current positions
            # (race-free whatever they are; the same as the writer's only after a rebuild)
            self._set_tiles()
        self._csr()

    def _sanitize(self) -> None:
        """Make derivatives consistent with the chosen integrator and control (a chained
        state may come from a run with other settings): velocity Verlet carries no third
        derivatives; at fixed volume L2 does not move."""
        a = self._a
        if self.params.integrator == "verlet":
            a["s_dddot"][:] = 0.0
            a["omega_ddot"][:] = 0.0
            a["cell"][K.K_L2DDD] = 0.0
        if self.params.control == "volume":
            a["cell"][K.K_L2D:K.K_L2DDD + 1] = 0.0

    # -- progress -------------------------------------------------------------------------
    @property
    def steps(self) -> int:
        return self._steps

    @property
    def time(self) -> float:
        return self._steps * self.dt

    @property
    def strain(self) -> float:
        return self._steps * self.dt * self.shear_rate

    def steps_for_strain(self, strain: float) -> int:
        """Smallest step count n with n dt gamma_dot >= strain."""
        per = self.dt * self.shear_rate
        n = max(0, int(math.ceil(strain / per)))
        while n * per < strain:
            n += 1
        while n > 0 and (n - 1) * per >= strain:
            n -= 1
        return n

    def advance_to(self, strain: float) -> None:
        self.advance_steps(self.steps_for_strain(strain) - self._steps)

    def advance_steps(self, nsteps: int) -> None:
        """Take ``nsteps`` whole time steps (raises RunFailure on blow-up)."""
        numba.set_num_threads(max(1, min(self.threads, numba.config.NUMBA_NUM_THREADS)))
        target = self._steps + int(nsteps)
        a = self._a
        while self._steps < target:
            # which thread runs which tiles of a sweep (never what is summed: any count of
            # threads gives the same bits)
            run_tiles, shares, cshares = K.thread_plan(
                self._sweeps, self._sweep_tiles, self._tile_load, a["tile_bounds"],
                numba.get_num_threads())
            taken, status, hmax = K.run_steps(
                target - self._steps, self._steps, a["s"], a["s_dot"], a["s_ddot"], a["s_dddot"],
                a["omega"], a["omega_dot"], a["omega_ddot"], a["cell"], a["nl_ref"], a["nl_disp"],
                self._istart, a["pair_i"], a["pair_j"], a["tangential_spring"], a["bridge_alive"],
                a["contact_birth"], a["bridge_birth"], a["sqrt_overlap_prev"], self._joffsets,
                self._jentries, self.consts, self.flags, a["tile_bounds"], run_tiles,
                shares, cshares, self._far, *self._liquid_arrays())
            self._steps += int(taken)
            if status == K.STATUS_FAILED:
                raise RunFailure(
                    f"dem run failed at step {self._steps} (strain {self.strain:.4g}): "
                    f"NaN or overlap {hmax:.3g} a beyond the bound {self.params.max_overlap} a")
            if status == K.STATUS_REBUILD:
                self._rebuild()

    def _liquid_arrays(self):
        """The migration arguments of :func:`kernel.run_steps` (empty without migration)."""
        a = self._a
        if self.migration is None:
            film = vol = np.zeros(0, np.int64)
        else:
            film, vol = a["film_volume"], a["bridge_volume"]
        return film, vol, self._bc, self.mconsts, self._joff_all, self._jent_all

    # -- measurements ---------------------------------------------------------------------
    def _cellview(self):
        c = self._a["cell"]
        return c[K.K_L1], c[K.K_L2], c[K.K_L3], c[K.K_L2D], c[K.K_DELTA]

    def _snapshot(self, pi, pj, spring, bridge, bc=None):
        a = self._a
        L1, L2, L3, L2d, delta = self._cellview()
        return K.pair_snapshot(a["s"], a["s_dot"], a["omega"], pi, pj, spring, bridge,
                               self.consts, self.flags, L1, L2, L3, L2d, delta,
                               self._bc if bc is None else bc)

    def velocities(self) -> np.ndarray:
        """(N, 3) total grain velocities v = L ds/dt + dL/dt s (length/time), id order."""
        return self._in_id_order(self._velocities_internal())

    def _velocities_internal(self) -> np.ndarray:
        L1, L2, L3, L2d, _ = self._cellview()
        a = self._a
        v = a["s_dot"] * np.array([L1, L2, L3])
        v[:, 1] += L2d * a["s"][:, 1]
        return v

    def positions(self) -> np.ndarray:
        """(N, 3) positions in [0, L1) x [0, L2) x [0, L3)."""
        L1, L2, L3, _, _ = self._cellview()
        return self._in_id_order(self._a["s"] * np.array([L1, L2, L3]))

    def stress(self, config=None) -> dict[str, np.ndarray]:
        """Stress tensor and its parts (SPEC §1.7, T1.15, 2.14–2.15), each (3, 3), computed
        by :class:`wetshear.measure.stress.Stress` on the snapshot ``config`` (default
        :meth:`configuration` ``(full=False)``, which holds every interacting pair).

        ``total = kinetic + contact + distant = kinetic + capillary + normal_elastic +
        normal_viscous + tangential``; soil-mechanics signs (compression positive),
        ``sigma_ab = (1/Omega)[sum m dv_a dv_b + sum F_a r_b]`` (not symmetrized), dv the
        velocity relative to the mean flow in the centre-of-mass frame."""
        from wetshear.measure.stress import Stress

        if config is None:
            config = self.configuration(full=False)
        return _stress_parts(Stress().compute(config))

    def sample(self) -> dict[str, float]:
        from wetshear.measure.sampling import scalar_measures
        from wetshear.measure.stress import Stress

        # the compiled parts of a sample (snapshot, stress and fabric sums, slice sums) run
        # on the run's threads, over blocks fixed by the state: the same bits on any count
        # (issue 29 item 6)
        numba.set_num_threads(max(1, min(self.threads, numba.config.NUMBA_NUM_THREADS)))
        # one snapshot and one stress computation for the stress columns and the
        # microstructure scalars; interacting pairs are all in the engine's list
        config = self.configuration(full=False)
        computed = Stress().compute(config)
        st = _stress_parts(computed)
        tot = st["total"]
        L1, L2, L3, _, delta = self._cellview()

        def s12(m):
            return 0.5 * (m[0, 1] + m[1, 0])

        sig12 = s12(tot)
        sig22 = tot[1, 1]
        N = self.params.N
        out = {
            "mu": abs(sig12) / sig22 if sig22 != 0 else math.nan,
            "Phi": N * math.pi * DIAMETER**3 / 6.0 / (L1 * L2 * L3),
            "L2": L2,
            "sigma22_over_P": sig22 / 1.0,
            "sigma_11": tot[0, 0], "sigma_22": sig22, "sigma_33": tot[2, 2],
            "sigma_12": sig12, "sigma_13": 0.5 * (tot[0, 2] + tot[2, 0]),
            "sigma_23": 0.5 * (tot[1, 2] + tot[2, 1]),
            "N1": tot[0, 0] - tot[1, 1], "N2": tot[1, 1] - tot[2, 2],
            "pressure": np.trace(tot) / 3.0,
            "image_shift": delta % L1,
        }
        short = {"kinetic": "kin", "contact": "c", "distant": "d", "capillary": "cap",
                 "normal_elastic": "Ne", "normal_viscous": "Nv", "tangential": "T"}
        for name, tag in short.items():
            m = st[name]
            out[f"sigma12_{tag}"] = s12(m)
            out[f"sigma22_{tag}"] = m[1, 1]
            out[f"pressure_{tag}"] = np.trace(m) / 3.0
        for name, tag in (("distant", "d"), ("capillary", "cap"), ("tangential", "T"), ("contact", "c")):
            out[f"sigma12_{name}_share"] = out[f"sigma12_{tag}"] / sig12 if sig12 != 0 else math.nan
        # per-sample microstructure scalars (z_c, z_d, z_plus, rattlers, fabric, S_w,
        # Delta_loc, ...) from the measurements module
        row = scalar_measures(config, computed)
        row.update(out)
        return {k: float(v) for k, v in row.items()}

    def configuration(self, full: bool = True):
        """Snapshot (:class:`wetshear.measure.configuration.Configuration`).

        ``full=True``: every pair of gap below max(D0, 0.1 a) + 0.02 a (a fresh list, history
        copied from the engine's), as needed for z(h). ``full=False``: the interacting pairs
        (contacts, bridges) of the engine's own list, which holds every one of them: all
        that the stress and the per-sample scalars read (a pair without contact and bridge
        carries no force), and cheaper (dry at N = 4000: 6400 pairs instead of the 15 400
        of gap below the bound)."""
        from wetshear.measure.configuration import Configuration, PairData

        a = self._a
        L1, L2, L3, L2d, delta = self._cellview()
        if full:
            reach = max(self.D0, 0.1) + 0.02
            pi, pj = pairs_within_unit(a["s"], L1, L2, L3, delta, DIAMETER + reach)
            spring, bridge, cbirth, bbirth, _ = carry_history(
                a["pair_i"], a["pair_j"], np.arange(self.params.N), pi, pj,
                a["tangential_spring"], a["bridge_alive"], a["contact_birth"], a["bridge_birth"],
                a["sqrt_overlap_prev"])
            vol = bc = None
            if self.migration is not None:
                vol, _ = MG.carry_pair_values(a["pair_i"], a["pair_j"], np.arange(self.params.N),
                                              pi, pj, a["bridge_volume"])
                bc = MG.all_bridge_constants(vol, LAWS[self.law], self.mconsts, DIAMETER)
        else:
            pi, pj = a["pair_i"], a["pair_j"]
            spring, bridge = a["tangential_spring"], a["bridge_alive"]
            cbirth, bbirth = a["contact_birth"], a["bridge_birth"]
            vol = a.get("bridge_volume")
            bc = None
        branch, gap, Ne, Nv, Fcap, T, contact, bridge = self._snapshot(pi, pj, spring, bridge, bc)
        if vol is None:
            vol = np.zeros(pi.shape[0], np.int64)
        t = self.time
        gid = a["grain_id"]
        if full:
            n = branch / np.linalg.norm(branch, axis=1)[:, None]
            force = (Ne + Nv + Fcap)[:, None] * n + T
            cage = np.where(contact, np.where(cbirth >= 0.0, t - cbirth, 0.0), np.nan)
            bage = np.where(bridge, np.where(bbirth >= 0.0, t - bbirth, 0.0), np.nan)
            gi, gj = gid[pi], gid[pj]
            positions, velocities = self.positions(), self.velocities()
            omega = self._in_id_order(a["omega"])
        else:
            # the per-sample path: compaction to the interacting pairs, normals, forces,
            # ages and the grains in id order in compiled parallel passes, the same bits as
            # the numpy form above on any number of threads (dem/snapshot_kernels.py)
            (gi, gj, branch, gap, n, force, Ne, Nv, Fcap, T, contact, bridge, cage, bage,
             vol) = SK.interacting_pairs(pi, pj, branch, gap, Ne, Nv, Fcap, T, contact, bridge,
                                         cbirth, bbirth, np.ascontiguousarray(vol, np.int64),
                                         gid, float(t), SK.BLOCK)
            positions, velocities, omega = SK.grains_in_id_order(
                a["s"], a["s_dot"], a["omega"], gid, L1, L2, L3, L2d)
        pairs = PairData(i=gi, j=gj, branch=branch, gap=gap, force=force,
                         force_normal_elastic=Ne, force_normal_viscous=Nv, force_capillary=Fcap,
                         force_tangential=T, contact=contact, bridge=bridge,
                         contact_age=cage, bridge_age=bage)
        pairs.__dict__["normal"] = n  # PairData.normal's cache: the same bits, computed once
        N = self.params.N
        p = self.params
        extra = {}
        if self.migration is not None:
            q = float(self.mconsts[MG.M_QUANTUM])
            pairs.bridge_volume = vol * q
            extra["film_volumes"] = self._in_id_order(a["film_volume"]) * q
            extra_params = {"V_max": self.V_max, "chi": self.migration.chi}
        else:
            extra_params = {}
        return Configuration(
            positions=positions, velocities=velocities,
            diameters=np.full(N, DIAMETER), masses=np.full(N, MASS),
            box=np.array([L1, L2, L3]), shear_rate=self.shear_rate, image_shift=float(delta % L1),
            strain=self.strain, time=t, pairs=pairs, dilation_rate=L2d / L2,
            angular_velocities=omega,
            parameters={"F0": p.F0, "D0": self.D0, "Pstar": p.Pstar, "P": 1.0, "V": p.V,
                        "mu": p.mu, "kappa": p.kappa, "I": p.I, "dt": self.dt, **extra_params},
            **extra)

    def microstructure(self) -> dict[str, np.ndarray]:
        """Fixed-shape microstructure arrays (SPEC §1.8) of
        :func:`wetshear.measure.sampling.microstructure_measures` on the full snapshot."""
        from wetshear.measure.sampling import microstructure_measures

        return microstructure_measures(self.configuration())

    def info(self) -> dict[str, Any]:
        """Numerical set-up (dt, D0, list reach, rebuild count) for logs."""
        return {"dt": self.dt, "D0": self.D0, "r_list": self.r_list, "law": self.law,
                "rebuilds": self.rebuilds, "pairs": int(self._a["pair_i"].shape[0])}
