"""Actuator kernels: the time-varying input deadzone (3.1), its inverse (3.2), width
profiles, and the ordered chain of further actuator elements (saturation, backlash and
its inverse, deadband, input delay, smooth deadzone approximation).

Signal path of one joint::

    τ (controller) ─ inverse deadzone (3.2) ─ u ─ chain[0] ─ … ─ chain[-1] ─ deadzone (3.1) ─ τ_in

Actuator parameter array ``ap`` (built by :meth:`neuroadapt.simulation.scenario.sections.Actuator.pack`),
for n joints (every per-joint block has n entries, joint j at offset j):

==========  =============================================================
0           deadzone profile kind: 0 none, 1 constant, 2 sinusoidal, 3 random
1           inverse deadzone on (1.0) or off (0.0)
2           n, the number of joints
3           index of the chain block in ``ap``
4           index P of the profile block in ``ap``
5 …         per joint: deadzone on (1.0 / 0.0); inverse bound d̄⁺; inverse bound
            d̄⁻; the joint whose widths this joint's equal (itself, or an earlier
            joint with the same profile parameters: its widths are copied, not
            evaluated again)
P …         profile: constant ``[d⁺ (n), d⁻ (n)]``; sinusoidal, per joint
            ``[d⁺0, a⁺, ω⁺, φ⁺, d⁻0, a⁻, ω⁻, φ⁻]`` with d(t) = d0 + a sin(ω t + φ);
            random ``[T_seg, n_seg, (d⁺, d⁻) for each segment and joint …]``
chain       ``[n_el, element, element, …]``, each element
            ``[kind, state offset, n_par, n_par parameters]`` (per-joint parameters,
            joint-major within each parameter: ``[p_1 … p_n, q_1 … q_n, …]``)
==========  =============================================================

State of the chain (``hs``, the hardware state array; ``hs[0]`` counts the committed
fine steps; ``hs[1:1 + R]`` the R recorded compensator estimates, recorded by the loop
with the samples; then the elements' own states): the stateful elements (backlash, backlash inverse, delay) are *explicitly
stepped discrete states*, not ODE states.  Their laws are rate-independent (backlash)
or defined on the sample grid (delay), and their input (the inverse deadzone's output)
jumps, so an ODE form v̇ = u̇ would need the derivative of a discontinuous signal.
They are updated once per fine step, by the first RK4 stage (``commit = True``, time
t_k); the other three stages see the element's response to their own input from the
state committed at t_k, without changing it (a delay's output is held over the step).

Deadzone compensators (adaptive deadzone inverse, NN precompensator) and the adaptive
backlash inverse read the tracking
error (rows ``e_row``, ``ed_row`` of ``sig``: e = q − q_d and ė as the law sees them)
and adapt their estimates by explicit Euler steps of their tuning laws: every
``m_up``-th committed step (1 for a continuous controller, T_s / dt for a sampled one),
with step h = m_up dt.  The estimate used over a step is the one committed at its
start: the commit first takes the update computed at the last update (``next`` →
``cur``, the recorded copy), evaluates the element, then computes the next update
from the error of this instant (with the projection, if any, applied to it).
"""

from __future__ import annotations

import numpy as np
from numba import njit

DZ_NONE = 0
DZ_CONSTANT = 1
DZ_SINUSOIDAL = 2
DZ_RANDOM = 3

N_AT = 2
CHAIN_AT = 3
PROFILE_AT = 4
HEAD = 5
#: the per-joint blocks after the head: deadzone on, d̄⁺, d̄⁻, the joint whose widths are copied
B_ON = 0
B_DBAR_PLUS = 1
B_DBAR_MINUS = 2
B_SAME = 3
N_BLOCKS = 4
#: entries per joint of the sinusoidal profile
SIN_STRIDE = 8

EL_SATURATION = 1
EL_BACKLASH = 2
EL_DEADBAND = 3
EL_DELAY = 4
EL_SMOOTH_DEADZONE = 5
EL_BACKLASH_INVERSE = 6
#: the adaptive backlash inverse (Tao & Kokotović) and the delay predictor (the identity on
#: the signal path; it keeps the law's torques for :mod:`.predictor`)
EL_ADAPTIVE_BACKLASH_INVERSE = 30
EL_PREDICTOR = 31
EL_ADAPTIVE_DZ_INVERSE = 20
EL_NN_DZ = 21


