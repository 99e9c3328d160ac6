"""Bench of the serial-chain kernels (:mod:`neuroadapt._kernels.chain`) on the 7-joint
Panda, side by side with Pinocchio's Python bindings and MuJoCo in the same run.

* Per call: RNEA, the mass matrix (CRBA), the forward dynamics and the two-velocity
  regressor, each timed inside a compiled loop of many calls over 64 random states (no
  Python call overhead), and the same kernels called one by one from Python; against
  ``pin.rnea``, ``pin.crba``, ``pin.aba`` and ``pin.computeJointTorqueRegressor`` called
  from Python (what a user of the bindings pays).  The forward dynamics is also timed by
  the articulated-body algorithm (``forward_dynamics_aba``), the alternative to CRBA +
  Cholesky.  Medians of ``reps`` repetitions, both
  in CPU time of the process (``time.process_time``: what the call costs, without the
  time other processes of a shared machine hold the core) and in wall time.
* Open loop: a sinusoidal joint torque τ_i(t) = A_i sin(ω_i t) (A = 0.2 × the effort
  limits, ω_i from 2π to 8π rad/s), tabulated once per step and held over it, from rest at
  the Panda's ready pose, dt = 1 ms, 1 s, through a compiled fixed-step RK4 of the forward
  dynamics (four evaluations a step), against ``mujoco.rollout`` of the same model file
  (single thread, its RK4 integrator and its default semi-implicit Euler, the torque
  given as ``qfrc_applied``, constraints off, so joint limits do not act on either).
  The two RK4 runs are the same method on the same model: their final states must
  agree to 1e-8 before a time is reported.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from numba import njit

from ..._kernels import chain as ck

#: Targets of issue 13 (µs per call, compiled loop; steps/s of the open-loop RK4).
TARGETS_US = {"rnea": 1.0, "mass_matrix": 1.0, "forward_dynamics": 2.0, "regressor": 5.0,
              "forward_dynamics_aba": 2.0}
TARGET_STEPS = 150_000.0


@njit(cache=True)
def _loop_rnea(pp, Q, qd, qdd, ws, out, reps):
    for r in range(reps):
        ck.rnea(pp, Q[r % Q.shape[0]], qd, qdd, ws, out)


@njit(cache=True)
def _loop_mass(pp, Q, ws, M, reps):
    for r in range(reps):
        ck.mass_matrix(pp, Q[r % Q.shape[0]], ws, M)


@njit(cache=True)
def _loop_fd(pp, Q, qd, tau, ws, out, reps):
    for r in range(reps):
        ck.forward_dynamics(pp, Q[r % Q.shape[0]], qd, tau, ws, out)


@njit(cache=True)
def _loop_aba(pp, Q, qd, tau, ws, out, reps):
    for r in range(reps):
        ck.forward_dynamics_aba(pp, Q[r % Q.shape[0]], qd, tau, ws, out)


@njit(cache=True)
def _loop_regressor(pp, Q, qd, qdd, ws, Y, reps):
    for r in range(reps):
        ck.regressor(pp, Q[r % Q.shape[0]], qd, qd, qdd, ws, Y)


@njit(cache=True, _nrt=False)
def rk4_open_loop(pp, q0, control, dt, ws, work, x_out):
    """Fixed-step RK4 of q̈ = FD(q, q̇, τ), τ = control[k] held over step k (the same table
    mujoco.rollout is given), from rest at q0; the final state [q, q̇] into ``x_out``.

    ``work`` is (13, n): q, q̇, the stage's q and q̇, then k_q (4 rows) and k_q̇ (4 rows);
    ``ws`` is the kernels' work array.  Nothing is allocated (``_nrt=False``: with
    reference counting every array view passed on would cost two runtime calls).
    """
    n = q0.shape[0]
    q, v, qs, vs = work[0], work[1], work[2], work[3]
    for i in range(n):
        q[i] = q0[i]
        v[i] = 0.0
    for s in range(control.shape[0]):
        tau = control[s]
        for st in range(4):
            if st == 0:
                for i in range(n):
                    qs[i] = q[i]
                    vs[i] = v[i]
            else:
                h = dt if st == 3 else 0.5 * dt
                for i in range(n):
                    qs[i] = q[i] + h * work[3 + st, i]
                    vs[i] = v[i] + h * work[8 + st, i]
            for i in range(n):
                work[4 + st, i] = vs[i]
            ck.forward_dynamics(pp, qs, vs, tau, ws, work[9 + st])
        for i in range(n):
            q[i] += dt / 6.0 * (work[4, i] + 2.0 * work[5, i] + 2.0 * work[6, i] + work[7, i])
            v[i] += dt / 6.0 * (work[9, i] + 2.0 * work[10, i] + 2.0 * work[11, i] + work[12, i])
    for i in range(n):
        x_out[i] = q[i]
        x_out[n + i] = v[i]


def _median_times(fn, reps: int) -> tuple[float, float]:
    """(median CPU s, median wall s) of ``reps`` calls of ``fn``."""
    cpu, wall = [], []
    for _ in range(reps):
        c0, w0 = time.process_time(), time.perf_counter()
        fn()
        cpu.append(time.process_time() - c0)
        wall.append(time.perf_counter() - w0)
    return statistics.median(cpu), statistics.median(wall)


def run_chain_bench(short: bool = False, reps: int = 5, log=None) -> dict:
    """Time the chain kernels on the Panda against Pinocchio and MuJoCo; the results dict."""
    import mujoco
    from mujoco import rollout

    from ...definitions import models as nm

    log = log or (lambda msg: None)
    ch = nm.load("panda")
    pp = ch.pack()
    n = ch.n
    rng = np.random.default_rng(13)
    lo, hi = ch.position_limits[:, 0], ch.position_limits[:, 1]
    Q = np.ascontiguousarray(rng.uniform(lo, hi, (64, n)))
    qd, qdd = rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)
    ws = np.zeros(ck.work_size(pp))
    out, M, Y = np.zeros(n), np.zeros((n, n)), np.zeros((n, ck.n_theta(pp)))
    calls = 2_000 if short else 100_000
    py_calls = 1_000 if short else 20_000
    res: dict = {"model": "panda", "n": n, "calls_per_rep": calls, "python_calls_per_rep": py_calls,
                 "reps": reps, "kernels": {}}

    log("  chain: per-call cost on the Panda (compiled loop, Python, Pinocchio)")
    loops = {
        "rnea": lambda r: _loop_rnea(pp, Q, qd, qdd, ws, out, r),
        "mass_matrix": lambda r: _loop_mass(pp, Q, ws, M, r),
        "forward_dynamics": lambda r: _loop_fd(pp, Q, qd, qdd, ws, out, r),
        "regressor": lambda r: _loop_regressor(pp, Q, qd, qdd, ws, Y, r),
        "forward_dynamics_aba": lambda r: _loop_aba(pp, Q, qd, qdd, ws, out, r),
    }
    q = Q[0]
    from_python = {
        "rnea": lambda: ck.rnea(pp, q, qd, qdd, ws, out),
        "mass_matrix": lambda: ck.mass_matrix(pp, q, ws, M),
        "forward_dynamics": lambda: ck.forward_dynamics(pp, q, qd, qdd, ws, out),
        "regressor": lambda: ck.regressor(pp, q, qd, qd, qdd, ws, Y),
        "forward_dynamics_aba": lambda: ck.forward_dynamics_aba(pp, q, qd, qdd, ws, out),
    }
    pin_calls = {}
    try:
        import pinocchio as pin

        model = pin.buildModelFromMJCF(ch.source)
        model.gravity.linear[:] = ch.gravity_acceleration
        data = model.createData()
        pin_calls = {
            "rnea": ("pin.rnea", lambda: pin.rnea(model, data, q, qd, qdd)),
            "mass_matrix": ("pin.crba", lambda: pin.crba(model, data, q)),
            "forward_dynamics": ("pin.aba", lambda: pin.aba(model, data, q, qd, qdd)),
            "regressor": ("pin.computeJointTorqueRegressor",
                          lambda: pin.computeJointTorqueRegressor(model, data, q, qd, qdd)),
        }
        res["pinocchio"] = pin.__version__
    except ImportError:
        res["pinocchio"] = None

    def py_loop(f):
        def run():
            for _ in range(py_calls):
                f()
        return run

    for name, loop in loops.items():
        loop(10)  # compile / load
        from_python[name]()
        cpu, wall = _median_times(lambda: loop(calls), reps)
        pcpu, pwall = _median_times(py_loop(from_python[name]), reps)
        e = {"us_cpu": cpu / calls * 1e6, "us_wall": wall / calls * 1e6,
             "python_us_cpu": pcpu / py_calls * 1e6, "python_us_wall": pwall / py_calls * 1e6,
             "target_us": TARGETS_US[name]}
        e["met"] = e["us_cpu"] <= e["target_us"]
        if name in pin_calls:
            label, f = pin_calls[name]
            f()
            c, w = _median_times(py_loop(f), reps)
            e.update({"pin_call": label, "pin_us_cpu": c / py_calls * 1e6, "pin_us_wall": w / py_calls * 1e6})
        res["kernels"][name] = e

    log("  chain: open-loop RK4 of the Panda against mujoco.rollout")
    T = 0.2 if short else 1.0
    dt = 1e-3
    nstep = int(round(T / dt))
    q0 = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
    amp = 0.2 * ch.effort_limits
    omega = np.linspace(1.0, 4.0, n) * 2.0 * np.pi
    tk = np.arange(nstep) * dt
    control = np.ascontiguousarray(amp[None, :] * np.sin(omega[None, :] * tk[:, None]))
    x = np.zeros(2 * n)
    work = np.zeros((13, n))
    rk4_open_loop(pp, q0, control[:2], dt, ws, work, x)  # compile / load
    cpu, wall = _median_times(lambda: rk4_open_loop(pp, q0, control, dt, ws, work, x), reps)
    ours = x.copy()

    m = mujoco.MjModel.from_xml_path(ch.source)
    m.opt.timestep = dt
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    d = mujoco.MjData(m)
    d.qpos[:] = q0
    spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state0 = np.zeros(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state0, spec)
    cspec = int(mujoco.mjtState.mjSTATE_QFRC_APPLIED)
    mj = {}
    for label, integ in (("rk4", mujoco.mjtIntegrator.mjINT_RK4), ("euler", mujoco.mjtIntegrator.mjINT_EULER)):
        m.opt.integrator = integ
        st, _ = rollout.rollout(m, d, state0[None], control[None], control_spec=cspec)  # warm-up
        c, w = _median_times(lambda: rollout.rollout(m, d, state0[None], control[None], control_spec=cspec), reps)
        # the full-physics state: [time, qpos, qvel, …]
        final = np.concatenate([st[0, -1, 1:1 + n], st[0, -1, 1 + n:1 + 2 * n]])
        mj[label] = {"steps_per_s_cpu": nstep / c, "steps_per_s_wall": nstep / w, "final": final}
    diff = float(np.max(np.abs(mj["rk4"]["final"] - ours)) / np.max(np.abs(ours)))
    if not diff < 1e-8:
        from ...errors import Disagreement

        raise Disagreement(f"open-loop RK4: neuroadapt and MuJoCo RK4 end {diff:.2e} apart (relative)")
    res["open_loop"] = {
        "horizon_s": T, "dt": dt, "steps": nstep,
        "steps_per_s_cpu": nstep / cpu, "steps_per_s_wall": nstep / wall,
        "mujoco_rk4_steps_per_s_cpu": mj["rk4"]["steps_per_s_cpu"],
        "mujoco_rk4_steps_per_s_wall": mj["rk4"]["steps_per_s_wall"],
        "mujoco_euler_steps_per_s_cpu": mj["euler"]["steps_per_s_cpu"],
        "mujoco_euler_steps_per_s_wall": mj["euler"]["steps_per_s_wall"],
        "ratio_to_mujoco_rk4": (nstep / cpu) / mj["rk4"]["steps_per_s_cpu"],
        "ratio_to_mujoco_euler": (nstep / cpu) / mj["euler"]["steps_per_s_cpu"],
        "rel_diff_final_state_vs_mujoco_rk4": diff,
        "target_steps_per_s": TARGET_STEPS, "met": nstep / cpu >= TARGET_STEPS,
        "mujoco": mujoco.__version__,
    }
    return res


def markdown(res: dict) -> str:
    """The chain section as Markdown."""
    lines = [f"Chain kernels, {res['model']} ({res['n']} joints); µs per call, medians of {res['reps']} "
             f"(CPU time of the process; wall time in brackets):", "",
             "| kernel | compiled loop | target | from Python | Pinocchio (Python) | |",
             "|---|---|---|---|---|---|"]
    for name, e in res["kernels"].items():
        pin = (f"{e['pin_us_cpu']:.3g} [{e['pin_us_wall']:.3g}]" if "pin_us_cpu" in e else "—")
        lines.append(f"| {name} | {e['us_cpu']:.3g} [{e['us_wall']:.3g}] | ≤ {e['target_us']:g} "
                     f"({'met' if e['met'] else 'NOT met'}) | {e['python_us_cpu']:.3g} [{e['python_us_wall']:.3g}] | "
                     f"{pin} | {e.get('pin_call', '')} |")
    o = res["open_loop"]
    lines += ["", f"Open loop, sinusoidal torque, {o['steps']} steps of dt = {o['dt']:g} s: neuroadapt RK4 "
                  f"{o['steps_per_s_cpu']:.3g} steps/s (wall {o['steps_per_s_wall']:.3g}; target ≥ "
                  f"{o['target_steps_per_s']:.3g}: {'met' if o['met'] else 'NOT met'}); mujoco.rollout, one "
                  f"thread: RK4 {o['mujoco_rk4_steps_per_s_cpu']:.3g} steps/s (ratio {o['ratio_to_mujoco_rk4']:.3g}), "
                  f"Euler {o['mujoco_euler_steps_per_s_cpu']:.3g} steps/s (ratio {o['ratio_to_mujoco_euler']:.3g}); "
                  f"final states of the two RK4 runs {o['rel_diff_final_state_vs_mujoco_rk4']:.1e} apart."]
    return "\n".join(lines)
