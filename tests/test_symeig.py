"""The allocation-free Jacobi eigensolver (fallback of the spectral norm) against LAPACK."""

from __future__ import annotations

import numpy as np
import pytest

from neuroadapt._kernels.symeig import top_eigenpair


def _top(G):
    k = G.shape[0]
    s = np.zeros(2 * k * k)
    s[:k * k] = G.reshape(-1)
    v = np.zeros(k)
    lam = top_eigenpair(s, 0, k, k * k, v, 0)
    return lam, v


@pytest.mark.parametrize("k", [1, 2, 3, 5, 10, 12])
def test_largest_eigenpair_matches_lapack(rng, k):
    for _ in range(20):
        B = rng.normal(size=(k + 1, k))
        G = B.T @ B
        lam, v = _top(G)
        ref = np.linalg.eigvalsh(G)[-1]
        assert abs(lam - ref) <= 8 * k * np.finfo(float).eps * ref
        assert abs(np.linalg.norm(v) - 1.0) <= 1e-13
        # an eigenvector of λ: residual at rounding level
        assert np.linalg.norm(G @ v - lam * v) <= 1e-13 * ref


def test_repeated_and_zero_eigenvalues():
    Q, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(6, 6)))
    G = Q @ np.diag([2.0, 2.0, 1.0, 0.0, 0.0, 0.5]) @ Q.T
    G = 0.5 * (G + G.T)
    lam, v = _top(G)
    assert abs(lam - 2.0) <= 1e-14
    assert np.linalg.norm(G @ v - 2.0 * v) <= 1e-13
    lam0, v0 = _top(np.zeros((4, 4)))
    assert lam0 == 0.0 and np.linalg.norm(v0) == 1.0


@pytest.mark.parametrize("scale", [1e-150, 1e-60, 1e60, 1e150])
def test_any_scale(rng, scale):
    B = rng.normal(size=(8, 6))
    G = B.T @ B
    lam, v = _top(G * scale)
    ref = np.linalg.eigvalsh(G)[-1] * scale
    assert abs(lam - ref) <= 64 * np.finfo(float).eps * ref
