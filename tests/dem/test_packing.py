"""Initial packings (SPEC §1.6): random, isotropic, dense (jammed frictionless, ~RCP).

Bounds and why:
* Phi in [0.625, 0.65]: jammed frictionless monodisperse spheres from a random quench sit at
  Phi_J ~ 0.63-0.64 (O'Hern et al. 2003; finite N lowers it slightly). Below 0.625 the state
  would not be jammed, above 0.65 it would be partly crystalline.
* largest overlap < 2.5e-4 a: the Hertz overlap at which N_e = P a^2 for the standard
  stiffness kappa = 8400 (SPEC §1.1): the packing stores less elastic force than the
  pressure the engine then imposes, so starting from it injects no spurious energy.
* isostatic: a jammed frictionless packing has z = 2d = 6 contacts per non-rattler
  (Maxwell counting, + O(1/N)); fewer means not jammed, many more means over-compressed.
* isotropy: each component of the contact fabric <n_a n_b> (T1.19) equals delta_ab/3
  within 5 standard errors estimated from the contacts themselves.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from wetshear.dem.packing import contact_pairs, packing_info, random_packing

N = 1000


@pytest.fixture(scope="module")
def packings():
    return {seed: random_packing(N, seed) for seed in (0, 1)}


def test_packing_is_deterministic_per_seed_and_thread_count():
    # serial kernels: same bits whatever numba's thread count
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = random_packing(200, 7)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        b = random_packing(200, 7)
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_different_seeds_give_different_packings(packings):
    assert not np.allclose(packings[0][0], packings[1][0])


@pytest.mark.parametrize("seed", [0, 1])
def test_positions_are_wrapped_in_a_cubic_box(packings, seed):
    pos, box = packings[seed]
    assert pos.shape == (N, 3) and pos.dtype == np.float64
    assert box.shape == (3,) and box[0] == box[1] == box[2]
    assert np.all(pos >= 0.0) and np.all(pos < box)


@pytest.mark.parametrize("seed", [0, 1])
def test_solid_fraction_is_random_close_packing(packings, seed):
    info = packing_info(*packings[seed])
    assert 0.625 <= info["Phi"] <= 0.65


@pytest.mark.parametrize("seed", [0, 1])
def test_overlaps_are_below_the_pressure_scale(packings, seed):
    info = packing_info(*packings[seed])
    hertz_overlap_at_unit_force = (3.0 / 8400.0**1.5) ** (2.0 / 3.0)  # 2.48e-4
    assert 0.0 < info["max_overlap"] < hertz_overlap_at_unit_force


@pytest.mark.parametrize("seed", [0, 1])
def test_jammed_packing_is_isostatic(packings, seed):
    pos, box = packings[seed]
    i, j, _, _ = contact_pairs(pos, box)
    # remove rattlers (fewer than d + 1 = 4 contacts) iteratively
    alive = np.ones(N, bool)
    while True:
        keep = alive[i] & alive[j]
        z = np.bincount(i[keep], minlength=N) + np.bincount(j[keep], minlength=N)
        drop = alive & (z < 4)
        if not drop.any():
            break
        alive &= ~drop
    n_stable = alive.sum()
    assert n_stable > 0.9 * N
    z_stable = 2.0 * keep.sum() / n_stable
    assert 5.95 <= z_stable <= 6.15


@pytest.mark.parametrize("seed", [0, 1])
def test_contact_fabric_is_isotropic(packings, seed):
    pos, box = packings[seed]
    _, _, n, _ = contact_pairs(pos, box)
    nn = n[:, :, None] * n[:, None, :]
    fabric = nn.mean(axis=0)
    stderr = nn.std(axis=0) / np.sqrt(len(n))
    assert np.trace(fabric) == pytest.approx(1.0)
    assert np.all(np.abs(fabric - np.eye(3) / 3.0) < 5.0 * stderr)


def test_polydisperse_diameters_are_respected():
    rng = np.random.default_rng(3)
    d = rng.uniform(0.8, 1.2, 300)
    pos, box = random_packing(300, 3, diameters=d)
    info = packing_info(pos, box, d)
    assert 0.6 < info["Phi"] < 0.7
    assert info["max_overlap"] < 2.5e-4


def test_bad_input_is_rejected():
    with pytest.raises(ValueError):
        random_packing(1, 0)
    with pytest.raises(ValueError):
        random_packing(10, 0, diameters=np.ones(9))


def test_progress_reports_every_minimisation_and_changes_nothing():
    # the runner shows the packing phase of a fresh run from these reports (issue 29)
    reports = []
    with_reports = random_packing(200, 7, progress=lambda **info: reports.append(info))
    plain = random_packing(200, 7)
    assert np.array_equal(with_reports[0], plain[0]) and np.array_equal(with_reports[1], plain[1])
    assert [r["minimisations"] for r in reports] == list(range(1, len(reports) + 1))
    assert reports[0]["stage"] == "compressing" and reports[-1]["stage"] == "descending"
    assert all(0.5 < r["Phi"] < 0.7 and r["iterations"] > 0 for r in reports)
