"""Fabric and anisotropy tensors on hand-built bond sets with known moments, and the
Appendix A expansion."""

from __future__ import annotations

import numpy as np
import pytest

from wetshear.measure.fabric import anisotropy_tensor, binned_density, expansion, fabric_tensor

SHEAR = 0.08  # deviator d_12 = d_21 of the sheared distributions


def uniform_directions(M, rng):
    v = rng.standard_normal((M, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def shear_deviator(d12=SHEAR):
    d = np.zeros((3, 3))
    d[0, 1] = d[1, 0] = d12
    return d


def sheared_directions(M, rng, d=None):
    """Directions with density E(n) = (1 + (15/2) d_ab n_a n_b)/(4 pi) (rejection), whose
    fabric is F = I/3 + d exactly."""
    d = shear_deviator() if d is None else d
    out = []
    while sum(len(o) for o in out) < M:
        n = uniform_directions(2 * M, rng)
        w = 1.0 + 7.5 * np.einsum("ka,ab,kb->k", n, d, n)
        keep = rng.random(2 * M) * (1 + 7.5 * np.abs(d).sum()) < w
        out.append(n[keep])
    return np.concatenate(out)[:M]


def test_isotropic_fabric_is_one_third_identity():
    n = uniform_directions(200_000, np.random.default_rng(0))
    np.testing.assert_allclose(fabric_tensor(n), np.eye(3) / 3, atol=5e-3)


def test_single_direction_fabric():
    e = np.array([[0.6, 0.8, 0.0]])
    np.testing.assert_allclose(fabric_tensor(np.repeat(e, 10, axis=0)), e.T @ e, atol=1e-15)


def test_sheared_fabric_has_the_built_in_f12():
    n = sheared_directions(200_000, np.random.default_rng(1))
    F = fabric_tensor(n)
    np.testing.assert_allclose(F, np.eye(3) / 3 + shear_deviator(), atol=5e-3)


@pytest.mark.parametrize("method", ["binned", "moment"])
def test_force_anisotropy_of_isotropic_directions(method):
    # Isotropic directions, mean force along n = 1 + (15/2) d_ab n_a n_b: 𝓕 = I/3 + d.
    rng = np.random.default_rng(2)
    n = uniform_directions(200_000, rng)
    f = (1.0 + 7.5 * np.einsum("ka,ab,kb->k", n, shear_deviator(), n)) * rng.exponential(1.0, len(n))
    np.testing.assert_allclose(anisotropy_tensor(n, f, method=method),
                               np.eye(3) / 3 + shear_deviator(), atol=6e-3)


def test_uniform_weights_have_no_anisotropy_whatever_the_fabric():
    n = sheared_directions(100_000, np.random.default_rng(3))
    K = anisotropy_tensor(n, np.ones(len(n)))
    np.testing.assert_allclose(K, np.eye(3) / 3, atol=1e-2)


def test_binned_estimator_separates_fabric_and_force_anisotropy():
    # Anisotropic directions (F_12 = 0.08) and a mean force along n of
    # f(n) = 1 + (15/2) dF_ab n_a n_b with dF_12 = -0.05: 𝓕 = f / <f> where <f> is the
    # average over bonds (over E), so 𝓕_ab = (I/3 + dF)/<f> and (1/4pi)∫𝓕 = 1/<f> != 1.
    rng = np.random.default_rng(4)
    n = sheared_directions(300_000, rng)
    dF = shear_deviator(-0.05)
    f = 1.0 + 7.5 * np.einsum("ka,ab,kb->k", n, dF, n)
    K = anisotropy_tensor(n, f, method="binned")
    expected = (np.eye(3) / 3 + dF) / np.mean(f)
    np.testing.assert_allclose(K, expected, atol=5e-3)
    # The first-order moment estimator mixes in the fabric at second order only.
    K1 = anisotropy_tensor(n, f, method="moment")
    assert K1[0, 1] == pytest.approx(expected[0, 1], abs=2e-2)


def test_expansion_is_exact_for_second_order_functions():
    # f = 1 + c (3 n3^2 - 1) + s n1 n2: moments by quadrature, then expand back.
    c, s = 0.3, 0.7
    u = np.polynomial.legendre.leggauss(40)
    mu, wu = u
    phi = (np.arange(80) + 0.5) * 2 * np.pi / 80
    U, P = np.meshgrid(mu, phi, indexing="ij")
    W = np.outer(wu, np.full(80, 2 * np.pi / 80)) / (4 * np.pi)
    st = np.sqrt(1 - U**2)
    n = np.stack([st * np.cos(P), st * np.sin(P), U], -1)
    f = 1 + c * (3 * n[..., 2] ** 2 - 1) + s * n[..., 0] * n[..., 1]
    f0 = np.sum(W * f)
    fab = np.einsum("ij,ij,ija,ijb->ab", W, f, n, n)
    np.testing.assert_allclose(expansion(f0, fab, n), f, atol=1e-12)


def test_expansion_reproduces_the_binned_distribution():
    rng = np.random.default_rng(5)
    d = shear_deviator(0.06)
    d[2, 2], d[0, 0] = 0.04, -0.04
    n = sheared_directions(400_000, rng, d)
    E, centres = binned_density(n, n_u=8, n_phi=16)
    F = fabric_tensor(n)
    model = expansion(1.0 / (4 * np.pi), F / (4 * np.pi), centres)
    # ~6000 directions (doubled) per bin: 1.3 % noise; bins are finite, so compare the
    # model averaged over each bin (sampled on a sub-grid) rather than at its centre.
    sub = []
    for du in np.linspace(-0.45, 0.45, 7):
        for dp in np.linspace(-0.45, 0.45, 7):
            u = np.clip(centres[..., 2] + du * 2 / 8, -1, 1)
            ph = np.arctan2(centres[..., 1], centres[..., 0]) + dp * 2 * np.pi / 16
            st = np.sqrt(1 - u**2)
            m = np.stack([st * np.cos(ph), st * np.sin(ph), u], -1)
            sub.append(expansion(1.0 / (4 * np.pi), F / (4 * np.pi), m))
    model = np.mean(sub, axis=0)
    rel = E / model - 1
    assert np.sqrt(np.mean(rel**2)) < 0.025
    assert np.max(np.abs(rel)) < 0.07
