r"""An event-located RK4 through the inverse deadzone's switch at τ = 0 (``simulation.method = "switch"``).

Why: the inverse deadzone (3.2) jumps at τ = 0, so the closed loop's right-hand side is
discontinuous there, and the loop slides along τ_j = 0; a fixed-step RK4 across the switch
converges at first order only (docs/performance.md "Work precision").  This integrator keeps
RK4's order on each smooth piece and handles the switch as an event-driven Filippov solver does
(Piiroinen & Kuznetsov, ACM TOMS 34 (3), 2008).

Each joint j has a **mode**: +1 or −1 (τ_j > 0 or < 0: the inverse deadzone's branch, frozen,
u = τ + d̄^± and τ_in = DZ(u), extended smoothly beyond τ = 0 for the rest of a step), or 0,
**sliding** on τ_j = 0 with Filippov's equivalent control

.. math:: \tau_{in,j} = \lambda_j \tau_{in,j}^+ + (1 - \lambda_j) \tau_{in,j}^-, \qquad
          \dot\tau_S(\lambda) = -\gamma\, \tau_S ,

for the set S of sliding joints.  q̈ is affine in τ_in and the laws' own states do not depend on
τ_in, so τ̇_S is affine in λ: the directional derivative of the law's output along the field,
τ̇ = d/dt τ(t, x) = [τ(t + ε, x + ε f) − τ(t, x)] / ε (:data:`FD_STEP`), at the field with every
sliding joint on its − branch and with each one in turn on its + branch (|S| + 1 more law
evaluations), gives λ without a Jacobian (|S| × |S| linear system).  γ = :data:`GAMMA` / dt keeps
τ_S at 0 against the steps' drift (the exact flow stays on τ_S = 0, where the term vanishes).

Within a mode the right-hand side is smooth, and every step is classical RK4.  At the end of
each step the event functions g_j are evaluated (with the next step's first stage: no extra
cost when nothing happens): g_j = mode_j τ_j for a joint on a branch, min(λ_j, 1 − λ_j) for a
sliding one.  If one is negative, the first root θ* of min_j g_j on the step fraction is
located by the Illinois method (regula falsi), each trial re-taking the partial RK4 step from
the step's start, to a fraction :data:`THETA_TOL` of the step; the loop steps to it and
decides, for each joint whose g_j ≤ 0 there:

- a joint on a branch: the equivalent-control solve with it added to S gives λ_j and
  b = ∂τ̇_j/∂λ_j: **sliding** if b < 0 (both branches point towards τ_j = 0) and 0 ≤ λ_j ≤ 1;
  otherwise the branch both rates point to (**transversal crossing**: λ_j > 1 with b < 0, or
  λ_j < 0 with b > 0, means τ̇ > 0 on both: +1; the mirror cases −1); a repelling switch
  (b > 0, 0 ≤ λ_j ≤ 1) is crossed in the direction it was approached;
- a sliding joint whose λ_j left [0, 1]: the branch of λ_j's side (λ_j > 1/2: +1, else −1).

At most :data:`MAX_EVENTS` events are located per step dt (beyond, the step is taken as it is
and counted in ``counts[C_UNRESOLVED]``).

The steps stay on the grid t_k = k dt, which are the metrics' and the recording's samples, as
for :mod:`.loop` (an event splits a step into sub-steps).  The recorded u of a sliding joint is
the equivalent command λ u⁺ + (1 − λ) u⁻.

Served: continuous laws of the package (no sampled controller), any plant, an actuator with
the deadzone (constant or sinusoidal widths) and its inverse and no further chain element;
:mod:`neuroadapt.simulation.simulate` refuses the rest before calling this.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from . import actuators, controllers, plants, references
from .actuators import B_DBAR_MINUS, B_DBAR_PLUS, HEAD
from .controllers import warm_size
from .loop import DIVERGED, N_AUX, OK, accumulate
from .signals import D_MINUS, D_PLUS, E, E_DOT, F_HAT, F_TRUE, N_SIG, Q_DES, Q_M, QD_DES, QD_M, TAU, TAU_IN, U

#: Finite-difference step ε [s] of the directional derivative τ̇ = [τ(t + ε, x + ε f) − τ(t, x)] / ε.
FD_STEP = 1e-8
#: γ dt of the stabilisation τ̇_S = −γ τ_S of the sliding joints.
GAMMA = 0.5
#: Events located per step dt at most.
MAX_EVENTS = 40
#: Illinois iterations per event at most, and the bracket (fraction of the sub-step) it stops at.
MAX_ITER = 60
THETA_TOL = 1e-11

# rows of the per-joint scratch ``ws`` (shape (N_WS, n))
(W_TP, W_TM, W_UP, W_UM, W_TIN, W_LAM, W_G, W_FB, W_RATE0, W_TAU0P, W_RHS, W_MODE_OLD, W_DIAG) = range(13)
N_WS = 13
# counters, ``counts``
C_EVENTS, C_SLIDE_EVALS, C_UNRESOLVED, C_EVALS = range(4)
N_COUNTS = 4


@njit(cache=True, _nrt=False, inline='always')
def law_at(t, x, dx, sig, plant_kind, pp, ap, rp, ckind, cp, work, warm, record):
    """The time signals at t into ``sig``, then the law at (t, x): τ into ``sig[TAU]`` and its
    state derivatives into ``dx[2n:]``.  Returns whether it has an estimate f̂."""
    n = sig.shape[1]
    references.into(rp, t, n, sig, Q_DES)
    actuators.widths_into(ap, t, n, sig, D_PLUS, D_MINUS)
    for j in range(n):
        sig[Q_M, j] = x[j]
        sig[QD_M, j] = x[n + j]
        sig[E, j] = x[j] - sig[Q_DES, j]
        sig[E_DOT, j] = x[n + j] - sig[QD_DES, j]
    c2, s2 = plants.trig(plant_kind, x[n - 1])
    return controllers.law(ckind, plant_kind, pp, cp, t, sig, c2, s2, x, 2 * n, dx, 2 * n, work, warm, record)


@njit(cache=True, _nrt=False)
def solve_small(A, b, m):
    """Solve A[:m, :m] y = b[:m] in place (y into b) by Gaussian elimination with partial
    pivoting; A is overwritten.  Returns False if A is singular."""
    for c in range(m):
        p = c
        for r in range(c + 1, m):
            if abs(A[r, c]) > abs(A[p, c]):
                p = r
        if A[p, c] == 0.0:
            return False
        if p != c:
            for k in range(m):
                A[c, k], A[p, k] = A[p, k], A[c, k]
            b[c], b[p] = b[p], b[c]
        for r in range(c + 1, m):
            f = A[r, c] / A[c, c]
            for k in range(c, m):
                A[r, k] -= f * A[c, k]
            b[r] -= f * b[c]
    for c in range(m - 1, -1, -1):
        s = b[c]
        for k in range(c + 1, m):
            s -= A[c, k] * b[k]
        b[c] = s / A[c, c]
    return True


@njit(cache=True, _nrt=False)
def evaluate(t, x, dx, sig, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis, record,
             ws, idx, mats, xp, dxp, fa, sigp, counts):
    """ẋ = f(t, x) in the joints' modes ``mode`` (+1, −1, 0: sliding), the signals of (t, x) into
    ``sig`` (τ_in, u of the mode; the time signals too) and the event functions into
    ``ws[W_G]`` (λ of the sliding joints into ``ws[W_LAM]``).

    Scratch: ``ws`` (N_WS × n), ``idx`` (n ints), ``mats`` (2 × n × n), ``xp``, ``dxp``, ``fa``
    (n_x each) and ``sigp`` (N_SIG × n).  Returns False if a sliding solve was singular."""
    n = sig.shape[1]
    nx = x.shape[0]
    counts[C_EVALS] += 1
    has_est = law_at(t, x, dx, sig, plant_kind, pp, ap, rp, ckind, cp, work, warm, record)
    inv = ap[1] != 0.0
    ns = 0
    for j in range(n):
        tau = sig[TAU, j]
        up = tau + ap[HEAD + B_DBAR_PLUS * n + j] if inv else tau
        um = tau + ap[HEAD + B_DBAR_MINUS * n + j] if inv else tau
        ws[W_UP, j] = up
        ws[W_UM, j] = um
        ws[W_TP, j] = actuators.deadzone(up, sig[D_PLUS, j], sig[D_MINUS, j])
        ws[W_TM, j] = actuators.deadzone(um, sig[D_PLUS, j], sig[D_MINUS, j])
        if mode[j] > 0:
            ws[W_TIN, j] = ws[W_TP, j]
            sig[U, j] = up
            ws[W_G, j] = tau
        elif mode[j] < 0:
            ws[W_TIN, j] = ws[W_TM, j]
            sig[U, j] = um
            ws[W_G, j] = -tau
        else:
            ws[W_TIN, j] = ws[W_TM, j]
            idx[ns] = j
            ns += 1
    c2, s2 = plants.trig(plant_kind, x[n - 1])
    tin = ws[W_TIN]
    plants.accel_into(plant_kind, pp, c2, s2, x, tin, pws, dx, zaxis)
    for j in range(n):
        dx[j] = x[n + j]
    ok = True
    if ns > 0:
        counts[C_SLIDE_EVALS] += 1
        eps = FD_STEP
        te = t + eps
        B = mats[0]
        D = mats[1]  # row b: q̈ with sliding joint idx[b] on its + branch, minus the base q̈
        for j in range(n):
            ws[W_FB, j] = dx[n + j]
        for i in range(nx):
            xp[i] = x[i] + eps * dx[i]
        law_at(te, xp, dxp, sigp, plant_kind, pp, ap, rp, ckind, cp, work, warm, False)
        for a in range(ns):
            j = idx[a]
            ws[W_TAU0P, a] = sigp[TAU, j]
            ws[W_RATE0, a] = (sigp[TAU, j] - sig[TAU, j]) / eps
        for b in range(ns):
            jb = idx[b]
            tin[jb] = ws[W_TP, jb]
            plants.accel_into(plant_kind, pp, c2, s2, x, tin, pws, fa, zaxis)
            tin[jb] = ws[W_TM, jb]
            for j in range(n):
                D[b, j] = fa[n + j] - ws[W_FB, j]
                xp[n + j] = x[n + j] + eps * fa[n + j]
            law_at(te, xp, dxp, sigp, plant_kind, pp, ap, rp, ckind, cp, work, warm, False)
            for a in range(ns):
                B[a, b] = (sigp[TAU, idx[a]] - ws[W_TAU0P, a]) / eps
            for j in range(n):
                xp[n + j] = x[n + j] + eps * dx[n + j]
        for a in range(ns):
            ws[W_RHS, a] = -gamma * sig[TAU, idx[a]] - ws[W_RATE0, a]
        # the diagonal ∂τ̇_j/∂λ_j before elimination: the attraction of each sliding joint
        for a in range(ns):
            ws[W_DIAG, a] = B[a, a]
        ok = solve_small(B, ws[W_RHS], ns)
        for a in range(ns):
            lam = ws[W_RHS, a] if ok else 0.5
            j = idx[a]
            ws[W_LAM, j] = lam
            tin[j] = ws[W_TM, j] + lam * (ws[W_TP, j] - ws[W_TM, j])
            sig[U, j] = ws[W_UM, j] + lam * (ws[W_UP, j] - ws[W_UM, j])
            ws[W_G, j] = min(lam, 1.0 - lam)
            for i in range(n):
                dx[n + i] += lam * D[a, i]
        for a in range(ns):  # keep the diagonals by joint (B was eliminated)
            mats[1, 0, idx[a]] = ws[W_DIAG, a]
    for j in range(n):
        sig[TAU_IN, j] = tin[j]
        if has_est:
            if record:
                sig[F_TRUE, j] += tin[j] - sig[TAU, j]
        else:
            sig[F_HAT, j] = 0.0
            sig[F_TRUE, j] = 0.0
    return ok


@njit(cache=True, _nrt=False)
def rk4_step(t, h, x, k1, out, kb, xs, sigs, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws,
             zaxis, ws, idx, mats, xp, dxp, fa, sigp, counts):
    """out = the RK4 step of size h from (t, x) in ``mode`` (k1 = f(t, x) given)."""
    nx = x.shape[0]
    k2 = kb[0]
    k3 = kb[1]
    k4 = kb[2]
    h2 = 0.5 * h
    for i in range(nx):
        xs[i] = x[i] + h2 * k1[i]
    evaluate(t + h2, xs, k2, sigs, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis, False,
             ws, idx, mats, xp, dxp, fa, sigp, counts)
    for i in range(nx):
        xs[i] = x[i] + h2 * k2[i]
    evaluate(t + h2, xs, k3, sigs, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis, False,
             ws, idx, mats, xp, dxp, fa, sigp, counts)
    for i in range(nx):
        xs[i] = x[i] + h * k3[i]
    evaluate(t + h, xs, k4, sigs, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis, False,
             ws, idx, mats, xp, dxp, fa, sigp, counts)
    for i in range(nx):
        out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, _nrt=False)
def min_g(ws, n):
    g = ws[W_G, 0]
    for j in range(1, n):
        if ws[W_G, j] < g:
            g = ws[W_G, j]
    return g


@njit(cache=True, _nrt=False)
def decide(t, x, k1, sig, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis,
           ws, idx, mats, xp, dxp, fa, sigp, counts, gneg):
    """The new modes at an event point (t, x), for the joints flagged in ``gneg`` (their g ≤ 0),
    then k1 = f(t, x) in them (see the module's docstring for the rule)."""
    n = sig.shape[1]
    for j in range(n):
        ws[W_MODE_OLD, j] = mode[j]
    # sliding joints that leave: the side of λ
    for j in range(n):
        if gneg[j] and mode[j] == 0:
            mode[j] = 1 if ws[W_LAM, j] > 0.5 else -1
    # joints on a branch that reached τ = 0: try them as sliding, with the others as they are
    trial = False
    for j in range(n):
        if gneg[j] and ws[W_MODE_OLD, j] != 0:
            mode[j] = 0
            trial = True
    if trial:
        evaluate(t, x, k1, sig, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis, False,
                 ws, idx, mats, xp, dxp, fa, sigp, counts)
        for j in range(n):
            if gneg[j] and ws[W_MODE_OLD, j] != 0:
                lam = ws[W_LAM, j]
                b = mats[1, 0, j]
                if b < 0.0 and 0.0 <= lam <= 1.0:
                    mode[j] = 0
                elif lam > 1.0:
                    mode[j] = 1 if b < 0.0 else -1
                elif lam < 0.0:
                    mode[j] = -1 if b < 0.0 else 1
                else:  # repelling: cross in the direction of approach
                    mode[j] = -int(ws[W_MODE_OLD, j])
    evaluate(t, x, k1, sig, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis, False,
             ws, idx, mats, xp, dxp, fa, sigp, counts)


@njit(cache=True, _nrt=False)
def steps(plant_kind, pp, ap, rp, ckind, cp, dt, n_steps, stride, bound, rec_x, rec_aux, acc, x, k1, xn, k1n,
          xl, kb, xs, sig, sign, sigs, mode, work, warm, pws, ws, idx, mats, xp, dxp, fa, sigp, counts, u_prev,
          gneg, xh, k1h):
    """The time loop of :func:`integrate` on its buffers.  Returns ``(status, k)``."""
    nx = x.shape[0]
    n = sig.shape[1]
    gamma = GAMMA / dt
    zaxis = plants.z_axes(plant_kind, pp)
    # the initial modes: the sign of τ(0) (τ = 0 exactly: the + branch)
    law_at(0.0, x, k1, sig, plant_kind, pp, ap, rp, ckind, cp, work, warm, False)
    for j in range(n):
        mode[j] = -1 if sig[TAU, j] < 0.0 else 1
    evaluate(0.0, x, k1, sig, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis, True,
             ws, idx, mats, xp, dxp, fa, sigp, counts)
    i_rec = 0
    k_rec = 0
    for k in range(n_steps + 1):
        accumulate(acc, sig, u_prev, k, n_steps, dt, ap)
        for j in range(n):
            u_prev[j] = sig[U, j]
        if k == k_rec:
            for c in range(nx):
                rec_x[i_rec, c] = x[c]
            for r in range(N_AUX):
                for j in range(n):
                    rec_aux[r, i_rec, j] = sig[r, j]
            i_rec += 1
            k_rec += stride
        if k == n_steps:
            return OK, k
        t0 = k * dt
        t_end = (k + 1) * dt
        events = 0
        while True:
            H = t_end - t0
            rk4_step(t0, H, x, k1, xn, kb, xs, sigs, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm,
                     pws, zaxis, ws, idx, mats, xp, dxp, fa, sigp, counts)
            evaluate(t_end, xn, k1n, sign, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis,
                     True, ws, idx, mats, xp, dxp, fa, sigp, counts)
            g1 = min_g(ws, n)
            if g1 >= 0.0 or events >= MAX_EVENTS:
                if g1 < 0.0:
                    counts[C_UNRESOLVED] += 1
                break
            # locate the first root of min_j g_j on (0, 1] (Illinois), re-taking the partial step
            events += 1
            counts[C_EVENTS] += 1
            # g at the sub-step's start: the last evaluation there (≥ 0 up to a just-switched joint)
            lo = 0.0
            glo = 1e-300  # treated as positive
            hi = 1.0
            ghi = g1
            for c in range(nx):
                xh[c] = xn[c]
                k1h[c] = k1n[c]
            side = 0
            for _ in range(MAX_ITER):
                if hi - lo <= THETA_TOL:
                    break
                th = (lo * ghi - hi * glo) / (ghi - glo)
                if not (lo < th < hi):
                    th = 0.5 * (lo + hi)
                rk4_step(t0, th * H, x, k1, xl, kb, xs, sigs, mode, gamma, plant_kind, pp, ap, rp, ckind, cp,
                         work, warm, pws, zaxis, ws, idx, mats, xp, dxp, fa, sigp, counts)
                evaluate(t0 + th * H, xl, k1h, sigs, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm,
                         pws, zaxis, False, ws, idx, mats, xp, dxp, fa, sigp, counts)
                g = min_g(ws, n)
                if g <= 0.0:
                    hi = th
                    ghi = g
                    for c in range(nx):
                        xh[c] = xl[c]
                    if side == -1:
                        glo *= 0.5
                    side = -1
                else:
                    lo = th
                    glo = g
                    if side == 1:
                        ghi *= 0.5
                    side = 1
            # to the event point (the far end of the bracket: g ≤ 0 there)
            t_ev = t0 + hi * H
            if hi >= 1.0:
                t_ev = t_end
            evaluate(t_ev, xh, k1, sig, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis,
                     False, ws, idx, mats, xp, dxp, fa, sigp, counts)
            for j in range(n):
                gneg[j] = ws[W_G, j] <= 0.0
            for c in range(nx):
                x[c] = xh[c]
            decide(t_ev, x, k1, sig, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws, zaxis,
                   ws, idx, mats, xp, dxp, fa, sigp, counts, gneg)
            t0 = t_ev
            if t0 >= t_end:  # the event at the step's end: evaluate there as a sample
                for c in range(nx):
                    xn[c] = x[c]
                evaluate(t_end, xn, k1n, sign, mode, gamma, plant_kind, pp, ap, rp, ckind, cp, work, warm, pws,
                         zaxis, True, ws, idx, mats, xp, dxp, fa, sigp, counts)
                break
        bad = False
        for c in range(nx):
            x[c] = xn[c]
            k1[c] = k1n[c]
            if not abs(x[c]) <= bound:
                bad = True
        for r in range(N_SIG):
            for j in range(n):
                sig[r, j] = sign[r, j]
        if bad:
            return DIVERGED, k + 1
    return OK, n_steps


@njit(cache=True)
def integrate(plant_kind, pp, ap, rp, ckind, cp, x0, dt, n_steps, stride, bound, rec_x, rec_aux, acc, counts):
    """RK4 with event location at the inverse deadzone's switch over t_k = k dt, k = 0 … n_steps
    (the module's docstring).  Records and accumulates as :func:`.loop.integrate` (no actuator
    chain state); ``counts`` (:data:`N_COUNTS`): events located, sliding evaluations,
    unresolved steps, evaluations.  Returns ``(status, k, x)``."""
    nx = x0.shape[0]
    n = acc.shape[1]
    x = np.empty(nx)
    for i in range(nx):
        x[i] = x0[i]
    k1 = np.empty(nx)
    xn = np.empty(nx)
    k1n = np.empty(nx)
    xl = np.empty(nx)
    kb = np.empty((3, nx))
    xs = np.empty(nx)
    xp = np.empty(nx)
    dxp = np.empty(nx)
    fa = np.empty(nx)
    xh = np.empty(nx)
    k1h = np.empty(nx)
    sig = np.zeros((N_SIG, n))
    sign = np.zeros((N_SIG, n))
    sigs = np.zeros((N_SIG, n))
    sigp = np.zeros((N_SIG, n))
    mode = np.zeros(n, dtype=np.int64)
    gneg = np.zeros(n, dtype=np.bool_)
    idx = np.zeros(n, dtype=np.int64)
    ws = np.zeros((N_WS, n))
    mats = np.zeros((2, n, n))
    u_prev = np.zeros(n)
    work = np.zeros(controllers.work_size(ckind, plant_kind, pp, cp))
    warm = np.zeros(warm_size(ckind, cp, n))
    pws = np.zeros(plants.work_size(plant_kind, pp))
    acc[:, :] = 0.0
    counts[:] = 0
    status, k = steps(plant_kind, pp, ap, rp, ckind, cp, dt, n_steps, stride, bound, rec_x, rec_aux, acc, x, k1,
                      xn, k1n, xl, kb, xs, sig, sign, sigs, mode, work, warm, pws, ws, idx, mats, xp, dxp, fa,
                      sigp, counts, u_prev, gneg, xh, k1h)
    return status, min(k, n_steps), x.copy()
