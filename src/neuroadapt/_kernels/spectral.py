"""Matrix norms of the MLNN's weight matrices: the spectral norm ‖A‖₂ (MATLAB
``norm(A)``, SPEC row 7) by a certified, warm-started Rayleigh-quotient iteration, and
the Frobenius norm.

Matrices are read in place from a flat array (row-major block ``a[ao:ao + m k]``),
so the closed loop passes its state vector without making views.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .symeig import top_eigenpair

NORM_SPECTRAL = 0
NORM_FROBENIUS = 1

RQI_MAXIT = 3
RQI_TOL = 1e-9
CERT_MARGIN = 64 * 2.2e-16


@njit(cache=True)
def frobenius(A):
    s = 0.0
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            s += A[i, j] * A[i, j]
    return np.sqrt(s)


@njit(cache=True)
def _gram(a, ao, m, k, s):
    """s[0:k²] = G = AᵀA for A = a[ao:ao + m k] (m × k row-major), symmetric.

    Summed row by row (G += aᵢ aᵢᵀ, upper triangle), so the innermost loop runs along a
    row of A and over contiguous entries of G.
    """
    for c in range(k * k):
        s[c] = 0.0
    for i in range(m):
        base = ao + i * k
        for c in range(k):
            x = a[base + c]
            for d in range(c, k):
                s[c * k + d] += x * a[base + d]
    for c in range(k):
        for d in range(c + 1, k):
            s[d * k + c] = s[c * k + d]


@njit(cache=True)
def _rayleigh(s, k, v, vo, w0):
    """s[w0:w0 + k] = G v and the Rayleigh quotient ρ = vᵀ G v (v = v[vo:vo + k], unit)."""
    rho = 0.0
    for c in range(k):
        acc = 0.0
        for d in range(k):
            acc += s[c * k + d] * v[vo + d]
        s[w0 + c] = acc
        rho += acc * v[vo + c]
    return rho


@njit(cache=True)
def _shifted_solve(s, k, mu, v, vo, f0, w0):
    """s[w0:w0 + k] = (G − μ I)⁻¹ v by Gaussian elimination with partial pivoting
    (s[f0:f0 + k²]: the factor).  A zero pivot (μ an eigenvalue to rounding) is replaced
    by ε ‖G‖ — in inverse iteration that only scales the result."""
    scale = 0.0
    for c in range(k):
        for d in range(k):
            s[f0 + c * k + d] = s[c * k + d]
        s[f0 + c * k + c] -= mu
        s[w0 + c] = v[vo + c]
        scale = max(scale, abs(s[c * k + c]))
    tiny = 2.2e-16 * scale + 1e-300
    for c in range(k):
        p = c
        for r in range(c + 1, k):
            if abs(s[f0 + r * k + c]) > abs(s[f0 + p * k + c]):
                p = r
        if p != c:
            for d in range(c, k):
                tmp = s[f0 + c * k + d]
                s[f0 + c * k + d] = s[f0 + p * k + d]
                s[f0 + p * k + d] = tmp
            tmp = s[w0 + c]
            s[w0 + c] = s[w0 + p]
            s[w0 + p] = tmp
        piv = s[f0 + c * k + c]
        if abs(piv) < tiny:
            piv = tiny
        # keep the pivot's reciprocal on the diagonal: one division per column
        inv = 1.0 / piv
        s[f0 + c * k + c] = inv
        for r in range(c + 1, k):
            f = s[f0 + r * k + c] * inv
            for d in range(c + 1, k):
                s[f0 + r * k + d] -= f * s[f0 + c * k + d]
            s[w0 + r] -= f * s[w0 + c]
    for c in range(k - 1, -1, -1):
        acc = s[w0 + c]
        for d in range(c + 1, k):
            acc -= s[f0 + c * k + d] * s[w0 + d]
        s[w0 + c] = acc * s[f0 + c * k + c]


@njit(cache=True)
def _dominates(s, k, mu, f0):
    """True if μ I − G is positive definite (Cholesky succeeds), i.e. λ_max(G) < μ.

    The factor's diagonal is kept as reciprocals (one division per row).
    """
    for c in range(k):
        for d in range(c + 1):
            acc = (mu if c == d else 0.0) - s[c * k + d]
            for e in range(d):
                acc -= s[f0 + c * k + e] * s[f0 + d * k + e]
            if c == d:
                if not acc > 0.0:
                    return False
                s[f0 + c * k + c] = 1.0 / np.sqrt(acc)
            else:
                s[f0 + c * k + d] = acc * s[f0 + d * k + d]
    return True


@njit(cache=True)
def spectral_norm_flat(a, ao, m, k, v, vo, s):
    """σ₁ of the m × k row-major matrix a[ao:ao + m k]; see :func:`spectral_norm`."""
    if k == 1:
        acc = 0.0
        for i in range(m):
            acc += a[ao + i] * a[ao + i]
        return np.sqrt(acc)
    if k == 2:
        p = 0.0
        b = 0.0
        d = 0.0
        for i in range(m):
            x0 = a[ao + 2 * i]
            x1 = a[ao + 2 * i + 1]
            p += x0 * x0
            b += x0 * x1
            d += x1 * x1
        h = 0.5 * (p - d)
        return np.sqrt(0.5 * (p + d) + np.sqrt(h * h + b * b))
    f0 = k * k
    w0 = 2 * k * k
    _gram(a, ao, m, k, s)
    trace = 0.0
    for c in range(k):
        trace += s[c * k + c]
    if not trace > 0.0:
        return 0.0
    nv = 0.0
    for c in range(k):
        nv += v[vo + c] * v[vo + c]
    rho = -1.0
    if nv > 0.0:
        nv = np.sqrt(nv)
        for c in range(k):
            v[vo + c] /= nv
        rho = _rayleigh(s, k, v, vo, w0)
        for _ in range(RQI_MAXIT):
            _shifted_solve(s, k, rho, v, vo, f0, w0)
            nw = 0.0
            for c in range(k):
                nw += s[w0 + c] * s[w0 + c]
            nw = np.sqrt(nw)
            if not (nw > 0.0 and nw < np.inf):
                rho = -1.0
                break
            for c in range(k):
                v[vo + c] = s[w0 + c] / nw
            rho = _rayleigh(s, k, v, vo, w0)
            res = 0.0
            for c in range(k):
                dd = s[w0 + c] - rho * v[vo + c]
                res += dd * dd
            if np.sqrt(res) <= RQI_TOL * rho:
                break
    if rho < 0.0 or not _dominates(s, k, rho * (1.0 + CERT_MARGIN * k) + 1e-300, f0):
        # the Gram matrix is intact (the LU and the certificate work at f0)
        rho = top_eigenpair(s, 0, k, f0, v, vo)
    return np.sqrt(max(rho, 0.0))


@njit(cache=True)
def spectral_norm(A, v, s):
    """Largest singular value σ₁ of A (m × k, C order), MATLAB ``norm(A)`` (SPEC row 7).

    σ₁² = λ_max(G), G = AᵀA.  For k ≤ 2 in closed form,
    λ_max = (a + d)/2 + √(((a − d)/2)² + b²).  Otherwise Rayleigh-quotient iteration
    warm-started from ``v`` (length k: the previous evaluation's top eigenvector,
    updated in place):

    ρ = vᵀGv,  v ← (G − ρI)⁻¹ v / ‖(G − ρI)⁻¹ v‖,

    which converges cubically, so from a warm start one step is enough (stop when
    ‖Gv − ρv‖ ≤ 1e-9 ρ; then |λ − ρ| ≤ ‖Gv − ρv‖²/gap ≤ 1e-18 ρ²/gap, rounding level).  The result is
    certified to be the *largest* eigenvalue: always ρ ≤ λ_max (Rayleigh), and a
    Cholesky factorisation of μI − G with μ = ρ (1 + 64 k ε) proves λ_max < μ.  If
    the certificate fails (cold start ``v = 0``, or the iteration locked onto another
    eigenvalue), cyclic Jacobi (:mod:`.symeig`) gives λ_max and resets ``v``.
    The relative error of σ₁ is therefore at most 32 k ε ≈ 7e-14 and in practice a
    few ε.  Deterministic: the same A and v give the same result.

    ``s`` is scratch of length ≥ 2 k² + k.  Cost per call (k = 10, m = 11), one RQI
    step: Gram 55·11 mult-adds, LU ≈ k³/3, two mat-vecs 2k², Cholesky ≈ k³/6, in all
    ≈ 2 400 flops (≈ 2·55·11 + 2·k³/3 + 4k² + k³/3).
    """
    m, k = A.shape
    return spectral_norm_flat(A.reshape(-1), 0, m, k, v, 0, s)


@njit(cache=True)
def matrix_norm(kind, a, ao, m, k, v, vo, s):
    """‖A‖ of the m × k row-major block a[ao:ao + m k]: spectral or Frobenius."""
    if kind == NORM_SPECTRAL:
        return spectral_norm_flat(a, ao, m, k, v, vo, s)
    acc = 0.0
    for i in range(m * k):
        acc += a[ao + i] * a[ao + i]
    return np.sqrt(acc)


