"""Matrix norms of the MLNN's weight matrices: the spectral norm ‖A‖₂ (MATLAB
``norm(A)``, docs/conventions.md §5.7) by a warm-started Rayleigh-quotient step certified by the
same LDLᵀ factorisation (inertia + Temple's inequality), and the Frobenius norm.

Matrices are read in place from a flat array (row-major block ``a[ao:ao + m k]``),
so the closed loop passes its state vector without making views.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, uint64 as _u

from .symeig import top_eigenpair

NORM_SPECTRAL = 0
NORM_FROBENIUS = 1

EPS = 2.220446049250313e-16
# Hot loops index with unsigned integers (numba then emits no negative-index
# wraparound test per access, which also blocks vectorisation) and allow FMA
# contraction only (no reassociation: results stay deterministic).
_1 = np.uint64(1)
_2 = np.uint64(2)
_3 = np.uint64(3)
_4 = np.uint64(4)
_5 = np.uint64(5)
_6 = np.uint64(6)
_7 = np.uint64(7)
_FM = {'contract'}
# Temple bound accepted on the main path (relative, on λ_max = σ₁²)
TEMPLE_TOL = 32 * EPS
# bound accepted on the rarer positive-definite paths, per column (k·64ε in all)
PD_TOL = 64 * EPS


@njit(cache=True)
def sum_squares(a, o, m):
    """Σ a[o:o + m]² with eight partial sums (a single running sum would be one chain
    of m dependent additions, latency-bound; eight keep both FMA ports busy)."""
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    s4 = 0.0
    s5 = 0.0
    s6 = 0.0
    s7 = 0.0
    b = _u(o)
    e = b + _u(m)
    while b + _u(8) <= e:
        s0 += a[b] * a[b]
        s1 += a[b + _1] * a[b + _1]
        s2 += a[b + _2] * a[b + _2]
        s3 += a[b + _3] * a[b + _3]
        s4 += a[b + _4] * a[b + _4]
        s5 += a[b + _5] * a[b + _5]
        s6 += a[b + _6] * a[b + _6]
        s7 += a[b + _7] * a[b + _7]
        b += _u(8)
    while b < e:
        s0 += a[b] * a[b]
        b += _1
    return ((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))


@njit(cache=True, fastmath=_FM)
def _gram(a, ao, m, k, s):
    """s[0:k²] = G = AᵀA for A = a[ao:ao + m k] (m × k row-major), full and symmetric.

    The upper triangle in tiles of two rows of G against 4, 2 or 1 columns: up to 8
    independent sums over the m rows of A in one loop, sharing their loads (the
    loop-carried latency, not the flops, is what costs at k = 10); then mirrored.
    Each entry is the plain dot product in row order.  Tiles of 2 × 8 (16 sums) were
    used before: with the 8 loaded columns they need more than the 16 SIMD
    registers, and the spilled sums made the Gram matrix ≈ 20 % slower.
    """
    kk = _u(k)
    base = _u(ao)
    c = 0
    while c < k:
        cc = _u(c)
        ce = _u(c + 1) if c + 1 < k else cc
        d = c
        while d + 4 <= k:
            dd = _u(d)
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            a3 = 0.0
            b0 = 0.0
            b1 = 0.0
            b2 = 0.0
            b3 = 0.0
            b = base
            for _ in range(m):
                x = a[b + cc]
                y = a[b + ce]
                q = b + dd
                q0 = a[q]
                q1 = a[q + _1]
                q2 = a[q + _2]
                q3 = a[q + _3]
                a0 += x * q0
                a1 += x * q1
                a2 += x * q2
                a3 += x * q3
                b0 += y * q0
                b1 += y * q1
                b2 += y * q2
                b3 += y * q3
                b += kk
            p = cc*kk + dd
            r = ce*kk + dd
            s[p] = a0
            s[p + _1] = a1
            s[p + _2] = a2
            s[p + _3] = a3
            s[r] = b0
            s[r + _1] = b1
            s[r + _2] = b2
            s[r + _3] = b3
            d += 4
        if d + 2 <= k:
            dd = _u(d)
            a0 = 0.0
            a1 = 0.0
            b0 = 0.0
            b1 = 0.0
            b = base
            for _ in range(m):
                x = a[b + cc]
                y = a[b + ce]
                q = b + dd
                q0 = a[q]
                q1 = a[q + _1]
                a0 += x * q0
                a1 += x * q1
                b0 += y * q0
                b1 += y * q1
                b += kk
            p = cc*kk + dd
            r = ce*kk + dd
            s[p] = a0
            s[p + _1] = a1
            s[r] = b0
            s[r + _1] = b1
            d += 2
        if d < k:
            dd = _u(d)
            a0 = 0.0
            b0 = 0.0
            b = base
            for _ in range(m):
                q0 = a[b + dd]
                a0 += a[b + cc] * q0
                b0 += a[b + ce] * q0
                b += kk
            s[cc*kk + dd] = a0
            s[ce*kk + dd] = b0
        c += 2
    for c in range(1, k):
        cc = _u(c)
        for d in range(c):
            dd = _u(d)
            s[cc * kk + dd] = s[dd * kk + cc]

@njit(cache=True, fastmath=_FM)
def _ldl(s, k, mu, f0, t0):
    """LDLᵀ of M = μI − G without pivoting (G = s[0:k²]), row-oriented (Crout): row i
    of s[f0:f0 + k²] gets l_ie (e < i), d_i on the diagonal and 1/d_i right of it
    (i < k − 1); s[t0:t0 + k] is work.

    Returns (number of negative pivots, S = Σ_j |d_j| ‖l_j‖²): the computed factors
    are exact for M + E with ‖E‖₂ ≤ γ_k ‖|L||D||L|ᵀ‖₂ ≤ γ_k S, so the count is the
    inertia of M + E.  A zero or non-finite pivot returns (−1, 0).
    """
    kk = _u(k)
    F = _u(f0)
    T = _u(t0)
    neg = 0
    S = 0.0
    for j in range(k):
        jj = _u(j)
        rj = F + jj * kk
        # t_e = l_je d_e, d_j = μ − g_jj − Σ l_je t_e
        acc = mu - s[jj * kk + jj]
        for e in range(j):
            ee = _u(e)
            t = s[rj + ee] * s[F + ee * kk + ee]
            s[T + ee] = t
            acc -= s[rj + ee] * t
        dj = acc
        if not (dj != 0.0 and abs(dj) < np.inf):
            return -1, 0.0
        if dj < 0.0:
            neg += 1
        s[rj + jj] = dj
        ad = abs(dj)
        S += ad
        inv = 1.0 / dj
        if j + 1 < k:
            s[rj + jj + _1] = inv
        # l_ij = (−g_ij − Σ_e l_ie t_e) / d_j, two rows at a time
        i = j + 1
        while i + 1 < k:
            ri = F + _u(i) * kk
            rn = ri + kk
            x0 = -s[_u(i) * kk + jj]
            x1 = -s[_u(i + 1) * kk + jj]
            for e in range(j):
                ee = _u(e)
                t = s[T + ee]
                x0 -= s[ri + ee] * t
                x1 -= s[rn + ee] * t
            x0 *= inv
            x1 *= inv
            s[ri + jj] = x0
            s[rn + jj] = x1
            S += ad * (x0 * x0 + x1 * x1)
            i += 2
        if i < k:
            ri = F + _u(i) * kk
            x0 = -s[_u(i) * kk + jj]
            for e in range(j):
                ee = _u(e)
                x0 -= s[ri + ee] * s[T + ee]
            x0 *= inv
            s[ri + jj] = x0
            S += ad * x0 * x0
    return neg, S


@njit(cache=True, fastmath=_FM)
def _ldl_solve(s, k, f0, w0, v, vo):
    """s[w0:w0 + k] = M⁻¹ v[vo:vo + k] with the factor of :func:`_ldl`."""
    kk = _u(k)
    F = _u(f0)
    W = _u(w0)
    V0 = _u(vo)
    s[W] = v[V0]
    for i in range(1, k):
        ri = F + _u(i) * kk
        acc = v[V0 + _u(i)]
        for e in range(i):
            acc -= s[ri + _u(e)] * s[W + _u(e)]
        s[W + _u(i)] = acc
    for i in range(k - 1):
        ii = _u(i)
        s[W + ii] *= s[F + ii * kk + ii + _1]
    last = _u(k - 1)
    s[W + last] /= s[F + last * kk + last]
    for i in range(k - 1, 0, -1):
        ri = F + _u(i) * kk
        x = s[W + _u(i)]
        for e in range(i):
            s[W + _u(e)] -= s[ri + _u(e)] * x


@njit(cache=True, fastmath=_FM)
def _matvec(s, k, x, xo, y, yo):
    """y[yo:yo + k] = G x[xo:xo + k] (G = s[0:k²]), four rows at a time, then two, then
    one (each sum in column order); returns xᵀGx, summed over the rows in pairs."""
    kk = _u(k)
    X = _u(xo)
    Y = _u(yo)
    rho = 0.0
    c = 0
    while c + 3 < k:
        g = _u(c) * kk
        h = g + kk
        g2 = h + kk
        h2 = g2 + kk
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        a3 = 0.0
        for d in range(k):
            dd = _u(d)
            xd = x[X + dd]
            a0 += s[g + dd] * xd
            a1 += s[h + dd] * xd
            a2 += s[g2 + dd] * xd
            a3 += s[h2 + dd] * xd
        cc = _u(c)
        y[Y + cc] = a0
        y[Y + cc + _1] = a1
        y[Y + cc + _2] = a2
        y[Y + cc + _3] = a3
        rho += a0 * x[X + cc] + a1 * x[X + cc + _1]
        rho += a2 * x[X + cc + _2] + a3 * x[X + cc + _3]
        c += 4
    while c + 1 < k:
        g = _u(c) * kk
        h = g + kk
        a0 = 0.0
        a1 = 0.0
        for d in range(k):
            xd = x[X + _u(d)]
            a0 += s[g + _u(d)] * xd
            a1 += s[h + _u(d)] * xd
        y[Y + _u(c)] = a0
        y[Y + _u(c + 1)] = a1
        rho += a0 * x[X + _u(c)] + a1 * x[X + _u(c + 1)]
        c += 2
    if c < k:
        g = _u(c) * kk
        a0 = 0.0
        for d in range(k):
            a0 += s[g + _u(d)] * x[X + _u(d)]
        y[Y + _u(c)] = a0
        rho += a0 * x[X + _u(c)]
    return rho


@njit(cache=True)
def _eigh_top(s, k, v, vo, trace):
    """Fallback: λ_max of G = s[0:k²] by cyclic Jacobi (:mod:`.symeig`; destroys G, uses
    s[k²:2k²]), its eigenvector into v.  No allocation: the hot kernels run without
    numba's reference counting.  G is first scaled by the power of two 2⁻ᵉ nearest
    1/tr G (exact), so Jacobi's ‖G‖_F² cannot overflow or underflow."""
    e = max(math.frexp(trace)[1], -1000)
    scale = math.ldexp(1.0, -e)
    for c in range(k * k):
        s[c] *= scale
    return math.ldexp(top_eigenpair(s, 0, k, k * k, v, vo), e)


