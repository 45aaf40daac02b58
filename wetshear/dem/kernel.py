"""The compiled step loop of the ``dem`` engine: predictor, pair forces, deterministic
gather, corrector, cell (L2) control, wrapping and the neighbour-list criterion.

:func:`run_steps` advances many steps in one call and returns when the requested number is
done, when the neighbour list must be rebuilt, or on failure (no Python per step).

Deterministic reductions (always; no atomic sums, nothing summed in thread order): grains are
stored in spatial cell order (``DEMSimulation._rebuild``) and split into tiles of
consecutive indices, fixed by N, the cell and the list at each list build and stored in the
state, never by the thread count (:func:`block_grid` and :func:`pair_blocks`: equal-work
blocks along 2, the default; :func:`tile_grid`: 2-D tiles, slabs along 2 times columns along
3, the ``schedule`` parameter). The pair loop runs over the tiles' (i, j > i) list segments;
the forces of the pairs in range are added in pair order: the reaction on i to i's sum, the
action on j to j's sum at once when j's tile is a target of i's (:func:`tiles_near`); the
loop runs one sweep per tile colour (:func:`tile_schedule`), so tiles running at the same
time never touch the same grain (see :func:`_pair_share`); which thread runs which tiles of
a sweep (:func:`sweep_shares`) changes no sum. The few remaining (far) pairs
store their action per pair and the corrector adds them in the fixed order of a CSR list
(:func:`neighbours.grain_pair_csr`). The predictor and corrector use blocks of equal grain
counts, as many as tiles, split over the threads like the pair loop's regions
(:func:`thread_plan`). Scalar reductions (virial, kinetic sum, max overlap, max
displacement) use these fixed tiles and blocks, summed serially. Every sum therefore has an
order fixed by the schedule: results are bitwise identical on 1, 2 or N threads. All the
steps of a :func:`run_steps` call run in one parallel region, phase after phase
(:func:`_step_region`).

Only pairs that interact are touched at a step: contacts and, wet, pairs in range that
hold a bridge or can form one apart (:func:`capillary.forms_apart`); the history of a pair
that stopped interacting is reset when it interacts again or when :func:`run_steps` returns
(see :func:`_reset_stale_history`), so outside the step loop it is always canonical.

Integrators share one predictor–corrector form with unscaled derivatives
(x, v, a = x'', b = x'''):
predict by Taylor expansion, evaluate forces with the predicted velocities, then with
da = a_new - a_pred: ``x += c_x da dt^2``, ``v += c_v da dt``, ``a = a_new``,
``b += c_b da / dt``.
* Gear order 3 (Allen & Tildesley coefficients 1/6, 5/6, 1, 1/3 of the scaled form):
  c_x = 1/12, c_v = 5/12, c_b = 1;
* velocity Verlet: c_x = 0, c_v = 1/2, c_b = 0 (b stays 0; the predicted velocity
  v + a dt is the one used by velocity-dependent forces).
Rotations use the same scheme on (omega, omega', omega'') (no orientation is needed for
spheres), L2 on (L2, L2', L2'', L2''').

Constant and flag vectors (``consts``, ``flags``) are read into local scalars once before the
loops: reading them from arrays inside the pair loop was measured twice as slow.
"""

from __future__ import annotations

import math

import llvmlite.binding as _llvm
import numba as nb
import numpy as np
from llvmlite import ir as _ir
from numba.core import cgutils as _cgutils
from numba.core import types as _types
from numba.extending import intrinsic as _intrinsic

from wetshear.dem.capillary import bridge_update, capillary_force, forms_apart
from wetshear.dem.contact import (
    clamp_viscous,
    coulomb_projection,
    elata_berryman_factor,
    hertz_normal,
    mindlin_increment,
    objective_rotation,
    objective_rotation_series,
    zeta_damping,
)
from wetshear.dem.migration import (
    EV_FORM,
    EV_RUPTURE,
    M_VMAX,
    M_VMIN,
    formation_volume,
    liquid_phase,
    set_bridge_constants,
)
from wetshear.dem.neighbours import fresh_history
from wetshear.numba_cache import refresh_if_changed
from wetshear.space.lees_edwards import (
    affine_velocity,
    image_velocity_x,
    nearest_image,
    nearest_image_wrapped,
    wrap_unit,
)

# The contact batch (_contact_batch) reads and writes 26 rows of one work array: LLVM's loop
# vectoriser needs a runtime overlap check per pair of rows, more than its default limit of
# 8, and so leaves the loop scalar. These options raise that limit for this process (set
# before anything here is compiled; they only allow more vectorisation, never change a
# result). Measured: the batch 2.2-2.6x faster per slot (1000 slots in cache). The corrector
# (_correct_grains) also needs more runtime checks of its index arithmetic ("SCEV
# assumptions") than the default 16.
LLVM_OPTIONS = ("-runtime-memory-check-threshold=512", "-vectorize-memory-check-threshold=512",
                "-vectorize-scev-check-threshold=512")
for _opt in LLVM_OPTIONS:
    _llvm.set_option("wetshear", _opt)

# fastmath without nnan/ninf (the failure test relies on NaN comparisons) and without
# reassoc: with reassoc the generated code, hence the rounding, depended on how it was
# compiled. A process that compiled the step loop fresh (a new install, an edited source)
# and one that loaded it from numba's cache advanced the same state to different bits (a
# sheared N = 4000 state, 1 step: 1936 springs differed in the last bits), so a run resumed
# by the other kind of process was not bitwise identical to an uninterrupted one
# (tests/dem/test_threads.py). Without reassoc every sum also keeps its written (schedule)
# order. Measured: no speed difference (N = 4000, 1 thread, 4 interleaved rounds).
FASTMATH = {"nsz", "arcp", "contract", "afn"}
# Every step kernel uses error_model="numpy": a division by zero gives inf/NaN (no Python
# exception from inside a parallel region), which the failure test of run_steps turns into
# STATUS_FAILED, and no zero-divisor check is compiled into the pair loop (measured
# 1.00-1.05x on the step: within the noise; adopted for the failure semantics).

# indices into the constant vector
(C_A, C_SQRT_AEFF, C_ET, C_DAMP, C_KT_RATIO, C_MU, C_F0, C_D0, C_CAP1, C_CAP2, C_CAP3, C_DT,
 C_GAMMA_DOT, C_MASS, C_INERTIA, C_P, C_CELL_MASS, C_SKIN, C_RLIST, C_OVERLAP_BOUND, C_REACH) = range(21)
N_CONSTS = 21
# indices into the flag vector
F_LAW, F_RULE, F_INTEGRATOR, F_CONTROL, F_CLAMP, F_MIGRATION = range(6)
N_FLAGS = 6
# indices into the cell vector
(K_L1, K_L2, K_L3, K_L2D, K_L2DD, K_L2DDD, K_DELTA) = range(7)
N_CELL = 7
# indices into the list reference vector
(R_STEP, R_L2) = range(2)

# Tiles of the pair loop (see _pair_share and DEMSimulation._rebuild). Grains are stored
# in cell order, slabs along 2 major, then cells along 3, then along 1 (cells at least r_list
# wide, so a grain's partners lie in its own slab and the next ones). A tile is a contiguous
# range of grain indices: row r, column c, tile t = r * n_cols + c. A pair (i, j) of the
# list (j > i, or across the periodic boundary along 2 from the upper grain,
# :func:`neighbours.orient_pairs`) adds its action on j to j's sum during i's tile's turn
# when j's tile is one of its targets, rows r .. r + R - 1 (periodic) and columns
# c - 1 .. c + 1 (:func:`tiles_near`), else it is stored per pair for the corrector (far).
# Tiles are coloured by (row mod R, col mod 3): tiles of one colour have disjoint targets,
# so one colour is one parallel sweep. Two kinds of grid:
# * blocks (n_cols = 1, R = BLOCK_PHASES): rows are consecutive grains of equal work, at
#   least 1/3 of a slab each (:func:`pair_blocks`), BLOCK_PHASES sweeps of ~ n_slabs 3/4
#   rows; the finest load balance and the fewest passes over memory (the default);
# * 2-D tiles (R = 2): a row is one slab along 2, a column a range of cell columns along 3;
#   6 sweeps of ~ (n_slabs / 2) (n_cols / 3) tiles: the width grows with the cell in two
#   directions (blocks stop at ~ 3 n_slabs / 4: 16 per sweep at N = 32000).
BLOCK_PHASES = 4
# Fewest blocks per sweep (load balance on a few threads) and their multiple (a sweep splits
# evenly over 2 and 4 threads).
MIN_BLOCKS_PER_SWEEP = 8
SWEEP_MULTIPLE = 4
# 2-D tiles: fewest grains per tile on average (at N = 4000, 1 thread: tiles of ~100 grains
# ran at 1.00-1.06e7 particle-steps/s, of ~50 at 9.0-9.4e6), and the tiles per sweep aimed at
# (a 64-core node). Which grid a run uses is its ``schedule`` parameter (DEMParams).
MIN_TILE_GRAINS = 96
TILES_PER_SWEEP = 64


