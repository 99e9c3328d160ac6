"""Plain numpy transcriptions of the thesis's appendix blocks (A.1, A.5–A.8), written
line by line from the MATLAB code, as an independent reference for the compiled laws.
MATLAB's 1-based indices are kept in comments where they matter."""

import numpy as np


def plant(T, q, q_dot, p1=3.473, p2=0.242, p3=0.196, fv1=5.3, fv2=1.1):
    """PLANT block (A.5)."""
    q2 = q[1]
    q1_dot, q2_dot = q_dot
    M = np.array([[p1 + 2 * p2 * np.cos(q2), p3 + p2 * np.cos(q2)], [p3 + p2 * np.cos(q2), p3]])
    Vm = np.array([[-p2 * np.sin(q2) * q2_dot, -p2 * np.sin(q2) * (q1_dot + q2_dot)],
                   [p2 * np.sin(q2) * q1_dot, 0.0]])
    Fd = np.array([[fv1, 0.0], [0.0, fv2]])
    return np.linalg.solve(M, T - Vm @ q_dot - Fd @ q_dot)


def inv_dz(T, dp=0.4, dm=0.18):
    """Inv_DZ block (A.1), elementwise."""
    T = np.asarray(T, dtype=float)
    n = (T > 0).astype(float)
    U = T + n * dp + (n - 1) * dm
    return np.where(T == 0, 0.0, U)


def deadzone(u, d_plus, d_minus):
    return np.where(u > d_plus, u - d_plus, np.where(u < d_minus, u - d_minus, 0.0))


def adaptive_controller(e, qd_dot, qd_ddot, q, q_dot, Theta_hat):
    """AdaptiveController block (A.6)."""
    e_dot = q_dot - qd_dot
    e1_dot, e2_dot = e_dot
    qd1_ddot, qd2_ddot = qd_ddot
    q1_dot, q2_dot = q_dot
    C2, S2 = np.cos(q[1]), np.sin(q[1])
    a = 2
    r = e_dot + a * e
    r1, r2 = r
    Y11 = a * e1_dot - qd1_ddot
    Y12 = (-S2 * q1_dot * r2 - C2 * (2 * qd1_ddot + qd2_ddot) + a * C2 * (2 * e1_dot + e2_dot)
           + S2 * q2_dot * (2 * q1_dot + q2_dot - r1 - r2))
    Y13 = a * e2_dot - qd2_ddot
    Y14 = -q1_dot
    Y15 = 0
    Y16 = -1
    Y17 = 0
    Y21 = 0
    Y22 = S2 * q1_dot * (r1 - q1_dot) + C2 * (a * e1_dot - qd1_ddot)
    Y23 = a * (e1_dot + e2_dot) - (qd1_ddot + qd2_ddot)
    Y24 = 0
    Y25 = -q2_dot
    Y26 = 0
    Y27 = -1
    Y = np.array([[Y11, Y12, Y13, Y14, Y15, Y16, Y17], [Y21, Y22, Y23, Y24, Y25, Y26, Y27]], dtype=float).T
    sigma = 0.1
    Gamma = 10
    Theta_hat_dot = Gamma * Y @ r - Gamma * sigma * np.linalg.norm(e) * Theta_hat
    K = 5
    T = -Y.T @ Theta_hat - K * r
    return r, Y, T, Theta_hat_dot


def slnn(w_hat, qd, qd_dot, qd_ddot, q, q_dot):
    """SLNN block (A.7)."""
    e = q - qd
    e_dot = q_dot - qd_dot
    X = np.concatenate([[1.0], q, q_dot, qd, qd_dot, qd_ddot])
    L = 10
    sigma_input = X.sum()
    sigma = np.concatenate([[1.0], np.zeros(L)])
    for i in range(2, L + 1):  # MATLAB i = 2:L
        sigma[i - 1] = 1 / (1 + np.exp(-sigma_input))
    Tw = 10
    a = 2
    r = e_dot + a * e
    phi = sigma
    w_hat_dot = Tw * np.outer(phi, r) - Tw * 0.1 * np.linalg.norm(e) * w_hat
    K = 5
    T = -w_hat.T @ phi - K * r
    return w_hat_dot, r, e, T


def mlnn(w_hat, v_hat, qd, qd_dot, qd_ddot, q, q_dot):
    """MLNN block (A.8)."""
    e = q - qd
    e_dot = q_dot - qd_dot
    L = 10
    X = np.concatenate([[1.0], q, q_dot, qd, qd_dot, qd_ddot])
    sigma = np.concatenate([[1.0], np.zeros(10)])
    sigma_hatd = np.zeros((11, 10))
    Tw = 10 * np.eye(11)
    Tv = 10 * np.eye(11)
    A = v_hat.T @ X
    for i in range(1, L + 1):
        sigma[i] = 1 / (1 + np.exp(-A[i - 1]))  # sigma(i+1)
    for j in range(1, L + 1):
        sigma_hatd[j, j - 1] = 0.5 * (1 - sigma[j] ** 2)  # sigma_hatd(j+1, j)
    a = 2
    r = e_dot + a * e
    w_hat_dot = Tw @ np.outer(sigma - sigma_hatd @ A, r)
    v_hat_dot = Tv @ np.outer(X, r) @ w_hat.T @ sigma_hatd
    K = 5
    T = (-w_hat.T @ sigma - K * r - e - 5 * (2 + np.linalg.norm(v_hat, 2)) ** 2 * r
         - 5 * (3 + np.linalg.norm(w_hat, 2)) ** 2 * r)
    return w_hat_dot, v_hat_dot, e, r, T


def pid(e, e_dot, integral_e, kp=(12, 6), ki=(3, 3), kd=(10, 12)):
    return -(np.asarray(kp) * e + np.asarray(ki) * integral_e + np.asarray(kd) * e_dot)


def reference(t):
    """(5.50) and its derivatives."""
    q = np.full(2, 2.5 + 1.2 * np.sin(t))
    return q, np.full(2, 1.2 * np.cos(t)), np.full(2, -1.2 * np.sin(t))


def widths(t):
    """The default profile of docs/conventions.md §3.1."""
    return 0.35 + 0.05 * np.sin(0.5 * t), -(0.14 + 0.04 * np.sin(0.7 * t))


def closed_loop(kind, t, x, deadzone_on=True):
    """ẋ of the thesis closed loop (two links) for kind in pid, adaptive, slnn, mlnn."""
    q, q_dot, xc = x[0:2], x[2:4], x[4:]
    qd, qd_dot, qd_ddot = reference(t)
    e = q - qd
    if kind == "pid":
        T = pid(e, q_dot - qd_dot, xc)
        dxc = e
    elif kind == "adaptive":
        _, _, T, dxc = adaptive_controller(e, qd_dot, qd_ddot, q, q_dot, xc)
    elif kind == "slnn":
        dW, _, _, T = slnn(xc.reshape(11, 2), qd, qd_dot, qd_ddot, q, q_dot)
        dxc = dW.reshape(-1)
    else:
        W, V = xc[:22].reshape(11, 2), xc[22:].reshape(11, 10)
        dW, dV, _, _, T = mlnn(W, V, qd, qd_dot, qd_ddot, q, q_dot)
        dxc = np.concatenate([dW.reshape(-1), dV.reshape(-1)])
    if deadzone_on:
        dp, dm = widths(t)
        tau_in = deadzone(inv_dz(T), dp, dm)
    else:
        tau_in = T
    return np.concatenate([q_dot, plant(tau_in, q, q_dot), dxc]), T
