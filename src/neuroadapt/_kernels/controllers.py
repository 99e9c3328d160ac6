"""Control-law kernels.  Each law maps (t, measurement, reference, controller state,
params) to the controller torque τ, the derivative of its own states, and (for the
adaptive and neural laws) its estimate f̂ of the unknown dynamics f in M ṙ = f + τ − C r.

Calling convention (few array arguments, see :mod:`.signals`): a law reads the
measurement, the reference, e and ė from rows of the signal array ``sig`` and writes
r, τ, f̂ and f_rigid there; its states are ``xv[xo:xo + n_states]`` and their
derivatives go to ``dxv[dxo:…]``; ``work`` is flat scratch indexed by offsets.

The dispatcher :func:`law` and the small laws (PID, adaptive) are inlined into the
right-hand side (``inline='always'``): a call with a dozen array arguments costs tens of
ns, as much as the whole adaptive law.  The large neural and composite laws stay calls;
inlining them too doubled the cold compile time (≈ 50 → 85 s) for no measured gain.

Controller parameter arrays ``cp`` always start with α (the filtered-error gain,
r = ė + α e (5.2); for laws that do not use r it only sets the reported r).
The layouts after it are written once, in :mod:`neuroadapt.controllers`, by the
``pack`` method of each configuration class.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import plants, references
from .signals import E, E_DOT, F_HAT, F_TRUE, Q_DES, Q_M, QD_DES, QD_M, QDD_DES, R, TAU
from .spectral import NORM_FROBENIUS, NORM_SPECTRAL, matrix_norm  # noqa: F401 (re-exported)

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

DERIV_THESIS = 0  # 0.5 (1 − σ²), the MLNN block's formula (docs/conventions.md §5.1)
DERIV_LOGISTIC = 1  # σ (1 − σ)

# ``warm`` carries values from one evaluation to the next: the warm start of the
# spectral-norm iteration (:mod:`.spectral`).


@njit(cache=True)
def n_states(ckind, plant_kind, pp, cp):
    """Number of controller states for this law."""
    n = plants.n_joints(plant_kind, pp)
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
def work_size(ckind, plant_kind, pp, cp):
    """Length of the laws' flat scratch ``work``."""
    n = plants.n_joints(plant_kind, pp)
    p = plants.n_params(plant_kind)
    L = int(cp[1]) if ckind == SLNN or ckind == MLNN else 0
    # an upper bound: the composite law's Y, G, R (3 n p) and ε (n), the neural input
    # (1 + 5n), the MLNN's vectors (4 L + 2) and the spectral norm's scratch (≤ 3 L² + 3 L)
    return 3 * n * p + 2 * n + (1 + 5 * n) + 4 * L + 2 + 3 * L * L + 3 * L


@njit(cache=True, _nrt=False)
def leakage(kind, sigma, sig):
    """Leakage factor ℓ in θ̂̇ = … − Γ ℓ θ̂: 0, σ, or σ‖e‖ (the blocks' e-modification)."""
    if kind == LEAK_SIGMA:
        return sigma
    if kind == LEAK_SIGMA_E:
        s = 0.0
        for j in range(sig.shape[1]):
            s += sig[E, j] * sig[E, j]
        return sigma * np.sqrt(s)
    return 0.0


@njit(cache=True, _nrt=False)
def logistic(a):
    return 1.0 / (1.0 + np.exp(-a))


@njit(cache=True, _nrt=False)
def activation_derivative(s, kind):
    """σ̂' from the unit's output s = σ(a): 0.5 (1 − s²) (MLNN block) or s (1 − s)."""
    if kind == DERIV_THESIS:
        return 0.5 * (1.0 - s * s)
    return s * (1.0 - s)


