"""Control-law kernels.  Each law maps (t, measurement, reference, controller state,
params) to the controller torque τ, the derivative of its own states, and (for the
adaptive and neural laws) its estimate f̂ of the unknown dynamics f in M ṙ = f + τ − C r.

Controller parameter arrays ``cp`` always start with α (the filtered-error gain,
r = ė + α e (5.2); for laws that do not use r it only sets the reported r).
The layouts after it are written once, in :mod:`neuroadapt.controllers`, by the
``pack`` method of each configuration class.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import plants, references

OPEN_LOOP = 0
PID = 1
STATE_FEEDBACK = 2
ADAPTIVE = 3
SLNN = 4
MLNN = 5
COMPOSITE = 6

LEAK_NONE = 0
LEAK_SIGMA = 1
LEAK_SIGMA_E = 2

NORM_SPECTRAL = 0
NORM_FROBENIUS = 1

DERIV_THESIS = 0  # 0.5 (1 − σ²), the MLNN block's formula (SPEC row 1)
DERIV_LOGISTIC = 1  # σ (1 − σ)

# work[0:SCRATCH] is scratch for the small vectors of the regressor; the rest of
# ``work`` is scratch of the law.  ``warm`` carries values from one evaluation to the
# next: the warm start of the spectral-norm iteration.
SCRATCH = 8
RQI_MAXIT = 3
RQI_TOL = 1e-9
CERT_MARGIN = 64 * 2.2e-16


@njit(cache=True)
def n_states(ckind, plant_kind, cp):
    """Number of controller states for this law."""
    n = plants.n_joints(plant_kind)
    if ckind == PID:
        return n
    if ckind == ADAPTIVE:
        return 2 if plant_kind == plants.ONE_LINK else 7
    if ckind == SLNN:
        L = int(cp[1])
        return (L + 1) * n
    if ckind == MLNN:
        L = int(cp[1])
        return (L + 1) * n + (1 + 5 * n) * L
    if ckind == COMPOSITE:
        p = plants.n_params(plant_kind)
        return p + n * p + n
    return 0


@njit(cache=True)
def leakage(kind, sigma, e):
    """Leakage factor ℓ in θ̂̇ = … − Γ ℓ θ̂: 0, σ, or σ‖e‖ (the blocks' e-modification)."""
    if kind == LEAK_SIGMA:
        return sigma
    if kind == LEAK_SIGMA_E:
        s = 0.0
        for j in range(e.shape[0]):
            s += e[j] * e[j]
        return sigma * np.sqrt(s)
    return 0.0


@njit(cache=True)
def logistic(a):
    return 1.0 / (1.0 + np.exp(-a))


@njit(cache=True)
def activation_derivative(s, kind):
    """σ̂' from the unit's output s = σ(a): 0.5 (1 − s²) (MLNN block) or s (1 − s)."""
    if kind == DERIV_THESIS:
        return 0.5 * (1.0 - s * s)
    return s * (1.0 - s)


@njit(cache=True)
def nn_input(q, qd, q_des, qd_des, qdd_des, X):
    """X = [1, q, q̇, q_d, q̇_d, q̈_d] (SLNN/MLNN blocks; 11 entries for two links)."""
    n = q.shape[0]
    X[0] = 1.0
    for j in range(n):
        X[1 + j] = q[j]
        X[1 + n + j] = qd[j]
        X[1 + 2 * n + j] = q_des[j]
        X[1 + 3 * n + j] = qd_des[j]
        X[1 + 4 * n + j] = qdd_des[j]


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
        G = s[0:k * k].copy().reshape((k, k))
        lam, vec = np.linalg.eigh(G)
        rho = lam[-1]
        for c in range(k):
            v[vo + c] = vec[c, k - 1]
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
    eigenvalue), the symmetric eigensolver (LAPACK) gives λ_max and resets ``v``.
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


@njit(cache=True)
def regressor_control(plant_kind, q, qd, qd_des, qdd_des, e, e_dot, alpha, Y, work):
    """The adaptive blocks' regressor Y(q, q̇, q_d, q̇_d) = −Y_SL(q, q̇, q̇_r, q̈_r) (5.5).

    With q̇_r = q̇_d − α e and q̈_r = q̈_d − α ė, Y θ = −M q̈_r − C q̇_r − F_v q̇ − dz.
    """
    n = q.shape[0]
    v = work[0:n]
    a = work[n:2 * n]
    for j in range(n):
        v[j] = qd_des[j] - alpha * e[j]
        a[j] = qdd_des[j] - alpha * e_dot[j]
    plants.slotine_li_regressor(plant_kind, q, qd, v, a, Y)
    for i in range(Y.shape[0]):
        for j in range(Y.shape[1]):
            Y[i, j] = -Y[i, j]