def block_grid(N: int, ncell) -> tuple[int, int, int]:
    """(n_blocks, 1, BLOCK_PHASES): the block grid for N grains in a cell of ``ncell`` (3,)
    list cells (as in the spatial sort), a function of the state at the list build only,
    never of the thread count, so results are bitwise identical on any number of threads.

    Blocks are as small as the target rule allows, at least slab / 3 grains (slab =
    N / n_slabs, n_slabs = ncell[1]), so that a partner one slab ahead is within 3 blocks;
    blocks per sweep ~ n_slabs 3/4, rounded down to a multiple of SWEEP_MULTIPLE (8 at
    N = 4000, 16 at 32000), at least MIN_BLOCKS_PER_SWEEP, at most N / 2 blocks in all."""
    n_slabs = max(1, int(ncell[1]))
    b_min = max(1.0, math.ceil(N / n_slabs / (BLOCK_PHASES - 1)))
    widest = int(N // (b_min * BLOCK_PHASES))
    per_sweep = max(MIN_BLOCKS_PER_SWEEP, SWEEP_MULTIPLE * (widest // SWEEP_MULTIPLE))
    n_blocks = int(max(BLOCK_PHASES, min(BLOCK_PHASES * per_sweep,
                                         BLOCK_PHASES * max(1, N // (2 * BLOCK_PHASES)))))
    return n_blocks, 1, BLOCK_PHASES


def tile_grid(N: int, ncell) -> tuple[int, int, int]:
    """(n_rows, n_cols, 2): the 2-D tile grid (see :func:`block_grid` for what fixes it).
    n_rows = n_slabs = ncell[1]; n_cols a multiple of 3 (the column colouring is periodic)
    of at most ncell[2] (every column at least one cell wide), aiming at TILES_PER_SWEEP
    tiles per sweep with at least MIN_TILE_GRAINS grains per tile (52 tiles per sweep at
    N = 32000). The block grid where the cell has fewer than 2 slabs or 3 cell columns."""
    n_slabs = max(1, int(ncell[1]))
    n3 = max(1, int(ncell[2]))
    if n3 < 3 or n_slabs < 2:
        return block_grid(N, ncell)
    k_want = -(-TILES_PER_SWEEP // ((n_slabs + 1) // 2))
    k_size = N // (3 * n_slabs * MIN_TILE_GRAINS)
    return n_slabs, 3 * max(1, min(n3 // 3, k_want, k_size)), 2


def pair_grid(N: int, ncell, schedule: str) -> tuple[int, int, int]:
    """The grid of the ``schedule`` parameter: ``blocks`` (:func:`block_grid`) or ``tiles``
    (:func:`tile_grid`)."""
    return tile_grid(N, ncell) if schedule == "tiles" else block_grid(N, ncell)


@nb.njit(cache=True)
def pair_blocks(pi, N, nblocks):
    """Grain boundaries (nblocks + 1,) of the rows of a block grid (:func:`block_grid`):
    consecutive grains, each block with about the same work, 1 + (its list pairs) per
    grain, so that the blocks of a sweep take the same time. A function of the list (built
    from the state at each rebuild) and of :func:`block_grid`, never of the thread count.

    Equal grain counts gave blocks of 239 to 760 list pairs at N = 4000 (one end slab holds
    the pairs across the periodic boundary along 2 as well as its own: the first one when
    they were stored from their lower grain, the last one since
    :func:`neighbours.orient_pairs`), which capped the 2-thread speed-up of the pair loop
    at ~1.7 by load imbalance alone."""
    M = pi.shape[0]
    cost = np.ones(N, np.int64)
    for p in range(M):
        cost[pi[p]] += 1
    total = N + M
    bounds = np.empty(nblocks + 1, np.int64)
    bounds[0] = 0
    b = 1
    acc = 0
    for g in range(N):
        acc += cost[g]
        # the first grain after which the cumulated work reaches b / nblocks of the total
        while b < nblocks and acc * nblocks >= b * total:
            bounds[b] = g + 1
            b += 1
    while b <= nblocks:
        bounds[b] = N
        b += 1
    return bounds


@nb.njit(cache=True, inline="always")
def tiles_near(ti, tj, n_rows, n_cols, R):
    """Whether tile ``tj`` is a target of tile ``ti`` (see the grid comment above): rows
    r .. r + R - 1 (periodic when n_rows is a multiple of R, always so for blocks),
    columns c - 1, c, c + 1 (periodic when n_cols >= 3; every column when n_cols <= 2).

    Two tiles of one colour (row mod R, col mod 3, see :func:`tile_schedule`) have disjoint
    target sets, each holding the tile itself, so a sweep never writes a grain from two
    tiles (the periodic rows keep this because the row colours then repeat with the
    period). This holds for any contiguous partition of the grains into tiles: the geometry
    of the sort only decides how few pairs are far (those of a tile more than R - 1 rows
    away: a few per mille, see :func:`neighbours.orient_pairs` for the pairs across the
    periodic boundary along 2)."""
    ri = ti // n_cols
    rj = tj // n_cols
    dr = rj - ri
    if dr < 0 and n_rows % R == 0:
        dr += n_rows
    if dr < 0 or dr >= R:
        return False
    if n_cols < 3:
        return True
    dc = (tj - rj * n_cols) - (ti - ri * n_cols)
    if dc < 0:
        dc += n_cols
    return dc <= 1 or dc == n_cols - 1


@nb.njit(cache=True)
def tile_schedule(n_rows, n_cols, R):
    """Sweeps of the pair loop: (offsets (nsweeps + 1,), tiles (n_rows n_cols,)); sweep c
    runs ``tiles[offsets[c]:offsets[c + 1]]`` in parallel. Colours (row mod R, col mod 3)
    (fewer where there are fewer rows or columns); within a sweep, tiles in storage order
    (see :func:`sweep_shares`)."""
    rc = min(n_rows, R)
    cc = min(n_cols, 3)
    tiles = np.empty(n_rows * n_cols, np.int64)
    offsets = np.zeros(rc * cc + 1, np.int64)
    m = 0
    for cr in range(rc):
        for ck in range(cc):
            for row in range(cr, n_rows, rc):
                for col in range(ck, n_cols, cc):
                    tiles[m] = row * n_cols + col
                    m += 1
            offsets[cr * cc + ck + 1] = m
    return offsets, tiles


@nb.njit(cache=True)
def tile_work(tiles, pi):
    """Work of each tile, (ntiles,): 1 + (its list pairs) per grain (the branch pass runs
    over every list pair, the rest of the pair loop over the pairs in range)."""
    ntiles = tiles.shape[0] - 1
    work = np.empty(ntiles)
    t = 0
    for b in range(ntiles):
        work[b] = tiles[b + 1] - tiles[b]
    for p in range(pi.shape[0]):
        while pi[p] >= tiles[t + 1]:
            t += 1
        work[t] += 1.0
    return work


@nb.njit(cache=True)
def sweep_shares(sweeps, sweep_tiles, work, nthreads):
    """Split of each sweep over ``nthreads`` threads, (nsweeps, nthreads + 1) positions in
    ``sweep_tiles``: thread t of sweep c runs ``sweep_tiles[shares[c, t]:shares[c, t + 1]]``,
    consecutive tiles of about equal ``work`` (:func:`tile_work`). Tiles within a sweep are
    in storage order, so a thread keeps about the same region of the cell in every sweep
    (its grains stay in its core's cache: in column-major order the 2-thread step at
    N = 4000 ran 10-20 % slower). Only which thread runs a tile depends on the thread count,
    never a sum: the tiles of a sweep write disjoint grains."""
    nsweeps = sweeps.shape[0] - 1
    shares = np.empty((nsweeps, nthreads + 1), np.int64)
    for c in range(nsweeps):
        m0 = sweeps[c]
        m1 = sweeps[c + 1]
        total = 0.0
        for m in range(m0, m1):
            total += work[sweep_tiles[m]]
        shares[c, 0] = m0
        t = 1
        acc = 0.0
        for m in range(m0, m1):
            # a tile goes to the thread whose share holds the middle of its work
            mid = acc + 0.5 * work[sweep_tiles[m]]
            while t < nthreads and mid * nthreads >= t * total:
                shares[c, t] = m
                t += 1
            acc += work[sweep_tiles[m]]
        while t <= nthreads:
            shares[c, t] = m1
            t += 1
    return shares


@nb.njit(cache=True)
def rotated_sweeps(sweeps, sweep_tiles, work, nthreads):
    """``sweep_tiles`` with each sweep's tiles rotated (storage order kept, cyclically) to
    start at the tile holding 1/(2 nthreads) of the sweep's ``work``: split into
    consecutive shares (:func:`sweep_shares`), the cell's periodic boundary along 2 (the
    last rows, whose targets wrap to the first ones) then lies inside the last thread's
    share instead of between the first and the last thread. Unchanged on one thread.
    Changes no sum: the tiles of a sweep write disjoint grains."""
    out = sweep_tiles.copy()
    if nthreads < 2:
        return out
    for c in range(sweeps.shape[0] - 1):
        m0 = sweeps[c]
        m1 = sweeps[c + 1]
        total = 0.0
        for m in range(m0, m1):
            total += work[sweep_tiles[m]]
        k = m0
        acc = 0.0
        while k < m1 - 1 and (acc + 0.5 * work[sweep_tiles[k]]) * 2 * nthreads < total:
            acc += work[sweep_tiles[k]]
            k += 1
        n = m1 - m0
        for m in range(n):
            out[m0 + m] = sweep_tiles[m0 + (k - m0 + m) % n]
    return out


@nb.njit(cache=True)
def corrector_shares(run_tiles, shares, tiles, nblocks, N):
    """Thread shares of the corrector's ``nblocks`` blocks of equal grain counts, (nthreads
    + 1,) positions m (block m mod nblocks): consecutive equal numbers of blocks, rotated
    to start at the block nearest to the first grain of the first thread's share of the
    pair loop's first sweep (``run_tiles``, ``shares``), so that each thread corrects about
    the grains whose forces it summed (they stay in its core's cache). Which thread
    corrects a block changes no sum."""
    nthreads = shares.shape[1] - 1
    out = np.empty(nthreads + 1, np.int64)
    rot = 0
    if nthreads > 1:
        rot = (tiles[run_tiles[shares[0, 0]]] * nblocks + N // 2) // N
    for t in range(nthreads + 1):
        out[t] = rot + t * nblocks // nthreads
    return out


def thread_plan(sweeps, sweep_tiles, work, tiles, nthreads: int):
    """Which thread runs what on ``nthreads`` threads, the arguments of :func:`run_steps`:
    (run_tiles, shares, cshares) = the sweeps' tiles in run order
    (:func:`rotated_sweeps`), each sweep's thread shares of them (:func:`sweep_shares`)
    and the corrector's (:func:`corrector_shares`, as many blocks as tiles). Changes no
    sum, only who computes it.

    Measured (N = 4000, dry, 2 threads, 6 interleaved rounds of 800 steps, best
    segments): the step 1.00-1.08x against consecutive unrotated shares and the
    corrector's static split (1.06-1.24x in a noisier hour); `make bench` the same day,
    2 threads / 1 thread: 1.34-1.69 before, 1.77 after. Cycle counters per tile showed why: on 2 threads the tiles next to the
    boundary between the two threads' grains ran 1.2-1.3x slower than on one (lines
    written by the other core), and with unrotated shares the first thread held both
    such boundaries (the periodic one, through the far pairs, and the middle one)."""
    run_tiles = rotated_sweeps(sweeps, sweep_tiles, work, nthreads)
    shares = sweep_shares(sweeps, run_tiles, work, nthreads)
    N = int(tiles[-1])
    return run_tiles, shares, corrector_shares(run_tiles, shares, tiles, tiles.shape[0] - 1, N)


def tile_bounds(tile: np.ndarray, ntiles: int) -> np.ndarray:
    """Grain boundaries (ntiles + 1,) of the tiles from each stored grain's tile index.
    The spatial sort makes ``tile`` non-decreasing; where it is not (a state restored from a
    version without stored tiles, or grains moved since the sort), its running maximum is
    used, which is still a contiguous partition (any partition is race-free, see
    :func:`tiles_near`)."""
    t = np.maximum.accumulate(np.minimum(np.asarray(tile, np.int64), ntiles - 1))
    return np.searchsorted(t, np.arange(ntiles + 1), side="left").astype(np.int64)


# Gear derivatives of a free grain (a rattler: no force) decay geometrically through the
# subnormal range, b <- b (1 - dt/dt) ~ 1e-16 b per step, where every floating-point
# operation on them costs ~100 cycles: with ~7 % rattlers this made the predictor and
# corrector 5x slower (measured, N = 4000 at I = 0.1). Derivatives below TINY (150 orders of
# magnitude below any physical value in reduced units) are set to exactly zero.
TINY = 1.0e-150

STATUS_DONE, STATUS_REBUILD, STATUS_FAILED = 0, 1, 2


@nb.njit(cache=True)
def _reset_stale_history(seen, k, spring, bridge, cbirth, bbirth, hprev):
    """Reset the history of every pair not within range at step ``k`` (the last step taken).

    Called before :func:`run_steps` returns, so that outside the step loop the history is
    canonical (a pair out of range has zero spring, no bridge, no birth times), exactly as
    if it had been reset at the step it left the range."""
    for p in range(seen.shape[0]):
        if seen[p] != k:
            fresh_history(p, spring, bridge, cbirth, bbirth, hprev)


@nb.njit(cache=True, inline="always")
def _flush(x):
    """x, or 0 when |x| < TINY (keeps derivatives out of the slow subnormal range)."""
    return 0.0 if abs(x) < TINY else x


@nb.njit(cache=True, inline="always")
def _kinetic_vy(L2, sdy):
    """Peculiar velocity along 2 entering the kinetic part of sigma_22 that drives L2
    (SPEC §1.4, T1.44): L2 ds_2/dt only. The cell's own rate dL2/dt s_2 is the affine
    dilation of the mean flow, not agitation: counted as kinetic pressure (~ n m L2_dot^2/3)
    it fed the dilation back into its own driving stress and ran the cell away at large I
    (N = 500, I = 0.562, dry: L2 x2 and a failed allocation by strain 0.6)."""
    return L2 * sdy


@nb.njit(cache=True, inline="always")
def _flat(x):
    """The flat view of a C-contiguous (N, k) array."""
    return x.reshape(x.size)


@nb.njit(cache=True, inline="always")
def _predict_component(c, s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, dt, h2, h3, hh):
    """Taylor predictor of component c of the flat (3 N,) state (grain c // 3) from its
    corrected state into (ps, psd, pw); the predicted derivatives are recomputed by the
    corrector (:func:`_correct_grains`)."""
    ps[c] = s[c] + dt * sd[c] + h2 * sdd[c] + h3 * sddd[c]
    psd[c] = sd[c] + dt * sdd[c] + hh * dt * sddd[c]
    pw[c] = w[c] + dt * wd[c] + h2 * wdd[c]


@nb.njit(cache=True, inline="always")
def _gear_derivatives(a, b, da, cb_dt):
    """Corrected second and third derivatives (a + da, b + cb/dt da), flushed to zero below
    TINY."""
    return _flush(a + da), _flush(b + cb_dt * da)


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def _predict(s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, dt, L2, kin22):
    """Predictor of the first step of a :func:`run_steps` call (later steps are predicted
    by :func:`_correct_share`, with the same expressions and the same bits); kinetic sum
    of m v_2^2 per block (mass factored out) at the predicted state, with the peculiar
    velocity v_2 = L2 ds_2/dt (see :func:`_kinetic_vy`)."""
    N = s.shape[0]
    h2 = 0.5 * dt * dt
    h3 = dt * dt * dt / 6.0
    hh = 0.5 * dt
    nblocks = kin22.shape[0]
    fs, fsd, fsdd, fsddd = _flat(s), _flat(sd), _flat(sdd), _flat(sddd)
    fw, fwd, fwdd, fps, fpsd, fpw = _flat(w), _flat(wd), _flat(wdd), _flat(ps), _flat(psd), _flat(pw)
    for b in nb.prange(nblocks):
        lo = b * N // nblocks
        hi = (b + 1) * N // nblocks
        acc = 0.0
        for i in range(lo, hi):
            for c in range(3 * i, 3 * i + 3):
                _predict_component(c, fs, fsd, fsdd, fsddd, fw, fwd, fwdd, fps, fpsd, fpw, dt, h2,
                                   h3, hh)
            vy = _kinetic_vy(L2, psd[i, 1])
            acc += vy * vy
        kin22[b] = acc


# Atomics of the step loop's synchronisation (_step_region): numba has no atomics, so they
# are LLVM instructions through numba's intrinsic extension API (a numba upgrade should
# re-run tests/dem/test_threads.py).

def _int64_vector(arr):
    """Whether an intrinsic's array argument is a 1-D int64 array (else no typing)."""
    return isinstance(arr, _types.Array) and arr.ndim == 1 and arr.dtype == _types.int64


def _item_pointer(context, builder, aryty, ary, idx):
    """Pointer to element ``idx`` of the 1-D array value ``ary``."""
    return _cgutils.get_item_pointer(context, builder, aryty,
                                     context.make_array(aryty)(context, builder, ary), [idx])


@_intrinsic
def _load_acquire(typingctx, arr, idx):
    """arr[idx] (int64), an atomic load with acquire ordering."""
    if not _int64_vector(arr):
        return None
    sig = _types.int64(arr, idx)

    def codegen(context, builder, signature, args):
        ptr = _item_pointer(context, builder, signature.args[0], args[0], args[1])
        return builder.load_atomic(ptr, "acquire", 8)
    return sig, codegen


@_intrinsic
def _add_release(typingctx, arr, idx, val):
    """arr[idx] += val (int64), atomically, with release ordering."""
    if not _int64_vector(arr):
        return None
    sig = _types.void(arr, idx, _types.int64)

    def codegen(context, builder, signature, args):
        ptr = _item_pointer(context, builder, signature.args[0], args[0], args[1])
        v = context.cast(builder, args[2], signature.args[2], _types.int64)
        builder.atomic_rmw("add", ptr, v, "release")
        return context.get_dummy_value()
    return sig, codegen


@_intrinsic
def _claim(typingctx, arr, idx, expected):
    """Atomically set arr[idx] (int64) from ``expected`` to ``expected + 1``; True where
    this call did it."""
    if not _int64_vector(arr):
        return None
    sig = _types.boolean(arr, idx, _types.int64)

    def codegen(context, builder, signature, args):
        ptr = _item_pointer(context, builder, signature.args[0], args[0], args[1])
        old = context.cast(builder, args[2], signature.args[2], _types.int64)
        new = builder.add(old, _ir.Constant(_ir.IntType(64), 1))
        res = builder.cmpxchg(ptr, old, new, "acq_rel", "acquire")
        return builder.extract_value(res, 1)
    return sig, codegen


@nb.njit(cache=True)
def step_sync(shares):
    """Work arrays of the phases' synchronisation in :func:`_step_region` (which zeroes
    them): finished shares per phase (a cache line per phase) and the claim counts (a line
    per share), for the pair loop's sweeps (``shares``) and the three other phases."""
    nph = shares.shape[0] + 3
    nthreads = shares.shape[1] - 1
    return np.zeros(8 * nph, np.int64), np.zeros(8 * nph * nthreads, np.int64)


# Rows of the pair-loop work array ``work[t]`` (N_WORK, CHUNK_ROW) of thread share t (see
# _pair_share), indexed by a contact's slot within its chunk (a block's contacts are
# compacted into act[istart[lo]:q1] and taken CHUNK_SLOTS at a time): the gather writes the
# branch vector, relative velocity, spin sum, history and capillary force, the contact
# batch the forces, torques, new history, overlap and exact-path flag.
(W_DX, W_DY, W_DZ, W_VX, W_VY, W_VZ, W_WX, W_WY, W_WZ, W_T0, W_T1, W_T2, W_HP, W_FCAP,
 W_FX, W_FY, W_FZ, W_MX, W_MY, W_MZ, W_T0N, W_T1N, W_T2N, W_HPN, W_H, W_EXACT) = range(26)
N_WORK = 26
# Contacts per chunk of the gather, batch and scatter passes: each thread's rows are one small
# array (26 x 264 x 8 B = 55 kB, L1/L2-resident) reused chunk after chunk, where rows over
# the whole list (26 x M: 3.7 MB at N = 4000) were a working set beyond the 2 MB L2.
# Measured (N = 4000, 1 thread, interleaved A/B): the step 1.19-1.38x dry, 1.11-1.46x wet;
# the same bits (each slot's arithmetic is unchanged; the batch's chunks are fixed by the
# tiles, not by the thread count). Chunks of 128 and 192 slots ran at the same speed; the
# row length is padded off a power of two (2112 B apart, not 2048): with 512 slots and no
# padding the 26 rows, 4 kB apart, fell into one L1 set and the step ran at half speed.
CHUNK_SLOTS = 256
CHUNK_ROW = CHUNK_SLOTS + 8


@nb.njit(cache=True)
def pair_work(M, nthreads):
    """Work arrays of :func:`_pair_share` for a list of M pairs and ``nthreads`` thread
    shares: (act (M,), work (nthreads, N_WORK, CHUNK_ROW))."""
    return np.empty(M, np.int64), np.empty((nthreads, N_WORK, CHUNK_ROW))


@nb.njit(cache=True, inline="always")
def _contact(dx, dy, dz, vx, vy, vz, wsx, wsy, wsz, t0, t1, t2, hp, fcap,
             a, sqrt_aeff, Et, damp, kt_ratio, mu, dt, clamp, exact):
    """Contact law of one pair in range (SPEC §1.2): branch vector d = r_j - r_i, relative
    velocity v of j's image w.r.t. i (centres), ws = omega_i + omega_j, stored spring
    (t0, t1, t2) and sqrt(h) of the last step ``hp``, capillary force ``fcap``.

    The contact.py sub-models composed with no branch around them (LLVM turns their small
    ``if``s into selects, so :func:`_contact_batch` vectorises; measured the same speed as
    hand-written selects); out of contact (h <= 0) every contact term is computed on h = 0
    and discarded. ``exact``: the objective rotation's exact form (:func:`objective_rotation`)
    instead of its series (:func:`objective_rotation_series`, whose flag says where the
    exact form is needed). Returns (force exerted by i on j (3), -(r/2) n x T (3), new
    spring (3), new sqrt(h) history, overlap h, needs_exact)."""
    r = math.sqrt(dx * dx + dy * dy + dz * dz)
    inv = 1.0 / r
    nx = dx * inv
    ny = dy * inv
    nz = dz * inv
    h = a - r
    # contact-point velocity: subtract (l_i w_i + l_j w_j) x n with the lever arm
    # l = R - h/2 = r/2 (equal spheres: the contact point is mid-overlap), so that a
    # rigidly rotating bonded pair has no relative contact-point motion (objectivity)
    lever = 0.5 * r
    ox = lever * wsx
    oy = lever * wsy
    oz = lever * wsz
    vx -= oy * nz - oz * ny
    vy -= oz * nx - ox * nz
    vz -= ox * ny - oy * nx
    vn = vx * nx + vy * ny + vz * nz
    contact = h > 0.0
    hc = h if contact else 0.0
    Ne, KN, sh = hertz_normal(hc, sqrt_aeff, Et)
    Nv = zeta_damping(sh, -vn, damp, sqrt_aeff)
    Nv = clamp_viscous(Ne, Nv, clamp)
    # objectivity: rotate with the normal, spin with the mean spin about it
    spin = 0.5 * dt * (wsx * nx + wsy * ny + wsz * nz)
    if exact:
        tx, ty, tz = objective_rotation(t0, t1, t2, nx, ny, nz, spin)
        need = False
    else:
        tx, ty, tz, need = objective_rotation_series(t0, t1, t2, nx, ny, nz, spin)
    f = elata_berryman_factor(sh, hp)
    tx *= f
    ty *= f
    tz *= f
    tx, ty, tz = mindlin_increment(tx, ty, tz, kt_ratio * KN, vx - vn * nx, vy - vn * ny,
                                   vz - vn * nz, dt)
    tx, ty, tz, _ = coulomb_projection(tx, ty, tz, mu * Ne)
    tx = tx if contact else 0.0
    ty = ty if contact else 0.0
    tz = tz if contact else 0.0
    fn = fcap + ((Ne + Nv) if contact else 0.0)
    return (fn * nx + tx, fn * ny + ty, fn * nz + tz,
            lever * (ny * tz - nz * ty), lever * (nz * tx - nx * tz), lever * (nx * ty - ny * tx),
            tx, ty, tz, sh if contact else 0.0, h, need and contact)


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _contact_batch(q0, q1, work, a, sqrt_aeff, Et, damp, kt_ratio, mu, dt, clamp):
    """:func:`_contact` over the slots q0 <= q < q1 of one chunk, rows of ``work`` in,
    rows out (structure of arrays, unsigned slot index, no indirection: the loop compiles
    to SIMD code, see :data:`LLVM_OPTIONS`). The exact-path flag row is 1.0 where the
    series rotation does not hold (:func:`_pair_share` redoes those pairs exactly)."""
    for q_ in range(q0, q1):
        q = np.uint64(q_)
        fx, fy, fz, mx, my, mz, tx, ty, tz, hn, h, need = _contact(
            work[W_DX, q], work[W_DY, q], work[W_DZ, q], work[W_VX, q], work[W_VY, q],
            work[W_VZ, q], work[W_WX, q], work[W_WY, q], work[W_WZ, q], work[W_T0, q],
            work[W_T1, q], work[W_T2, q], work[W_HP, q], work[W_FCAP, q], a, sqrt_aeff, Et,
            damp, kt_ratio, mu, dt, clamp, False)
        work[W_FX, q] = fx
        work[W_FY, q] = fy
        work[W_FZ, q] = fz
        work[W_MX, q] = mx
        work[W_MY, q] = my
        work[W_MZ, q] = mz
        work[W_T0N, q] = tx
        work[W_T1N, q] = ty
        work[W_T2N, q] = tz
        work[W_HPN, q] = hn
        work[W_H, q] = h
        work[W_EXACT, q] = 1.0 if need else 0.0


@nb.njit(cache=True, inline="always")
def _branch(p, s, pi, pj, L1, L2, L3, shift):
    """Branch vector (dx, dy, dz) and image row of list pair p (unsigned index)."""
    i = np.uint64(pi[p])
    j = np.uint64(pj[p])
    return nearest_image_wrapped(s[i, 0], s[i, 1], s[i, 2], s[j, 0], s[j, 1], s[j, 2],
                                 L1, L2, L3, shift)


@nb.njit(cache=True, inline="always")
def _slot_pair(q_, act, pi, pj, seen, k, spring, bridge, cbirth, bbirth, hprev):
    """The pair (p, i, j) of slot q_ (unsigned indices), marked in range at step k; its
    history is reset first if it was out of range at step k - 1 (lazy reset)."""
    p = np.uint64(act[np.uint64(q_)])
    if seen[p] != k - 1:
        fresh_history(p, spring, bridge, cbirth, bbirth, hprev)
    seen[p] = k
    return p, np.uint64(pi[p]), np.uint64(pj[p])


@nb.njit(cache=True, inline="always")
def _add_pair_force(p, i, j, far, own, pfw, fx, fy, fz, wx, wy, wz):
    """Force (fx, fy, fz) exerted by i on j and (wx, wy, wz) = (r/2) n x T: the action on j
    into ``own[j]`` (near pair) or ``pfw[p]`` (far pair, ``far[p]``: gathered by the
    corrector), the reaction on i into ``own[i]`` (see :func:`_pair_share`)."""
    if not far[p]:
        own[j, 0] += fx
        own[j, 1] += fy
        own[j, 2] += fz
        own[j, 3] += wx
        own[j, 4] += wy
        own[j, 5] += wz
    else:
        pfw[p, 0] = fx
        pfw[p, 1] = fy
        pfw[p, 2] = fz
        pfw[p, 3] = wx
        pfw[p, 4] = wy
        pfw[p, 5] = wz
    own[i, 0] -= fx
    own[i, 1] -= fy
    own[i, 2] -= fz
    own[i, 3] += wx
    own[i, 4] += wy
    own[i, 5] += wz


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _pair_share(m0, m1, rows, s, sd, w, pairs, own, k, cell, consts, flags, vir22, maxh, tiles,
                sweep_tiles, liq):
    """Pair forces at the predicted state of the tiles ``sweep_tiles[m0:m1]`` (a thread's
    share of a sweep, see :func:`_step_region`); updates the per-pair history in place;
    ``rows`` are this thread's work rows (:func:`pair_work`). ``pairs`` = (istart, pi, pj,
    spring, bridge, cbirth, bbirth, hprev, seen, act, far, pfw) (see :func:`run_steps`),
    ``cell`` = (L1, L2, L3, L2d, delta, t_now) the predicted cell of step k. (Tuples: a call
    of more than 30 arguments reaches numba as ``f(*args)``, which it cannot inline.)

    Per tile of grains (``tiles[b]:tiles[b + 1]``, see :func:`tile_grid`), over its pairs
    (i, pj[p]), j > i, i.e. the list segments ``istart[lo]:istart[hi]``:

    1. branch vectors (nearest image) of all the block's list pairs in one flat loop, with
       two branch-free compactions of the pair indices into the block's own slots of
       ``act`` (pair order kept): contacts, r <= a, upwards from q0 = istart[lo] (to q1),
       and (wet only) the other pairs in range, a < r <= a + reach, that hold a bridge (or
       under a rule that forms bridges apart, all of them), downwards from istart[hi] - 1;
       the rest of the list is not touched again;
    2. the contact-less bridges (wet), one scalar loop: bridge state, capillary force along
       the centre line, contact history reset;
    then, chunk by chunk of CHUNK_SLOTS contact slots of q0..q1, in this thread's rows
    ``work[t]`` (rows ``W_*``, small enough to stay in cache):

    3. gather (slot order): branch vector, relative velocity, spin sum, history and
       capillary force of each contact of the chunk;
    4. the contact law of every slot of the chunk, :func:`_contact_batch` (SIMD);
    5. scatter (slot order): the pairs whose objective rotation needs the exact form are
       redone with it; history, birth times and the forces.

    Forces (passes 2 and 5): the reaction on i is added to ``own[i]`` (N, 6) = (force on i,
    -torque on i), the action on j (force exerted by i on j, (r/2) n x T) to ``own[j]``
    when j's tile is a target of i's (near pair, :func:`tiles_near`), else (``far[p]``)
    stored in ``pfw`` (M, 6) for the fixed-order gather of the corrector (far pair: a
    partner more than R - 1 rows away, 0.6 % of the list at N = 4000).

    Measured on one thread, N = 4000, I = 0.1 (docs/benchmarks.md): 1.17-1.22x dry,
    1.2-1.25x wet against the single-pass scalar loop; the batch alone is 2.2-2.6x faster
    per contact than the same law compiled scalar.

    The torque on both grains is -(r/2) n x T (lever arm r/2 = R - h/2).
    vir22 (ntiles,) partial sums of F_2 r_2; maxh (ntiles,) largest overlap per tile.

    History is reset lazily (see :func:`_reset_stale_history`): ``seen[p]`` is the step
    ``k`` at which pair p was last within interaction range; a pair found in range whose
    ``seen[p]`` is not ``k - 1`` left the range in between and starts fresh. Pairs out of
    range are neither read nor written (most of the list: 65 % of the pairs when dry).
    Neither are the pairs in range without contact and without a bridge under a rule that
    forms bridges only at contact (hysteresis: 70 % of the pairs in bridge range at P* = 1,
    V = 1e-3, N = 4000): their history is canonical (a bridge forms at contact, and a
    pair's contact history is reset while its bridge lives), they get no force and keep no
    bridge, exactly as if they were out of range; a stale bridge flag (a pair back in range)
    sends a pair to pass 2, which resets it. Measured: wet step 1.08-1.12x, same bits.

    Liquid migration (``flags[F_MIGRATION]``, docs/migration.md; ``liq`` = (film, vol, bc,
    evbuf, nev, mc, ...), see :func:`run_steps`): every pair holding a bridge goes to pass 2
    whatever its distance (so that no bridge leaves the range unseen and its liquid is always
    returned), whose rupture gap and force constants are the bridge's own (``bc[p]``); a
    contact's capillary force is that of its own bridge; a contact without one forms it
    from the films as they were at the start of the step (a guess: formations and
    ruptures change the films in the serial :func:`migration.liquid_phase`). Formations
    and ruptures are flagged in the tile's segment of ``evbuf`` (``nev[b]`` of them).
    """
    istart, pi, pj, spring, bridge, cbirth, bbirth, hprev, seen, act, far, pfw = pairs
    film, vol, bc, evbuf, nev, mc = liq[0], liq[1], liq[2], liq[3], liq[4], liq[5]
    L1, L2, L3, L2d, delta, t_now = cell
    # hoist every constant into a local scalar (see module docstring)
    a = consts[C_A]
    sqrt_aeff = consts[C_SQRT_AEFF]
    Et = consts[C_ET]
    damp = consts[C_DAMP]
    kt_ratio = consts[C_KT_RATIO]
    mu = consts[C_MU]
    F0 = consts[C_F0]
    D0 = consts[C_D0]
    c1 = consts[C_CAP1]
    c2 = consts[C_CAP2]
    c3 = consts[C_CAP3]
    dt = consts[C_DT]
    gd = consts[C_GAMMA_DOT]
    reach = consts[C_REACH]
    law = flags[F_LAW]
    rule = flags[F_RULE]
    clamp = flags[F_CLAMP] != 0  # normal clamp N_e + N_v >= 0 (loop invariant)
    wet = law != 0
    migr = flags[F_MIGRATION] != 0  # liquid migration (loop invariant)
    migr_i = np.int64(1 if migr else 0)
    vmax = np.int64(mc[M_VMAX])
    vmin = np.int64(mc[M_VMIN])
    apart = np.int64(forms_apart(rule))
    rint = a + reach
    rint2 = rint * rint
    a2 = a * a
    fcap_contact = capillary_force(law, 0.0, F0, c1, c2, c3)  # 0 when dry
    ximg = image_velocity_x(1.0, gd, L2)  # 1-velocity of the upper image
    shift = delta / L1
    L2d_over_L2 = L2d / L2
    for m in range(m0, m1):
        b = sweep_tiles[m]
        lo = tiles[b]
        hi = tiles[b + 1]
        q0 = istart[lo]
        acc = 0.0  # virial F_2 r_2 of the block's pairs
        hmax = 0.0
        ne = 0  # liquid events of the tile (migration), into evbuf[q0:]
        # pass 1: branch vectors of all the block's list pairs in one flat loop, and two
        # branch-free compactions into the block's own slots q0 <= q < istart[hi]: the
        # pairs with r <= a (contacts; and NaN, so that it reaches the failure test)
        # upwards from q0, the other pairs in range (a < r <= a + reach: wet only, the
        # bridges without contact; a pair without a bridge only if the rule forms
        # bridges apart) downwards from istart[hi] - 1
        q = q0
        qb = istart[hi] - 1
        if wet:
            for p_ in range(istart[lo], istart[hi]):
                dx, dy, dz, _ = _branch(np.uint64(p_), s, pi, pj, L1, L2, L3, shift)
                r2 = dx * dx + dy * dy + dz * dz
                act[np.uint64(q)] = p_
                act[np.uint64(qb)] = p_
                # integer arithmetic, not "and" (a branch per pair)
                beyond = np.int64(r2 > a2)
                q += 1 - beyond
                live = np.int64(bridge[np.uint64(p_)]) | apart
                # (migration: every bridge, at any distance)
                qb -= beyond * ((np.int64(r2 <= rint2) | migr_i) & live)
        else:
            # dry: reach = 0, only the first class
            for p_ in range(istart[lo], istart[hi]):
                dx, dy, dz, _ = _branch(np.uint64(p_), s, pi, pj, L1, L2, L3, shift)
                act[np.uint64(q)] = p_
                q += 0 if dx * dx + dy * dy + dz * dz > a2 else 1
        q1 = q
        # pass 2: bridges without contact (wet): capillary force, contact history reset
        for q_ in range(qb + 1, istart[hi]):
            p, i, j = _slot_pair(q_, act, pi, pj, seen, k, spring, bridge, cbirth, bbirth,
                                 hprev)
            dx, dy, dz, _ = _branch(p, s, pi, pj, L1, L2, L3, shift)
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            g = r - a
            alive_old = bridge[p]
            if migr:  # the bridge's own rupture gap and law constants
                D0p = bc[p, 3]
                c1p = bc[p, 0]
                c2p = bc[p, 1]
                c3p = bc[p, 2]
            else:
                D0p = D0
                c1p = c1
                c2p = c2
                c3p = c3
            alive = bridge_update(rule, alive_old, g, D0p)
            if alive and not alive_old:
                bbirth[p] = t_now
            elif not alive:
                bbirth[p] = -1.0
                if migr and vol[p] > 0:  # rupture: its liquid is returned in liquid_phase
                    evbuf[np.uint64(q0 + ne)] = 2 * np.int64(p) + EV_RUPTURE
                    ne += 1
            bridge[p] = alive
            fcap = capillary_force(law, g, F0, c1p, c2p, c3p) if alive else 0.0
            cbirth[p] = -1.0
            hprev[p] = 0.0
            spring[p, 0] = 0.0
            spring[p, 1] = 0.0
            spring[p, 2] = 0.0
            inv = 1.0 / r
            fy = fcap * (dy * inv)
            _add_pair_force(p, i, j, far, own, pfw, fcap * (dx * inv), fy,
                            fcap * (dz * inv), 0.0, 0.0, 0.0)
            acc += fy * dy
        # passes 3-5 chunk by chunk of CHUNK_SLOTS slots, in this thread's rows
        for ch0 in range(q0, q1, CHUNK_SLOTS):
            ch1 = min(ch0 + CHUNK_SLOTS, q1)
            # pass 3: gather
            for q_ in range(ch0, ch1):
                q = np.uint64(q_ - ch0)
                p, i, j = _slot_pair(q_, act, pi, pj, seen, k, spring, bridge, cbirth, bbirth,
                                     hprev)
                dx, dy, dz, nimg = _branch(p, s, pi, pj, L1, L2, L3, shift)
                rows[W_DX, q] = dx
                rows[W_DY, q] = dy
                rows[W_DZ, q] = dz
                # relative velocity of j's image w.r.t. i (SPEC §1.4: v = L ds/dt + dL/dt s)
                rows[W_VX, q] = L1 * sd[j, 0] - L1 * sd[i, 0] + nimg * ximg
                rows[W_VY, q] = L2 * sd[j, 1] - L2 * sd[i, 1] + L2d_over_L2 * dy
                rows[W_VZ, q] = L3 * sd[j, 2] - L3 * sd[i, 2]
                rows[W_WX, q] = w[i, 0] + w[j, 0]
                rows[W_WY, q] = w[i, 1] + w[j, 1]
                rows[W_WZ, q] = w[i, 2] + w[j, 2]
                rows[W_T0, q] = spring[p, 0]
                rows[W_T1, q] = spring[p, 1]
                rows[W_T2, q] = spring[p, 2]
                rows[W_HP, q] = hprev[p]
                # capillary bridge of a contact (r <= a, g <= 0): every rule keeps or forms
                # it and every law has its contact value there (capillary.py, tested)
                fc = fcap_contact
                if migr:
                    # migration: the contact value of the bridge's own volume; a contact
                    # without a bridge forms one from the films (a guess, see above)
                    if not bridge[p]:
                        v, _, _ = formation_volume(film[i], film[j], vmax, vmin)
                        if v > 0:
                            bridge[p] = True
                            bbirth[p] = t_now
                            vol[p] = v
                            set_bridge_constants(p, vol, bc, law, mc, a)
                            evbuf[np.uint64(q0 + ne)] = 2 * np.int64(p) + EV_FORM
                            ne += 1
                    fc = capillary_force(law, 0.0, F0, bc[p, 0], bc[p, 1], bc[p, 2]) \
                        if bridge[p] else 0.0
                elif wet and not bridge[p]:
                    bridge[p] = True
                    bbirth[p] = t_now
                rows[W_FCAP, q] = fc
            # pass 4: the contact law, SIMD over the slots
            _contact_batch(0, ch1 - ch0, rows, a, sqrt_aeff, Et, damp, kt_ratio, mu, dt, clamp)
            # pass 5: scatter
            for q_ in range(ch0, ch1):
                q = np.uint64(q_ - ch0)
                p = np.uint64(act[np.uint64(q_)])
                i = np.uint64(pi[p])
                j = np.uint64(pj[p])
                if rows[W_EXACT, q] != 0.0:
                    fx, fy, fz, wx, wy, wz, tx, ty, tz, hn, h, _ = _contact(
                        rows[W_DX, q], rows[W_DY, q], rows[W_DZ, q], rows[W_VX, q],
                        rows[W_VY, q], rows[W_VZ, q], rows[W_WX, q], rows[W_WY, q],
                        rows[W_WZ, q], rows[W_T0, q], rows[W_T1, q], rows[W_T2, q],
                        rows[W_HP, q], rows[W_FCAP, q], a, sqrt_aeff, Et, damp, kt_ratio, mu,
                        dt, clamp, True)
                else:
                    fx = rows[W_FX, q]
                    fy = rows[W_FY, q]
                    fz = rows[W_FZ, q]
                    wx = rows[W_MX, q]
                    wy = rows[W_MY, q]
                    wz = rows[W_MZ, q]
                    tx = rows[W_T0N, q]
                    ty = rows[W_T1N, q]
                    tz = rows[W_T2N, q]
                    hn = rows[W_HPN, q]
                    h = rows[W_H, q]
                if h > 0.0:
                    if h > hmax:
                        hmax = h
                    if cbirth[p] < 0.0:
                        cbirth[p] = t_now
                else:
                    cbirth[p] = -1.0
                spring[p, 0] = tx
                spring[p, 1] = ty
                spring[p, 2] = tz
                hprev[p] = hn
                _add_pair_force(p, i, j, far, own, pfw, fx, fy, fz, wx, wy, wz)
                acc += fy * rows[W_DY, q]
        vir22[b] = acc
        maxh[b] = hmax
        if migr:
            nev[b] = ne


def no_liquid(N: int = 0):
    """The ``liq`` tuple of :func:`_pair_share` without liquid migration (empty arrays,
    never read): for the probes that call :func:`_pair_forces`."""
    from wetshear.dem.migration import N_MCONSTS

    e = np.zeros(0, np.int64)
    return (e, e, np.zeros((0, 4)), e, np.zeros(1, np.int64), np.zeros(N_MCONSTS),
            np.zeros(N + 1, np.int64), e, e)


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _pair_forces(s, sd, w, istart, pj, spring, bridge, cbirth, bbirth, hprev, seen, k, pfw, own,
                 consts, flags, L1, L2, L3, L2d, delta, t_now, vir22, maxh, pi, act, work, tiles,
                 sweep_tiles, shares, far, liq):
    """The pair forces of one step, every share of every sweep in order on this thread
    (:func:`_pair_share`; the step loop runs the same shares in parallel, with the same
    sums): the two-grain probes of the tests."""
    pairs = (istart, pi, pj, spring, bridge, cbirth, bbirth, hprev, seen, act, far, pfw)
    cell = (L1, L2, L3, L2d, delta, t_now)
    for c in range(shares.shape[0]):
        for u in range(shares.shape[1] - 1):
            _pair_share(shares[c, u], shares[c, u + 1], work[0], s, sd, w, pairs, own, k, cell,
                        consts, flags, vir22, maxh, tiles, sweep_tiles, liq)


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _correct_grains(lo, hi, s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, disp, own, inv_mL1,
                    inv_mL2, inv_mL3, inv_I, cx, cv, cb, dt, L1, L2, L3, delta, gd, L2n, dd2, vy2):
    """Corrector, non-affine displacement and wrapping of grains lo <= i < hi with the
    summed forces ``own[i]``, then their predictor (see :func:`_correct_share`); per grain
    the squared displacement into ``dd2[i]`` and the kinetic term into ``vy2[i]``.

    Flat (3 N,) views with unsigned indices, no branch (the wrap as arithmetic,
    ``lees_edwards.wrap_unit``), no call and no store merged
    into a memset, so that the loop compiles to SIMD code (AVX2, 4 lanes; see
    :data:`LLVM_OPTIONS`). The same expressions as the scalar form; the vector code rounds
    some of them differently (fused multiply-adds)."""
    cb_dt = cb * (1.0 / dt)
    dt2 = dt * dt
    h2 = 0.5 * dt * dt
    h3 = dt * dt * dt / 6.0
    hh = 0.5 * dt
    shift = delta / L1
    vshift = gd * L2 / L1
    for i_ in range(lo, hi):
        i = np.uint64(i_)
        # flat (unsigned) indices of the grain's 3 components and 6 force/torque entries
        c0 = np.uint64(3) * i
        c1 = c0 + np.uint64(1)
        c2 = c0 + np.uint64(2)
        o0 = np.uint64(6) * i
        o1 = o0 + np.uint64(1)
        o2 = o0 + np.uint64(2)
        o3 = o0 + np.uint64(3)
        o4 = o0 + np.uint64(4)
        o5 = o0 + np.uint64(5)
        fx = own[o0]
        fy = own[o1]
        fz = own[o2]
        tx = own[o3]
        ty = own[o4]
        tz = own[o5]
        # predicted derivatives of step k
        a0 = sdd[c0] + dt * sddd[c0]
        a1 = sdd[c1] + dt * sddd[c1]
        a2 = sdd[c2] + dt * sddd[c2]
        e0 = wd[c0] + dt * wdd[c0]
        e1 = wd[c1] + dt * wdd[c1]
        e2 = wd[c2] + dt * wdd[c2]
        # m d2s/dt2 = L^-1 F (SPEC §1.4); I domega/dt = torque = -sum (r/2) n x T
        da0 = fx * inv_mL1 - a0
        da1 = fy * inv_mL2 - a1
        da2 = fz * inv_mL3 - a2
        dw0 = -inv_I * tx - e0
        dw1 = -inv_I * ty - e1
        dw2 = -inv_I * tz - e2
        # non-affine displacement over the step (streaming advance removed), from the
        # corrected positions before wrapping
        x0 = ps[c0] + cx * dt2 * da0
        x1 = ps[c1] + cx * dt2 * da1
        x2 = ps[c2] + cx * dt2 * da2
        ymid = 0.5 * (x1 + s[c1]) * L2
        d0 = disp[c0] + L1 * (x0 - s[c0]) - affine_velocity(ymid, gd) * dt
        d1 = disp[c1] + L2 * (x1 - s[c1])
        d2 = disp[c2] + L3 * (x2 - s[c2])
        disp[c0] = d0
        disp[c1] = d1
        disp[c2] = d2
        dd2[i] = d0 * d0 + d1 * d1 + d2 * d2
        v0 = psd[c0] + cv * dt * da0
        s[c0], s[c1], s[c2], sd[c0] = wrap_unit(x0, x1, x2, v0, shift, vshift)
        sd[c1] = psd[c1] + cv * dt * da1
        sd[c2] = psd[c2] + cv * dt * da2
        sdd[c0], sddd[c0] = _gear_derivatives(a0, sddd[c0], da0, cb_dt)
        sdd[c1], sddd[c1] = _gear_derivatives(a1, sddd[c1], da1, cb_dt)
        sdd[c2], sddd[c2] = _gear_derivatives(a2, sddd[c2], da2, cb_dt)
        w[c0] = pw[c0] + cv * dt * dw0
        w[c1] = pw[c1] + cv * dt * dw1
        w[c2] = pw[c2] + cv * dt * dw2
        wd[c0], wdd[c0] = _gear_derivatives(e0, wdd[c0], dw0, cb_dt)
        wd[c1], wdd[c1] = _gear_derivatives(e1, wdd[c1], dw1, cb_dt)
        wd[c2], wdd[c2] = _gear_derivatives(e2, wdd[c2], dw2, cb_dt)
        # predictor of step k + 1
        _predict_component(c0, s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, dt, h2, h3, hh)
        _predict_component(c1, s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, dt, h2, h3, hh)
        _predict_component(c2, s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, dt, h2, h3, hh)
        vy = _kinetic_vy(L2n, psd[c1])
        vy2[i] = vy * vy


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _correct_share(m0, m1, grains, own, pfw, joffsets, jentries, seen, k, coef, sums):
    """Fixed-order per-grain force sum, corrector, non-affine displacement and wrapping of
    step k, then the predictor of step k + 1, for the blocks m mod nblocks, m0 <= m < m1 (a
    thread's share, :func:`corrector_shares`), per block of grains: the far-pair sums (a
    scalar loop over the few grains that have far pairs), :func:`_correct_grains` (SIMD),
    the block's partial sums. Measured: the corrector from 23 % to ~19 % of a step
    (N = 4000, dry, 1 thread, perf), the step 1.00-1.05x.

    (s, ..., wdd) hold the corrected state of step k - 1 and receive that of step k;
    (ps, psd, pw) hold the predicted positions, velocities and spins of step k and receive
    those of step k + 1 (the other predicted derivatives are recomputed here). So the
    state arrays are the corrected state whenever :func:`run_steps` returns.

    Grain g's force is the sum, in pair order, of the far pairs in range at step ``k``
    where g is the second member (``pfw``, CSR ``joffsets``/``jentries``), then ``own[g]``
    (its near pairs and its own segment, accumulated by :func:`_pair_share`), which is
    then zeroed for the next step. The written order is the order of the sums (no
    reassociation, see FASTMATH). L2 is the predicted cell edge of
    step k, L2n the predicted edge of step k + 1 (kinetic sum ``kin22``).

    ``grains`` = (s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, disp), ``coef`` =
    (1/(m L1), 1/(m L2), 1/(m L3), 1/I, c_x, c_v, c_b, dt, L1, L2, L3, delta, gamma_dot,
    L2n), ``sums`` = (kin22, vir22, maxh, maxd2, dd2, vy2) (tuples, see :func:`_pair_share`)."""
    s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, disp = grains
    inv_mL1, inv_mL2, inv_mL3, inv_I, cx, cv, cb, dt, L1, L2, L3, delta, gd, L2n = coef
    kin22, _, _, maxd2, dd2, vy2 = sums
    N = s.shape[0]
    nblocks = kin22.shape[0]
    # flat views (3 N,) and (6 N,) for the SIMD corrector
    fs, fsd, fsdd, fsddd = _flat(s), _flat(sd), _flat(sdd), _flat(sddd)
    fw, fwd, fwdd, fps, fpsd, fpw = _flat(w), _flat(wd), _flat(wdd), _flat(ps), _flat(psd), _flat(pw)
    fdisp, fown = _flat(disp), _flat(own)
    for m in range(m0, m1):
        b = m % nblocks
        lo = b * N // nblocks
        hi = (b + 1) * N // nblocks
        # far pairs first, in pair order, then the grain's own sum (the order of the sums)
        for i in range(lo, hi):
            if joffsets[i] < joffsets[i + 1]:
                fx = 0.0
                fy = 0.0
                fz = 0.0
                tx = 0.0
                ty = 0.0
                tz = 0.0
                for e in range(joffsets[i], joffsets[i + 1]):
                    q = jentries[e]
                    if seen[q] == k:
                        fx += pfw[q, 0]
                        fy += pfw[q, 1]
                        fz += pfw[q, 2]
                        tx += pfw[q, 3]
                        ty += pfw[q, 4]
                        tz += pfw[q, 5]
                own[i, 0] = fx + own[i, 0]
                own[i, 1] = fy + own[i, 1]
                own[i, 2] = fz + own[i, 2]
                own[i, 3] = tx + own[i, 3]
                own[i, 4] = ty + own[i, 4]
                own[i, 5] = tz + own[i, 5]
        _correct_grains(lo, hi, fs, fsd, fsdd, fsddd, fw, fwd, fwdd, fps, fpsd, fpw, fdisp, fown,
                        inv_mL1, inv_mL2, inv_mL3, inv_I, cx, cv, cb, dt, L1, L2, L3, delta, gd,
                        L2n, dd2, vy2)
        own[lo:hi] = 0.0  # for the next step's pair loop
        dmax = 0.0
        acc = 0.0
        for i in range(lo, hi):
            if dd2[i] > dmax:
                dmax = dd2[i]
            acc += vy2[i]
        maxd2[b] = dmax
        kin22[b] = acc


@nb.njit(cache=True)
def far_pairs(pi, pj, tiles, n_cols, R):
    """Mask of the pairs whose action on j is gathered by the corrector: j's tile is not a
    target of i's (:func:`tiles_near`; ``tiles`` the grain boundaries of the pair-loop
    tiles). With grains in spatial cell order and the pairs across the periodic boundary
    along 2 stored from their upper grain (:func:`neighbours.orient_pairs`), 117 of 18000
    list pairs at N = 4000 (717 with those pairs stored from the lower grain)."""
    ntiles = tiles.shape[0] - 1
    N = tiles[ntiles]
    n_rows = ntiles // n_cols
    tile = np.empty(N, np.int64)
    for t in range(ntiles):
        for g in range(tiles[t], tiles[t + 1]):
            tile[g] = t
    M = pi.shape[0]
    far = np.empty(M, np.bool_)
    for p in range(M):
        far[p] = not tiles_near(tile[pi[p]], tile[pj[p]], n_rows, n_cols, R)
    return far


@nb.njit(cache=True, inline="always")
def _cell_predict(cellv, dt, pressure_control):
    """Predicted (L2, dL2/dt, d2L2/dt2) of the next step (fixed L2 under volume control)."""
    L2 = cellv[K_L2]
    if not pressure_control:
        return L2, 0.0, 0.0
    L2d = cellv[K_L2D]
    L2dd = cellv[K_L2DD]
    L2ddd = cellv[K_L2DDD]
    return (L2 + dt * L2d + 0.5 * dt * dt * L2dd + dt * dt * dt / 6.0 * L2ddd,
            L2d + dt * L2dd + 0.5 * dt * dt * L2ddd,
            L2dd + dt * L2ddd)


# Values one phase of the step loop hands to the next (_step_region), whichever thread runs
# them: the predicted cell of the current step and of the next, the shear offset of the
# current step, the virial and largest overlap of the current step.
(V_L2P, V_L2DP, V_L2DDP, V_L2N, V_L2DN, V_L2DDN, V_DELTA, V_VIR, V_HMAX) = range(9)
N_STEPV = 9
# the step loop's outcome: the step it stopped after, and why (STATUS_*)
(O_LAST, O_STATUS) = range(2)


@nb.njit(cache=True, error_model="numpy")
def _cell_phase(k, stepv, cellv, kin22, vir22, maxh, consts, flags):
    """Step k after its pair loop, serial: the sums of the fixed blocks (kinetic, virial,
    largest overlap), the cell corrector (pressure control) and the cell predictor of
    step k + 1 (into ``stepv``)."""
    ntiles = kin22.shape[0]
    dt = consts[C_DT]
    mass = consts[C_MASS]
    P = consts[C_P]
    cell_mass = consts[C_CELL_MASS]
    pressure_control = flags[F_CONTROL] == 0
    cx, cv, cb = _gear_coefficients(flags)
    L1 = cellv[K_L1]
    L3 = cellv[K_L3]
    L2p = stepv[V_L2P]
    L2dp = stepv[V_L2DP]
    L2ddp = stepv[V_L2DDP]
    hmax = 0.0
    kin = 0.0
    vir = 0.0
    for b in range(ntiles):
        kin += kin22[b]
        vir += vir22[b]
        if maxh[b] > hmax:
            hmax = maxh[b]
    if pressure_control:
        volume = L1 * L2p * L3
        sigma22 = (mass * kin + vir) / volume
        # M d2L2/dt2 = (Omega/L2)(sigma_22 - P) (SPEC §1.4)
        da = L1 * L3 * (sigma22 - P) / cell_mass - L2ddp
        L2ddd = cellv[K_L2DDD]
        cellv[K_L2] = L2p + cx * dt * dt * da
        cellv[K_L2D] = L2dp + cv * dt * da
        cellv[K_L2DD] = L2ddp + da
        cellv[K_L2DDD] = L2ddd + cb / dt * da
    cellv[K_DELTA] = stepv[V_DELTA]
    stepv[V_L2N], stepv[V_L2DN], stepv[V_L2DDN] = _cell_predict(cellv, dt, pressure_control)
    stepv[V_VIR] = vir
    stepv[V_HMAX] = hmax


@nb.njit(cache=True, error_model="numpy")
def _end_phase(k, nsteps, step0, stepv, cellv, nlref, kin22, maxd2, consts, outcome):
    """Step k after its corrector, serial: the failure test, the neighbour-list criterion
    and the last requested step decide whether the loop stops (``outcome``); else the
    predicted cell and shear offset of step k + 1 become the current ones."""
    ntiles = kin22.shape[0]
    dt = consts[C_DT]
    gd = consts[C_GAMMA_DOT]
    dmax2 = 0.0
    kin_next = 0.0
    for b in range(ntiles):
        kin_next += kin22[b]
        if maxd2[b] > dmax2:
            dmax2 = maxd2[b]
    # NaN anywhere propagates into the virial or kinetic sums (comparisons with NaN are
    # false, so every test is written to fail on NaN)
    status = -1
    if (not (stepv[V_HMAX] <= consts[C_OVERLAP_BOUND]) or not (abs(cellv[K_L2]) < 1e300)
            or not (dmax2 < 1e300) or not (abs(stepv[V_VIR]) < 1e300)
            or not (abs(kin_next) < 1e300)):
        status = STATUS_FAILED
    else:
        # neighbour-list criterion on non-affine motion (see neighbours.py)
        dgamma = abs((step0 + k + 1 - nlref[R_STEP]) * dt * gd)
        dl2 = abs(cellv[K_L2] / nlref[R_L2] - 1.0)
        if 2.0 * math.sqrt(dmax2) + (dgamma + dl2) * consts[C_RLIST] >= consts[C_SKIN]:
            status = STATUS_REBUILD
        elif k == nsteps - 1:
            status = STATUS_DONE
    if status >= 0:
        outcome[O_STATUS] = status
        outcome[O_LAST] = k
    stepv[V_L2P] = stepv[V_L2N]
    stepv[V_L2DP] = stepv[V_L2DN]
    stepv[V_L2DDP] = stepv[V_L2DDN]
    stepv[V_DELTA] = cellv[K_DELTA] + gd * cellv[K_L2] * dt  # dDelta/dt = gamma_dot L2 (T3.3)


@nb.njit(cache=True, inline="always")
def _gear_coefficients(flags):
    """(c_x, c_v, c_b) of the integrator (see the module docstring)."""
    if flags[F_INTEGRATOR] == 0:
        return 1.0 / 12.0, 5.0 / 12.0, 1.0
    return 0.0, 0.5, 0.0


@nb.njit(cache=True, error_model="numpy")
def _phase_values(k, step0, stepv, cellv, consts, flags):
    """The scalars a share of step k needs from the serial phases (the cell, the shear
    offset, the inverse masses), read through a call: numba's parfor pass hoists a plain
    load of an array out of the region where it sees no store to that array in the region's
    own code (the serial phases are calls of their own, compiled without fastmath, as
    the step loop's serial part always was). (L1, L2p, L3, L2dp, delta of the pair loop,
    t_now, 1/(m L1), 1/(m L2p), 1/(m L3), 1/I, c_x, c_v, c_b, delta of the corrector, L2n)."""
    dt = consts[C_DT]
    mass = consts[C_MASS]
    L1 = cellv[K_L1]
    L3 = cellv[K_L3]
    L2p = stepv[V_L2P]
    cx, cv, cb = _gear_coefficients(flags)
    return (L1, L2p, L3, stepv[V_L2DP], stepv[V_DELTA], (step0 + k + 1) * dt, 1.0 / (mass * L1),
            1.0 / (mass * L2p), 1.0 / (mass * L3), 1.0 / consts[C_INERTIA], cx, cv, cb,
            cellv[K_DELTA], stepv[V_L2N])


@nb.njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _phase(ph, k, u, rows, nsteps, step0, grains, pairs, own, cellv, nlref, joffsets, jentries,
           consts, flags, tiles, sweep_tiles, shares, cshares, sums, stepv, outcome, liq):
    """Share u of phase ph of step k (see :func:`_step_region`; inlined there, so that the
    pair loop and the corrector are compiled into the region itself, where numba declares
    the arrays free of aliases: as separate functions both ran 1.5x slower). ``grains``,
    ``pairs``, ``sums``: see :func:`_pair_share` and :func:`_correct_share`."""
    nsweeps = shares.shape[0]
    kin22, vir22, maxh, maxd2, _, _ = sums
    if ph == nsweeps:
        if flags[F_MIGRATION] != 0:
            # liquid bookkeeping of the step (serial, pair order), before the virial sum
            (L1, L2p, L3, _, delta, _, _, _, _, _, _, _, _, _, _) = _phase_values(
                k, step0, stepv, cellv, consts, flags)
            film, vol, bc, evbuf, nev, mc, joff, jent, scratch = liq
            liquid_phase(grains[7], (L1, L2p, L3, delta), pairs[1], pairs[2], pairs[0], joff,
                         jent, pairs[4], pairs[6], pairs[10], own, pairs[11], vir22, film, vol,
                         bc, evbuf, nev, tiles, scratch, mc, flags[F_LAW], consts[C_F0],
                         consts[C_A])
        _cell_phase(k, stepv, cellv, kin22, vir22, maxh, consts, flags)
    elif ph == nsweeps + 2:
        _end_phase(k, nsteps, step0, stepv, cellv, nlref, kin22, maxd2, consts, outcome)
    else:
        (L1, L2p, L3, L2dp, delta, t_now, inv_mL1, inv_mL2, inv_mL3, inv_I, cx, cv, cb, delta_c,
         L2n) = _phase_values(k, step0, stepv, cellv, consts, flags)
        if ph < nsweeps:
            ps, psd, pw = grains[7:10]
            _pair_share(shares[ph, u], shares[ph, u + 1], rows, ps, psd, pw, pairs, own, k,
                        (L1, L2p, L3, L2dp, delta, t_now), consts, flags, vir22, maxh, tiles,
                        sweep_tiles, liq)
        else:
            seen, pfw = pairs[8], pairs[11]
            _correct_share(cshares[u], cshares[u + 1], grains, own, pfw, joffsets, jentries,
                           seen, k, (inv_mL1, inv_mL2, inv_mL3, inv_I, cx, cv, cb, consts[C_DT],
                                     L1, L2p, L3, delta_c, consts[C_GAMMA_DOT], L2n), sums)


@nb.njit(cache=True, inline="always")
def _phase_shares(ph, nsweeps, nthreads):
    """Shares of phase ph of a step (:func:`_step_region`): one per thread for the sweeps
    and the corrector, one for the serial phases (the cell, the end of the step)."""
    return nthreads if ph < nsweeps or ph == nsweeps + 1 else 1


@nb.njit(cache=True, parallel=True, fastmath=FASTMATH, error_model="numpy")
def _step_region(nsteps, step0, s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, cellv, nlref, disp,
                 istart, pi, pj, spring, bridge, cbirth, bbirth, hprev, seen, pfw, own, act, work,
                 joffsets, jentries, consts, flags, tiles, sweep_tiles, shares, cshares, far,
                 kin22, vir22, maxh, maxd2, dd2, vy2, stepv, outcome, sync, claims, liq):
    """Steps 0 .. (at most) nsteps - 1 in one parallel region, as a sequence of phases per
    step: the pair loop's sweeps (each split into thread shares, :func:`_pair_share`), the
    cell (serial, :func:`_cell_phase`), the corrector and predictor (thread shares,
    :func:`_correct_share`), the end of the step (serial, :func:`_end_phase`: stop or go
    on). A phase starts once every share of the phase before has finished.

    Each thread runs its own share of each phase (the serial ones: thread 0). A thread
    whose next phase cannot start yet first runs any share of the unfinished phase that
    nobody has claimed (``claims``: a compare-and-swap of the share's step count), else
    waits (``sync``: the shares finished per phase, over all steps). So the loop never
    waits for a thread that has not started, whatever the threading layer does with the
    region's iterations (fewer threads than shares, nesting); on a full team every thread
    mostly runs its own shares, which stay in its core's cache. A share writes the same
    grains whoever runs it, and every phase follows the one before: the same sums in the
    same order as one thread running the phases in turn (the same bits). Counters and
    flags are one cache line (8 int64) each; release/acquire atomics order the phases'
    writes between the threads.

    Sweeps (:func:`tile_schedule`): one per tile colour; sweep c runs the tiles
    ``sweep_tiles[sweeps[c]:sweeps[c + 1]]``, whose target sets are disjoint, so no two
    threads ever add to the same grain and every grain's sum is accumulated in an order
    fixed by the tiles, not by the thread count (the slots, and so the SIMD batches, are
    fixed by the tiles).

    Measured (N = 4000, 2 threads): a parallel region cost ~1.4 us per launch on 1 thread
    and ~2.9 us on 2 (an empty call of the pair loop, 4 regions: 5.4 / 11.7 us per step,
    6-7 % of the 2-thread step); one region for the pair loop's sweeps, dry 1.00-1.08x
    against a region per sweep (16 rounds, mean 1.03x), wet 0.97-1.07x (8 rounds, mean
    1.03x); one region for all the steps of a call, with the pair loop and corrector
    inlined, against that: 1 thread 1.04-1.05x, 2 threads 1.03-1.08x (dry; same bits on
    any thread count, a new rounding: docs/benchmarks.md, session 9)."""
    nthreads = shares.shape[1] - 1
    nsweeps = shares.shape[0]
    nph = nsweeps + 3
    if sync.shape[0] < 8 * nph or claims.shape[0] < 8 * nph * nthreads:
        raise ValueError("_step_region: sync/claims smaller than step_sync(shares) makes them")
    for e in range(sync.shape[0]):  # plain loops: an array expression is a region of its own
        sync[e] = 0
    for e in range(claims.shape[0]):
        claims[e] = 0
    for t in nb.prange(nthreads):
        rows = work[t]  # this thread's work rows (N_WORK, CHUNK_ROW)
        g = 0  # this thread's next phase, counted over the steps: step g // nph
        while True:
            ph = -1  # the phase, step and share to run, if any
            if g > 0:
                kp = (g - 1) // nph
                pp = g - 1 - kp * nph
                n_pp = _phase_shares(pp, nsweeps, nthreads)
                if _load_acquire(sync, np.intp(8 * pp)) < (kp + 1) * n_pp:
                    # the phase before is unfinished: run a share of it nobody has claimed
                    # (test before the compare-and-swap), else wait
                    u = 0
                    while u < n_pp and (
                            _load_acquire(claims, np.intp(8 * (pp * nthreads + u))) != kp
                            or not _claim(claims, np.intp(8 * (pp * nthreads + u)), kp)):
                        u += 1
                    if u == n_pp:
                        continue  # (an x86 pause in the wait: the 2-thread step 0.95-1.00x)
                    ph = pp
                    k = kp
                # the step the loop stopped after (an atomic load: numba's parfor pass
                # hoists a plain load of an array out of the region where it sees no
                # store to it in the region's own code)
                elif pp == nsweeps + 2 and _load_acquire(outcome, np.intp(O_LAST)) == kp:
                    break
            if ph < 0:  # this thread's own share of its next phase
                k = g // nph
                own_ph = g - k * nph
                u = np.int64(t)  # (the prange index may be unsigned: unified with int64 as float)
                g += 1
                if (t < _phase_shares(own_ph, nsweeps, nthreads)
                        and _claim(claims, np.intp(8 * (own_ph * nthreads + t)), k)):
                    ph = own_ph
            if ph >= 0:
                _phase(ph, k, u, rows, nsteps, step0,
                       (s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, disp),
                       (istart, pi, pj, spring, bridge, cbirth, bbirth, hprev, seen, act, far, pfw),
                       own, cellv, nlref, joffsets, jentries, consts, flags, tiles, sweep_tiles,
                       shares, cshares, (kin22, vir22, maxh, maxd2, dd2, vy2), stepv, outcome,
                       liq)
                _add_release(sync, np.intp(8 * ph), 1)


@nb.njit(cache=True, error_model="numpy")
def run_steps(nsteps, step0, s, sd, sdd, sddd, w, wd, wdd, cellv, nlref, disp,
              istart, pi, pj, spring, bridge, cbirth, bbirth, hprev, joffsets, jentries, consts, flags,
              tiles, sweep_tiles, shares, cshares, far, film, vol, bc, mconsts, joff_all, jent_all):
    """Advance up to ``nsteps`` steps from step index ``step0`` (:func:`_step_region`).

    Liquid migration (``flags[F_MIGRATION]``; empty arrays otherwise): ``film`` (N,) and
    ``vol`` (M,) int64 volumes in quanta, ``bc`` (M, 4) the bridges' constants,
    ``mconsts`` (:data:`migration.N_MCONSTS`), ``joff_all``/``jent_all`` the CSR of every
    pair by its second member (a grain's bridges in :func:`migration.liquid_phase`).

    Returns (steps_taken, status, max_overlap): status 0 = all done, 1 = neighbour list must
    be rebuilt before the next step, 2 = failure (NaN, or overlap above the bound).
    """
    N = s.shape[0]
    M = pj.shape[0]
    ntiles = tiles.shape[0] - 1  # pair-loop tiles (tile_grid); the corrector's blocks: as many
    if nsteps <= 0:
        return 0, STATUS_DONE, 0.0
    dt = consts[C_DT]
    pfw = np.empty((M, 6))  # rows of the far pairs in range at the current step
    act, work = pair_work(M, shares.shape[1] - 1)  # slots of the pairs in range; rows per thread
    own = np.zeros((N, 6))  # per-grain sums of the pair loop (zeroed by the corrector)
    seen = np.full(M, -1, np.int64)  # step (of this call) each pair was last in range
    ps = np.empty_like(s)  # predicted positions, velocities and spins of the current step
    psd = np.empty_like(sd)
    pw = np.empty_like(w)
    kin22 = np.zeros(ntiles)  # per-block partial sums of the fixed schedule
    vir22 = np.zeros(ntiles)
    maxh = np.zeros(ntiles)
    maxd2 = np.zeros(ntiles)
    dd2 = np.empty(N)  # per-grain squared displacement and kinetic term (corrector)
    vy2 = np.empty(N)
    stepv = np.zeros(N_STEPV)
    outcome = np.full(2, -1, np.int64)
    stepv[V_L2P], stepv[V_L2DP], stepv[V_L2DDP] = _cell_predict(cellv, dt, flags[F_CONTROL] == 0)
    stepv[V_DELTA] = cellv[K_DELTA] + consts[C_GAMMA_DOT] * cellv[K_L2] * dt
    _predict(s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, dt, stepv[V_L2P], kin22)
    sync, claims = step_sync(shares)
    nev = np.zeros(ntiles, np.int64)  # liquid events per tile (migration)
    nbuf = M if flags[F_MIGRATION] != 0 else 0
    liq = (film, vol, bc, np.empty(nbuf, np.int64), nev, mconsts, joff_all, jent_all,
           np.empty(nbuf, np.int64))
    _step_region(nsteps, step0, s, sd, sdd, sddd, w, wd, wdd, ps, psd, pw, cellv, nlref, disp,
                 istart, pi, pj, spring, bridge, cbirth, bbirth, hprev, seen, pfw, own, act, work,
                 joffsets, jentries, consts, flags, tiles, sweep_tiles, shares, cshares, far,
                 kin22, vir22, maxh, maxd2, dd2, vy2, stepv, outcome, sync, claims, liq)
    last = outcome[O_LAST]
    _reset_stale_history(seen, last, spring, bridge, cbirth, bbirth, hprev)
    return last + 1, outcome[O_STATUS], stepv[V_HMAX]


@nb.njit(cache=True, parallel=True)
def pair_snapshot(s, sd, w, pi, pj, spring, bridge, consts, flags, L1, L2, L3, L2d, delta, bc):
    """Per-pair quantities at the current state, history untouched (for stress and
    configuration snapshots).

    Returns branch (M,3), gap (M,), Ne (M,), Nv (M,), Fcap (M,), T (M,3), contact (M,),
    bridge (M,) with the conventions of :class:`wetshear.measure.configuration.PairData`.
    ``bc`` (M, 4): the bridges' own constants under liquid migration (else unread).
    """
    migr = flags[F_MIGRATION] != 0
    a = consts[C_A]
    sqrt_aeff = consts[C_SQRT_AEFF]
    Et = consts[C_ET]
    damp = consts[C_DAMP]
    F0 = consts[C_F0]
    c1 = consts[C_CAP1]
    c2 = consts[C_CAP2]
    c3 = consts[C_CAP3]
    gd = consts[C_GAMMA_DOT]
    law = flags[F_LAW]
    clamp = flags[F_CLAMP] != 0
    M = pi.shape[0]
    branch = np.empty((M, 3))
    gap = np.empty(M)
    Ne = np.zeros(M)
    Nv = np.zeros(M)
    Fcap = np.zeros(M)
    T = np.zeros((M, 3))
    contact = np.zeros(M, np.bool_)
    # each pair writes its own slots only: parallel over the pairs, the same bits on any
    # number of threads (issue 29 item 6)
    for p in nb.prange(M):
        i = pi[p]
        j = pj[p]
        dx, dy, dz, nimg = nearest_image(s[i, 0], s[i, 1], s[i, 2], s[j, 0], s[j, 1], s[j, 2],
                                         L1, L2, L3, delta)
        branch[p, 0] = dx
        branch[p, 1] = dy
        branch[p, 2] = dz
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        g = r - a
        gap[p] = g
        nx = dx / r
        ny = dy / r
        nz = dz / r
        if law != 0 and bridge[p]:
            if migr:
                Fcap[p] = capillary_force(law, g, F0, bc[p, 0], bc[p, 1], bc[p, 2])
            else:
                Fcap[p] = capillary_force(law, g, F0, c1, c2, c3)
        if g < 0.0:
            h = -g
            contact[p] = True
            vx = L1 * (sd[j, 0] - sd[i, 0]) + image_velocity_x(nimg, gd, L2)
            vy = L2 * (sd[j, 1] - sd[i, 1]) + L2d * (dy / L2)
            vz = L3 * (sd[j, 2] - sd[i, 2])
            vn = vx * nx + vy * ny + vz * nz  # rotations do not change the normal rate
            Ne[p], _, sh = hertz_normal(h, sqrt_aeff, Et)
            Nv[p] = clamp_viscous(Ne[p], zeta_damping(sh, -vn, damp, sqrt_aeff), clamp)
            T[p, 0] = spring[p, 0]
            T[p, 1] = spring[p, 1]
            T[p, 2] = spring[p, 2]
    return branch, gap, Ne, Nv, Fcap, T, contact, bridge.copy()


# numba caches this module's compiled code keyed on this file only: recompile when the njit
# code it calls from other modules changes (see wetshear.numba_cache)
refresh_if_changed(globals())
