"""Sampled-data control: the same control law (:func:`controllers.law`, no second
copy) evaluated only at the sample instants t_s = s T_s, its torque held (ZOH).

At t_s, from the sensor reading (q_m, q̇_m) (:mod:`.sensors`) and the reference at
t_s, the law gives τ_s, held over [t_s, t_s + T_s), and the derivative of its states
x_c.  The states advance over the period by one classical RK4 step of length T_s on
ẋ_c = g(x_c; q_m, q̇_m, q_d(t_s), …) with the measurement and the reference held —
exact where g does not depend on x_c (the PID integrator gets x_c += T_s e_s) and
fourth order in T_s for the adaptive and neural laws.  The states are piecewise
constant (x_c,s on [t_s, t_{s+1}); their derivative in the fine loop is 0), and the
plant is integrated with the fine step dt in between.  There is no computation
delay: τ_s acts from t_s on (a delay can be added with ``actuator.chain = ["delay"]``).
"""

from __future__ import annotations

from numba import njit

from . import controllers, plants, references
from .sensors import (HS_AT, M, NXC, S_COUNT, S_HAS_EST, T_S, V_E, V_EDOT, V_FHAT, V_FHAT_S,
                      V_FRIGID, V_FRIGID_S, V_QDDDES, V_QDDES, V_QDES, V_QDM, V_QM, V_R, V_TAU,
                      V_TAU_S, N_VECTORS, S_VECTORS, DELAY, measure, vec)


@njit(cache=True)
def period_steps(sp):
    """T_s / dt, or 0 for a continuous controller."""
    return int(sp[M])


@njit(cache=True)
def sample(s, t, x, plant_kind, pp, rp, ckind, cp, sp, hs, work, warm):
    """Controller sample s at time t = s T_s: advance x_c over the last period, then
    measure, evaluate the law and hold its torque.

    The controller states are piecewise constant, x_c(t) = x_c,s on [t_s, t_{s+1}):
    the RK4 step from x_c,s−1 to x_c,s (with the measurement and reference of sample
    s − 1, kept in ``hs``) is taken here, at t_s, before the law is evaluated on
    x_c,s.  ``x`` is the closed-loop state; its part ``x[2n:]`` is updated in place.
    ``work`` is the loop's scratch (the law gets ``work[n:]``, as in the loop).
    """
    n = plants.n_joints(plant_kind)
    nxc = int(sp[NXC])
    xc = x[2 * n:2 * n + nxc]
    o = int(sp[HS_AT]) + S_VECTORS + N_VECTORS * n + (int(sp[DELAY]) + 1) * 2 * n
    k1 = hs[o:o + nxc]
    qm = vec(sp, hs, V_QM, n)
    qdm = vec(sp, hs, V_QDM, n)
    q_des = vec(sp, hs, V_QDES, n)
    qd_des = vec(sp, hs, V_QDDES, n)
    qdd_des = vec(sp, hs, V_QDDDES, n)
    e = vec(sp, hs, V_E, n)
    e_dot = vec(sp, hs, V_EDOT, n)
    r = vec(sp, hs, V_R, n)
    if s > 0 and nxc > 0:
        advance(t - sp[T_S], xc, k1, hs[o + nxc:o + 5 * nxc], plant_kind, pp, ckind, cp, sp, hs,
                qm, qdm, q_des, qd_des, qdd_des, e, e_dot, r, work, warm)
    measure(sp, hs, s, x[0:n], x[n:2 * n], qm, qdm)
    references.evaluate(rp, t, n, q_des, qd_des, qdd_des)
    for j in range(n):
        e[j] = qm[j] - q_des[j]
        e_dot[j] = qdm[j] - qd_des[j]
    has_est = controllers.law(ckind, plant_kind, pp, cp, t, qm, qdm, q_des, qd_des, qdd_des,
                              e, e_dot, r, xc, k1, vec(sp, hs, V_TAU, n), vec(sp, hs, V_FHAT, n),
                              vec(sp, hs, V_FRIGID, n), work[n:], warm)
    hs[int(sp[HS_AT]) + S_HAS_EST] = 1.0 if has_est else 0.0
    hs[int(sp[HS_AT]) + S_COUNT] = s + 1


@njit(cache=True)
def advance(t, xc, k1, scratch, plant_kind, pp, ckind, cp, sp, hs, qm, qdm, q_des, qd_des, qdd_des,
            e, e_dot, r, work, warm):
    """x_c ← x_c + T_s/6 (k1 + 2 k2 + 2 k3 + k4): classical RK4 over one period on
    ẋ_c = g(x_c; held measurement and reference), k1 = g(x_c) from the law's own call."""
    n = qm.shape[0]
    nxc = xc.shape[0]
    Ts = sp[T_S]
    k2 = scratch[0:nxc]
    k3 = scratch[nxc:2 * nxc]
    k4 = scratch[2 * nxc:3 * nxc]
    xs = scratch[3 * nxc:4 * nxc]
    tau_s = vec(sp, hs, V_TAU_S, n)
    f_hat_s = vec(sp, hs, V_FHAT_S, n)
    f_rigid_s = vec(sp, hs, V_FRIGID_S, n)
    for i in range(nxc):
        xs[i] = xc[i] + 0.5 * Ts * k1[i]
    controllers.law(ckind, plant_kind, pp, cp, t, qm, qdm, q_des, qd_des, qdd_des,
                    e, e_dot, r, xs, k2, tau_s, f_hat_s, f_rigid_s, work[n:], warm)
    for i in range(nxc):
        xs[i] = xc[i] + 0.5 * Ts * k2[i]
    controllers.law(ckind, plant_kind, pp, cp, t, qm, qdm, q_des, qd_des, qdd_des,
                    e, e_dot, r, xs, k3, tau_s, f_hat_s, f_rigid_s, work[n:], warm)
    for i in range(nxc):
        xs[i] = xc[i] + Ts * k3[i]
    controllers.law(ckind, plant_kind, pp, cp, t, qm, qdm, q_des, qd_des, qdd_des,
                    e, e_dot, r, xs, k4, tau_s, f_hat_s, f_rigid_s, work[n:], warm)
    for i in range(nxc):
        xc[i] += Ts / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def held(cp, sp, hs, e, e_dot, r, dxc, tau, f_hat, f_rigid):
    """Between samples: the held τ_s (and f̂_s), ẋ_c = 0, and r = ė + α e of the true
    error for the record.  Returns whether the law has an estimate."""
    n = e.shape[0]
    alpha = cp[0]
    t_h = vec(sp, hs, V_TAU, n)
    fh = vec(sp, hs, V_FHAT, n)
    fr = vec(sp, hs, V_FRIGID, n)
    for j in range(n):
        r[j] = e_dot[j] + alpha * e[j]
        tau[j] = t_h[j]
        f_hat[j] = fh[j]
        f_rigid[j] = fr[j]
    for i in range(dxc.shape[0]):
        dxc[i] = 0.0
    return hs[int(sp[HS_AT]) + S_HAS_EST] != 0.0