@njit(cache=True, _nrt=False)
def nn_input(sig, X, xo):
    """X = [1, q, q̇, q_d, q̇_d, q̈_d] into X[xo:xo + 1 + 5n] (SLNN/MLNN blocks; 11
    entries for two links)."""
    n = sig.shape[1]
    X[xo] = 1.0
    for j in range(n):
        X[xo + 1 + j] = sig[Q_M, j]
        X[xo + 1 + n + j] = sig[QD_M, j]
        X[xo + 1 + 2 * n + j] = sig[Q_DES, j]
        X[xo + 1 + 3 * n + j] = sig[QD_DES, j]
        X[xo + 1 + 4 * n + j] = sig[QDD_DES, j]


@njit(cache=True, _nrt=False, inline='always')
def regressor_control(plant_kind, sig, c2, s2, alpha, Y, yo):
    """The adaptive blocks' regressor Y(q, q̇, q_d, q̇_d) = −Y_SL(q, q̇, q̇_r, q̈_r) (5.5),
    row-major (n × p) into Y[yo:yo + n p]; c2, s2 = cos, sin of the measured q₂.

    With q̇_r = q̇_d − α e and q̈_r = q̈_d − α ė, Y θ = −M q̈_r − C q̇_r − F_v q̇ − dz.
    """
    n = sig.shape[1]
    j2 = n - 1
    plants.regressor_into(
        plant_kind, c2, s2, sig[QD_M, 0], sig[QD_M, j2],
        sig[QD_DES, 0] - alpha * sig[E, 0], sig[QD_DES, j2] - alpha * sig[E, j2],
        sig[QDD_DES, 0] - alpha * sig[E_DOT, 0], sig[QDD_DES, j2] - alpha * sig[E_DOT, j2], Y, yo)
    for i in range(n * plants.n_params(plant_kind)):
        Y[yo + i] = -Y[yo + i]


@njit(cache=True, _nrt=False)
def f_rigid(plant_kind, pp, sig, Y, yo):
    """f_rigid = Y θ with the true θ (dz = 0) from the regressor at Y[yo:], into sig[F_TRUE]."""
    n = sig.shape[1]
    p = plants.n_params(plant_kind)
    for i in range(n):
        fr = 0.0
        for k in range(p - n):
            fr += Y[yo + i * p + k] * pp[k]
        sig[F_TRUE, i] = fr


@njit(cache=True, _nrt=False, inline='always')
def law(ckind, plant_kind, pp, cp, t, sig, c2, s2, xv, xo, dxv, dxo, work, warm, record):
    """Evaluate one control law.  Returns True if the law has an estimate f̂.

    Writes r (5.2), τ, the state derivative ``dxv[dxo:]``, and for estimating laws f̂
    and, if ``record`` (the signals are kept: first RK4 stage, sample instants), the true
    rigid-body part f_rigid = Y θ (dz = 0) of the same regressor into ``sig[F_TRUE]``.
    c2, s2: cos and sin of the measured q₂ (1, 0 for one link).
    """
    n = sig.shape[1]
    alpha = cp[0]
    for j in range(n):
        sig[R, j] = sig[E_DOT, j] + alpha * sig[E, j]
    if ckind == MLNN:
        return law_mlnn(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, warm, record)
    if ckind == ADAPTIVE:
        return law_adaptive(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record)
    if ckind == PID:
        return law_pid(cp, sig, xv, xo, dxv, dxo)
    if ckind == SLNN:
        return law_slnn(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record)
    if ckind == COMPOSITE:
        return law_composite(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record)
    if ckind == STATE_FEEDBACK:
        # τ = −K x + N q_d, x = [q, q̇]  (ControlInput block, (4.5))
        sig[TAU, 0] = -(cp[1] * sig[Q_M, 0] + cp[2] * sig[QD_M, 0]) + cp[3] * sig[Q_DES, 0]
        return False
    # OPEN_LOOP: τ(t) = offset + Σ a sin(ω t + φ): cp[1:] has the reference layout.
    for j in range(n):
        sig[TAU, j] = references.joint(cp[1:], t, j)[0]
    return False


