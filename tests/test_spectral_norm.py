"""The kernel's spectral norm (docs/conventions.md §5.7) against ``numpy.linalg.norm(·, 2)`` (LAPACK SVD).

The method (one warm-started Rayleigh-quotient step, certified by the inertia of its
LDLᵀ factor and Temple's inequality, with positive-definite and Jacobi fallbacks)
promises a relative error ≤ 32 k ε for any start vector; these tests hold it to
64 k ε on random, structured and adversarial matrices of all small shapes, cold and
warm, and along slowly varying sequences like the ones a run produces — including a
crossing and a near-crossing of the two largest singular values, the hardest cases
for a warm start (it then points at the wrong singular vector).
"""

from __future__ import annotations

import numpy as np
import pytest

from neuroadapt._kernels import spectral as sp
from neuroadapt._kernels.spectral import spectral_norm

EPS = np.finfo(float).eps


def _norm(A, v=None):
    A = np.ascontiguousarray(A, dtype=float)
    k = A.shape[1]
    v = np.zeros(k) if v is None else np.array(v, dtype=float)
    s = np.zeros(2 * k * k + k)
    return spectral_norm(A, v, s), v


def _tol(A):
    return 64 * A.shape[1] * EPS


def _with_singular_values(m, k, sv, seed):
    rng = np.random.default_rng(seed)
    U, _ = np.linalg.qr(rng.normal(size=(m, m)))
    V, _ = np.linalg.qr(rng.normal(size=(k, k)))
    S = np.zeros((m, k))
    S[:len(sv), :len(sv)] = np.diag(sv)
    return U @ S @ V.T


@pytest.mark.parametrize("shape", [(11, 10), (11, 2), (11, 1), (3, 3), (10, 11), (30, 20), (5, 4)])
@pytest.mark.parametrize("seed", range(5))
def test_random_cold_start(shape, seed):
    A = np.random.default_rng(seed).normal(size=shape)
    got, _ = _norm(A)
    exact = np.linalg.norm(A, 2)
    assert abs(got - exact) <= _tol(A) * exact


@pytest.mark.parametrize("seed", range(10))
def test_random_warm_starts(seed):
    """Any start vector — random, the true top vector, the second one — gives σ₁."""
    rng = np.random.default_rng(100 + seed)
    A = rng.uniform(-0.1, 0.1, (11, 10))
    exact = np.linalg.norm(A, 2)
    _, _, Vt = np.linalg.svd(A)
    for v in (rng.normal(size=10), Vt[0], Vt[1], Vt[-1], Vt[1] + 1e-9 * Vt[0]):
        got, v_out = _norm(A, v)
        assert abs(got - exact) <= _tol(A) * exact
        # the warm vector comes back as the top right singular vector
        assert abs(abs(v_out @ Vt[0]) - 1.0) < 1e-8


@pytest.mark.parametrize("gap", [1e-1, 1e-4, 1e-8, 1e-12, 0.0])
@pytest.mark.parametrize("start", ["cold", "second", "top"])
def test_near_equal_top_singular_values(gap, start):
    sv = [1.0, 1.0 - gap, 0.5, 0.3, 0.1]
    A = _with_singular_values(11, 10, sv, seed=7)
    _, _, Vt = np.linalg.svd(A)
    v = {"cold": None, "second": Vt[1], "top": Vt[0]}[start]
    got, _ = _norm(A, v)
    assert abs(got - 1.0) <= _tol(A)


@pytest.mark.parametrize("case", ["zero", "rank1", "repeated", "identity_block", "huge", "tiny", "one_row"])
def test_adversarial(case):
    rng = np.random.default_rng(3)
    if case == "zero":
        A = np.zeros((11, 10))
    elif case == "rank1":
        A = np.outer(rng.normal(size=11), rng.normal(size=10))
    elif case == "repeated":
        A = _with_singular_values(11, 10, [2.0] * 10, seed=1)
    elif case == "identity_block":
        A = np.vstack([np.eye(10), np.zeros((1, 10))])
    elif case == "huge":
        A = 1e60 * rng.normal(size=(11, 10))
    elif case == "tiny":
        A = 1e-60 * rng.normal(size=(11, 10))
    else:
        A = rng.normal(size=(1, 10))
    exact = np.linalg.norm(A, 2)
    for v in (None, rng.normal(size=10)):
        got, _ = _norm(A, v)
        assert abs(got - exact) <= _tol(A) * exact
        assert np.isfinite(got)


