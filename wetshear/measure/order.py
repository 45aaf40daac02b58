"""Bond-orientational order: the global Steinhardt parameter Q6 (crystallisation under shear).

Equal spheres sheared slowly can order (docs/measurements.md: 12 of 24 suspension replicas
at N = 300, Vi = 0.01 crystallised, Phi creeping up and mu* falling as they did). A state that
changes phase has no steady value and no error bar, so every engine records how ordered its
packing is.

Definition (Steinhardt, Nelson & Ronchetti, PRB 28, 784 (1983)): over the K neighbour bonds
of the packing, each counted once, with unit vectors n_k,

    Q_6m = (1/K) sum_k Y_6m(n_k),        Q6 = sqrt(4 pi / 13 sum_{m=-6}^{6} |Q_6m|^2).

Y_6m(-n) = Y_6m(n) (even l), so a bond's sense does not matter. Neighbours are the pairs whose
surface gap is below ``Q6_REACH`` mean diameters (0.3: the first shell of a dense packing, 1.3 d
centre to centre, between the nearest neighbours of an fcc crystal at Phi >= 0.55, <= 1.13 d,
and its second shell, >= 1.41 x 1.13 = 1.6 d at Phi = 0.55 and 1.41 d at close packing: at
Phi < 0.69 the 0.3 a reach holds the first shell only), found with all Lees–Edwards images. Reference values:
perfect fcc 0.575, hcp 0.485; an isotropic packing has E[Q6^2] = 1/K (each bond's own
4 pi / 13 sum_m |Y_6m|^2 = 1), i.e. Q6 ~ 1/sqrt(K) ~ 0.02 for N = 500 (K ~ 4 N): values
well above sqrt(3/K) mean order. Tested on fcc, hcp and random packings
(tests/measure/test_order.py).
"""

from __future__ import annotations

import numpy as np

from wetshear.measure.coordination import neighbour_branches

#: neighbour bonds: surface gap below this many mean diameters.
Q6_REACH = 0.3
#: a run whose steady-window mean Q6 exceeds this is flagged ``ordered`` (result.json, the
#: dataset, ``status``) and left out of the fits unless asked: 2.3x the largest Q6 of 72
#: disordered packings measured (0.064: 24 bidisperse suspensions at N = 300, 48 dem runs at
#: N = 500, final states of docs/measurements.md's coverage campaigns), well below the 0.29-0.43
#: of the equal-sphere suspensions that crystallised there.
ORDERED_Q6 = 0.15


def _ylm_factors(l: int):
    """Per m = 0 ... l: N_lm d^m P_l / dz^m as polynomial coefficients (highest first), so that
    Y_lm(n) = (-1)^m N_lm P_l^(m)(n_3) (n_1 + i n_2)^m for a unit vector n (Condon–Shortley
    phase; (1 - z^2)^(m/2) e^(i m phi) = (n_1 + i n_2)^m)."""
    from math import factorial, pi, sqrt

    P = np.polynomial.legendre.leg2poly(np.eye(l + 1)[l])  # P_l, lowest power first
    out = []
    for m in range(l + 1):
        norm = sqrt((2 * l + 1) / (4 * pi) * factorial(l - m) / factorial(l + m))
        out.append((-1) ** m * norm * np.polynomial.polynomial.polyder(P, m)[::-1])
    return out


_Y6 = _ylm_factors(6)


def steinhardt_q(normals: np.ndarray, l: int = 6) -> float:
    """Global Q_l of bond directions ``normals`` (K, 3) (any length, any sense; NaN if K = 0).

    The spherical harmonics are evaluated as polynomials of the bond's unit vector
    (:func:`_ylm_factors`; checked against ``scipy.special.sph_harm_y`` in the tests),
    30x faster than the general routine on 10^4 bonds."""
    n = np.asarray(normals, float)
    if len(n) == 0:
        return float("nan")
    n = n / np.linalg.norm(n, axis=1)[:, None]
    factors = _Y6 if l == 6 else _ylm_factors(l)
    w = n[:, 0] + 1j * n[:, 1]
    power, wm = 0.0, np.ones(len(n), complex)
    for m in range(l + 1):
        q = np.mean(np.polyval(factors[m], n[:, 2]) * wm)
        power += (1.0 if m == 0 else 2.0) * abs(q) ** 2  # |Q_l,-m| = |Q_lm|
        wm = wm * w
    return float(np.sqrt(4.0 * np.pi / (2 * l + 1) * power))


def bond_order(config, reach: float = Q6_REACH) -> float:
    """Q6 of one configuration (module docstring); ``reach`` in mean diameters."""
    a = float(np.mean(config.diameters))
    _, _, r, _ = neighbour_branches(config, reach * a)
    return steinhardt_q(r, 6)
