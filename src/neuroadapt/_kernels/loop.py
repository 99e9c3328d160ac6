"""The closed loop: one right-hand side over the full state and its fixed-step RK4.

State ``x = [q (n), q̇ (n), controller states]``.  Every evaluation of the right-hand
side also writes the signals of that instant into ``aux`` (shape ``(N_AUX, n)``,
rows below), so recording costs nothing: a recorded sample is the first RK4 stage.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from . import actuators, controllers, plants, references, sampled, sensors

Q_DES, QD_DES, QDD_DES, E, R, TAU, U, TAU_IN, F_HAT, F_TRUE, D_PLUS, D_MINUS = range(12)
N_AUX = 12

# Accumulated metrics, rows of ``acc`` (shape (N_ACC, n)), over every step t_k = k dt,
# k = 0 … N.  Integrals by the trapezoidal rule; "raw" are the plain sample sums.
(ISE, IAE, ITAE, RAW_SE, RAW_AE, RAW_TAE, SUM_TAU2, MAX_TAU, INT_TAU2, TV_U,
 SUM_EST2, SUM_R2, MAX_E) = range(13)
N_ACC = 13

OK = 0
DIVERGED = 1


@njit(cache=True)
def work_size(ckind, plant_kind, cp):
    n = plants.n_joints(plant_kind)
    L = int(cp[1]) if ckind == controllers.SLNN or ckind == controllers.MLNN else 0
    # the MLNN's spectral norm needs 2 L² + L more (Gram matrix, LU, vector)
    return controllers.SCRATCH + 4 * (1 + 5 * n) + 4 * 7 * n + 8 * (L + 2) + 2 * L * L + L


@njit(cache=True)
def warm_size(ckind, cp, n):
    """Length of the ``warm`` array: the MLNN's top singular vectors of V̂ and Ŵ."""
    return int(cp[1]) + n + 2 if ckind == controllers.MLNN else 4


@njit(cache=True)
def rhs(t, x, dx, aux, plant_kind, pp, ap, rp, ckind, cp, work, warm, sp, hs, commit):
    """ẋ = f(t, x) of the closed loop; returns True if the law has an estimate f̂.

    ``sp`` / ``hs``: sampled-data parameters and the hardware state (actuator chain,
    sampled controller; :mod:`.sensors`, :mod:`.sampled`).  A sampled controller's
    torque is the one held since its last sample (ẋ_c = 0 here).  ``commit``: this
    is the step's first stage, which advances the actuator chain's discrete states.
    """
    n = plants.n_joints(plant_kind)
    q = x[0:n]
    qd = x[n:2 * n]
    references.evaluate(rp, t, n, aux[Q_DES], aux[QD_DES], aux[QDD_DES])
    e = aux[E]
    r = aux[R]
    e_dot = work[0:n]
    for j in range(n):
        e[j] = q[j] - aux[Q_DES, j]
        e_dot[j] = qd[j] - aux[QD_DES, j]
    if sampled.period_steps(sp) > 0:
        has_est = sampled.held(cp, sp, hs, e, e_dot, r, dx[2 * n:], aux[TAU], aux[F_HAT], aux[F_TRUE])
    else:
        has_est = controllers.law(
            ckind, plant_kind, pp, cp, t, q, qd, aux[Q_DES], aux[QD_DES], aux[QDD_DES],
            e, e_dot, r, x[2 * n:], dx[2 * n:], aux[TAU], aux[F_HAT], aux[F_TRUE],
            work[n:], warm)
    actuators.apply_step(ap, t, aux[TAU], aux[U], aux[TAU_IN], aux[D_PLUS], aux[D_MINUS], hs, commit)
    plants.forward_dynamics(plant_kind, pp, q, qd, aux[TAU_IN], dx[n:2 * n])
    for j in range(n):
        dx[j] = qd[j]
        if has_est:
            # the true f of M ṙ = f + τ − C r: rigid-body part plus the deadzone residual
            aux[F_TRUE, j] += aux[TAU_IN, j] - aux[TAU, j]
        else:
            aux[F_HAT, j] = 0.0
            aux[F_TRUE, j] = 0.0
    return has_est


@njit(cache=True)
def accumulate(acc, aux, aux_prev, k, n_steps, dt):
    """Add sample k (time k dt) to the metric accumulators."""
    t = k * dt
    w = 0.5 * dt if (k == 0 or k == n_steps) else dt
    for j in range(aux.shape[1]):
        e = aux[E, j]
        ae = abs(e)
        tau = aux[TAU, j]
        acc[ISE, j] += w * e * e
        acc[IAE, j] += w * ae
        acc[ITAE, j] += w * t * ae
        acc[RAW_SE, j] += e * e
        acc[RAW_AE, j] += ae
        acc[RAW_TAE, j] += t * ae
        acc[SUM_TAU2, j] += tau * tau
        if abs(tau) > acc[MAX_TAU, j]:
            acc[MAX_TAU, j] = abs(tau)
        acc[INT_TAU2, j] += w * tau * tau
        if k > 0:
            acc[TV_U, j] += abs(aux[U, j] - aux_prev[U, j])
        d = aux[F_HAT, j] - aux[F_TRUE, j]
        acc[SUM_EST2, j] += d * d
        acc[SUM_R2, j] += aux[R, j] * aux[R, j]
        if ae > acc[MAX_E, j]:
            acc[MAX_E, j] = ae


