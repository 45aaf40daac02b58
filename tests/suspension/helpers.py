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
