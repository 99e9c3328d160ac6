r"""Bench of control laws on the 7-joint Panda: neuroadapt's compiled closed loop against
the same law written in Python over MuJoCo and over Pinocchio, in one run, taking turns.

For each law (``pid``, ``computed_torque``, ``adaptive``, ``mlnn`` in its corrected variant
with 10 hidden units) on the ``panda-track`` preset (the Panda with the thesis-style
deadzone, its inverse and the saturation on every joint, q_d = pose + 0.3 sin t, dt = 1e-4):

* ``neuroadapt`` — :func:`neuroadapt.simulate` (compiled RK4, the law at every stage,
  every step recorded, metrics accumulated);
* ``pinocchio-rk4`` — a plain-Python fixed-step RK4 of the same closed loop: the law in
  numpy at every stage, the actuator (inverse deadzone (3.2), saturation, deadzone (3.1)
  with the preset's widths) in numpy, q̈ by ``pin.aba``.  The same method on the same
  model as neuroadapt, so its final state must agree with neuroadapt's to
  ``RTOL_SAME_METHOD`` before a time is reported;
* ``mujoco`` — MuJoCo's own step, what a MuJoCo user writes: ``mj_step1`` (positions,
  velocities, M and the bias), the law and the actuator in numpy on that state,
  ``qfrc_applied`` = τ_in, ``mj_step2`` (MuJoCo's default semi-implicit Euler; the split is
  MuJoCo's documented way to put a controller inside ``mj_step``), the law's states by
  explicit Euler.  One law evaluation per step against RK4's four, and a different
  integrator: its tracking error must agree with neuroadapt's to ``RTOL_OTHER_METHOD``
  (a sanity check, not the same computation), constraints off (joint limits act on none).

What each baseline law computes (n = 7 joints, e = q − q_d, ė = q̇ − q̇_d):

* ``pid``: τ = −(K_p e + K_i ∫e + K_d ė), the integral a state.
* ``computed_torque``: τ = M(q)(q̈_d − K_d ė − K_p e) + b(q, q̇) with the exact model.
  Pinocchio: one ``pin.rnea(q, q̇, a)`` (M a + b in one call, cheaper than ``pin.crba`` plus
  ``pin.nonLinearEffects``); MuJoCo: ``mj_mulM`` on the ``qM`` of ``mj_step1`` plus its
  ``qfrc_bias``.
* ``adaptive`` (Slotine–Li): q̇ᵣ = q̇_d − α e, q̈ᵣ = q̈_d − α ė, r = ė + α e,
  τ = Y(q, q̇, q̇ᵣ, q̈ᵣ) θ̂ − K r, θ̂̇ = −Γ Yᵀ r − Γ ℓ θ̂ (ℓ = 0, σ or σ‖e‖), θ̂ the 13 n
  parameters of :func:`neuroadapt._kernels.chain.regressor` (10 inertial per link, then
  viscous, Coulomb, armature per joint).  Pinocchio has only the one-velocity regressor
  Y₁(q, v, a) (Y₁θ = M a + C(q, v) v + g); the two-velocity Y with the Christoffel C is
  exact from two calls by polarisation, C(q, q̇) q̇ᵣ = ¼[c(q̇ + q̇ᵣ) − c(q̇ − q̇ᵣ)] with
  c(v) = C(q, v) v:  Y = (5/4) Y₁(q, (q̇ + q̇ᵣ)/√5, (4/5) q̈ᵣ) − (1/4) Y₁(q, q̇ − q̇ᵣ, 0)
  (the M, C and g parts come out with weights 1, ¼ − ¼, 5/4 − 1/4), columns reordered to
  neuroadapt's θ and the friction and armature columns appended.  MuJoCo has no
  regressor: its adaptive baseline calls the same two Pinocchio functions, so that row
  measures MuJoCo's step plus Pinocchio's regressor.
* ``mlnn`` (corrected): X = [1, q, q̇, q_d, q̇_d, q̈_d], σ̂ = [1, σ(V̂ᵀX)], σ̂' = [0; diag
  σ(1 − σ)], τ = −Ŵᵀσ̂ − K r − e − c_v (v̄ + ‖V̂‖_F)² r − c_w (w̄ + ‖Ŵ‖_F)² r,
  Ŵ̇ = Γ_w[(σ̂ − σ̂' V̂ᵀX) rᵀ − σ_w Ŵ], V̂̇ = Γ_v[X rᵀ Ŵᵀ σ̂' − σ_v V̂]; no model.

A law is benched only where neuroadapt has it on a chain: its kind must be in
:data:`neuroadapt.definitions.controllers.KINDS` and ``panda-track`` with it must validate; otherwise its
row says "not available yet" and why.  The law parameters and the initial controller
states of the baselines are read from that scenario (:func:`neuroadapt.simulation.simulate.assemble`).
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

#: The benched laws: name → (controller kind, variant).
LAWS: dict[str, tuple[str, str | None]] = {
    "pid": ("pid", None),
    "computed_torque": ("computed_torque", None),
    "adaptive": ("adaptive", None),
    "mlnn": ("mlnn", "corrected"),
}
#: Targets of issue 14 (neuroadapt RK4 steps/s on the Panda; not timed tests).
TARGETS = {"adaptive": 100_000.0, "computed_torque": 150_000.0, "mlnn": 50_000.0}
#: Final state of the Python RK4 against neuroadapt's (relative to its largest entry).
RTOL_SAME_METHOD = 1e-9
#: ISE of MuJoCo's Euler step with the law held over each step against neuroadapt's RK4.
RTOL_OTHER_METHOD = 5e-2
FULL = {"horizon": 1.0, "py_steps": 2000}
SHORT = {"horizon": 0.01, "py_steps": 40}
IMPLS = ("neuroadapt", "pinocchio-rk4", "mujoco")


def scenario(law: str, horizon: float):
    """``panda-track`` with the law, or the reason it is not available (a string)."""
    from ...definitions import controllers as ctl
    from ...errors import ScenarioError
    from ...simulation.scenario.presets import preset

    kind, variant = LAWS[law]
    if kind not in ctl.KINDS:
        return f"not available yet: neuroadapt has no controller kind {kind!r}"
    try:
        return preset("panda-track", controller=kind, variant=variant,
                      overrides={"simulation.horizon": horizon, "simulation.stride": 1})
    except (ScenarioError, ValueError) as err:
        return "not available yet: " + " ".join(str(err).split())


# ------------------------------------------------------------------ the loop in numpy
class _Loop:
    """Reference, actuator and law of a scenario in numpy (the baselines' common part)."""

    def __init__(self, s, dyn):
        from ...simulation.simulate import assemble, saturation_limit

        a = assemble(s)
        n = self.n = a.n
        self.dyn = dyn
        ref = s.reference
        if ref.kind != "sinusoid" or ref.harmonics:
            raise ValueError("the law bench needs a one-term sinusoidal reference")

        def v(x, d):
            return np.full(n, d) if x is None else np.asarray(x, dtype=float)
        self.r_off, self.r_amp = v(ref.offset, 2.5), v(ref.amplitude, 1.2)
        self.r_w, self.r_ph = v(ref.omega, 1.0), v(ref.phase, 0.0)
        act = s.actuator
        dz = act.deadzone
        if dz.kind != "sinusoidal" or dz.joints is not None or set(act.chain) - {"saturation"}:
            raise ValueError("the law bench needs a sinusoidal deadzone on every joint and at most a saturation")

        def pj(x):
            return np.broadcast_to(np.asarray(x, dtype=float), (n,)).copy()
        self.dp = [pj(getattr(dz, f)) for f in ("d_plus", "d_plus_amplitude", "d_plus_omega", "d_plus_phase")]
        self.dm = [pj(getattr(dz, f)) for f in ("d_minus", "d_minus_amplitude", "d_minus_omega", "d_minus_phase")]
        self.inverse = act.inverse.enabled
        self.dbar_p, self.dbar_m = pj(act.inverse.dbar_plus), pj(act.inverse.dbar_minus)
        u_max = saturation_limit(s)
        self.u_max = None if u_max is None else np.asarray(u_max, dtype=float)
        self.x0 = a.x0.copy()
        self.states = a.states
        self.c = s.controller
        self.kind = s.controller.kind
        # the model-based laws' resolved gains (the defaults come from ω_n, ζ and the model)
        self.kp_kd = ((np.asarray(a.info["gain_kp"]), np.asarray(a.info["gain_kd"]))
                      if "gain_kp" in a.info else None)

    def reference(self, t):
        arg = self.r_w * t + self.r_ph
        sn, cs = np.sin(arg), np.cos(arg)
        return (self.r_off + self.r_amp * sn, self.r_amp * self.r_w * cs,
                -self.r_amp * self.r_w * self.r_w * sn)

    def actuator(self, tau, t):
        """τ → inverse deadzone (3.2) → saturation → deadzone (3.1) → τ_in."""
        u = np.where(tau > 0, tau + self.dbar_p, np.where(tau < 0, tau + self.dbar_m, 0.0)) if self.inverse else tau
        if self.u_max is not None:
            u = np.clip(u, -self.u_max, self.u_max)
        d0, da, dw, dph = self.dp
        dplus = d0 + da * np.sin(dw * t + dph)
        d0, da, dw, dph = self.dm
        dminus = d0 + da * np.sin(dw * t + dph)
        return np.where(u > dplus, u - dplus, np.where(u < dminus, u - dminus, 0.0))

    def law(self, t, q, qd, xc):
        """(τ, ẋ_c) of the law at (t, q, q̇) with controller states xc."""
        n, c = self.n, self.c
        q_d, qd_d, qdd_d = self.reference(t)
        e, ed = q - q_d, qd - qd_d
        if self.kind == "pid":
            tau = -(np.asarray(c.kp) * e + np.asarray(c.ki) * xc + np.asarray(c.kd) * ed)
            return tau, e
        if self.kind == "computed_torque":
            kp, kd = self.kp_kd if self.kp_kd is not None else (np.asarray(c.kp), np.asarray(c.kd))
            a = qdd_d - kd * ed - kp * e
            return self.dyn.inverse_dynamics(q, qd, a), xc[:0]
        alpha = c.alpha
        r = ed + alpha * e
        if self.kind == "adaptive":
            Y = self.dyn.regressor(q, qd, qd_d - alpha * e, qdd_d - alpha * ed)
            o = self.states["theta_hat"][0] - 2 * n  # θ̂'s offset in the controller states
            th = xc[o:o + Y.shape[1]]
            tau = Y @ th - c.K * r
            leak = {"none": 0.0, "sigma": c.sigma, "sigma_e": c.sigma * np.linalg.norm(e)}[c.leakage]
            dx = np.zeros_like(xc)
            dx[o:o + th.size] = -c.Gamma * (Y.T @ r) - c.Gamma * leak * th
            return tau, dx
        # mlnn, corrected variant
        L = c.L
        # offsets of the states in x = [q, q̇, controller states]
        ow, ov = self.states["W_hat"][0] - 2 * n, self.states["V_hat"][0] - 2 * n
        W = xc[ow:ow + (L + 1) * n].reshape(L + 1, n)
        V = xc[ov:ov + (1 + 5 * n) * L].reshape(1 + 5 * n, L)
        X = np.concatenate(([1.0], q, qd, q_d, qd_d, qdd_d))
        A = V.T @ X
        sg = 1.0 / (1.0 + np.exp(-A))
        sig = np.concatenate(([1.0], sg))
        dsg = sg * (1.0 - sg)  # σ̂' = [0; diag(dsg)]
        nv, nw = np.linalg.norm(V), np.linalg.norm(W)
        tau = -W.T @ sig - c.K * r - e - c.c_v * (c.v_bar + nv) ** 2 * r - c.c_w * (c.w_bar + nw) ** 2 * r
        g = sig.copy()
        g[1:] -= dsg * A
        Wd = c.Gamma_w * (np.outer(g, r) - c.sigma_w * W)
        Vd = c.Gamma_v * (np.outer(X, (W[1:] @ r) * dsg) - c.sigma_v * V)
        dx = np.empty_like(xc)
        dx[ow:ow + Wd.size] = Wd.ravel()
        dx[ov:ov + Vd.size] = Vd.ravel()
        return tau, dx


class _Pinocchio:
    """M a + b, q̈ and the two-velocity regressor from Pinocchio's Python bindings."""

    def __init__(self, ch):
        import pinocchio as pin

        self.pin = pin
        self.model = pin.buildModelFromMJCF(ch.source)
        self.model.gravity.linear[:] = ch.gravity_acceleration
        self.model.armature[:] = ch.armature
        self.data = self.model.createData()
        n = self.n = ch.n
        # Pinocchio's (m, mc, Ixx, Ixy, Iyy, Ixz, Iyz, Izz) → neuroadapt's (…, Ixx, Ixy, Ixz, Iyy, Iyz, Izz)
        perm = np.concatenate([10 * i + np.array([0, 1, 2, 3, 4, 5, 7, 6, 8, 9]) for i in range(n)])
        self.inv = np.argsort(perm)
        self.viscous, self.coulomb, self.width = ch.viscous, ch.coulomb, ch.width
        self.s5 = 1.0 / math.sqrt(5.0)

    def _dry(self, qd):
        w = self.width
        return np.where(w > 0, np.tanh(qd / np.where(w > 0, w, 1.0)), np.sign(qd))

    def friction(self, qd):
        return self.viscous * qd + self.coulomb * self._dry(qd)

    def inverse_dynamics(self, q, qd, a):
        # pin.rnea includes the armature (model.armature) times a
        return self.pin.rnea(self.model, self.data, q, qd, a) + self.friction(qd)

    def forward_dynamics(self, q, qd, tau):
        return self.pin.aba(self.model, self.data, q, qd, tau - self.friction(qd))

    def regressor(self, q, qd, qd_r, qdd_r):
        reg = self.pin.computeJointTorqueRegressor
        Y1 = reg(self.model, self.data, q, (qd + qd_r) * self.s5, 0.8 * qdd_r)
        Y = 1.25 * Y1
        Y -= 0.25 * reg(self.model, self.data, q, qd - qd_r, np.zeros(self.n))
        return np.hstack([Y[:, self.inv], np.diag(qd), np.diag(self._dry(qd)), np.diag(qdd_r)])


def pinocchio_rk4(loop: _Loop, dt: float, n_steps: int):
    """Plain-Python RK4 of the closed loop over ``n_steps``; (final state, ISE)."""
    n = loop.n
    dyn = loop.dyn

    def f(t, x):
        q, qd, xc = x[:n], x[n:2 * n], x[2 * n:]
        tau, dxc = loop.law(t, q, qd, xc)
        return np.concatenate((qd, dyn.forward_dynamics(q, qd, loop.actuator(tau, t)), dxc))

    x = loop.x0.copy()
    ise = 0.0
    for k in range(n_steps + 1):
        t = k * dt
        e = x[:n] - loop.reference(t)[0]
        ise += (0.5 if k in (0, n_steps) else 1.0) * dt * float(e @ e)
        if k == n_steps:
            break
        k1 = f(t, x)
        k2 = f(t + 0.5 * dt, x + 0.5 * dt * k1)
        k3 = f(t + 0.5 * dt, x + 0.5 * dt * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x, ise


class _MuJoCoDyn:
    """M a + b from the ``qM`` and ``qfrc_bias`` that ``mj_step1`` left in the data."""

    def __init__(self, mujoco, m, d, regressor_from):
        self.mj, self.m, self.d = mujoco, m, d
        self.res = np.zeros(m.nv)
        self.regressor = regressor_from.regressor if regressor_from is not None else None

    def inverse_dynamics(self, q, qd, a):
        self.mj.mj_mulM(self.m, self.d, self.res, a)
        # qfrc_passive is −(joint damping) q̇: the viscous friction, with its sign turned
        return self.res + self.d.qfrc_bias - self.d.qfrc_passive


def mujoco_run(loop: _Loop, model_path: str, q0: np.ndarray, dt: float, n_steps: int, regressor_from=None):
    """mj_step1 / law / mj_step2 over ``n_steps`` (semi-implicit Euler, the law held over
    each step); (final state, ISE)."""
    import mujoco

    n = loop.n
    m = mujoco.MjModel.from_xml_path(model_path)
    m.opt.timestep = dt
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    d = mujoco.MjData(m)
    d.qpos[:] = q0[:n]
    d.qvel[:] = q0[n:2 * n]
    loop.dyn = _MuJoCoDyn(mujoco, m, d, regressor_from)
    xc = loop.x0[2 * n:].copy()
    ise = 0.0
    for k in range(n_steps + 1):
        t = k * dt
        q, qd = d.qpos.copy(), d.qvel.copy()
        e = q - loop.reference(t)[0]
        ise += (0.5 if k in (0, n_steps) else 1.0) * dt * float(e @ e)
        if k == n_steps:
            break
        mujoco.mj_step1(m, d)
        tau, dxc = loop.law(t, q, qd, xc)
        d.qfrc_applied[:] = loop.actuator(tau, t)
        mujoco.mj_step2(m, d)
        xc = xc + dt * dxc
    return np.concatenate((d.qpos, d.qvel, xc)), ise


# ------------------------------------------------------------------ the bench
def _times(fn, reps_list, name):
    c0, w0 = time.process_time(), time.perf_counter()
    out = fn()
    reps_list.setdefault(name, []).append((time.process_time() - c0, time.perf_counter() - w0))
    return out


def run_law_bench(short: bool = False, reps: int = 5, laws: tuple[str, ...] | None = None, log=None) -> dict:
    """Time each available law on the Panda against its Pinocchio and MuJoCo baselines.

    Raises
    ------
    neuroadapt.errors.Disagreement
        If a baseline's run disagrees with neuroadapt's (final state of the Python RK4,
        ISE of MuJoCo) beyond its tolerance; no time is reported then.
    """
    from ...definitions import models as nm
    from ...errors import Disagreement
    from ...simulation.simulate import simulate

    log = log or (lambda msg: None)
    cfg = SHORT if short else FULL
    laws = tuple(laws or LAWS)
    ch = nm.load("panda")
    try:
        pin_dyn = _Pinocchio(ch)
        pin_version = pin_dyn.pin.__version__
    except ImportError:
        pin_dyn, pin_version = None, None
    try:
        import mujoco

        mj_version = mujoco.__version__
    except ImportError:
        mj_version = None
    res = {"model": "panda", "preset": "panda-track", "reps": reps, "pinocchio": pin_version, "mujoco": mj_version,
           "tolerances": {"pinocchio-rk4_final_state": RTOL_SAME_METHOD, "mujoco_ise": RTOL_OTHER_METHOD},
           "laws": {}}
    for law in laws:
        s = scenario(law, cfg["horizon"])
        if isinstance(s, str):
            log(f"  laws: {law}: {s}")
            res["laws"][law] = {"available": False, "reason": s}
            continue
        dt = s.simulation.dt
        N, n_py = s.simulation.n_steps, cfg["py_steps"]
        s_py = s.with_overrides({"simulation.horizon": n_py * dt})
        ref = simulate(s_py)  # also the compile / load
        x_ref = np.concatenate((ref.q[-1], ref.qd[-1]))
        entry = {"available": True, "neuroadapt_steps": N, "baseline_steps": n_py, "dt": dt, "impls": {}}
        runs = {"neuroadapt": lambda s=s: simulate(s)}
        checks = {}
        if pin_dyn is not None:
            pin_loop = _Loop(s_py, pin_dyn)
            runs["pinocchio-rk4"] = lambda lp=pin_loop, dt=dt, k=n_py: pinocchio_rk4(lp, dt, k)
        if mj_version is not None and (law != "adaptive" or pin_dyn is not None):
            mj_loop = _Loop(s_py, None)
            runs["mujoco"] = lambda lp=mj_loop, dt=dt, k=n_py: mujoco_run(lp, ch.source, lp.x0, dt, k, pin_dyn)
        for name, fn in runs.items():  # warm-up, and the agreement checks
            if name == "neuroadapt":
                fn()
                continue
            x, ise = fn()
            if name == "pinocchio-rk4":
                err = float(np.max(np.abs(x[:2 * ch.n] - x_ref)) / np.max(np.abs(x_ref)))
                checks[name] = {"rel_diff_final_state": err}
                ok = err <= RTOL_SAME_METHOD
            else:
                err = abs(ise - ref.metrics["ise"]) / ref.metrics["ise"]
                checks[name] = {"rel_diff_ise": err}
                ok = err <= RTOL_OTHER_METHOD
            if not ok:
                raise Disagreement(f"law bench, {law}: {name} differs from neuroadapt by {err:.2e} (relative)")
        timing: dict = {}
        for rep in range(reps):  # taking turns
            for name, fn in runs.items():
                _times(fn, timing, name)
            log(f"  laws: {law}: repetition {rep + 1}/{reps} "
                + ", ".join(f"{k} {v[-1][0]:.3g} s" for k, v in timing.items()))
        for name, tv in timing.items():
            steps = N if name == "neuroadapt" else n_py
            cpu = statistics.median(t[0] for t in tv)
            wall = statistics.median(t[1] for t in tv)
            entry["impls"][name] = {"steps_per_s_cpu": steps / cpu, "steps_per_s_wall": steps / wall,
                                    "runs_cpu_s": [t[0] for t in tv], **checks.get(name, {})}
        na_sps = entry["impls"]["neuroadapt"]["steps_per_s_cpu"]
        for name, e in entry["impls"].items():
            e["neuroadapt_ratio"] = na_sps / e["steps_per_s_cpu"]
        if law in TARGETS:
            entry["target_steps_per_s"] = TARGETS[law]
            entry["met"] = na_sps >= TARGETS[law]
        res["laws"][law] = entry
    return res


def markdown(res: dict) -> str:
    """The law section as Markdown."""
    lines = [(f"Laws on the {res['model']} ({res['preset']}); RK4 steps/s (CPU time of the process), medians of "
              f"{res['reps']}, implementations taking turns; neuroadapt ÷ baseline in brackets:"), "",
             "| law | neuroadapt | target | Pinocchio + Python RK4 | MuJoCo mj_step1/2 + Python law |",
             "|---|---|---|---|---|"]
    for law, e in res["laws"].items():
        if not e["available"]:
            lines.append(f"| {law} | {' '.join(e['reason'].split())} | | | |")
            continue
        im = e["impls"]

        def cell(name, im=im):
            if name not in im:
                return "—"
            return f"{im[name]['steps_per_s_cpu']:.3g} ({im[name]['neuroadapt_ratio']:.3g}×)"
        tgt = (f"≥ {e['target_steps_per_s']:.3g} ({'met' if e['met'] else 'NOT met'})"
               if "target_steps_per_s" in e else "")
        lines.append(f"| {law} | {im['neuroadapt']['steps_per_s_cpu']:.3g} | {tgt} | {cell('pinocchio-rk4')} | "
                     f"{cell('mujoco')} |")
    return "\n".join(lines)