@pytest.mark.parametrize("m", range(1, 13))
@pytest.mark.parametrize("k", range(1, 13))
def test_all_small_shapes(m, k):
    """Every shape up to 12 × 12, cold and from random, top, second and last vectors."""
    rng = np.random.default_rng(1000 + 13 * m + k)
    for _ in range(3):
        A = rng.normal(size=(m, k))
        exact = np.linalg.norm(A, 2)
        _, _, Vt = np.linalg.svd(A)
        for v in (None, rng.normal(size=k), Vt[0], Vt[-1], Vt[min(1, len(Vt) - 1)]):
            got, _ = _norm(A, v)
            assert abs(got - exact) <= _tol(A) * exact


@pytest.mark.parametrize("k", [3, 5, 8, 10, 12])
@pytest.mark.parametrize("case", ["zero_column", "rank2", "orthogonal", "tiny", "huge", "subnormal_free"])
def test_structured(k, case):
    """Rank-deficient, repeated (scaled orthogonal: all σ equal) and extreme scales."""
    rng = np.random.default_rng(k)
    A = rng.normal(size=(11, k))
    if case == "zero_column":
        A[:, 0] = 0.0
        A[:, -1] = 0.0
    elif case == "rank2":
        A = np.outer(rng.normal(size=11), rng.normal(size=k)) + np.outer(rng.normal(size=11), rng.normal(size=k))
    elif case == "orthogonal":
        Q, _ = np.linalg.qr(rng.normal(size=(max(11, k), k)))
        A = 3.0 * Q[:11]
    elif case == "tiny":
        A = 1e-150 * A
    elif case == "huge":
        A = 1e150 * A
    exact = np.linalg.norm(A, 2)
    for v in (None, rng.normal(size=k), 1e-200 * rng.normal(size=k), 1e200 * rng.normal(size=k)):
        got, v_out = _norm(A, v)
        assert np.isfinite(got)
        assert abs(got - exact) <= _tol(A) * exact
        assert abs(np.linalg.norm(v_out) - 1.0) < 1e-12


def test_warm_vector_any_scale():
    """The warm vector need not be normalised; it comes back as the unit top vector."""
    rng = np.random.default_rng(21)
    A = rng.normal(size=(11, 10))
    exact = np.linalg.norm(A, 2)
    _, _, Vt = np.linalg.svd(A)
    for scale in (1e-150, 1e-8, 1.0, 1e8, 1e150):
        got, v_out = _norm(A, scale * (Vt[0] + 1e-3 * rng.normal(size=10)))
        assert abs(got - exact) <= _tol(A) * exact
        assert abs(abs(v_out @ Vt[0]) - 1.0) < 1e-12