@njit(cache=True)
def law(ckind, plant_kind, pp, cp, t, q, qd, q_des, qd_des, qdd_des, e, e_dot, r,
        xc, dxc, tau, f_hat, f_rigid, work, warm):
    """Evaluate one control law.  Returns True if the law has an estimate f̂.

    Writes τ, the state derivative ``dxc``, r (5.2), and for estimating laws f̂ and
    the true rigid-body part f_rigid = Y θ (dz = 0) of the same regressor.

    Each law is its own small function; this one only dispatches.  (Small functions
    also keep numba's reference counting of array arguments cheap: in one large
    function with every law inline, the array views of all branches cost ≈ 0.25 µs
    per call even for the PID.)
    """
    n = q.shape[0]
    alpha = cp[0]
    for j in range(n):
        r[j] = e_dot[j] + alpha * e[j]
    if ckind == MLNN:
        return law_mlnn(plant_kind, pp, cp, q, qd, q_des, qd_des, qdd_des, e, e_dot, r,
                        xc, dxc, tau, f_hat, f_rigid, work, warm)
    if ckind == ADAPTIVE:
        return law_adaptive(plant_kind, pp, cp, q, qd, qd_des, qdd_des, e, e_dot, r,
                            xc, dxc, tau, f_hat, f_rigid, work)
    if ckind == PID:
        return law_pid(cp, e, e_dot, xc, dxc, tau)
    if ckind == SLNN:
        return law_slnn(plant_kind, pp, cp, q, qd, q_des, qd_des, qdd_des, e, e_dot, r,
                        xc, dxc, tau, f_hat, f_rigid, work)
    if ckind == COMPOSITE:
        return law_composite(plant_kind, pp, cp, q, qd, qd_des, qdd_des, e, e_dot, r,
                             xc, dxc, tau, f_hat, f_rigid, work)
    if ckind == STATE_FEEDBACK:
        # τ = −K x + N q_d, x = [q, q̇]  (ControlInput block, (4.5))
        tau[0] = -(cp[1] * q[0] + cp[2] * qd[0]) + cp[3] * q_des[0]
        return False
    # OPEN_LOOP: τ(t) = offset + Σ a sin(ω t + φ): cp[1:] has the reference layout.
    qq = work[SCRATCH:SCRATCH + n]
    vv = work[SCRATCH + n:SCRATCH + 2 * n]
    references.evaluate(cp[1:], t, n, tau, qq, vv)
    return False


@njit(cache=True)
def law_pid(cp, e, e_dot, xc, dxc, tau):
    """τ = −(K_p e + K_i ∫e + K_d ė), per joint (block Two Link PID); ẋ_c = e."""
    n = e.shape[0]
    for j in range(n):
        tau[j] = -(cp[1 + j] * e[j] + cp[1 + n + j] * xc[j] + cp[1 + 2 * n + j] * e_dot[j])
        dxc[j] = e[j]
    return False


@njit(cache=True)
def law_adaptive(plant_kind, pp, cp, q, qd, qd_des, qdd_des, e, e_dot, r, xc, dxc, tau,
                 f_hat, f_rigid, work):
    """Classical adaptive law (one link (4.17)–(4.23); two links (5.6)–(5.7))."""
    alpha = cp[0]
    K = cp[1]
    Gamma = cp[2]
    ell = leakage(int(cp[4]), cp[3], e)
    if plant_kind == plants.ONE_LINK:
        # Y = [−q̇, −q̈_d + α ė], Φ = [B, J]: τ = −Y Φ̂ − K r,
        # Φ̂̇ = Γ Yᵀ r − Γ ℓ Φ̂  (4.17), (4.23), AdaptiveControl block
        y0 = -qd[0]
        y1 = -qdd_des[0] + alpha * e_dot[0]
        f_hat[0] = y0 * xc[0] + y1 * xc[1]
        f_rigid[0] = y0 * pp[1] + y1 * pp[0]
        tau[0] = -f_hat[0] - K * r[0]
        dxc[0] = Gamma * y0 * r[0] - Gamma * ell * xc[0]
        dxc[1] = Gamma * y1 * r[0] - Gamma * ell * xc[1]
        return True
    # τ = −Y θ̂ − k r, θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂  (5.6), (5.7), AdaptiveController block
    Y = work[SCRATCH:SCRATCH + 14].reshape((2, 7))
    regressor_control(plant_kind, q, qd, qd_des, qdd_des, e, e_dot, alpha, Y, work)
    for i in range(2):
        fh = 0.0
        fr = 0.0
        for k in range(7):
            fh += Y[i, k] * xc[k]
            if k < 5:
                fr += Y[i, k] * pp[k]
        f_hat[i] = fh
        f_rigid[i] = fr
        tau[i] = -fh - K * r[i]
    for k in range(7):
        dxc[k] = Gamma * (Y[0, k] * r[0] + Y[1, k] * r[1]) - Gamma * ell * xc[k]
    return True