# How spectral_norm_path's value was obtained: the closed form (k ≤ 2, or a zero or
# non-finite G), one of the three certificates of the warm-started step (plus
# PATH_RETRY when it was the retry's), or Jacobi.
PATH_CLOSED = 0
PATH_TEMPLE = 1
PATH_PD = 2
PATH_SECOND = 3
PATH_RETRY = 3
PATH_JACOBI = 7


@njit(cache=True)
def spectral_norm_path(a, ao, m, k, v, vo, s):
    """(σ₁, path) of the m × k row-major matrix a[ao:ao + m k]: the value of
    :func:`spectral_norm` and how it was obtained (``PATH_*``)."""
    if k == 1:
        acc = 0.0
        for i in range(m):
            acc += a[ao + i] * a[ao + i]
        return np.sqrt(acc), PATH_CLOSED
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
        return np.sqrt(0.5 * (p + d) + np.sqrt(h * h + b * b)), PATH_CLOSED
    f0 = k * k
    w0 = 2 * k * k
    kk = _u(k)
    V0 = _u(vo)
    W = _u(w0)
    _gram(a, ao, m, k, s)
    trace = 0.0
    nv = 0.0
    for c in range(k):
        cc = _u(c)
        trace += s[cc * kk + cc]
        nv += v[V0 + cc] * v[V0 + cc]
    if not trace > 0.0:
        return 0.0, PATH_CLOSED
    if not trace < np.inf:
        return np.inf, PATH_CLOSED
    if nv > 0.0 and nv < np.inf:
        # rounding bound of a Rayleigh quotient / residual of a unit vector:
        # γ_2k ‖|G|‖₂ ≤ 2kε ‖G‖_F ≤ 2kε tr G (plus the normalisation)
        err = 2.0 * (k + 2) * EPS * trace
        # the warm-started step, and once more from its improved vector
        for attempt in range(2):
            retry = attempt * PATH_RETRY
            # Rayleigh shift ρ₀ = vᵀGv / vᵀv (v need not be normalised)
            rho0 = _matvec(s, k, v, vo, s, w0) / nv
            # shift just above ρ₀: if v is already converged, μ₀I − G is positive
            # definite and certifies λ_max ≤ μ₀ directly
            mu0 = rho0 * (1.0 + 0.5 * PD_TOL * k)
            neg, S = _ldl(s, k, mu0, f0, w0)
            if neg < 0:
                break
            # one Rayleigh-quotient step: w = (μ₀I − G)⁻¹ v
            _ldl_solve(s, k, f0, w0, v, vo)
            nw = 0.0
            for c in range(k):
                x = s[W + _u(c)]
                nw += x * x
            if not (nw > 0.0 and nw < np.inf):
                break
            scale = 1.0 / np.sqrt(nw)
            for c in range(k):
                v[V0 + _u(c)] = s[W + _u(c)] * scale
            # ρ₁ = vᵀGv and the residual ‖Gv − ρ₁v‖ of the new unit v
            rho1 = _matvec(s, k, v, vo, s, w0)
            res = 0.0
            for c in range(k):
                dd = s[W + _u(c)] - rho1 * v[V0 + _u(c)]
                res += dd * dd
            # M + E has `neg` negative eigenvalues, ‖E‖ ≤ γ_{k+1} S:
            # G has at most `neg` eigenvalues above α = μ₀ + γ_{k+1} S
            alpha = mu0 + 2.0 * (k + 1) * EPS * S
            if neg == 1:
                # exactly one eigenvalue (λ_max) above α, so by Temple's inequality
                # ρ₁ ≤ λ_max ≤ ρ₁ + ‖r₁‖² / (ρ₁ − α)
                den = rho1 - err - alpha
                rr = np.sqrt(res) + 2.0 * err
                if den > 0.0 and rr * rr <= TEMPLE_TOL * rho1 * den:
                    return np.sqrt(rho1), retry + PATH_TEMPLE
            elif neg == 0:
                # λ_max ≤ α, and ρ₀, ρ₁ ≤ λ_max
                best = max(rho0, rho1)
                if alpha - best <= PD_TOL * k * best:
                    return np.sqrt(best), retry + PATH_PD
            # second factorisation: μI − G positive definite proves λ_max ≤ μ + γ S
            mu = rho1 * (1.0 + 0.25 * PD_TOL * k)
            neg2, S2 = _ldl(s, k, mu, f0, w0)
            if neg2 == 0 and mu + 2.0 * (k + 1) * EPS * S2 - rho1 <= PD_TOL * k * rho1:
                return np.sqrt(rho1), retry + PATH_SECOND
            nv = 0.0
            for c in range(k):
                nv += v[V0 + _u(c)] * v[V0 + _u(c)]
    return np.sqrt(max(_eigh_top(s, k, v, vo, trace), 0.0)), PATH_JACOBI


