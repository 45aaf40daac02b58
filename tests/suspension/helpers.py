"""Plain-numpy references shared by the suspension tests."""

import numpy as np


def branch_vector(pos, i, j, box, shift):
    """r_j - r_i at the nearest Lees–Edwards image (sheared boundary normal to 2), written
    out independently of the engine's kernels."""
    r = pos[j] - pos[i]
    k = np.round(r[1] / box[1])
    r[1] -= k * box[1]
    r[0] -= k * shift
    r[0] -= np.round(r[0] / box[0]) * box[0]
    r[2] -= np.round(r[2] / box[2]) * box[2]
    return r


def assert_hessian_of(potential, Xi, b, rng):
    """Xi and b are the Hessian and minus the gradient at 0 of the quadratic ``potential``:
    its polarisation Phi(u+v) - Phi(u) - Phi(v) + Phi(0) = v . Xi u, and its linear part
    Phi(v) - Phi(0) - v.Xi.v/2 = -b . v, for random u, v (to 1e-9 of the matrix scale)."""
    import pytest

    n = Xi.shape[0]
    u, v = rng.standard_normal((2, n))
    f = potential
    scale = np.abs(Xi).max() * n
    assert f(u + v) - f(u) - f(v) + f(0 * u) == pytest.approx(v @ Xi @ u, abs=1e-9 * scale)
    assert f(v) - f(0 * v) - 0.5 * v @ Xi @ v == pytest.approx(-b @ v, abs=1e-9 * scale)