@njit(cache=True, _nrt=False)
def deadzone(u, d_plus, d_minus):
    """τ_in = u − d⁺ (u > d⁺); 0 (d⁻ ≤ u ≤ d⁺); u − d⁻ (u < d⁻)   (3.1)."""
    if u > d_plus:
        return u - d_plus
    if u < d_minus:
        return u - d_minus
    return 0.0


@njit(cache=True, _nrt=False)
def inverse_deadzone(tau, dbar_plus, dbar_minus):
    """u = τ + d̄⁺ (τ > 0); 0 (τ = 0); τ + d̄⁻ (τ < 0)   (3.2), block Inv_DZ."""
    if tau > 0.0:
        return tau + dbar_plus
    if tau < 0.0:
        return tau + dbar_minus
    return 0.0


@njit(cache=True, _nrt=False)
def saturation(u, u_max):
    """sat(u) = max(−u_max, min(u_max, u))."""
    if u > u_max:
        return u_max
    if u < -u_max:
        return -u_max
    return u


@njit(cache=True, _nrt=False)
def deadband(u, width, center):
    """y = c (|u − c| ≤ w); u (|u − c| > w): no output change inside the band.

    Unlike the deadzone (3.1) the output is not shifted outside the band: it jumps
    from c to c ± w at the band's edges.
    """
    if abs(u - center) <= width:
        return center
    return u


@njit(cache=True, _nrt=False)
def backlash(v_prev, u, width):
    """Play operator of width b: v = min(u + b/2, max(u − b/2, v_prev)).

    The output follows u − b/2 while u pushes upwards, u + b/2 while it pushes
    downwards, and holds inside the play (Tao & Kokotović, 1996, slope m = 1).
    """
    h = 0.5 * width
    lo = u - h
    if v_prev < lo:
        return lo
    hi = u + h
    if v_prev > hi:
        return hi
    return v_prev


@njit(cache=True, _nrt=False)
def backlash_inverse(tau, tau_prev, u_prev, width):
    """Backlash inverse: u = τ + b/2 (τ rising), τ − b/2 (τ falling), u_prev (τ held).

    Followed by a backlash of the same width it gives v = τ after the first
    reversal of τ: the jump of b at a reversal crosses the play at once.
    """
    if tau > tau_prev:
        return tau + 0.5 * width
    if tau < tau_prev:
        return tau - 0.5 * width
    return u_prev


@njit(cache=True, _nrt=False)
def adaptive_backlash_inverse(tau, tau_prev, s_prev, b_hat):
    """Adaptive backlash inverse (Tao & Kokotović 1996, the inverse with estimated
    play, slope 1): u = τ + ŝ b̂/2, ŝ = +1 (τ rising), −1 (τ falling), held (τ held).
    Returns ``(u, ŝ)``; ŝ = 0 before τ first moves (u = τ)."""
    s = s_prev
    if tau > tau_prev:
        s = 1.0
    elif tau < tau_prev:
        s = -1.0
    return tau + 0.5 * s * b_hat, s


@njit(cache=True, _nrt=False)
def backlash_update(b_hat, s, e, ed, lam, gamma, h, b_min, b_max):
    """One explicit-Euler step of ḃ̂ = −(γ/2) ŝ r, r = ė + λ e (e = q − q_d, the law's
    sign), projected onto [b_min, b_max] (docs/conventions.md §3.5)."""
    b = b_hat - h * 0.5 * gamma * s * (ed + lam * e)
    if b < b_min:
        return b_min
    if b > b_max:
        return b_max
    return b


@njit(cache=True, _nrt=False)
def smooth_deadzone(u, d_plus, d_minus, eps):
    """Smooth approximation of (3.1), for analysis only (not the thesis model):

    D_ε(u) = ε ln(1 + e^{(u − d⁺)/ε}) − ε ln(1 + e^{(d⁻ − u)/ε}),

    strictly increasing, C^∞, and |D_ε(u) − D(u)| ≤ ε ln 2 (approached at u = d⁺, d⁻).
    """
    a = (u - d_plus) / eps
    b = (d_minus - u) / eps
    return eps * (softplus(a) - softplus(b))