@njit(cache=True, _nrt=False, inline='always')
def law_pid(cp, sig, xv, xo, dxv, dxo):
    """τ = −(K_p e + K_i ∫e + K_d ė), per joint (block Two Link PID); ẋ_c = e."""
    n = sig.shape[1]
    for j in range(n):
        e = sig[E, j]
        sig[TAU, j] = -(cp[1 + j] * e + cp[1 + n + j] * xv[xo + j] + cp[1 + 2 * n + j] * sig[E_DOT, j])
        dxv[dxo + j] = e
    return False


@njit(cache=True, _nrt=False, inline='always')
def law_adaptive(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record):
    """Classical adaptive law (one link (4.17)–(4.23); two links (5.6)–(5.7))."""
    alpha = cp[0]
    K = cp[1]
    Gamma = cp[2]
    ell = leakage(int(cp[4]), cp[3], sig)
    if plant_kind == plants.ONE_LINK:
        # Y = [−q̇, −q̈_d + α ė], Φ = [B, J]: τ = −Y Φ̂ − K r,
        # Φ̂̇ = Γ Yᵀ r − Γ ℓ Φ̂  (4.17), (4.23), AdaptiveControl block
        y0 = -sig[QD_M, 0]
        y1 = -sig[QDD_DES, 0] + alpha * sig[E_DOT, 0]
        r = sig[R, 0]
        fh = y0 * xv[xo] + y1 * xv[xo + 1]
        sig[F_HAT, 0] = fh
        if record:
            sig[F_TRUE, 0] = y0 * pp[1] + y1 * pp[0]
        sig[TAU, 0] = -fh - K * r
        dxv[dxo] = Gamma * y0 * r - Gamma * ell * xv[xo]
        dxv[dxo + 1] = Gamma * y1 * r - Gamma * ell * xv[xo + 1]
        return True
    # τ = −Y θ̂ − k r, θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂  (5.6), (5.7), AdaptiveController block
    regressor_control(plant_kind, sig, c2, s2, alpha, work, 0)
    if record:
        f_rigid(plant_kind, pp, sig, work, 0)
    for i in range(2):
        fh = 0.0
        for k in range(7):
            fh += work[i * 7 + k] * xv[xo + k]
        sig[F_HAT, i] = fh
        sig[TAU, i] = -fh - K * sig[R, i]
    r0 = sig[R, 0]
    r1 = sig[R, 1]
    for k in range(7):
        dxv[dxo + k] = Gamma * (work[k] * r0 + work[7 + k] * r1) - Gamma * ell * xv[xo + k]
    return True


@njit(cache=True, _nrt=False)
def law_composite(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record):
    """Composite adaptive law (Slotine & Li 1989; §3.3 filtering (3.5)–(3.17)).

    θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂ + Γ_p Φ_Fᵀ ε, ε = τ_F − Φ_F θ̂,  Φ_F = G(q, q̇) + h,
    ḣ = −p_F h − p_F G + R,  τ̇_F = −p_F τ_F + τ.
    """
    n = sig.shape[1]
    alpha = cp[0]
    K = cp[1]
    Gamma = cp[2]
    ell = leakage(int(cp[4]), cp[3], sig)
    pF = cp[5]
    Gamma_p = cp[6]
    p = plants.n_params(plant_kind)
    # work: Y (n p), G (n p), R (n p), ε (n), as (n, p) row-major blocks
    Y0 = 0
    G0 = n * p
    R0 = 2 * n * p
    e0 = 3 * n * p
    regressor_control(plant_kind, sig, c2, s2, alpha, work, Y0)
    # G, R at the measured (q, q̇): views are fine here (not a hot law)
    G = work[G0:G0 + n * p].reshape((n, p))
    Rr = work[R0:R0 + n * p].reshape((n, p))
    plants.filter_regressors(plant_kind, sig[Q_M], sig[QD_M], G, Rr)
    th0 = xo
    h0 = xo + p
    tf0 = xo + p + n * p
    if record:
        f_rigid(plant_kind, pp, sig, work, Y0)
    for i in range(n):
        fh = 0.0
        pred = 0.0
        for k in range(p):
            fh += work[Y0 + i * p + k] * xv[th0 + k]
            pred += (work[G0 + i * p + k] + xv[h0 + i * p + k]) * xv[th0 + k]
        sig[F_HAT, i] = fh
        sig[TAU, i] = -fh - K * sig[R, i]
        work[e0 + i] = xv[tf0 + i] - pred
    for k in range(p):
        acc = 0.0
        for i in range(n):
            acc += (work[Y0 + i * p + k] * sig[R, i] * Gamma
                    + Gamma_p * (work[G0 + i * p + k] + xv[h0 + i * p + k]) * work[e0 + i])
        dxv[dxo + k] = acc - Gamma * ell * xv[th0 + k]
    for i in range(n):
        for k in range(p):
            c = i * p + k
            dxv[dxo + p + c] = -pF * xv[h0 + c] - pF * work[G0 + c] + work[R0 + c]
        dxv[dxo + p + n * p + i] = -pF * xv[tf0 + i] + sig[TAU, i]
    return True