@njit(cache=True)
def integrate(plant_kind, pp, ap, rp, ckind, cp, x0, dt, n_steps, stride, bound,
              rec_x, rec_aux, acc, sp, hs):
    """Classical RK4 with step dt over t_k = k dt, k = 0 … n_steps.

    Samples k = 0, stride, 2 stride, … go into ``rec_x`` / ``rec_aux``; every step
    goes into ``acc``.  Stops at the first step whose state is non-finite or has an
    entry beyond ``bound`` in magnitude.  Returns ``(status, k, x)`` with the step
    reached and the state there (the offending one if diverged).

    ``sp`` / ``hs`` (see :func:`rhs`): with a sampled controller (period m steps) the
    controller is sampled at every k with k mod m = 0, before the step's first stage;
    ``hs`` is updated in place (pass a fresh copy per run).
    """
    nx = x0.shape[0]
    n = plants.n_joints(plant_kind)
    x = x0.copy()
    xs = np.empty(nx)
    k1 = np.empty(nx)
    k2 = np.empty(nx)
    k3 = np.empty(nx)
    k4 = np.empty(nx)
    aux = np.zeros((N_AUX, n))
    aux_s = np.zeros((N_AUX, n))
    aux_prev = np.zeros((N_AUX, n))
    work = np.zeros(work_size(ckind, plant_kind, cp))
    warm = np.zeros(warm_size(ckind, cp, n))
    acc[:, :] = 0.0
    h2 = 0.5 * dt
    m = sampled.period_steps(sp)
    for k in range(n_steps + 1):
        t = k * dt
        if m > 0 and k % m == 0:
            sampled.sample(k // m, t, x, plant_kind, pp, rp, ckind, cp, sp, hs, work, warm)
        rhs(t, x, k1, aux, plant_kind, pp, ap, rp, ckind, cp, work, warm, sp, hs, True)
        accumulate(acc, aux, aux_prev, k, n_steps, dt)
        aux_prev[:, :] = aux
        if k % stride == 0:
            i = k // stride
            rec_x[i, :] = x
            rec_aux[i, :, :] = aux
        if k == n_steps:
            break
        for i in range(nx):
            xs[i] = x[i] + h2 * k1[i]
        rhs(t + h2, xs, k2, aux_s, plant_kind, pp, ap, rp, ckind, cp, work, warm, sp, hs, False)
        for i in range(nx):
            xs[i] = x[i] + h2 * k2[i]
        rhs(t + h2, xs, k3, aux_s, plant_kind, pp, ap, rp, ckind, cp, work, warm, sp, hs, False)
        for i in range(nx):
            xs[i] = x[i] + dt * k3[i]
        rhs(t + dt, xs, k4, aux_s, plant_kind, pp, ap, rp, ckind, cp, work, warm, sp, hs, False)
        bad = False
        for i in range(nx):
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            if not abs(x[i]) <= bound:
                bad = True
        if bad:
            return DIVERGED, k + 1, x
    return OK, n_steps, x


@njit(cache=True)
def rhs_only(t, x, plant_kind, pp, ap, rp, ckind, cp, warm):
    """ẋ and the signals at (t, x): the same right-hand side, for scipy's solvers."""
    n = plants.n_joints(plant_kind)
    dx = np.empty(x.shape[0])
    aux = np.zeros((N_AUX, n))
    work = np.zeros(work_size(ckind, plant_kind, cp))
    # continuous controller, stateless chain (solve_ivp has no fixed grid to step on)
    sp = np.zeros(sensors.NOISE)
    hs = np.zeros(actuators.chain_state_size(ap, n))
    rhs(t, x, dx, aux, plant_kind, pp, ap, rp, ckind, cp, work, warm, sp, hs, False)
    return dx, aux


@njit(cache=True, parallel=True)
def integrate_batch(plant_kind, PP, AP, RP, ckind, CP, X0, dt, n_steps, bound,
                    status, k_end, X_end, ACC, SP, HS):
    """Many scenarios of one structure in one call, spread over the cores (``prange``).

    Row ``b`` of every argument is scenario ``b``, stored scenario-major: each thread
    integrates whole scenarios, reading and writing only its own contiguous rows, so
    there is no sharing between threads and the inner loops over one scenario's states
    stay unit-stride.  Each scenario runs the very same :func:`integrate` as a single
    run (recording only sample 0), hence its accumulators ``ACC[b]`` and final state are
    bit-identical to a single run; a diverging scenario stops on its own (``status[b]``,
    ``k_end[b]``, ``X_end[b]``) without affecting the others.

    Parameter rows may be zero-padded beyond each scenario's own layout length.
    ``dt``, ``n_steps`` and ``bound`` are per-scenario arrays.
    """
    B = X0.shape[0]
    nx = X0.shape[1]
    n = ACC.shape[2]
    for b in prange(B):
        rec_x = np.empty((1, nx))
        rec_aux = np.empty((1, N_AUX, n))
        st, k, x = integrate(plant_kind, PP[b], AP[b], RP[b], ckind, CP[b], X0[b], dt[b],
                             n_steps[b], n_steps[b] + 1, bound[b], rec_x, rec_aux, ACC[b], SP[b], HS[b])
        status[b] = st
        k_end[b] = k
        X_end[b, :] = x
