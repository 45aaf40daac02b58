"""Small numba building blocks shared by the engines' pair searches."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def ensure_pair_capacity(pi, pj, used, needed):
    """Return (pi, pj) with room for ``needed`` entries, keeping the first ``used``.

    Pair lists are built into preallocated int64 arrays (M,) that double when full, so a
    search never needs a second pass to count pairs."""
    cap = pi.shape[0]
    if needed <= cap:
        return pi, pj
    while cap < needed:
        cap *= 2
    pi2 = np.empty(cap, np.int64)
    pj2 = np.empty(cap, np.int64)
    pi2[:used] = pi[:used]
    pj2[:used] = pj[:used]
    return pi2, pj2