@njit(cache=True, _nrt=False)
def nn_prologue(plant_kind, pp, cp, sig, c2, s2, work, record):
    """The neural laws' input X = work[0:1 + 5n], and (if ``record``) f_rigid = Y θ
    into sig[F_TRUE] from the adaptive blocks' regressor, for the estimation error
    f̂ − f.  Returns the offset of the first free entry of ``work``."""
    n = sig.shape[1]
    nin = 1 + 5 * n
    nn_input(sig, work, 0)
    if record:
        regressor_control(plant_kind, sig, c2, s2, cp[0], work, nin)
        f_rigid(plant_kind, pp, sig, work, nin)
    return nin + n * plants.n_params(plant_kind)


@njit(cache=True, _nrt=False)
def law_slnn(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, record):
    """τ = −Ŵᵀ φ − K r,  Ŵ̇ = Γ_w φ rᵀ − Γ_w ℓ Ŵ   (5.16), (5.17), SLNN block."""
    n = sig.shape[1]
    nin = 1 + 5 * n
    L = int(cp[1])
    P0 = nn_prologue(plant_kind, pp, cp, sig, c2, s2, work, record)
    K = cp[2]
    Gamma_w = cp[3]
    ell = leakage(int(cp[5]), cp[4], sig)
    thesis = cp[6] == 0.0
    # φ = work[P0:P0 + L + 1], X = work[0:nin]
    work[P0] = 1.0
    if thesis:
        # every unit gets Σx (V ≡ 1); the block's loop i = 2:L leaves the last at 0
        s = 0.0
        for i in range(nin):
            s += work[i]
        sg = logistic(s)
        for i in range(1, L):
            work[P0 + i] = sg
        work[P0 + L] = 0.0
    else:
        # V (nin × L, row-major) at cp[7:]
        for l in range(L):
            a = 0.0
            for i in range(nin):
                a += cp[7 + i * L + l] * work[i]
            work[P0 + 1 + l] = logistic(a)
    for j in range(n):
        fh = 0.0
        for i in range(L + 1):
            fh += xv[xo + i * n + j] * work[P0 + i]
        sig[F_HAT, j] = fh
        sig[TAU, j] = -fh - K * sig[R, j]
    for i in range(L + 1):
        for j in range(n):
            dxv[dxo + i * n + j] = Gamma_w * work[P0 + i] * sig[R, j] - Gamma_w * ell * xv[xo + i * n + j]
    return True


