"""Hand-written baselines: the thesis closed loops as plain numpy right-hand sides.

These are independent transcriptions of the thesis's Simulink blocks (appendix A.5–A.8:
PLANT, AdaptiveController, MLNN) plus the deadzone (3.1), the inverse deadzone (3.2)
(block Inv_DZ) and the path (5.50), written the way a user would write them by hand —
they call nothing in :mod:`neuroadapt._kernels`, so they also cross-check the kernels.
Only the initial state (which the thesis does not give; docs/conventions.md §4.3) is taken from the
scenario.

State layouts (the same as neuroadapt's, so that one x0 serves all):
PID ``x = [q (2), q̇ (2), ∫e dt (2)]`` (6 states); adaptive ``x = [q (2), q̇ (2), θ̂ (7)]``
(11 states); MLNN
``x = [q (2), q̇ (2), vec Ŵ (11 × 2, row-major), vec V̂ (11 × 10, row-major)]`` (136).
"""

from __future__ import annotations

import math

import numpy as np

# PLANT block (A.5)
P1, P2, P3, FV1, FV2 = 3.473, 0.242, 0.196, 5.3, 1.1
# Inv_DZ block bounds (docs/conventions.md §3.2) and the default width profile
DBAR_PLUS, DBAR_MINUS = 0.4, -0.18


def widths(t: float) -> tuple[float, float]:
    """d⁺(t) = 0.35 + 0.05 sin 0.5t,  d⁻(t) = −(0.14 + 0.04 sin 0.7t)  (docs/conventions.md §3.1)."""
    return 0.35 + 0.05 * math.sin(0.5 * t), -(0.14 + 0.04 * math.sin(0.7 * t))


def reference(t: float):
    """q_d = [2.5 + 1.2 sin t] × 2 (5.50) and its two derivatives."""
    s, c = math.sin(t), math.cos(t)
    return (np.array([2.5 + 1.2 * s, 2.5 + 1.2 * s]), np.array([1.2 * c, 1.2 * c]),
            np.array([-1.2 * s, -1.2 * s]))


def actuator(T: np.ndarray, t: float) -> np.ndarray:
    """Controller torque → inverse deadzone (3.2) → deadzone (3.1) → joint torque."""
    dp, dm = widths(t)
    u = np.where(T > 0, T + DBAR_PLUS, np.where(T < 0, T + DBAR_MINUS, 0.0))
    return np.where(u > dp, u - dp, np.where(u < dm, u - dm, 0.0))


def plant(T: np.ndarray, q: np.ndarray, q_dot: np.ndarray) -> np.ndarray:
    """PLANT block (A.5): q̈ = M⁻¹ (T − V_m q̇ − F_d q̇)."""
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    M = np.array([[P1 + 2 * P2 * c2, P3 + P2 * c2], [P3 + P2 * c2, P3]])
    Vm = np.array([[-P2 * s2 * q_dot[1], -P2 * s2 * (q_dot[0] + q_dot[1])], [P2 * s2 * q_dot[0], 0.0]])
    Fd = np.array([[FV1, 0.0], [0.0, FV2]])
    return np.linalg.solve(M, T - Vm @ q_dot - Fd @ q_dot)


def adaptive_controller(e, qd_dot, qd_ddot, q, q_dot, theta_hat):
    """AdaptiveController block (A.6): returns r, T, θ̂̇."""
    e_dot = q_dot - qd_dot
    C2, S2 = math.cos(q[1]), math.sin(q[1])
    a = 2.0
    r = e_dot + a * e
    Y = np.array([
        [a * e_dot[0] - qd_ddot[0],
         -S2 * q_dot[0] * r[1] - C2 * (2 * qd_ddot[0] + qd_ddot[1]) + a * C2 * (2 * e_dot[0] + e_dot[1])
         + S2 * q_dot[1] * (2 * q_dot[0] + q_dot[1] - r[0] - r[1]),
         a * e_dot[1] - qd_ddot[1], -q_dot[0], 0.0, -1.0, 0.0],
        [0.0, S2 * q_dot[0] * (r[0] - q_dot[0]) + C2 * (a * e_dot[0] - qd_ddot[0]),
         a * (e_dot[0] + e_dot[1]) - (qd_ddot[0] + qd_ddot[1]), 0.0, -q_dot[1], 0.0, -1.0],
    ]).T
    sigma, Gamma, K = 0.1, 10.0, 5.0
    theta_hat_dot = Gamma * Y @ r - Gamma * sigma * np.linalg.norm(e) * theta_hat
    T = -Y.T @ theta_hat - K * r
    return r, T, theta_hat_dot


def mlnn_controller(w_hat, v_hat, qd, qd_dot, qd_ddot, q, q_dot, variant: str = "thesis"):
    """MLNN block (A.8); ``corrected``: σ(1 − σ), σ-mod (5.44)–(5.45), Frobenius norms."""
    e = q - qd
    e_dot = q_dot - qd_dot
    L = 10
    X = np.concatenate([[1.0], q, q_dot, qd, qd_dot, qd_ddot])
    A = v_hat.T @ X
    sigma = np.concatenate([[1.0], 1.0 / (1.0 + np.exp(-A))])
    sigma_hatd = np.zeros((L + 1, L))
    if variant == "thesis":
        sigma_hatd[1:, :] = np.diag(0.5 * (1.0 - sigma[1:] ** 2))
    else:
        sigma_hatd[1:, :] = np.diag(sigma[1:] * (1.0 - sigma[1:]))
    Tw = 10.0 * np.eye(L + 1)
    Tv = 10.0 * np.eye(X.size)
    a = 2.0
    r = e_dot + a * e
    w_hat_dot = Tw @ np.outer(sigma - sigma_hatd @ A, r)
    v_hat_dot = Tv @ np.outer(X, r) @ w_hat.T @ sigma_hatd
    if variant == "thesis":
        nv, nw = np.linalg.norm(v_hat, 2), np.linalg.norm(w_hat, 2)
    else:
        w_hat_dot -= Tw @ (0.1 * w_hat)
        v_hat_dot -= Tv @ (0.1 * v_hat)
        nv, nw = np.linalg.norm(v_hat), np.linalg.norm(w_hat)
    K = 5.0
    T = -w_hat.T @ sigma - K * r - e - 5 * (2 + nv) ** 2 * r - 5 * (3 + nw) ** 2 * r
    return w_hat_dot, v_hat_dot, e, r, T