@njit(cache=True, _nrt=False)
def softplus(a):
    """ln(1 + e^a) without overflow."""
    if a > 0.0:
        return a + np.log1p(np.exp(-a))
    return np.log1p(np.exp(a))


@njit(cache=True, _nrt=False)
def clip(x, lo, hi):
    """x projected onto [lo, hi]."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


@njit(cache=True, _nrt=False)
def adaptive_dz_inverse(ap, p, so, j, n, u, e, ed, hs, step, commit):
    r"""Adaptive deadzone inverse (Tao & Kokotović 1994) of joint ``j``, unit slopes.

    Output: the inverse (3.2) on the estimates, v = u + d̂⁺ (u > 0); 0 (u = 0);
    u + d̂⁻ (u < 0).  Tuning law, r = ė + λ e, χ± the indicators of u ≷ 0:

    .. math:: \dot{\hat d}^\pm = -\gamma\, \chi^\pm\, r, \qquad
              \hat d^\pm_{k+1} = \Pi_{[\underline d^\pm, \overline d^\pm]}
              \bigl(\hat d^\pm_k - h \gamma \chi^\pm_k r_k\bigr)

    Parameters at ``ap[p]``: λ, γ, d⁺ lower, d⁺ upper, d⁻ lower, d⁻ upper (n each),
    m_up, h, the offset of the recorded estimates [d̂⁺ (n), d̂⁻ (n)] in ``hs``; state at
    ``hs[so]``: the next estimates [d̂⁺ (n), d̂⁻ (n)].
    """
    ro = int(ap[p + 6 * n + 2])
    update = commit and step % int(ap[p + 6 * n]) == 0
    if update:
        hs[ro + j] = hs[so + j]
        hs[ro + n + j] = hs[so + n + j]
    dp = hs[ro + j]
    dm = hs[ro + n + j]
    y = inverse_deadzone(u, dp, dm)
    if update:
        g = ap[p + n + j] * ap[p + 6 * n + 1] * (ed + ap[p + j] * e)  # h γ r
        hs[so + j] = clip(dp - g, ap[p + 2 * n + j], ap[p + 3 * n + j]) if u > 0.0 else dp
        hs[so + n + j] = clip(dm - g, ap[p + 4 * n + j], ap[p + 5 * n + j]) if u < 0.0 else dm
    return y


@njit(cache=True, _nrt=False)
def nn_dz(ap, p, so, j, n, w, e, ed, hs, step, commit):
    r"""NN deadzone precompensator (Selmic & Lewis 2000) of joint ``j``.

    Two one-input networks with fixed first layers — K − 1 tanh units
    σ_k(x) = tanh((x/a_j − c_k)/Δ) on the centres c_k evenly over [−1, 1] (spacing Δ) of
    the input scaled by the joint's span a_j, and a bias unit σ_0 = 1 — and tuned output
    weights: NN II, Ŵ_iᵀσ(w), the precompensator u = w + Ŵ_iᵀσ(w); NN I, Ŵᵀσ(u), on the
    command u, the estimate of the deadzone's clipping part sat_d (τ_in = D(u) =
    u − sat_d(u) for (3.1)), so that 1 − ρ, ρ = Ŵᵀσ'(u), is the estimated slope D'(u) of
    the deadzone at u.  Tuning laws with r = ė + λ e (e = q − q_d: r is minus the paper's r):

    .. math:: \dot{\hat W}_i = -T\sigma(w)\, r\, (1 - \rho) - k_1 T |r| \hat W_i
              - k_2 T |r| \lVert\hat W_i\rVert \hat W_i, \qquad
              \dot{\hat W} = -S \sigma'(u)\, (\hat W_i^\top \sigma(w))\, r - k_1 S |r| \hat W

    by explicit Euler steps h — Selmic & Lewis's laws with their NN I (the deadzone, u − Ŵᵀσ(u))
    written for its clipping part (docs/conventions.md §3.3).  Parameters at ``ap[p]``: λ, T, S,
    k1, k2, a (n each), then K (weights per network), Δ, m_up, h, the offset of the recorded
    weights in ``hs`` ([Ŵ (n × K), Ŵ_i (n × K)]), and the K − 1 centres; state at ``hs[so]``:
    the next weights, same layout.
    """
    q = p + 6 * n
    K = int(ap[q])
    span = ap[p + 5 * n + j]
    dlt = ap[q + 1]
    ro = int(ap[q + 4])
    c0 = q + 5
    update = commit and step % int(ap[q + 2]) == 0
    w1 = j * K  # NN I of joint j
    w2 = n * K + j * K  # NN II of joint j
    if update:
        for k in range(K):
            hs[ro + w1 + k] = hs[so + w1 + k]
            hs[ro + w2 + k] = hs[so + w2 + k]
    x = w / span
    phi = hs[ro + w2]  # Ŵ_iᵀσ(w), the bias unit first
    for k in range(1, K):
        phi += hs[ro + w2 + k] * np.tanh((x - ap[c0 + k - 1]) / dlt)
    u = w + phi
    if update:
        xu = u / span
        ds = 1.0 / (dlt * span)  # d/du of the units' argument
        rho = 0.0  # Ŵᵀσ'(u)
        for k in range(1, K):
            a = np.tanh((xu - ap[c0 + k - 1]) / dlt)
            rho += hs[ro + w1 + k] * (1.0 - a * a) * ds
        r = ed + ap[p + j] * e
        ar = abs(r)
        h = ap[q + 3]
        T = ap[p + n + j]
        S = ap[p + 2 * n + j]
        k1 = ap[p + 3 * n + j]
        k2 = ap[p + 4 * n + j]
        nwi = 0.0
        for k in range(K):
            nwi += hs[ro + w2 + k] * hs[ro + w2 + k]
        nwi = np.sqrt(nwi)
        for k in range(K):
            if k == 0:
                sk = 1.0
                dk = 0.0
            else:
                sk = np.tanh((x - ap[c0 + k - 1]) / dlt)
                a = np.tanh((xu - ap[c0 + k - 1]) / dlt)
                dk = (1.0 - a * a) * ds
            wi = hs[ro + w2 + k]
            wk = hs[ro + w1 + k]
            hs[so + w2 + k] = wi + h * T * (-sk * r * (1.0 - rho) - k1 * ar * wi - k2 * ar * nwi * wi)
            hs[so + w1 + k] = wk + h * S * (-dk * phi * r - k1 * ar * wk)
    return u


@njit(cache=True, _nrt=False, inline='always')
def profile_kind(ap):
    """The deadzone profile kind of ``ap`` (``DZ_NONE`` … ``DZ_RANDOM``).

    A fact of the scenario: the loop generated for one kind reads its value here
    (:mod:`.special`), so the other kinds' branches are not compiled."""
    return int(ap[0])


@njit(cache=True, _nrt=False, inline='always')
def chain_length(ap):
    """The number of elements in the actuator chain of ``ap``.

    A fact of the scenario: the loop generated for an actuator without a chain reads 0
    here (:mod:`.special`), so no chain element is compiled into it."""
    return int(ap[int(ap[CHAIN_AT])])


@njit(cache=True, _nrt=False, inline='always')
def widths(ap, t, j, n):
    """Deadzone widths (d⁺(t), d⁻(t)) of joint ``j``; (0, 0) where it is off."""
    kind = profile_kind(ap)
    if kind == DZ_NONE or ap[HEAD + B_ON * n + j] == 0.0:
        return 0.0, 0.0
    p = int(ap[PROFILE_AT])
    if kind == DZ_CONSTANT:
        return ap[p + j], ap[p + n + j]
    if kind == DZ_SINUSOIDAL:
        p += SIN_STRIDE * j
        return (ap[p] + ap[p + 1] * np.sin(ap[p + 2] * t + ap[p + 3]),
                ap[p + 4] + ap[p + 5] * np.sin(ap[p + 6] * t + ap[p + 7]))
    n_seg = int(ap[p + 1])
    k = int(t / ap[p])
    if k >= n_seg:
        k = n_seg - 1
    base = p + 2 + 2 * (k * n + j)
    return ap[base], ap[base + 1]


@njit(cache=True, _nrt=False)
def chain_element(ap, i, j, n, u, sig, e_row, ed_row, hs, step, commit):
    """Output of the chain element at ``ap[i]`` for joint ``j`` and input ``u``; the
    compensators read the tracking error e, ė of joint j in rows ``e_row``, ``ed_row``
    of ``sig``."""
    kind = int(ap[i])
    so = int(ap[i + 1])
    p = i + 3
    if kind == EL_ADAPTIVE_DZ_INVERSE:
        return adaptive_dz_inverse(ap, p, so, j, n, u, sig[e_row, j], sig[ed_row, j], hs, step, commit)
    if kind == EL_NN_DZ:
        return nn_dz(ap, p, so, j, n, u, sig[e_row, j], sig[ed_row, j], hs, step, commit)
    if kind == EL_SATURATION:
        return saturation(u, ap[p + j])
    if kind == EL_DEADBAND:
        return deadband(u, ap[p + j], ap[p + n + j])
    if kind == EL_SMOOTH_DEADZONE:
        return smooth_deadzone(u, ap[p + j], ap[p + n + j], ap[p + 2 * n + j])
    if kind == EL_BACKLASH:
        v = backlash(hs[so + j], u, ap[p + j])
        if commit:
            hs[so + j] = v
        return v
    if kind == EL_BACKLASH_INVERSE:
        # state: [τ_prev (n), u_prev (n), started]; before the first step τ_prev = τ_0
        started = hs[so + 2 * n] != 0.0
        tau_prev = hs[so + j] if started else u
        u_prev = hs[so + n + j] if started else u
        y = backlash_inverse(u, tau_prev, u_prev, ap[p + j])
        if commit:
            hs[so + j] = u
            hs[so + n + j] = y
            if j == n - 1:
                hs[so + 2 * n] = 1.0
        return y
    if kind == EL_DELAY:
        # ring buffer of the last `length` committed inputs per joint; output u_{k−m},
        # 0 before t = τ_d (nothing was commanded before t = 0), held over each step
        m = int(ap[p + j])
        if m == 0:
            return u
        length = int(ap[p + n])
        buf = so + j * length
        if commit:
            hs[buf + step % length] = u
        # the fine step k of this stage: hs[0] = k at the commit (stage 1), k + 1 after it
        k = step if commit else step - 1
        if k < m:
            return 0.0
        return hs[buf + (k - m) % length]
    if kind == EL_ADAPTIVE_BACKLASH_INVERSE:
        # params [b_min (n), b_max (n), γ (n), λ (n), period p, h = p dt, offset ro of the
        # recorded b̂ in hs]; state [τ_prev (n), ŝ (n), next b̂ (n), started]; the b̂ used over
        # the step is the recorded one, hs[ro + j], taken from the next at each update
        ro = int(ap[p + 4 * n + 2])
        update = commit and step % int(ap[p + 4 * n]) == 0
        if update:
            hs[ro + j] = hs[so + 2 * n + j]
        started = hs[so + 3 * n] != 0.0
        tau_prev = hs[so + j] if started else u
        y, s = adaptive_backlash_inverse(u, tau_prev, hs[so + n + j], hs[ro + j])
        if commit:
            hs[so + j] = u
            hs[so + n + j] = s
            if update:
                hs[so + 2 * n + j] = backlash_update(hs[ro + j], s, sig[e_row, j], sig[ed_row, j],
                                                     ap[p + 3 * n + j],
                                                     ap[p + 2 * n + j], ap[p + 4 * n + 1], ap[p + j],
                                                     ap[p + n + j])
            if j == n - 1:
                hs[so + 3 * n] = 1.0
        return y
    return u


@njit(cache=True, _nrt=False, inline='always')
def joint_step(ap, j, n, tau, d_plus, d_minus, sig, e_row, ed_row, hs, step, commit):
    """Joint ``j``: controller torque τ → command u (inverse deadzone) → chain →
    deadzone with widths (d⁺, d⁻) → τ_in (the tracking error in rows ``e_row``,
    ``ed_row`` of ``sig``).  Returns ``(u, τ_in)``; with a deadzone compensator in the
    chain, u is its output."""
    u = (inverse_deadzone(tau, ap[HEAD + B_DBAR_PLUS * n + j], ap[HEAD + B_DBAR_MINUS * n + j])
         if ap[1] != 0.0 else tau)
    v = u
    c0 = int(ap[CHAIN_AT])
    i = c0 + 1
    for _ in range(int(ap[c0])):
        v = chain_element(ap, i, j, n, v, sig, e_row, ed_row, hs, step, commit)
        if is_compensator(int(ap[i])):
            u = v
        i += 3 + int(ap[i + 2])
    return u, deadzone(v, d_plus, d_minus)


@njit(cache=True, _nrt=False, inline='always')
def is_compensator(kind):
    """True for the deadzone compensators (their output is the command u, in place of (3.2))."""
    return kind == EL_ADAPTIVE_DZ_INVERSE or kind == EL_NN_DZ


@njit(cache=True, _nrt=False, inline='always')
def saturation_limit(ap, j, n):
    """u_max of joint ``j`` of the chain's first saturation element, 0.0 if there is none."""
    c0 = int(ap[CHAIN_AT])
    i = c0 + 1
    for _ in range(int(ap[c0])):
        if int(ap[i]) == EL_SATURATION:
            return ap[i + 3 + j]
        i += 3 + int(ap[i + 2])
    return 0.0


@njit(cache=True, _nrt=False, inline='always')
def apply_rows(ap, sig, tau_row, e_row, ed_row, u_row, tau_in_row, dp_row, dm_row, hs, commit):
    """:func:`joint_step` for every joint on rows of the signal array ``sig`` (the
    widths already in rows ``dp_row``, ``dm_row``; the tracking error e = q − q_d and
    ė the law sees in rows ``e_row``, ``ed_row``, read by the compensators).

    ``hs`` holds the chain's discrete states (``hs[0]``: committed steps so far);
    ``commit`` is True once per fine step (its first RK4 stage), which advances them.
    """
    n = sig.shape[1]
    step = int(hs[0])
    if is_identity(ap):
        # no deadzone, no inverse, no element: u = τ_in = τ (as the deadzone (3.1) with
        # zero widths gives it: a zero of either sign comes out as +0.0)
        for j in range(n):
            tau = sig[tau_row, j]
            sig[u_row, j] = tau
            sig[tau_in_row, j] = tau if tau != 0.0 else 0.0
    else:
        # :func:`joint_step` element by element over the joints (each element's kind is
        # read once; every (element, joint) pair computes what it computes there)
        inv = ap[1] != 0.0
        for j in range(n):
            tau = sig[tau_row, j]
            u = inverse_deadzone(tau, ap[HEAD + B_DBAR_PLUS * n + j], ap[HEAD + B_DBAR_MINUS * n + j]) if inv else tau
            sig[u_row, j] = u
            sig[tau_in_row, j] = u  # the chain's signal, until the deadzone
        n_el = chain_length(ap)
        if n_el != 0:  # the test a loop without a chain reads as 0 != 0 (nothing below compiled)
            i = int(ap[CHAIN_AT]) + 1
            for _ in range(n_el):
                kind = int(ap[i])
                if kind == EL_SATURATION:
                    for j in range(n):
                        sig[tau_in_row, j] = saturation(sig[tau_in_row, j], ap[i + 3 + j])
                elif kind == EL_PREDICTOR:
                    # the identity on the signal; it keeps the law's torque τ_k (:mod:`.predictor`)
                    if commit:
                        L = int(ap[i + 4])
                        so = int(ap[i + 1])
                        for j in range(n):
                            hs[so + j * L + step % L] = sig[tau_row, j]
                else:
                    comp = is_compensator(int(ap[i]))
                    for j in range(n):
                        sig[tau_in_row, j] = chain_element(ap, i, j, n, sig[tau_in_row, j], sig, e_row, ed_row, hs,
                                                           step, commit)
                        if comp:  # u: the command after the inverse, here the compensator's
                            sig[u_row, j] = sig[tau_in_row, j]
                i += 3 + int(ap[i + 2])
        for j in range(n):
            sig[tau_in_row, j] = deadzone(sig[tau_in_row, j], sig[dp_row, j], sig[dm_row, j])
    if commit:
        hs[0] = step + 1


@njit(cache=True, _nrt=False, inline='always')
def is_identity(ap):
    """True if the actuator passes τ through unchanged: no deadzone profile, no inverse
    deadzone and an empty chain."""
    return profile_kind(ap) == DZ_NONE and ap[1] == 0.0 and chain_length(ap) == 0


@njit(cache=True, _nrt=False, inline='always')
def widths_into(ap, t, n, sig, dp_row, dm_row):
    """The deadzone widths at t into rows ``dp_row``, ``dm_row`` of ``sig``.

    A joint with the same profile as an earlier one (the thesis: every joint) copies
    that joint's widths instead of evaluating the same sines again.  A sinusoidal
    profile: the sines of joint 0's ω⁺ t + φ⁺ and ω⁻ t + φ⁻ serve every joint with
    the same ω and φ (other d0 or amplitude; the same argument, so the same value as
    :func:`widths` computes)."""
    s0 = HEAD + B_SAME * n
    kind = profile_kind(ap)  # compared in each test, not kept in a flag: a constant in a generated loop
    p0 = int(ap[PROFILE_AT])
    sp0 = np.sin(ap[p0 + 2] * t + ap[p0 + 3]) if kind == DZ_SINUSOIDAL else 0.0
    sm0 = np.sin(ap[p0 + 6] * t + ap[p0 + 7]) if kind == DZ_SINUSOIDAL else 0.0
    for j in range(n):
        src = int(ap[s0 + j])
        if src != j:
            sig[dp_row, j] = sig[dp_row, src]
            sig[dm_row, j] = sig[dm_row, src]
        elif kind == DZ_SINUSOIDAL and ap[HEAD + B_ON * n + j] != 0.0:
            # widths()'s arithmetic, term for term
            p = p0 + SIN_STRIDE * j
            sp = sp0 if ap[p + 2] == ap[p0 + 2] and ap[p + 3] == ap[p0 + 3] else np.sin(ap[p + 2] * t + ap[p + 3])
            sm = sm0 if ap[p + 6] == ap[p0 + 6] and ap[p + 7] == ap[p0 + 7] else np.sin(ap[p + 6] * t + ap[p + 7])
            sig[dp_row, j] = ap[p] + ap[p + 1] * sp
            sig[dm_row, j] = ap[p + 4] + ap[p + 5] * sm
        else:
            sig[dp_row, j], sig[dm_row, j] = widths(ap, t, j, n)


@njit(cache=True)
def drive(ap, tau_seq, hs, tau_in_seq, u_seq):
    """Feed a command sequence τ_k (rows, shape (K, n)) through the actuator, one
    committed step per row at t_k = k (deadzone widths of profile kind 0 or constant
    only make sense here), with zero tracking error; writes τ_in and u per row.  For
    tests and plots."""
    z = np.zeros(tau_seq.shape)
    drive_error(ap, tau_seq, z, z, hs, tau_in_seq, u_seq)


@njit(cache=True)
def drive_error(ap, tau_seq, e_seq, ed_seq, hs, tau_in_seq, u_seq):
    """:func:`drive` with the tracking error e_k, ė_k (rows, shape (K, n)) that the
    compensators adapt on."""
    n = tau_seq.shape[1]
    sig = np.zeros((2, n))
    for k in range(tau_seq.shape[0]):
        step = int(hs[0])
        for j in range(n):
            sig[0, j] = e_seq[k, j]
            sig[1, j] = ed_seq[k, j]
        for j in range(n):
            dp, dm = widths(ap, float(k), j, n)
            u_seq[k, j], tau_in_seq[k, j] = joint_step(ap, j, n, tau_seq[k, j], dp, dm, sig, 0, 1, hs, step, True)
        hs[0] = step + 1


@njit(cache=True)
def chain_state_size(ap, n):
    """Length of ``hs`` the chain of ``ap`` needs (``hs[0]`` included)."""
    c0 = int(ap[CHAIN_AT])
    size = 1
    i = c0 + 1
    for _ in range(int(ap[c0])):
        kind = int(ap[i])
        so = int(ap[i + 1])
        if kind == EL_BACKLASH:
            size = max(size, so + n)
        elif kind == EL_BACKLASH_INVERSE:
            size = max(size, so + 2 * n + 1)
        elif kind == EL_DELAY:
            size = max(size, so + n * int(ap[i + 3 + n]))
        elif kind == EL_ADAPTIVE_BACKLASH_INVERSE:
            size = max(size, so + 3 * n + 1)
        elif kind == EL_PREDICTOR:
            m = int(ap[i + 3])
            size = max(size, so + n * (m + 1) + 7 * 2 * n + 7 * n)
        elif kind == EL_ADAPTIVE_DZ_INVERSE:
            size = max(size, so + 2 * n)
        elif kind == EL_NN_DZ:
            size = max(size, so + 2 * n * int(ap[i + 3 + 6 * n]))
        i += 3 + int(ap[i + 2])
    return size