def test_sequence_with_crossing_top_singular_values():
    """A(t) = U diag(s(t)) Vᵀ with s₁ and s₂ crossing at t = 0.5: warm start carried along."""
    rng = np.random.default_rng(11)
    U, _ = np.linalg.qr(rng.normal(size=(11, 11)))
    V, _ = np.linalg.qr(rng.normal(size=(10, 10)))
    v = np.zeros(10)
    s = np.zeros(210)
    worst = 0.0
    for t in np.linspace(0.0, 1.0, 2001):
        sv = np.array([1.0 + 0.2 * t, 1.2 - 0.2 * t, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
        S = np.zeros((11, 10))
        S[:10, :10] = np.diag(sv)
        A = np.ascontiguousarray(U @ S @ V.T)
        got = spectral_norm(A, v, s)
        exact = np.linalg.norm(A, 2)
        worst = max(worst, abs(got - exact) / exact)
    assert worst <= 64 * 10 * EPS


@pytest.mark.parametrize("gap", [1e-3, 1e-7, 1e-10])
def test_sequence_with_near_crossing(gap):
    """s₁ and s₂ approach within ``gap`` and separate again (no crossing), while the
    singular vectors rotate: the warm start is carried through the near-degeneracy."""
    rng = np.random.default_rng(12)
    U, _ = np.linalg.qr(rng.normal(size=(11, 11)))
    V, _ = np.linalg.qr(rng.normal(size=(10, 10)))
    B = rng.normal(size=(10, 10))
    B = 0.5 * (B - B.T)
    v = np.zeros(10)
    s = np.zeros(210)
    worst = 0.0
    for t in np.linspace(0.0, 1.0, 801):
        sv = np.array([1.0 + 0.2 * abs(t - 0.5), 1.0 - gap - 0.2 * abs(t - 0.5),
                       0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1, 0.05])
        # rotate the right singular vectors slowly: exp(t B) by a few Taylor terms
        R = np.eye(10) + t * B + (t * B) @ (t * B) / 2
        R, _ = np.linalg.qr(R)
        S = np.zeros((11, 10))
        S[:10, :10] = np.diag(sv)
        A = np.ascontiguousarray(U @ S @ (V @ R).T)
        got = spectral_norm(A, v, s)
        exact = np.linalg.norm(A, 2)
        worst = max(worst, abs(got - exact) / exact)
    assert worst <= 64 * 10 * EPS


def test_warm_vector_on_the_wrong_singular_vector():
    """A warm start exactly on the second (or any other) right singular vector — where a
    Rayleigh-quotient step stays — must still give σ₁ (the certificate rejects it)."""
    for gap in (0.3, 1e-2, 1e-6):
        sv = [1.0, 1.0 - gap, 0.5, 0.3, 0.1]
        A = _with_singular_values(11, 10, sv, seed=8)
        _, _, Vt = np.linalg.svd(A)
        for j in range(1, 10):
            got, v_out = _norm(A, Vt[j])
            assert abs(got - 1.0) <= _tol(A)
            assert abs(abs(v_out @ Vt[0]) - 1.0) < 1e-8


@pytest.mark.parametrize("gap", [0.5, 0.05])
@pytest.mark.parametrize("delta", [1e-2, 3e-2, 1e-1])
def test_retry_from_the_improved_vector(gap, delta):
    """A warm vector at angle ≈ δ from the top one (as at coarse time steps): one step
    leaves it at ≈ δ³, not yet at rounding level, so neither certificate nor the second
    factorisation accepts; the retry from that vector (≈ δ⁹) is certified, gives σ₁ to
    the documented bound and returns the top vector, without Jacobi."""
    sv = [1.0, 1.0 - gap, 0.5, 0.3, 0.1]
    for seed in range(5):
        A = np.ascontiguousarray(_with_singular_values(11, 10, sv, seed=seed))
        _, _, Vt = np.linalg.svd(A)
        d = np.random.default_rng(seed + 100).normal(size=10)
        d -= (d @ Vt[0]) * Vt[0]
        v = Vt[0] + delta * d / np.linalg.norm(d)
        value, path = sp.spectral_norm_path(A.reshape(-1), 0, 11, 10, v, 0, np.zeros(210))
        assert sp.PATH_RETRY < path < sp.PATH_JACOBI
        assert abs(value - np.linalg.norm(A, 2)) <= _tol(A) * np.linalg.norm(A, 2)
        assert abs(abs(v @ Vt[0]) - 1.0) < 1e-12


def test_paths_of_the_first_step_and_of_jacobi():
    """A converged warm vector ends on the first step's certificates, a cold start on
    Jacobi, a vector far from the top one (δ ≈ 1) on Jacobi after a failed retry."""
    A = np.ascontiguousarray(_with_singular_values(11, 10, [1.0, 0.6, 0.5, 0.3, 0.1], seed=4))
    _, _, Vt = np.linalg.svd(A)
    s = np.zeros(210)
    for v, paths in ((Vt[0].copy(), (sp.PATH_TEMPLE, sp.PATH_PD)), (np.zeros(10), (sp.PATH_JACOBI,)),
                     (Vt[0] + Vt[3], (sp.PATH_JACOBI,))):
        value, path = sp.spectral_norm_path(A.reshape(-1), 0, 11, 10, v, 0, s)
        assert path in paths
        assert abs(value - 1.0) <= _tol(A)


def test_deterministic():
    A = np.random.default_rng(5).normal(size=(11, 10))
    v0 = np.random.default_rng(6).normal(size=10)
    a, va = _norm(A, v0)
    b, vb = _norm(A, v0)
    assert a == b
    assert np.array_equal(va, vb)


def test_in_the_mlnn_run():
    """Along a thesis-variant MLNN run, the kernel's norms of V̂(t) equal numpy's."""
    import neuroadapt as na
    from neuroadapt.studies.bench._jit import spectral_norms

    s = na.preset("thesis-2link", controller="mlnn", variant="thesis",
                  overrides={"simulation.horizon": 0.2, "simulation.stride": 20})
    Vs = np.ascontiguousarray(na.simulate(s).states["V_hat"])
    out = np.empty(Vs.shape[0])
    spectral_norms(Vs, out)
    exact = np.array([np.linalg.norm(V, 2) for V in Vs])
    assert np.max(np.abs(out - exact) / exact) <= 64 * 10 * EPS
