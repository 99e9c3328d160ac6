"""The closed loop: one right-hand side over the full state and its fixed-step RK4.

State ``x = [q (n), q̇ (n), controller states]``.  Every evaluation of the right-hand
side also writes the signals of that instant into the signal array ``sig`` (shape
``(N_SIG, n)``, rows in :mod:`.signals`), so recording costs nothing: a recorded sample
is the first RK4 stage (its first ``N_AUX`` rows).

The signals that depend on time only — the reference and the deadzone widths — are
evaluated once per distinct stage time (t_k + h/2 serves stages 2 and 3, and t_{k+1}
serves stage 4 and the next step's stage 1), by :func:`time_signals`, before the
right-hand side runs.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from . import actuators, controllers, plants, predictor, references, sampled, sensors
from .controllers import warm_size  # noqa: F401 (re-exported)
# the signal rows, also for the recorded signals of neuroadapt.simulation.simulate
from .signals import (D_MINUS, D_PLUS, E, E_DOT, E_DOT_S, E_S, F_HAT, F_TRUE, N_SIG, Q_DES, Q_M,  # noqa: F401
                      QD_DES, QD_M, QDD_DES, R, TAU, TAU_IN, U)

#: The recorded rows of ``sig`` (Q_DES … D_MINUS).
N_AUX = 12

# Accumulated metrics, rows of ``acc`` (shape (N_ACC, n)), over every step t_k = k dt,
# k = 0 … N.  Integrals by the trapezoidal rule; "raw" are the plain sample sums.
# SUM_TAU_IN2: Σ τ_in² (the torque at the joint); SAT_STEPS: the steps in which the
# command |u| exceeds the limit of the chain's first saturation element.
(ISE, IAE, ITAE, RAW_SE, RAW_AE, RAW_TAE, SUM_TAU2, MAX_TAU, INT_TAU2, TV_U,
 SUM_EST2, SUM_R2, MAX_E, SUM_TAU_IN2, SAT_STEPS) = range(15)
N_ACC = 15

OK = 0
DIVERGED = 1


@njit(cache=True, _nrt=False)
def time_signals(rp, ap, t, n, sig):
    """The reference q_d, q̇_d, q̈_d and the deadzone widths d⁺, d⁻ at t into ``sig``."""
    references.into(rp, t, n, sig, Q_DES)
    actuators.widths_into(ap, t, n, sig, D_PLUS, D_MINUS)


@njit(cache=True, _nrt=False)
def copy_time_signals(src, dst):
    for j in range(src.shape[1]):
        dst[Q_DES, j] = src[Q_DES, j]
        dst[QD_DES, j] = src[QD_DES, j]
        dst[QDD_DES, j] = src[QDD_DES, j]
        dst[D_PLUS, j] = src[D_PLUS, j]
        dst[D_MINUS, j] = src[D_MINUS, j]


@njit(cache=True, _nrt=False, inline='always')
def rhs(t, x, dx, sig, plant_kind, pp, ap, rp, ckind, cp, work, warm, sp, hs, pws, commit, record, zaxis, held=False):
    """ẋ = f(t, x) of the closed loop; returns True if the law has an estimate f̂.

    ``sig`` must hold the time signals at t (:func:`time_signals`); the rest of the
    signals of this instant are written into it.  ``sp`` / ``hs``: sampled-data
    parameters and the hardware state (actuator chain, sampled controller;
    :mod:`.sensors`, :mod:`.sampled`).  A sampled controller's torque is the one held
    since its last sample (ẋ_c = 0 here).  ``commit``: this is the step's first stage,
    which advances the actuator chain's discrete states.  ``record``: the signals are
    kept, so the record-only ones (the true f) are computed too.  ``pws``: the plant's
    work array (:func:`.plants.work_size`); ``zaxis``: :func:`.plants.z_axes` of the plant
    (checked once per run).  n, the number of joints, is ``sig.shape[1]``.
    ``held``: τ, u and τ_in in ``sig`` are this instant's already (a law of t alone,
    evaluated at this t by the previous stage), so the law and the actuator are skipped;
    ``held == 2``: only τ is (the previous step's last stage, at the same t), so the law
    is skipped and the actuator runs (it commits its step on the first stage).

    A law that uses the plant's own M(q) and b(q, q̇) or link rotations
    (:func:`.controllers.on_plant`: computed torque on a chain, the adaptive law on a
    z-axis chain) gets them under ideal sensing (a continuous controller,
    no predictor: the law's (q, q̇) is x's): the forward dynamics is split around the law
    and the actuator, :func:`.plants.form_into` before and :func:`.plants.solve_into`
    after, so M and b are formed once for both.
    """
    n = sig.shape[1]
    for j in range(n):
        sig[Q_M, j] = x[j]
        sig[QD_M, j] = x[n + j]
        sig[E, j] = x[j] - sig[Q_DES, j]
        sig[E_DOT, j] = x[n + j] - sig[QD_DES, j]
    c2, s2 = plants.trig(plant_kind, x[n - 1])
    # the error the actuator's compensators adapt on: the one the law sees
    e_row, ed_row = E, E_DOT
    formed = False  # the plant's M and b are in pws already (formed for the law)
    if held:  # the law is skipped; r (5.2) is of this state, as the law would write it
        has_est = False
        alpha = cp[0]
        for j in range(n):
            sig[R, j] = sig[E_DOT, j] + alpha * sig[E, j]
    elif sampled.period_steps(sp) > 0:
        has_est = sampled.held(cp, sp, hs, sig, dx, 2 * n)
        e_row, ed_row = E_S, E_DOT_S
    else:
        # a delay predictor feeds the law x̂(t + τ̂_d) (:mod:`.predictor`)
        pi = predictor.find(ap)
        if pi < 0 and controllers.on_plant(ckind, plant_kind, cp, zaxis):
            # ideal sensing (continuous, no predictor): the law's (q, q̇) is the plant's,
            # so it takes the plant's M and b (or link rotations), formed here for the
            # forward dynamics too
            plants.form_into(plant_kind, pp, x, n, pws, zaxis)
            formed = True
            has_est = controllers.law_on_plant(ckind, pp, cp, sig, x, 2 * n, dx, 2 * n, work, pws, record)
        else:
            if pi >= 0:
                c2, s2 = predictor.before_law(plant_kind, pp, ap, rp, pi, t, sig, hs, pws)
            has_est = controllers.law(ckind, plant_kind, pp, cp, t, sig, c2, s2, x, 2 * n, dx, 2 * n,
                                      work, warm, record)
            if pi >= 0:
                predictor.after_law(ap, pi, cp[0], sig, hs)
                c2, s2 = plants.trig(plant_kind, x[n - 1])
    if not held or held == 2:
        actuators.apply_rows(ap, sig, TAU, e_row, ed_row, U, TAU_IN, D_PLUS, D_MINUS, hs, commit)
    if formed:
        plants.solve_into(plant_kind, pp, sig[TAU_IN], pws, dx)
    else:
        plants.accel_into(plant_kind, pp, c2, s2, x, sig[TAU_IN], pws, dx, zaxis)
    for j in range(n):
        dx[j] = x[n + j]
        if has_est:
            if record:
                # the true f of M ṙ = f + τ − C r: rigid-body part plus the deadzone residual
                sig[F_TRUE, j] += sig[TAU_IN, j] - sig[TAU, j]
        else:
            sig[F_HAT, j] = 0.0
            sig[F_TRUE, j] = 0.0
    return has_est


@njit(cache=True, _nrt=False)
def accumulate(acc, aux, u_prev, k, n_steps, dt, ap):
    """Add sample k (time k dt; signals ``aux``, previous command ``u_prev``) to the
    metric accumulators (``ap``: the actuator, for its saturation limit)."""
    t = k * dt
    w = 0.5 * dt if (k == 0 or k == n_steps) else dt
    n = u_prev.shape[0]
    for j in range(n):
        tau_in = aux[TAU_IN, j]
        acc[SUM_TAU_IN2, j] += tau_in * tau_in
        u_max = actuators.saturation_limit(ap, j, n)
        if u_max > 0.0 and abs(aux[U, j]) > u_max:
            acc[SAT_STEPS, j] += 1.0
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
            acc[TV_U, j] += abs(aux[U, j] - u_prev[j])
        d = aux[F_HAT, j] - aux[F_TRUE, j]
        acc[SUM_EST2, j] += d * d
        acc[SUM_R2, j] += aux[R, j] * aux[R, j]
        if ae > acc[MAX_E, j]:
            acc[MAX_E, j] = ae


@njit(cache=True)
def integrate(plant_kind, pp, ap, rp, ckind, cp, x0, dt, n_steps, stride, bound,
              rec_x, rec_aux, acc, sp, hs, rec_hs):
    """Classical RK4 with step dt over t_k = k dt, k = 0 … n_steps.

    Samples k = 0, stride, 2 stride, … go into ``rec_x[i]`` and ``rec_aux[:, i]``
    (shape ``(N_AUX, n_rec, n)``: the first ``N_AUX`` signal rows, each signal
    contiguous) and the actuator's compensator estimates ``hs[1:1 + R]`` into
    ``rec_hs[i]`` (shape ``(n_rec, R)``, R = 0 without one); every step goes into
    ``acc``.  Stops at the first step whose
    state is non-finite or has an entry beyond ``bound`` in magnitude.  Returns
    ``(status, k, x)`` with the step reached and the state there (the offending one if
    diverged).

    ``sp`` / ``hs`` (see :func:`rhs`): with a sampled controller (period m steps) the
    controller is sampled at every k with k mod m = 0, before the step's first stage;
    ``hs`` is updated in place (pass a fresh copy per run).

    This function owns the buffers (it allocates, so it keeps numba's reference
    counting); the steps run in :func:`steps`, without it, one call per sample period
    (one call in all for a continuous controller).
    """
    nx = x0.shape[0]
    n = acc.shape[1]
    xb = np.empty(2 * nx)  # the state x, then the stage state
    for i in range(nx):  # not xb[:nx] = x0: a slice assignment compiles numba's shape-error message
        xb[i] = x0[i]
    kb = np.empty(4 * nx)  # k1 … k4
    # the signals at t_k (stage 1: the recorded ones), t_k + h/2 (stages 2, 3), t_{k+1}
    sigs = np.zeros((3, N_SIG, n))
    u_prev = np.zeros(n)
    work = np.zeros(controllers.work_size(ckind, plant_kind, pp, cp))
    warm = np.zeros(warm_size(ckind, cp, n))
    pws = np.zeros(plants.work_size(plant_kind, pp))
    acc[:, :] = 0.0
    m = sampled.period_steps(sp)
    time_signals(rp, ap, 0.0, n, sigs[0])
    # int(0), not 0: a literal is typed Literal[int](0), so steps() would be compiled twice
    # (for that type, then for the int64 k it returns)
    k = int(0)
    status = OK
    while k <= n_steps:
        if m > 0:
            sampled.sample(k // m, k * dt, xb[:nx], plant_kind, pp, rp, ckind, cp, sp, hs, work, warm)
        last = n_steps if m == 0 else min(k + m - 1, n_steps)
        status, k = steps(k, last, plant_kind, pp, ap, rp, ckind, cp, dt, n_steps, stride, bound,
                          rec_x, rec_aux, acc, sp, hs, xb, kb, sigs, u_prev, work, warm, pws, rec_hs)
        if status != OK:
            break
    return status, min(k, n_steps), xb[:nx].copy()


@njit(cache=True, _nrt=False)
def steps(k_first, k_last, plant_kind, pp, ap, rp, ckind, cp, dt, n_steps, stride, bound,
          rec_x, rec_aux, acc, sp, hs, xb, kb, sigs, u_prev, work, warm, pws, rec_hs):
    """Steps k = k_first … k_last of :func:`integrate` on its buffers (``xb``: x, stage
    state; ``kb``: k1 … k4; ``sigs``: the signals at t_k, t_k + h/2, t_{k+1}, the first
    holding those at t_{k_first}).  Returns ``(status, k)``: the next step, or the step
    reached when diverged.

    The four stages go through one call site of the right-hand side, inlined here: a
    call passes every array as a struct of several words, which cost as much as a
    small law (PID and adaptive are ≈ 15 % faster per evaluation this way), while four
    inlined copies would crowd the instruction cache and lengthen the cold compile.
    """
    nx = rec_x.shape[1]
    n = sigs.shape[2]
    x = xb[0:nx]
    xs = xb[nx:2 * nx]
    sig = sigs[0]
    sig_h = sigs[1]
    sig_e = sigs[2]
    k1 = kb[0:nx]
    k2 = kb[nx:2 * nx]
    k3 = kb[2 * nx:3 * nx]
    k4 = kb[3 * nx:4 * nx]
    h2 = 0.5 * dt
    # a law of t alone (the open-loop torque source, continuous): it reads no reference
    # and its stage-3 τ, u, τ_in are stage 2's (same t; the actuator's discrete states
    # only change on the first stage), so t + h/2 needs the widths only and stage 3
    # skips the law and the actuator; the first stage of step k + 1 takes τ from the
    # last stage of step k (both at t_{k+1}) and runs only the actuator (held = 2)
    time_only = ckind == controllers.OPEN_LOOP and sampled.period_steps(sp) == 0
    zaxis = plants.z_axes(plant_kind, pp)  # the chain's fast kernels apply (once per call)
    i_rec = (k_first + stride - 1) // stride  # the next recorded sample, at step k_rec
    k_rec = i_rec * stride
    for k in range(k_first, k_last + 1):
        t = k * dt
        t_next = (k + 1) * dt
        for stage in range(4):
            if stage == 0:
                ts = t
                xin = x
                kout = k1
                sg = sig
            elif stage == 1:
                if time_only:
                    actuators.widths_into(ap, t + h2, n, sig_h, D_PLUS, D_MINUS)
                else:
                    time_signals(rp, ap, t + h2, n, sig_h)
                time_signals(rp, ap, t_next, n, sig_e)
                for i in range(nx):
                    xs[i] = x[i] + h2 * k1[i]
                ts = t + h2
                xin = xs
                kout = k2
                sg = sig_h
            elif stage == 2:
                for i in range(nx):
                    xs[i] = x[i] + h2 * k2[i]
                kout = k3
            else:
                for i in range(nx):
                    xs[i] = x[i] + dt * k3[i]
                ts = t_next
                kout = k4
                sg = sig_e
            # the first stage commits the actuator chain's step and is recorded
            first = stage == 0
            held = 0
            if time_only:
                if stage == 2:
                    held = 1
                elif first and k > k_first:
                    held = 2
            rhs(ts, xin, kout, sg, plant_kind, pp, ap, rp, ckind, cp, work, warm, sp, hs, pws, first, first, zaxis,
                held)
            if first:
                accumulate(acc, sig, u_prev, k, n_steps, dt, ap)
                for j in range(n):
                    u_prev[j] = sig[U, j]
                if k == k_rec:
                    for c in range(nx):
                        rec_x[i_rec, c] = x[c]
                    for r in range(N_AUX):
                        for j in range(n):
                            rec_aux[r, i_rec, j] = sig[r, j]
                    for c in range(rec_hs.shape[1]):
                        rec_hs[i_rec, c] = hs[1 + c]
                    i_rec += 1
                    k_rec += stride
                if k == n_steps:
                    return OK, k + 1
        copy_time_signals(sig_e, sig)
        if time_only:
            for j in range(n):
                sig[TAU, j] = sig_e[TAU, j]
        bad = False
        for i in range(nx):
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            if not abs(x[i]) <= bound:
                bad = True
        if bad:
            return DIVERGED, k + 1
    return OK, k_last + 1


@njit(cache=True, _nrt=False)
def estimate_error(X, off, theta, out):
    """out[i] = ‖X[i, off:off + p] − θ‖ for every recorded row i (p = len(θ))."""
    p = theta.shape[0]
    for i in range(X.shape[0]):
        s = 0.0
        for c in range(p):
            d = X[i, off + c] - theta[c]
            s += d * d
        out[i] = np.sqrt(s)


@njit(cache=True)
def rhs_only(t, x, plant_kind, pp, ap, rp, ckind, cp, warm):
    """ẋ and the signals ``sig`` at (t, x): the same right-hand side, for scipy's solvers."""
    n = plants.n_joints(plant_kind, pp)
    dx = np.empty(x.shape[0])
    sig = np.zeros((N_SIG, n))
    work = np.zeros(controllers.work_size(ckind, plant_kind, pp, cp))
    pws = np.zeros(plants.work_size(plant_kind, pp))
    # continuous controller, stateless chain (solve_ivp has no fixed grid to step on)
    sp = np.zeros(sensors.NOISE)
    hs = np.zeros(actuators.chain_state_size(ap, n))
    time_signals(rp, ap, t, n, sig)
    rhs(t, x, dx, sig, plant_kind, pp, ap, rp, ckind, cp, work, warm, sp, hs, pws, False, True,
        plants.z_axes(plant_kind, pp))
    return dx, sig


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
        rec_aux = np.empty((N_AUX, 1, n))
        rec_hs = np.empty((1, 0))
        st, k, x = integrate(plant_kind, PP[b], AP[b], RP[b], ckind, CP[b], X0[b], dt[b],
                             n_steps[b], n_steps[b] + 1, bound[b], rec_x, rec_aux, ACC[b], SP[b], HS[b],
                             rec_hs)
        status[b] = st
        k_end[b] = k
        X_end[b, :] = x