def pid_controller(e, e_dot, integral_e):
    """Two Link PID block (4.2): T = −(K_p e + K_i ∫e dt + K_d ė), the thesis's gains."""
    kp, ki, kd = np.array([12.0, 6.0]), np.array([3.0, 3.0]), np.array([10.0, 12.0])
    return -(kp * e + ki * integral_e + kd * e_dot)


def rhs_pid(t: float, x: np.ndarray) -> np.ndarray:
    """ẋ of the two-link PID closed loop (A.5 + Two Link PID + actuator); d/dt ∫e = e."""
    q, q_dot, integral_e = x[0:2], x[2:4], x[4:6]
    qd, qd_dot, _ = reference(t)
    e = q - qd
    T = pid_controller(e, q_dot - qd_dot, integral_e)
    return np.concatenate([q_dot, plant(actuator(T, t), q, q_dot), e])


def rhs_adaptive(t: float, x: np.ndarray) -> np.ndarray:
    """ẋ of the two-link classical adaptive closed loop (A.5 + A.6 + actuator)."""
    q, q_dot, theta_hat = x[0:2], x[2:4], x[4:11]
    qd, qd_dot, qd_ddot = reference(t)
    _, T, theta_hat_dot = adaptive_controller(q - qd, qd_dot, qd_ddot, q, q_dot, theta_hat)
    return np.concatenate([q_dot, plant(actuator(T, t), q, q_dot), theta_hat_dot])


def make_rhs_mlnn(variant: str):
    """ẋ of the two-link MLNN closed loop (A.5 + A.8 + actuator) for one variant."""

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q, q_dot = x[0:2], x[2:4]
        w_hat = x[4:26].reshape(11, 2)
        v_hat = x[26:136].reshape(11, 10)
        qd, qd_dot, qd_ddot = reference(t)
        w_dot, v_dot, _, _, T = mlnn_controller(w_hat, v_hat, qd, qd_dot, qd_ddot, q, q_dot, variant)
        return np.concatenate([q_dot, plant(actuator(T, t), q, q_dot), w_dot.ravel(), v_dot.ravel()])

    return rhs


def error(t: float, x: np.ndarray) -> np.ndarray:
    """Tracking error e = q − q_d at (t, x)."""
    return x[0:2] - reference(t)[0]


def make_rhs(case: str):
    """The right-hand side of a bench case: ``pid``, ``adaptive``, ``mlnn-thesis``, ``mlnn-corrected``."""
    if case == "pid":
        return rhs_pid
    if case == "adaptive":
        return rhs_adaptive
    return make_rhs_mlnn(case.split("-", 1)[1])


def solve_ivp_run(case: str, x0: np.ndarray, t_grid: np.ndarray, stats: dict | None = None) -> np.ndarray:
    """scipy ``solve_ivp`` (RK45, rtol 1e-6, atol 1e-8), output on ``t_grid``; returns e (N+1, 2).

    ``stats``, if given, receives ``nfev`` (right-hand-side evaluations).
    """
    from scipy.integrate import solve_ivp

    sol = solve_ivp(make_rhs(case), (t_grid[0], t_grid[-1]), x0, method="RK45", t_eval=t_grid,
                    rtol=1e-6, atol=1e-8)
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed on {case}: {sol.message}")
    if stats is not None:
        stats["nfev"] = int(sol.nfev)
    qd = 2.5 + 1.2 * np.sin(t_grid)
    return sol.y[0:2].T - qd[:, None]


def control_run(case: str, x0: np.ndarray, t_grid: np.ndarray) -> np.ndarray:
    """python-control ``nlsys`` + ``input_output_response``; returns e (N+1, 2).

    The closed loop is an autonomous system (no inputs); its update function is the
    same transcription, called as ``updfcn(t, x, u, params)``.
    """
    import control as ct

    rhs = make_rhs(case)
    sys = ct.nlsys(lambda t, x, u, params: rhs(t, x), None, states=x0.size, inputs=0,
                   outputs=x0.size, name=case)
    resp = ct.input_output_response(sys, t_grid, 0, x0, solve_ivp_method="RK45",
                                    solve_ivp_kwargs={"rtol": 1e-6, "atol": 1e-8})
    qd = 2.5 + 1.2 * np.sin(t_grid)
    return np.asarray(resp.states)[0:2].T - qd[:, None]


def rk4_python_run(case: str, x0: np.ndarray, dt: float, n_steps: int) -> np.ndarray:
    """Plain-Python classical RK4 with step dt over ``n_steps`` steps; returns e (N+1, 2)."""
    rhs = make_rhs(case)
    x = np.array(x0, dtype=float)
    out = np.empty((n_steps + 1, 2))
    for k in range(n_steps + 1):
        t = k * dt
        out[k] = error(t, x)
        if k == n_steps:
            break
        k1 = rhs(t, x)
        k2 = rhs(t + 0.5 * dt, x + 0.5 * dt * k1)
        k3 = rhs(t + 0.5 * dt, x + 0.5 * dt * k2)
        k4 = rhs(t + dt, x + dt * k3)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out