@njit(cache=True)
def law_composite(plant_kind, pp, cp, q, qd, qd_des, qdd_des, e, e_dot, r, xc, dxc, tau,
                  f_hat, f_rigid, work):
    """Composite adaptive law (Slotine & Li 1989; §3.3 filtering (3.5)–(3.17)).

    θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂ + Γ_p Φ_Fᵀ ε, ε = τ_F − Φ_F θ̂,  Φ_F = G(q, q̇) + h,
    ḣ = −p_F h − p_F G + R,  τ̇_F = −p_F τ_F + τ.
    """
    n = q.shape[0]
    alpha = cp[0]
    K = cp[1]
    Gamma = cp[2]
    ell = leakage(int(cp[4]), cp[3], e)
    pF = cp[5]
    Gamma_p = cp[6]
    p = plants.n_params(plant_kind)
    off = SCRATCH
    Y = work[off:off + n * p].reshape((n, p))
    off += n * p
    G = work[off:off + n * p].reshape((n, p))
    off += n * p
    R = work[off:off + n * p].reshape((n, p))
    off += n * p
    eps = work[off:off + n]
    regressor_control(plant_kind, q, qd, qd_des, qdd_des, e, e_dot, alpha, Y, work)
    plants.filter_regressors(plant_kind, q, qd, G, R)
    theta_hat = xc[0:p]
    h = xc[p:p + n * p].reshape((n, p))
    tau_F = xc[p + n * p:p + n * p + n]
    for i in range(n):
        fh = 0.0
        fr = 0.0
        pred = 0.0
        for k in range(p):
            fh += Y[i, k] * theta_hat[k]
            if k < p - n:
                fr += Y[i, k] * pp[k]
            pred += (G[i, k] + h[i, k]) * theta_hat[k]
        f_hat[i] = fh
        f_rigid[i] = fr
        tau[i] = -fh - K * r[i]
        eps[i] = tau_F[i] - pred
    for k in range(p):
        s = 0.0
        for i in range(n):
            s += Y[i, k] * r[i] * Gamma + Gamma_p * (G[i, k] + h[i, k]) * eps[i]
        dxc[k] = s - Gamma * ell * theta_hat[k]
    dh = dxc[p:p + n * p].reshape((n, p))
    for i in range(n):
        for k in range(p):
            dh[i, k] = -pF * h[i, k] - pF * G[i, k] + R[i, k]
        dxc[p + n * p + i] = -pF * tau_F[i] + tau[i]
    return True


@njit(cache=True)
def nn_prologue(plant_kind, pp, cp, q, qd, q_des, qd_des, qdd_des, e, e_dot, f_rigid, work):
    """The neural laws' input X = work[SCRATCH:SCRATCH + 1 + 5n] and f_rigid = Y θ.

    f_rigid comes from the adaptive blocks' regressor, for the estimation error f̂ − f.
    Returns the offset of the first free entry of ``work``.
    """
    n = q.shape[0]
    nin = 1 + 5 * n
    X = work[SCRATCH:SCRATCH + nin]
    nn_input(q, qd, q_des, qd_des, qdd_des, X)
    p = plants.n_params(plant_kind)
    Yr = work[SCRATCH + nin:SCRATCH + nin + n * p].reshape((n, p))
    regressor_control(plant_kind, q, qd, qd_des, qdd_des, e, e_dot, cp[0], Yr, work)
    for i in range(n):
        fr = 0.0
        for k in range(p - n):
            fr += Yr[i, k] * pp[k]
        f_rigid[i] = fr
    return SCRATCH + nin + n * p