@njit(cache=True)
def spectral_norm_flat(a, ao, m, k, v, vo, s):
    """σ₁ of the m × k row-major matrix a[ao:ao + m k]; see :func:`spectral_norm`."""
    return spectral_norm_path(a, ao, m, k, v, vo, s)[0]


@njit(cache=True)
def spectral_norm(A, v, s):
    """Largest singular value σ₁ of A (m × k, C order), MATLAB ``norm(A)`` (docs/conventions.md §5.7).

    σ₁² = λ_max(G), G = AᵀA.  For k ≤ 2 in closed form,
    λ_max = (a + d)/2 + √(((a − d)/2)² + b²).  Otherwise a Rayleigh-quotient step
    warm-started from ``v`` (length k: the previous evaluation's top eigenvector,
    updated in place), whose single factorisation also certifies the result:

    1. ρ₀ = vᵀGv / vᵀv and μ₀ = ρ₀ (1 + 32 k ε);
    2. LDLᵀ of μ₀I − G without pivoting (≈ k³/6 mult-adds, k divisions).  By
       Sylvester's law of inertia the number of negative pivots is the number of
       eigenvalues of G above μ₀ — exactly for a matrix within ‖E‖ ≤ γ_{k+1} S of G,
       S = Σ_j |d_j| ‖l_j‖², a bound computed along with the factor;
    3. w = (μ₀I − G)⁻¹ v with the same factor, v ← w / ‖w‖ (cubic convergence:
       from a warm start v is then accurate to rounding), ρ₁ = vᵀGv, r = Gv − ρ₁v;
    4. certificate.  One negative pivot: λ_max is the only eigenvalue above
       α = μ₀ + γ_{k+1} S, and Temple's inequality gives ρ₁ ≤ λ_max ≤ ρ₁ + ‖r‖²/(ρ₁ − α);
       accepted if that gap (with rounding bounds on ρ₁ and ‖r‖) is ≤ 32 ε ρ₁.
       No negative pivot: λ_max ≤ α, accepted if α − ρ ≤ 64 k ε ρ.
       Otherwise (v moved a lot, a near-converged v between the two tests, or v on
       another eigenvector) a second LDLᵀ of μI − G, μ = ρ₁ (1 + 16 k ε), all pivots
       positive proves λ_max ≤ μ + γ_{k+1} S (accepted within 64 k ε);
    5. if that fails too, steps 1–4 once more from the improved v (a warm vector
       that was not yet converged, e.g. at coarse time steps, where consecutive
       matrices differ more: the second step reaches rounding level);
    6. and if the retry fails, or on a cold start (``v = 0``), cyclic Jacobi
       (:mod:`.symeig`) gives λ_max and resets ``v``.

    Since every ρ is a Rayleigh quotient (≤ λ_max) and the certificate bounds
    λ_max from above, the result can never be a smaller eigenvalue.  The relative
    error of σ₁ is ≤ 16 ε + (k + 2) ε tr G / λ_max on the main path (≈ 1.3e-14 for
    the MLNN's V̂), ≤ 32 k ε on the others, and in practice a few ε.
    Deterministic: the same A and v give the same result.  The retry (step 5) only
    runs where Jacobi ran before it was added, so a call that did not reach Jacobi
    gives the same bits as before; one that did may now differ from Jacobi's result
    in its last bits (both within the bound), and so may the next calls' warm vectors.

    ``s`` is scratch of length ≥ 2 k² + k.  Cost per call (k = 10, m = 11), main
    path: Gram in 2 × 4/2/1 tiles 2·60·11 = 1 320 flops, two Rayleigh quotients
    2·(2k² + 2k) = 440, LDLᵀ with the bound S ≈ k³/3 + 2k² ≈ 565, the two triangular
    solves 190, vector updates ≈ 85: ≈ 2 600 flops; ≈ 0.5 µs on the recorded V̂(t)
    of the thesis run (the previous LU + Cholesky version: ≈ 1.7 µs on the same
    machine).  The second factorisation (≈ 565 more) runs on ≈ 2–14 % of the calls
    at the thesis's step (a third at dt = 1/300), the retry on ≈ 1.6 % at dt = 1/300,
    Jacobi only on a cold start.  The flops hardly changed: the time goes
    to the latency of short dependent loops, which the tiling, one factorisation
    instead of two, unsigned indices (no wraparound test per access) and FMA
    contraction cut.
    """
    m, k = A.shape
    return spectral_norm_flat(A.reshape(-1), 0, m, k, v, 0, s)


@njit(cache=True)
def matrix_norm(kind, a, ao, m, k, v, vo, s):
    """‖A‖ of the m × k row-major block a[ao:ao + m k]: spectral or Frobenius."""
    if kind == NORM_SPECTRAL:
        return spectral_norm_flat(a, ao, m, k, v, vo, s)
    return np.sqrt(sum_squares(a, ao, m * k))