@njit(cache=True, _nrt=False)
def law_mlnn(plant_kind, pp, cp, sig, c2, s2, xv, xo, dxv, dxo, work, warm, record):
    """MLNN block: σ̂ = [1, σ(V̂ᵀX)], (5.37)–(5.38) (+ σ-mod (5.44)–(5.45) if on), and
    τ = −Ŵᵀσ̂ − K r − e − c_v (v̄ + ‖V̂‖)² r − c_w (w̄ + ‖Ŵ‖)² r.

    Ŵ (L+1 × n) and V̂ (1+5n × L) are read and written in place in ``xv`` / ``dxv``
    (row-major, Ŵ first).
    """
    n = sig.shape[1]
    nin = 1 + 5 * n
    L = int(cp[1])
    off = nn_prologue(plant_kind, pp, cp, sig, c2, s2, work, record)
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
    # Ŵ, V̂ and their derivatives, row-major; work: X (nin) at 0, A (L), σ̂ (L+1),
    # σ̂' (L), Ŵr (L+1), then the norm's scratch.  Views (free without reference
    # counting) indexed from 0 let LLVM drop the negative-index checks of offsets.
    W = xv[xo:xo + nW]
    V = xv[xo + nW:xo + nW + nin * L]
    dW = dxv[dxo:dxo + nW]
    dV = dxv[dxo + nW:dxo + nW + nin * L]
    X = work[0:nin]
    A = work[off:off + L]
    S = work[off + L:off + 2 * L + 1]
    D = work[off + 2 * L + 1:off + 3 * L + 1]
    Wr = work[off + 3 * L + 1:off + 4 * L + 2]
    # A = V̂ᵀX: four columns of V̂ at a time, each sum in a register (summed in row
    # order i = 0 … nin − 1, as a plain dot product)
    l = 0
    while l + 4 <= L:
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        a3 = 0.0
        b = l
        for i in range(nin):
            xi = X[i]
            a0 += V[b] * xi
            a1 += V[b + 1] * xi
            a2 += V[b + 2] * xi
            a3 += V[b + 3] * xi
            b += L
        A[l] = a0
        A[l + 1] = a1
        A[l + 2] = a2
        A[l + 3] = a3
        l += 4
    while l < L:
        a0 = 0.0
        b = l
        for i in range(nin):
            a0 += V[b] * X[i]
            b += L
        A[l] = a0
        l += 1
    S[0] = 1.0
    for l in range(L):
        sg = logistic(A[l])
        S[1 + l] = sg
        D[l] = activation_derivative(sg, deriv)
    scratch = work[off + 4 * L + 2:]
    nV = matrix_norm(norm_kind, xv, xo + nW, nin, L, warm, 0, scratch)
    nWn = matrix_norm(norm_kind, xv, xo, L + 1, n, warm, L, scratch)
    robust = c_v * (v_bar + nV) ** 2 + c_w * (w_bar + nWn) ** 2
    for j in range(n):
        fh = 0.0
        for i in range(L + 1):
            fh += W[i * n + j] * S[i]
        sig[F_HAT, j] = fh
        r = sig[R, j]
        sig[TAU, j] = -fh - K * r - sig[E, j] - robust * r
    # Ŵ̇ = Γ_w (σ̂ − σ̂' V̂ᵀX) rᵀ  (5.37)
    for i in range(L + 1):
        g = S[0] if i == 0 else S[i] - D[i - 1] * A[i - 1]
        acc = 0.0
        b = i * n
        for j in range(n):
            r = sig[R, j]
            dW[b + j] = Gamma_w * g * r
            acc += W[b + j] * r
        Wr[i] = acc
    # V̂̇ = Γ_v X rᵀ Ŵᵀ σ̂'  (5.38): entry (i, l) = Γ_v X_i σ'_l (Ŵ r)_{l+1}
    for l in range(L):
        D[l] *= Wr[l + 1]
    for i in range(nin):
        gx = Gamma_v * X[i]
        b = i * L
        for l in range(L):
            dV[b + l] = gx * D[l]
    if sigma_mod:
        gw = Gamma_w * sigma_w
        for i in range(nW):
            dW[i] -= gw * W[i]
        gv = Gamma_v * sigma_v
        for i in range(nin * L):
            dV[i] -= gv * V[i]
    return True
