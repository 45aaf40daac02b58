"""The ``suspension`` engine (SPEC §2): Stokes-flow suspension with pair lubrication.

Each step (SPEC §2.4, trapezoidal rule with an Euler predictor):

1. build Xi(t) and b(t) (pair list with skin, :mod:`resistance`), solve for u = (Vt, epsdot);
2. choose dt so that the largest relative change of xi_N or of a pair normal is x_obj;
   move to the predicted state (positions, L2, shift) with explicit Euler;
3. rebuild Xi, b there, solve again, and move from t with the mean of both velocities.

Pressure control: the epsdot row of Xi enforces sigma_22 = P at every instant;
L2 evolves as dL2/dt = -epsdot L2 and the Lees–Edwards shift as dDelta/dt = gamma_dot L2.
Rate control (fixed volume): no epsdot unknown.

General case (SPEC §2.7, ``tangential_lubrication: true`` or ``mu > 0``): 6 unknowns per
grain (translations and rotations), the pair drag on the mid-gap relative velocity, the
one-body rotational drag and frictional contacts with an objective tangential spring
(:mod:`wetshear.suspension.general`); the tangential spring state is advanced with the same
trapezoidal rule (predicted for the second solve, averaged for the move). With both off the
central-force code path runs unchanged (same bits, same checkpoints).

Signs: soil mechanics (compression positive) for every stored stress, so sigma_12 < 0 for
gamma_dot > 0; ``eta_r = -sigma_12 / (eta0 gamma_dot)`` (the usual, positive, relative
viscosity) and ``mu = |sigma_12| / sigma_22``.
"""

from __future__ import annotations

import time as _time

import numpy as np

from wetshear.engine import Simulation, State
from wetshear.errors import InputError, RunFailure
from wetshear.measure.configuration import Configuration, PairData
from wetshear.space.lees_edwards import affine_velocities as affine_velocity
from wetshear.space.lees_edwards import wrap_positions
from wetshear.space.neighbours import find_pairs
from wetshear.suspension import general as gen
from wetshear.suspension import resistance as rs
from wetshear.suspension.packing import random_configuration, species_diameters
from wetshear.suspension.params import SuspensionParams
from wetshear.suspension.solver import PreconditionedSolver, resolve_backend

P_REF = 1.0  # reduced pressure unit (SPEC §2.5)
MAX_OVERLAP = 0.05  # overlap / pair mean diameter beyond which a run fails (pass-through risk)
#: constraints that can set dt, in the order of the ``dt_limits`` counters and the
#: ``dt_share_*`` sample columns: strain per step <= x_obj; x_obj on xi_N; x_obj on n_ij;
#: contact stability; the a priori pass-through guard (dt_rule "error": the Euler predictor
#: closes at most GUARD of any effective gap and turns no normal by more than GUARD rad).
#: ``dt_limits`` has one more counter: rejected (repeated) steps.
LIMITERS = ("strain", "xi", "normal", "contact", "guard")
GUARD = 0.5
GROW, SHRINK, SAFETY = 2.0, 0.2, 0.9  # step-size controller of dt_rule "error"
MAX_REJECTIONS = 30


def refactor_threshold(params: SuspensionParams) -> int:
    """CG iterations beyond which the preconditioner is refreshed (solver.refactor_iterations).

    Automatic rule: if iterations grow linearly since the last factorization, the average
    cost per solve is least when refreshing at i0 + sqrt(2 s F / c) iterations (F: one
    factorization, c: one iteration); F/c grows like N^(2/3) for 3D nested-dissection
    orderings, hence 8 (N/500)^(1/3), 8 being the best value measured at N = 500.

    With friction (mu > 0) the iterations grow much faster after a factorization (every
    stick -> slide switch removes a contact dashpot, a rank-2 change the old factor does not
    know; ~4 per step at Vi = 0.01), so the same rule puts the best threshold higher:
    20 (N/500)^(1/3), 20 being the best of 8, 12, 20, 40 measured at N = 500, Vi = 0.01
    (CPU per unit strain 1.5x below 8's; docs/benchmarks.md, issue 26)."""
    n = params.solver.refactor_iterations
    base = 20.0 if params.mu > 0.0 else 8.0
    return n if n > 0 else max(4, int(round(base * (params.N / 500.0) ** (1.0 / 3.0))))


def make_state(positions: np.ndarray, diameters: np.ndarray, box, shift: float = 0.0) -> State:
    """A start state from a hand-made configuration (for ``initialize(seed, start=...)``).

    positions (N, 3), diameters (N,), box (3,) = (L1, L2, L3), shift = Lees–Edwards Delta."""
    return {"positions": np.array(positions, dtype=float),
            "diameters": np.array(diameters, dtype=float),
            "box": np.array(box, dtype=float), "shift": np.array(float(shift))}


