"""The sample loop of a controller written in Python (``controller.kind = "python"``).

A Python loop over the samples s = 0, 1, … of the controller period T_s = m dt.  At
t_s = s T_s:

1. the sensors read the true state, exactly as for a built-in sampled law
   (:func:`neuroadapt._kernels.sensors.measure`: noise, quantisation, velocity
   estimate, delay);
2. the user's function gives τ_s from (t_s, q_m, q̇_m, q_d(t_s), q̇_d(t_s), q̈_d(t_s),
   state); τ_s is checked (n finite numbers) and written into the held-torque slot of
   the hardware state ``hs``;
3. the compiled :func:`neuroadapt._kernels.loop.steps` integrates the m fine RK4 steps
   of the period with τ_s held (the sampled path of the right-hand side,
   :func:`neuroadapt._kernels.sampled.held`) through the actuator chain, recording and
   accumulating the metrics as a compiled run does.

The buffers (state, stages, signals, accumulators, recording, actuator and sensor state)
are those of :func:`neuroadapt._kernels.loop.integrate`, carried across the calls, so
the fine steps are the very ones of a built-in sampled law: the Python law computing
PID equals the built-in sampled ``pid`` (tests/test_python_law.py).  The reference at
t_s is the one the steps computed for their last step's end (``sigs[0]``).  The cost
beyond the compiled loop is one call of the user's function and one of ``steps`` per
sample (docs/performance.md).
"""

from __future__ import annotations

import numpy as np

from .._kernels import loop as _l
from .._kernels import plants as _kp
from .._kernels import sensors as _ks
from ..definitions.actuators import recorded_size
from .._kernels import special as _special
from ..definitions.laws.python import Call, user_traceback
from ..errors import UserCodeError
from . import metrics as _metrics


def _torque(out, n: int, call: Call, t: float, state):
    """(τ, state) from the function's return ``out`` (τ, or a pair (τ, new_state) whose
    first item is a sequence); UserCodeError if τ is not n finite numbers."""
    if isinstance(out, tuple) and len(out) == 2 and np.ndim(out[0]) == 1:
        out, state = out
    try:
        tau = np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        tau = None
    if tau is None or tau.shape != (n,) or not np.isfinite(tau).all():
        what = (f"{type(out).__name__} {_short(out)}" if tau is None or tau.ndim == 0 else
                f"shape {tau.shape}" if tau.shape != (n,) else f"non-finite τ = {np.array2string(tau, precision=4)}")
        raise UserCodeError(f"controller.callable {call.name!r} returned {what} at t = {t:.6g} s; it must return "
                            f"τ, {n} finite numbers (one per joint) [N m], or a pair (τ, new_state)")
    return tau, state


def _short(x) -> str:
    text = repr(x)
    return text if len(text) <= 60 else text[:57] + "..."


def run(s, a, diverged, saturates: bool, every: int | None = None):
    """Simulate scenario ``s`` (assembled as ``a``, ``a.call`` its :class:`Call`) with the
    RK4 of :func:`neuroadapt.simulation.simulate.simulate`; returns (t, rec_x, rec_aux, metrics, x_T,
    rec_hs) as its compiled path does (x_T: the state at T).  ``diverged(a, t, x, bound)`` builds the SimulationDiverged it
    raises; ``saturates``: the actuator chain has a saturation limit (for the metrics);
    ``every``: record every ``every`` steps instead of ``simulation.record_every``.
    Raises UserCodeError for the user's exception or bad return."""
    call: Call = a.call
    sim = s.simulation
    N, dt, stride, bound = sim.n_steps, sim.dt, every or sim.record_every, sim.divergence_bound
    n, nx = a.n, a.x0.size
    n_rec = N // stride + 1
    rec_x = np.empty((n_rec, nx))
    rec_aux = np.empty((_l.N_AUX, n_rec, n))
    rec_hs = np.empty((n_rec, recorded_size(s.actuator, n)))
    acc = np.zeros((_l.N_ACC, n))
    sp, hs = a.sp, a.hs.copy()
    m = int(sp[_ks.M])
    base = int(sp[_ks.HS_AT]) + _ks.S_VECTORS
    tau_held = hs[base + _ks.V_TAU * n: base + (_ks.V_TAU + 1) * n]
    qm = hs[base + _ks.V_QM * n: base + (_ks.V_QM + 1) * n]
    qdm = hs[base + _ks.V_QDM * n: base + (_ks.V_QDM + 1) * n]
    e_s = hs[base + _ks.V_E * n: base + (_ks.V_E + 1) * n]  # the error the actuator's compensators adapt on
    ed_s = hs[base + _ks.V_EDOT * n: base + (_ks.V_EDOT + 1) * n]
    # the buffers of loop.integrate
    xb = np.empty(2 * nx)
    xb[:nx] = a.x0
    q, qd = xb[:n], xb[n:2 * n]
    kb = np.empty(4 * nx)
    sigs = np.zeros((3, _l.N_SIG, n))
    sig = sigs[0]
    u_prev = np.zeros(n)
    work = np.zeros(1)  # the compiled laws' scratch: unused on the sampled path
    warm = np.zeros(4)
    pws = np.zeros(_kp.work_size(a.plant, a.pp))
    _l.time_signals(a.rp, a.ap, 0.0, n, sig)
    steps = _special.loop_for(a.ckind, a.plant, True).steps  # compiles no law and only this plant
    f, state = call.function, call.state0
    k = 0
    while k <= N:
        t = k * dt
        _ks.measure(sp, hs, k // m, q, qd, qm, qdm)
        try:
            out = f(t, qm.copy(), qdm.copy(), sig[_l.Q_DES].copy(), sig[_l.QD_DES].copy(),
                    sig[_l.QDD_DES].copy(), state)
        except Exception as err:  # the user's code: report it with its traceback
            raise UserCodeError(f"controller.callable {call.name!r} raised {type(err).__name__} at t = {t:.6g} s: "
                                f"{err}", user_traceback(err)) from err
        tau_held[:], state = _torque(out, n, call, t, state)
        e_s[:] = qm - sig[_l.Q_DES]
        ed_s[:] = qdm - sig[_l.QD_DES]
        status, k = steps(k, min(k + m - 1, N), a.plant, a.pp, a.ap, a.rp, a.ckind, a.cp, dt, N, stride,
                             bound, rec_x, rec_aux, acc, sp, hs, xb, kb, sigs, u_prev, work, warm, pws, rec_hs)
        if status != _l.OK:
            raise diverged(a, min(k, N) * dt, xb[:nx].copy(), bound)
    t_rec = np.arange(n_rec) * (dt * stride)
    return t_rec, rec_x, rec_aux, _metrics.from_accumulators(acc, N + 1, False, saturates), xb[:nx].copy(), rec_hs
