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

DERIV_THESIS = 0  # 0.5 (1 − σ²), the MLNN block's formula (SPEC row 1)
DERIV_LOGISTIC = 1  # σ (1 − σ)

# work[0:SCRATCH] is scratch for the small vectors of the regressor; the rest of
# ``work`` is scratch of the law.  ``warm`` carries values from one evaluation to the
# next: the warm start of the spectral-norm iteration (:mod:`.spectral`).
SCRATCH = 8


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