class SuspensionSimulation(Simulation):
    """One suspension run (see the module docstring)."""

    name = "suspension"
    finite_columns = ("mu", "Phi", "sigma11", "sigma22", "sigma33", "sigma12", "eta_r")
    # CHOLMOD (54 % of a step) runs on cvxopt's single-threaded OpenBLAS; the numba parts
    # are serial too (docs/benchmarks.md, "Threads"): one core per run, parallel runs instead
    uses_threads = False

    def __init__(self, params: SuspensionParams, *, threads: int = 1, deterministic: bool = True):
        super().__init__(params, threads=threads, deterministic=deterministic)
        p = params
        self.pressure = p.control == "pressure"
        self.gamma_dot = float(p.Vi)
        self.kn = float(p.kappa) * P_REF  # K_N = kappa a P with a = 1
        self.gauge = not p.stokes_drag
        self.reach = float(p.g_max + p.solver.skin)
        self.rotations = p.rotations
        self.block = gen.NB if self.rotations else 3
        self.friction = p.mu > 0.0
        self.kt = float(p.tangential_stiffness) * self.kn
        # tangential contact dashpot K_T tau_c, tau_c = contact_relaxation / gamma_dot
        self.dashpot = self.kt * float(p.contact_relaxation) / self.gamma_dot
        self.external_force: np.ndarray | None = None  # (N, 3) test/extension hook
        self.external_torque: np.ndarray | None = None  # (N, 3), general case only
        self.timers = {"build": 0.0, "factorize": 0.0, "solve": 0.0, "other": 0.0}
        self._solver = PreconditionedSolver(
            resolve_backend(p.solver.backend), p.solver.rtol, refactor_threshold(p),
            p.solver.max_iterations, constraint_rows=[self.block * p.N] if self.pressure else [],
            constraint_rtol=p.solver.constraint_rtol)
        self._cache = None
        self.last_dt = 0.0
        self._coulomb_switches = 0  # stick -> slide switches inside solves (run information)

    # -- creation -------------------------------------------------------------------------
    def initialize(self, seed: int, start: State | None = None) -> None:
        p = self.params
        if start is None:
            d = species_diameters(p.N, p.polydispersity.size_ratio,
                                  p.polydispersity.large_volume_fraction)
            pos, box = random_configuration(p.N, p.Phi, d, seed, p.aspect, p.min_gap)
            if p.equilibrate_collisions > 0:
                from wetshear.suspension.isotropic import equilibrate_hard_spheres

                pos = equilibrate_hard_spheres(pos, d, box, seed, p.equilibrate_collisions)
            shift = 0.0
        else:
            pos = np.array(start["positions"], dtype=float)
            d = np.array(start["diameters"], dtype=float)
            box = np.array(start["box"], dtype=float)
            shift = float(np.asarray(start.get("shift", 0.0)))
            if pos.shape[0] != p.N:
                raise InputError("the chained start state has another number of grains",
                                 key="N", value=pos.shape[0], allowed=str(p.N))
        self._pos = np.ascontiguousarray(pos)
        self._diam = d
        self._box = np.array(box, dtype=float)
        self._shift = shift % self._box[0]
        self._strain = 0.0
        self._time = 0.0
        self._steps = 0
        self._reset_counters()
        self._drag = 3.0 * np.pi * d if p.stokes_drag else np.zeros(p.N)
        self._rdrag = np.pi * d**3
        wrap_positions(self._pos, *self._box, self._shift)
        self._u = np.zeros(self.ndof)
        self._pi = None
        self._rebuild_list()

    def _reset_counters(self, limits=None, mark=None, window=None, dt_next=None) -> None:
        n = len(LIMITERS) + 1
        self._limits = np.zeros(n, np.int64) if limits is None else np.array(limits, np.int64)
        # run bookkeeping at the previous sample(): steps, strain, limiter counts
        self._mark = np.zeros(2 + n) if mark is None else np.array(mark, float)
        self._window = np.full(1 + n, np.nan) if window is None else np.array(window, float)
        # dt proposed by the controller for the next step and the constraint behind it
        # (dt <= 0: none yet, the first step uses the rate rule)
        self._dt_next = np.zeros(2) if dt_next is None else np.array(dt_next, float)

    @property
    def ndof(self) -> int:
        return self.block * self.params.N + (1 if self.pressure else 0)

    def _rebuild_list(self) -> None:
        old = (self._pi, getattr(self, "_pj", None))
        try:
            self._pi, self._pj = find_pairs(self._pos, self._diam, self._box, self._shift, self.reach)
        except ValueError as exc:
            if self._steps == 0:
                raise InputError("the cell is smaller than twice the pair-search radius",
                                 key="N", value=self.params.N, hint="use more grains") from exc
            raise RunFailure(f"the cell became too thin (L2 = {self._box[1]:.3g})") from exc
        (self._indptr, self._indices, self._diag_ptr, self._pair_ptr,
         self._eps_ptr) = self._pattern()
        self._solver.set_pattern(self._indptr, self._indices, self.block)
        self._list_disp = np.zeros((self.params.N, 3))
        self._list_strain = 0.0
        if self.rotations:
            # the tangential springs follow their pairs into the new list
            if old[0] is None:
                self._xt = np.zeros((self._pi.shape[0], 3))
                self._slide = np.zeros(self._pi.shape[0], bool)
            else:
                self._xt, self._slide = gen.carry_history(
                    old[0], old[1], self._pi, self._pj, self.params.N, self._xt, self._slide)

    def _pattern(self):
        if self.rotations:
            return rs.build_pattern(self.params.N, self._pi, self._pj, self.pressure, self.block)
        return rs.build_pattern(self.params.N, self._pi, self._pj, self.pressure)

    def _list_valid(self) -> bool:
        # pairs outside the list were beyond (1 + g_max + skin) d; they stay beyond the cutoff
        # while twice the largest non-affine displacement plus the affine strain times the
        # list radius is below skin * d_min.
        d_min = float(self._diam.min())
        r_list = float(self._diam.max()) * (1.0 + self.reach)
        worst = 2.0 * float(np.sqrt(np.max(np.sum(self._list_disp**2, axis=1))))
        return worst + self._list_strain * r_list < self.params.solver.skin * d_min

    # -- state ----------------------------------------------------------------------------
    def state(self) -> State:
        s = self._solver
        fd = s.factor_data if s.factor_data is not None else np.zeros(0)
        return {
            "positions": self._pos.copy(), "diameters": self._diam.copy(),
            "box": self._box.copy(), "shift": np.array(self._shift),
            "strain": np.array(self._strain), "time": np.array(self._time),
            "steps": np.array(self._steps, dtype=np.int64),
            "pairs_i": self._pi.copy(), "pairs_j": self._pj.copy(),
            "list_displacement": self._list_disp.copy(), "list_strain": np.array(self._list_strain),
            "solution": self._u.copy(), "factor_matrix": fd.copy(),
            "needs_refactor": np.array(bool(s.needs_refactor)),
            "dt_limits": self._limits.copy(), "sample_mark": self._mark.copy(),
            "sample_window": self._window.copy(), "dt_next": self._dt_next.copy(),
        } | ({"tangential_displacement": self._xt.copy(), "sliding": self._slide.copy()}
             if self.rotations else {})

    def load_state(self, state: State) -> None:
        p = self.params
        self._pos = np.array(state["positions"], dtype=float)
        self._diam = np.array(state["diameters"], dtype=float)
        self._box = np.array(state["box"], dtype=float)
        self._shift = float(state["shift"])
        self._strain = float(state["strain"])
        self._time = float(state["time"])
        self._steps = int(state["steps"])
        self._reset_counters(state.get("dt_limits"), state.get("sample_mark"),
                             state.get("sample_window"), state.get("dt_next"))
        self._drag = 3.0 * np.pi * self._diam if p.stokes_drag else np.zeros(p.N)
        self._rdrag = np.pi * self._diam**3
        self._pi = np.array(state["pairs_i"], dtype=np.int64)
        self._pj = np.array(state["pairs_j"], dtype=np.int64)
        (self._indptr, self._indices, self._diag_ptr, self._pair_ptr,
         self._eps_ptr) = self._pattern()
        self._solver.set_pattern(self._indptr, self._indices, self.block)
        if self.rotations:
            self._xt = np.array(state["tangential_displacement"], dtype=float).reshape(-1, 3)
            self._slide = np.array(state["sliding"], dtype=bool)
        self._list_disp = np.array(state["list_displacement"], dtype=float)
        self._list_strain = float(state["list_strain"])
        self._u = np.array(state["solution"], dtype=float)
        fd = np.asarray(state["factor_matrix"], dtype=float)
        self._solver.restore(fd if fd.size else None, bool(state["needs_refactor"]))
        self._cache = None

    # -- progress -------------------------------------------------------------------------
    @property
    def strain(self) -> float:
        return self._strain

    @property
    def time(self) -> float:
        return self._time

    @property
    def steps(self) -> int:
        return self._steps

    def advance_to(self, strain: float) -> None:
        if self.gamma_dot <= 0.0:
            raise RunFailure("advance_to needs a positive shear rate")
        while self._strain < strain:
            self.step()

    def advance_steps(self, n: int) -> None:
        """Take ``n`` whole steps (also at zero shear rate, e.g. the squeeze tests)."""
        for _ in range(int(n)):
            self.step()

    # -- the physics ----------------------------------------------------------------------
    def _system(self, pos, box, shift, predict=None):
        """Geometry, pair resistances, and the assembled system at one configuration.

        General case: the tangential springs are those of the current state, or, with
        ``predict = (s1, u1, dt)``, those the Euler predictor carries them to."""
        if self.rotations:
            return self._system_general(pos, box, shift, predict)
        p = self.params
        t0 = _time.perf_counter()
        r, gap = rs.pair_geometry(pos, self._diam, box[0], box[1], box[2], shift, self._pi, self._pj)
        R, nrm, xin = rs.pair_resistance(r, gap, self._diam, self._pi, self._pj, p.g_min, p.g_max)
        f_ext = self.external_force if self.external_force is not None else np.zeros((p.N, 3))
        P_omega = P_REF * float(np.prod(box))
        data, b, fc = rs.assemble(self._indices.shape[0], p.N, self.pressure, self._pi, self._pj,
                                  r, gap, R, nrm, self._diag_ptr, self._pair_ptr, self._eps_ptr,
                                  self._drag, self.kn, self.gamma_dot, P_omega, self.gauge, f_ext)
        self.timers["build"] += _time.perf_counter() - t0
        return {"r": r, "gap": gap, "R": R, "nrm": nrm, "xi": xin, "data": data, "b": b, "fc": fc,
                "P_omega": P_omega}

    def _system_general(self, pos, box, shift, predict=None):
        r, gap = rs.pair_geometry(pos, self._diam, box[0], box[1], box[2], shift, self._pi, self._pj)
        if predict is None:
            xt, slide = self._xt, self._slide
        else:
            s1, u1, dt = predict
            nrm0 = r / (gap + 0.5 * (self._diam[self._pi] + self._diam[self._pj]))[:, None]
            xt, slide = self._advance_springs(s1, u1, None, None, dt, gap, nrm0)
        return self._assemble_general(r, gap, box, xt, slide)

    def _assemble_general(self, r, gap, box, xt, slide):
        """The general-case system at one geometry, for tangential springs ``xt`` and
        sliding flags ``slide`` (which decide the contact dashpots)."""
        p = self.params
        t0 = _time.perf_counter()
        jo = p.lubrication_model == "jeffrey_onishi"
        nrm, lev, levl, xin, xit, xir, xid = gen.pair_coefficients(
            r, gap, self._diam, self._pi, self._pj, p.g_min, p.g_max, p.tangential_lubrication,
            self.dashpot, slide, self.friction, jo, p.contact_lubrication == "held")
        fcon = gen.contact_forces(gap, nrm, xt, self.kn, self.kt)
        N = p.N
        f_ext = np.zeros((N, 6))
        if self.external_force is not None:
            f_ext[:, :3] = self.external_force
        if self.external_torque is not None:
            f_ext[:, 3:] = self.external_torque
        P_omega = P_REF * float(np.prod(box))
        data, b = gen.assemble(self._indices.shape[0], N, self.pressure, self._pi, self._pj, r, nrm,
                               lev, levl, xin, xit, xir, xid, fcon, self._diag_ptr, self._pair_ptr,
                               self._eps_ptr, self._drag, self._rdrag, self.gamma_dot, P_omega,
                               f_ext, jo)
        fc = np.where(gap < 0.0, self.kn * (-gap), 0.0)
        self.timers["build"] += _time.perf_counter() - t0
        return {"r": r, "gap": gap, "nrm": nrm, "lev": lev, "levl": levl if jo else lev,
                "xi": xin, "xit": xit, "xir": xir, "xid": xid,
                "fcon": fcon, "data": data, "b": b, "fc": fc, "P_omega": P_omega,
                "xt": xt, "slide": slide, "box": box}

    def _solve_system(self, sysm, x0, update=True):
        """Solve the system; in the frictional case, make the solution Coulomb-consistent.

        A sticking contact's force is its spring plus its dashpot, and only the solve says
        what the dashpot carries: a sticking contact whose solved tangential force exceeds
        mu F_N is switched to sliding (no dashpot; its spring put on the cone along that
        force, so that it carries mu F_N) and the system solved again from the last solution, until no sticking contact is beyond the
        cone (switches go one way, stick -> slide, so this ends; in practice after one or two
        extra solves, each a few CG iterations on the same factor). Returns (system, u)."""
        u = self._solve(sysm, x0, update)
        if not self.friction:
            return sysm, u
        p = self.params
        while True:
            dv = self._relative_velocity(sysm, u)
            over = gen.beyond_cone(sysm["gap"], sysm["nrm"], sysm["fcon"], sysm["xid"], dv,
                                   self.kn, p.mu)
            if not over.any():
                return sysm, u
            if update:
                self._coulomb_switches += int(np.count_nonzero(over))
            # a switched contact slides: its spring goes onto the cone, along the force it
            # would have had (the force a sliding contact carries, mu F_N)
            xt = gen.onto_cone(sysm["gap"], sysm["nrm"], sysm["xt"], sysm["xid"], dv, over,
                               self.kn, self.kt, p.mu)
            sysm = self._assemble_general(sysm["r"], sysm["gap"], sysm["box"], xt,
                                          sysm["slide"] | over)
            u = self._solve(sysm, u, update)

    def _relative_velocity(self, sysm, u):
        """dV at the mid-gap points (general case), cached in the system."""
        if "dv" not in sysm or sysm["dv_of"] is not u:
            sysm["dv"] = gen.relative_velocities(self._pi, self._pj, sysm["r"], sysm["nrm"],
                                                 sysm["lev"], u, self.params.N, self.pressure,
                                                 self.gamma_dot)
            sysm["dv_of"] = u
        return sysm["dv"]

    def _lubrication_velocity(self, sysm, u):
        """dV at the tangential lubrication's point: the mid-gap one (:meth:`_relative_velocity`)
        but for the Jeffrey–Onishi lever arms of unequal spheres."""
        if sysm["levl"] is sysm["lev"]:
            return self._relative_velocity(sysm, u)
        return gen.relative_velocities(self._pi, self._pj, sysm["r"], sysm["nrm"], sysm["levl"],
                                       u, self.params.N, self.pressure, self.gamma_dot)

    def _rolling(self, sysm, omega):
        """Tangential part of omega_i - omega_j per pair (M, 3)."""
        dw = omega[self._pi] - omega[self._pj]
        return dw - np.sum(dw * sysm["nrm"], axis=1)[:, None] * sysm["nrm"]

    def _advance_springs(self, sa, ua, sb, ub, dt, gap, nrm):
        """Tangential springs after a move of dt from the current state.

        Corrector (``sb, ub`` given: the system at the end of the move and its solution):
        the mean of the relative velocities (and spins) of ``ua`` and ``ub``, and the
        stick/slip test on the spring plus the dashpot force of ``sb``. Predictor (``sb`` is
        None): Euler with ``ua`` and the test on the spring force alone (the dashpot force
        at the predicted state is what the second solve finds; the force at t would count
        the load the dashpot passes to the spring twice)."""
        if not self.friction:
            return self._xt, self._slide
        N = self.params.N
        dva = self._relative_velocity(sa, ua)
        wa = ua[:gen.NB * N].reshape(N, gen.NB)[:, 3:]
        if sb is None:
            dv, w, dv_end, dashpot_end = dva, np.ascontiguousarray(wa), dva, np.zeros(dva.shape[0])
        else:
            dvb = self._relative_velocity(sb, ub)
            wb = ub[:gen.NB * N].reshape(N, gen.NB)[:, 3:]
            dv, w = 0.5 * (dva + dvb), np.ascontiguousarray(0.5 * (wa + wb))
            dv_end, dashpot_end = dvb, sb["xid"]
        # (from the springs the solve at t used: those of the state, with the contacts that
        # solve switched to sliding put on the cone)
        return gen.update_tangential(self._pi, self._pj, sa["xt"], dv, w, dt, gap, nrm, dv_end,
                                     dashpot_end, self.kn, self.kt, self.params.mu)

    def _solve(self, sysm, x0, update=True):
        s = self._solver
        f0, s0 = s.timers["factorize"], s.timers["solve"]
        # (the cell-balance row is held to constraint_rtol of P Omega: sigma_22 = P to that)
        u = s.solve(sysm["data"], sysm["b"], x0, update=update, row_scale=sysm["P_omega"])
        self.timers["factorize"] += s.timers["factorize"] - f0
        self.timers["solve"] += s.timers["solve"] - s0
        if not np.all(np.isfinite(u)):
            raise RunFailure("the velocity solve returned NaN or inf")
        return u


    def _split(self, u):
        N = self.params.N
        nb = self.block
        vt = u[:nb * N].reshape(N, nb)
        if nb != 3:
            vt = np.ascontiguousarray(vt[:, :3])
        eps = float(u[nb * N]) if self.pressure else 0.0
        return vt, eps

    def _omega(self, u):
        """Angular velocities (N, 3) of the general case."""
        N = self.params.N
        return np.ascontiguousarray(u[:gen.NB * N].reshape(N, gen.NB)[:, 3:])

    def _choose_dt(self, sysm, vt, eps):
        """dt and the index (LIMITERS) of the constraint that set it.

        ``rate`` rule: x_obj bounds gamma_dot dt and the first-order changes of xi_N and n_ij
        from their rates at t. ``error`` rule: the strain cap, the contact cap, the a priori
        guard, and the controller's proposal from the previous step (the rate rule for the
        first step)."""
        p = self.params
        rx, rn = rs.pair_rates(self._pi, self._pj, sysm["r"], sysm["gap"], self._diam, sysm["nrm"],
                               vt, self.gamma_dot, eps, p.g_min, p.g_max)
        inf = float("inf")
        cands = [(p.x_obj / self.gamma_dot if self.gamma_dot > 0 else inf, 0)]
        if p.dt_rule == "error":
            cands += [(GUARD / rx if rx > 0 else inf, 4), (GUARD / rn if rn > 0 else inf, 4)]
        if p.dt_rule == "rate" or self._dt_next[0] <= 0.0:
            cands += [(p.x_obj / rx if rx > 0 else inf, 1), (p.x_obj / rn if rn > 0 else inf, 2)]
        else:
            cands.append((float(self._dt_next[0]), int(self._dt_next[1])))
        contact = sysm["gap"] < 0.0
        if np.any(contact):
            # explicit-predictor stability of the stiff contact modes: dt K_N / xi_N <= c
            cands.append((p.solver.contact_stability * float(np.min(sysm["xi"][contact])) / self.kn, 3))
            if self.friction:
                # explicit update of the sticking tangential springs: dt K_T/(xi_T + gamma_T) <= c
                stick = contact & ~sysm["slide"]
                if np.any(stick):
                    res = sysm["xit"][stick] + sysm["xid"][stick]
                    cands.append((p.solver.contact_stability * float(np.min(res)) / self.kt, 3))
        dt, which = min(cands)
        if not dt < inf:
            raise RunFailure("nothing moves: no time scale for the adaptive step")
        return dt, which

    def step(self) -> None:
        """One trapezoidal step (SPEC §2.4); with dt_rule "error" a step whose
        predictor-corrector discrepancy exceeds x_obj is repeated with a smaller dt."""
        p = self.params
        gd = self.gamma_dot
        pos0, box0, sh0 = self._pos, self._box, self._shift
        s1 = self._system(pos0, box0, sh0)
        s1, u1 = self._solve_system(s1, self._u)
        vt1, e1 = self._split(u1)
        t0 = _time.perf_counter()
        dt, which = self._choose_dt(s1, vt1, e1)
        v1 = vt1 + affine_velocity(pos0[:, 1], gd, e1)
        self.timers["other"] += _time.perf_counter() - t0
        for attempt in range(MAX_REJECTIONS + 1):
            pos_p = pos0 + dt * v1
            box_p = box0.copy()
            box_p[1] = box0[1] * (1.0 - e1 * dt)
            sh_p = sh0 + gd * box0[1] * dt
            if self.rotations:
                s2 = self._system(pos_p, box_p, sh_p, predict=(s1, u1, dt))
            else:
                s2 = self._system(pos_p, box_p, sh_p)
            s2, u2 = self._solve_system(s2, u1)
            vt2, e2 = self._split(u2)
            if p.dt_rule != "error":
                break
            ex, en = rs.step_error(self._pi, self._pj, s1["r"], s1["gap"], s1["nrm"], s2["r"],
                                   self._diam, vt1, e1, vt2, e2, gd, dt, p.g_min, p.g_max)
            err, tag = (ex, 1) if ex >= en else (en, 2)
            if err > p.x_obj and attempt < MAX_REJECTIONS:
                self._limits[-1] += 1
                dt *= max(SHRINK, SAFETY * np.sqrt(p.x_obj / err))
                which = tag
                continue
            grow = GROW if err <= 0.0 else min(GROW, SAFETY * np.sqrt(p.x_obj / err))
            self._dt_next[:] = (dt * grow, tag)
            break
        t0 = _time.perf_counter()
        v2 = vt2 + affine_velocity(pos_p[:, 1], gd, e2)
        pos = pos0 + 0.5 * dt * (v1 + v2)
        box = box0.copy()
        box[1] = box0[1] - 0.5 * dt * (e1 * box0[1] + e2 * box_p[1])
        shift = (sh0 + 0.5 * dt * gd * (box0[1] + box_p[1])) % box[0]
        wrap_positions(pos, box[0], box[1], box[2], shift)
        r_new, gap_new = self._check_moves(s1, pos, box, shift)
        if self.rotations:
            dmean = 0.5 * (self._diam[self._pi] + self._diam[self._pj])
            self._xt, self._slide = self._advance_springs(s1, u1, s2, u2, dt, gap_new,
                                                          r_new / (gap_new + dmean)[:, None])
        self._pos, self._box, self._shift = pos, box, shift
        self._u = u2
        self._time += dt
        self._strain += gd * dt
        self._steps += 1
        self._limits[which] += 1
        self.last_dt = dt
        self._cache = None
        self._list_disp += 0.5 * dt * (vt1 + vt2)
        self._list_strain += dt * (gd + 0.5 * abs(e1 + e2))
        self.timers["other"] += _time.perf_counter() - t0
        if not self._list_valid():
            self._rebuild_list()

    def _check_moves(self, s_old, pos, box, shift):
        """No pass-through: normals of lubricated pairs never flip; overlaps stay small."""
        p = self.params
        r, gap = rs.pair_geometry(pos, self._diam, box[0], box[1], box[2], shift, self._pi, self._pj)
        dmean = 0.5 * (self._diam[self._pi] + self._diam[self._pj])
        if gap.size:
            worst = float(np.max(-gap / dmean))
            if worst > MAX_OVERLAP:
                raise RunFailure(f"overlap of {worst:.3g} pair diameters at strain {self._strain:.4g} "
                                 "(grains passing through each other)")
            near = s_old["gap"] <= p.g_max * dmean
            cosang = np.sum(r[near] * s_old["r"][near], axis=1)
            if np.any(cosang <= 0.0):
                raise RunFailure(f"a lubricated pair passed through itself at strain {self._strain:.4g}")
        if not np.all(np.isfinite(pos)):
            raise RunFailure("positions became NaN or inf")
        if box[1] <= 0.0 or not np.isfinite(box[1]):
            raise RunFailure("the cell height L2 collapsed")
        return r, gap

    # -- run information ------------------------------------------------------------------
    def run_window(self) -> dict[str, float]:
        """Steps per unit strain and the share of steps whose dt each constraint set, over
        the steps since the previous call that found new steps (since the start for the
        first one). Repeated calls at the same step return the same values."""
        if self._steps > self._mark[0]:
            now = np.concatenate(([self._steps, self._strain], self._limits.astype(float)))
            d = now - self._mark
            spu = d[0] / d[1] if d[1] > 0 else float("nan")
            self._window = np.concatenate(([spu], d[2:] / d[0]))
            self._mark = now
        out = {"steps_per_strain": float(self._window[0])}
        for k, name in enumerate(LIMITERS):
            out["dt_share_" + name] = float(self._window[1 + k])
        out["dt_rejected_per_step"] = float(self._window[-1])
        return out

    def info(self) -> dict:
        """Whole-run numerical bookkeeping (for logs and benchmarks)."""
        c = self._solver.counts
        tot = max(int(self._steps), 1)
        return {"steps": int(self._steps), "strain": float(self._strain),
                "steps_per_strain": self._steps / self._strain if self._strain > 0 else float("nan"),
                "dt_shares": {n: int(v) / tot for n, v in zip(LIMITERS, self._limits[:-1], strict=True)},
                "rejected_steps": int(self._limits[-1]),
                "last_dt": float(self.last_dt), "pairs": int(self._pi.shape[0]),
                "factorizations": int(c["factorizations"]),
                "coulomb_switches_per_step": self._coulomb_switches / tot,
                "cg_iterations_per_solve": c["iterations"] / max(c["solves"], 1)}

    # -- measurements ---------------------------------------------------------------------
    def _measure(self):
        """Solve at the current instant (without touching the solver schedule) and cache."""
        if self._cache is not None and self._cache[0] == self._steps:
            return self._cache[1]
        sysm = self._system(self._pos, self._box, self._shift)
        sysm, u = self._solve_system(sysm, self._u, update=False)
        vt, eps = self._split(u)
        if self.rotations:
            dv = self._relative_velocity(sysm, u)
            dvl = self._lubrication_velocity(sysm, u)
            fn, ft, fcn, fct = gen.pair_forces(sysm["nrm"], sysm["xi"], sysm["xit"], sysm["xid"],
                                               sysm["fcon"], dv, dvl)
            m = {"sys": sysm, "vt": vt, "eps": eps, "fh": fn + ft, "fc": fcn, "fh_t": ft,
                 "fc_t": fct, "dv": dv, "dvl": dvl, "omega": self._omega(u)}
        else:
            fh, fcn = rs.pair_forces(self._pi, self._pj, sysm["r"], sysm["R"], sysm["nrm"],
                                     sysm["fc"], vt, self.gamma_dot, eps)
            m = {"sys": sysm, "vt": vt, "eps": eps, "fh": fh, "fc": fcn}
        self._cache = (self._steps, m)
        return m

    def stress(self) -> dict[str, np.ndarray]:
        """Stress tensors (3, 3), compression positive: total, hydrodynamic, contact.

        General case (SPEC §2.7): ``sigma = (1/Omega) sum_pairs F_ij (x) r_ij`` is not
        symmetric; the tensors returned are its symmetric parts, and ``antisymmetric`` is
        the antisymmetric part of the pair sum, ``one_body_antisymmetric`` that of the
        one-body rotational drag torques T_i = -c_r (omega_i - omega_inf) on the grains,
        ``(1/(2 Omega)) eps_abk sum_i T_i,k``. With every torque balanced the two cancel
        (the lever arms add up to |r_ij|, so sum_pairs r_ij x F_ij = sum_i T_i), which
        :meth:`sample` reports."""
        m = self._measure()
        vol = float(np.prod(self._box))
        r = m["sys"]["r"]
        sh = np.einsum("pa,pb->ab", m["fh"], r) / vol
        sc = np.einsum("pa,pb->ab", m["fc"], r) / vol
        if not self.rotations:
            return {"total": sh + sc, "hydro": sh, "contact": sc}
        full = sh + sc
        out = {"total": 0.5 * (full + full.T), "hydro": 0.5 * (sh + sh.T),
               "contact": 0.5 * (sc + sc.T), "antisymmetric": 0.5 * (full - full.T)}
        for name, f in (("hydro_tangential", m["fh_t"]), ("contact_tangential", m["fc_t"])):
            t = np.einsum("pa,pb->ab", f, r) / vol
            out[name] = 0.5 * (t + t.T)
        torque = -self._rdrag[:, None] * (m["omega"] - np.array([0.0, 0.0, -0.5 * self.gamma_dot]))
        tt = torque.sum(axis=0)
        eps3 = np.zeros((3, 3, 3))
        eps3[0, 1, 2] = eps3[1, 2, 0] = eps3[2, 0, 1] = 1.0
        eps3[0, 2, 1] = eps3[2, 1, 0] = eps3[1, 0, 2] = -1.0
        out["one_body_antisymmetric"] = np.einsum("abk,k->ab", eps3, tt) / (2.0 * vol)
        return out

    def _dissipation(self, m):
        """(one-body, pair) dissipation rates at the measured instant."""
        sysm = m["sys"]
        vt, eps = m["vt"], m["eps"]
        if self.rotations:
            dw = m["omega"].copy()
            dw[:, 2] += 0.5 * self.gamma_dot
            drag_diss = float(np.sum(self._drag[:, None] * vt**2) + np.sum(self._rdrag[:, None] * dw**2))
            def tangential2(v):
                vn = np.sum(v * sysm["nrm"], axis=1)
                return vn, np.sum(v * v, axis=1) - vn * vn
            dn, dt2 = tangential2(m["dv"])
            _, dl2 = tangential2(m["dvl"])
            roll = self._rolling(sysm, m["omega"])
            pair_diss = float(np.sum(sysm["xi"] * dn * dn + sysm["xid"] * dt2 + sysm["xit"] * dl2
                                     + sysm["xir"] * np.sum(roll * roll, axis=1)))
            return drag_diss, pair_diss
        drag_diss = float(np.sum(self._drag[:, None] * vt**2))
        dv = (vt[self._pi] - vt[self._pj])
        dv[:, 0] -= self.gamma_dot * sysm["r"][:, 1]
        dv[:, 1] += eps * sysm["r"][:, 1]
        pair_diss = float(np.einsum("pa,pab,pb->", dv, sysm["R"], dv))
        return drag_diss, pair_diss

    def sample(self) -> dict[str, float]:
        p = self.params
        m = self._measure()
        st = self.stress()
        s, sc = st["total"], st["contact"]
        sysm = m["sys"]
        vol = float(np.prod(self._box))
        dmean = 0.5 * (self._diam[self._pi] + self._diam[self._pj])
        gap = sysm["gap"]
        near = gap <= p.g_max * dmean
        cont = gap < 0.0
        nrm = sysm["nrm"]
        eps = m["eps"]
        drag_diss, pair_diss = self._dissipation(m)
        total_diss = drag_diss + pair_diss
        N = p.N
        out = {
            "mu": abs(s[0, 1]) / s[1, 1] if s[1, 1] != 0 else float("nan"),
            "Phi": float(np.pi * np.sum(self._diam**3) / 6.0 / vol),
            "sigma22_over_P": s[1, 1] / P_REF,
            "eta_r": -s[0, 1] / self.gamma_dot if self.gamma_dot > 0 else float("nan"),
            "sigma11": s[0, 0], "sigma22": s[1, 1], "sigma33": s[2, 2], "sigma12": s[0, 1],
            "N1": s[0, 0] - s[1, 1], "N2": s[1, 1] - s[2, 2],
            "sigma12_contact_share": sc[0, 1] / s[0, 1] if s[0, 1] != 0 else float("nan"),
            "drag_dissipation_share": drag_diss / total_diss if total_diss > 0 else 0.0,
            "z_c": 2.0 * float(np.count_nonzero(cont)) / N,
            "z": 2.0 * float(np.count_nonzero(near)) / N,
            "epsdot": eps,
            "max_overlap": float(max(0.0, np.max(-gap / dmean))) if gap.size else 0.0,
            "L2": float(self._box[1]),
        }
        out.update(self.run_window())
        if self.rotations:
            out.update(self._general_columns(st, m, cont))
        for tag, sel in (("_near", near), ("_c", cont)):
            nn = nrm[sel]
            k = max(nn.shape[0], 1)
            for name, (a, b) in (("F11", (0, 0)), ("F22", (1, 1)), ("F33", (2, 2)), ("F12", (0, 1))):
                out[name + tag] = float(np.sum(nn[:, a] * nn[:, b]) / k)
        return {k: float(v) for k, v in out.items()}

    def _general_columns(self, st, m, cont) -> dict[str, float]:
        """Sample columns of the general case (SPEC §2.7): the tangential shares of sigma_12,
        sliding contacts, the antisymmetric stress and the grains' spin."""
        s12 = st["total"][0, 1]
        share = (lambda x: x / s12) if s12 != 0 else (lambda x: float("nan"))  # noqa: E731
        n_c = int(np.count_nonzero(cont))
        asym = st["antisymmetric"]
        spin = m["omega"][:, 2] + 0.5 * self.gamma_dot
        return {
            "sigma12_lubrication_share": share(st["hydro"][0, 1]),
            "sigma12_tangential_lubrication_share": share(st["hydro_tangential"][0, 1]),
            "sigma12_friction_share": share(st["contact_tangential"][0, 1]),
            "sliding_fraction": (float(np.count_nonzero(m["sys"]["slide"] & cont)) / n_c
                                 if n_c else float("nan")),
            # pair sum alone: the one-body rotational drag's share; with it: the torque balance
            "sigma_antisymmetric_pair": float(asym[0, 1]) / P_REF,
            "sigma_antisymmetric": float(np.max(np.abs(asym + st["one_body_antisymmetric"]))) / P_REF,
            "spin_excess": float(np.mean(spin)) / self.gamma_dot,
        }

    def microstructure(self) -> dict[str, np.ndarray]:
        """The engine-independent microstructure arrays (velocity and Phi profiles, z(h),
        fabric and force anisotropy, distributions, ...) of :mod:`wetshear.measure.sampling`."""
        from wetshear.measure.sampling import microstructure_measures

        return microstructure_measures(self.configuration())

    def configuration(self) -> Configuration:
        p = self.params
        m = self._measure()
        sysm = m["sys"]
        dmean = 0.5 * (self._diam[self._pi] + self._diam[self._pj])
        keep = sysm["gap"] <= p.g_max * dmean
        fh, fc = m["fh"][keep], m["fc"][keep]
        nrm = sysm["nrm"][keep]
        fhn = np.sum(fh * nrm, axis=1)
        ftan = fh - fhn[:, None] * nrm
        if self.rotations:
            ftan = ftan + m["fc_t"][keep]
        gap = sysm["gap"][keep]
        M = int(np.count_nonzero(keep))
        pairs = PairData(i=self._pi[keep].copy(), j=self._pj[keep].copy(), branch=sysm["r"][keep].copy(),
                         gap=gap.copy(), force=fh + fc, force_normal_elastic=sysm["fc"][keep].copy(),
                         force_normal_viscous=fhn, force_capillary=np.zeros(M),
                         force_tangential=ftan, contact=gap < 0.0, bridge=np.zeros(M, bool),
                         contact_age=np.full(M, np.nan), bridge_age=np.full(M, np.nan))
        vel = m["vt"] + affine_velocity(self._pos[:, 1], self.gamma_dot, m["eps"])
        return Configuration(positions=self._pos.copy(), velocities=vel, diameters=self._diam.copy(),
                             masses=np.pi * self._diam**3 / 6.0, box=self._box.copy(),
                             shear_rate=self.gamma_dot, image_shift=float(self._shift),
                             strain=self._strain, time=self._time, pairs=pairs,
                             parameters={"P": P_REF, "Vi": p.Vi, "eta0": 1.0, "kappa": p.kappa,
                                         "control": p.control},
                             angular_velocities=m["omega"].copy() if self.rotations else None)