@njit(cache=True)
def law_slnn(plant_kind, pp, cp, q, qd, q_des, qd_des, qdd_des, e, e_dot, r, xc, dxc, tau,
             f_hat, f_rigid, work):
    """τ = −Ŵᵀ φ − K r,  Ŵ̇ = Γ_w φ rᵀ − Γ_w ℓ Ŵ   (5.16), (5.17), SLNN block."""
    n = q.shape[0]
    nin = 1 + 5 * n
    L = int(cp[1])
    off = nn_prologue(plant_kind, pp, cp, q, qd, q_des, qd_des, qdd_des, e, e_dot, f_rigid, work)
    X = work[SCRATCH:SCRATCH + nin]
    K = cp[2]
    Gamma_w = cp[3]
    ell = leakage(int(cp[5]), cp[4], e)
    thesis = cp[6] == 0.0
    phi = work[off:off + L + 1]
    phi[0] = 1.0
    if thesis:
        # every unit gets Σx (V ≡ 1); the block's loop i = 2:L leaves the last at 0
        s = 0.0
        for i in range(nin):
            s += X[i]
        sg = logistic(s)
        for i in range(1, L):
            phi[i] = sg
        phi[L] = 0.0
    else:
        V = cp[7:7 + nin * L].reshape((nin, L))
        for l in range(L):
            a = 0.0
            for i in range(nin):
                a += V[i, l] * X[i]
            phi[1 + l] = logistic(a)
    W = xc[0:(L + 1) * n].reshape((L + 1, n))
    dW = dxc[0:(L + 1) * n].reshape((L + 1, n))
    for j in range(n):
        fh = 0.0
        for i in range(L + 1):
            fh += W[i, j] * phi[i]
        f_hat[j] = fh
        tau[j] = -fh - K * r[j]
    for i in range(L + 1):
        for j in range(n):
            dW[i, j] = Gamma_w * phi[i] * r[j] - Gamma_w * ell * W[i, j]
    return True


@njit(cache=True)
def law_mlnn(plant_kind, pp, cp, q, qd, q_des, qd_des, qdd_des, e, e_dot, r, xc, dxc, tau,
             f_hat, f_rigid, work, warm):
    """MLNN block: σ̂ = [1, σ(V̂ᵀX)], (5.37)–(5.38) (+ σ-mod (5.44)–(5.45) if on), and
    τ = −Ŵᵀσ̂ − K r − e − c_v (v̄ + ‖V̂‖)² r − c_w (w̄ + ‖Ŵ‖)² r.

    Ŵ (L+1 × n) and V̂ (1+5n × L) are read and written in place in ``xc`` / ``dxc``
    (row-major, Ŵ first) by flat index — no array views in the hot path.
    """
    n = q.shape[0]
    nin = 1 + 5 * n
    L = int(cp[1])
    off = nn_prologue(plant_kind, pp, cp, q, qd, q_des, qd_des, qdd_des, e, e_dot, f_rigid, work)
    X0 = SCRATCH
    K = cp[2]
    Gamma_w = cp[3]
    Gamma_v = cp[4]
    sigma_w = cp[5]
    sigma_v = cp[6]
    c_v = cp[7]
    v_bar = cp[8]
    c_w = cp[9]
    w_bar = cp[10]
    deriv = int(cp[11])
    sigma_mod = cp[12] != 0.0
    norm_kind = int(cp[13])
    nW = (L + 1) * n
    # work layout: A (L), σ̂ (L+1), σ̂' (L), Ŵr (L+1), then the norm's scratch
    A0 = off
    S0 = A0 + L
    D0 = S0 + L + 1
    R0 = D0 + L
    scratch = work[R0 + L + 1:]
    for l in range(L):
        acc = 0.0
        for i in range(nin):
            acc += xc[nW + i * L + l] * work[X0 + i]
        work[A0 + l] = acc
    work[S0] = 1.0
    for l in range(L):
        sg = logistic(work[A0 + l])
        work[S0 + 1 + l] = sg
        work[D0 + l] = activation_derivative(sg, deriv)
    nV = matrix_norm(norm_kind, xc, nW, nin, L, warm, 0, scratch)
    nWn = matrix_norm(norm_kind, xc, 0, L + 1, n, warm, L, scratch)
    robust = c_v * (v_bar + nV) ** 2 + c_w * (w_bar + nWn) ** 2
    for j in range(n):
        fh = 0.0
        for i in range(L + 1):
            fh += xc[i * n + j] * work[S0 + i]
        f_hat[j] = fh
        tau[j] = -fh - K * r[j] - e[j] - robust * r[j]
    # Ŵ̇ = Γ_w (σ̂ − σ̂' V̂ᵀX) rᵀ  (5.37)
    for i in range(L + 1):
        g = work[S0] if i == 0 else work[S0 + i] - work[D0 + i - 1] * work[A0 + i - 1]
        acc = 0.0
        for j in range(n):
            dxc[i * n + j] = Gamma_w * g * r[j]
            acc += xc[i * n + j] * r[j]
        work[R0 + i] = acc
    # V̂̇ = Γ_v X rᵀ Ŵᵀ σ̂'  (5.38): entry (i, l) = Γ_v X_i σ'_l (Ŵ r)_{l+1}
    for i in range(nin):
        for l in range(L):
            dxc[nW + i * L + l] = Gamma_v * work[X0 + i] * work[D0 + l] * work[R0 + l + 1]
    if sigma_mod:
        for i in range(nW):
            dxc[i] -= Gamma_w * sigma_w * xc[i]
        for i in range(nin * L):
            dxc[nW + i] -= Gamma_v * sigma_v * xc[nW + i]
    return True
