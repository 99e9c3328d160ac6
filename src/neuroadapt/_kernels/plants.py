"""Plant dynamics kernels: the one-link motor (2.7) and the planar two-link arm (2.9).

Parameter arrays ``pp``:

* one link  (``ONE_LINK``): ``[J, B]``, dynamics ``J q̈ + B q̇ = τ_in``; θ = [J, B, dz].
* two links (``TWO_LINK``): ``[p1, p2, p3, fv1, fv2]``, dynamics (2.9)
  ``M(q) q̈ + C(q, q̇) q̇ + F_v q̇ = τ_in``; θ = [p1, p2, p3, fv1, fv2, dz1, dz2] (2.12).
"""

from __future__ import annotations

import numpy as np
from numba import njit

ONE_LINK = 0
TWO_LINK = 1


@njit(cache=True)
def n_joints(kind):
    return 1 if kind == ONE_LINK else 2


@njit(cache=True)
def n_params(kind):
    return 3 if kind == ONE_LINK else 7


@njit(cache=True)
def mass_matrix(kind, pp, q, M):
    """M(q) (2.9); for one link M = [[J]]."""
    if kind == ONE_LINK:
        M[0, 0] = pp[0]
        return
    c2 = np.cos(q[1])
    M[0, 0] = pp[0] + 2.0 * pp[1] * c2
    M[0, 1] = pp[2] + pp[1] * c2
    M[1, 0] = M[0, 1]
    M[1, 1] = pp[2]


@njit(cache=True)
def coriolis_matrix(kind, pp, q, qd, C):
    """C(q, q̇) (2.9); zero for one link."""
    if kind == ONE_LINK:
        C[0, 0] = 0.0
        return
    s2 = np.sin(q[1])
    C[0, 0] = -pp[1] * s2 * qd[1]
    C[0, 1] = -pp[1] * s2 * (qd[0] + qd[1])
    C[1, 0] = pp[1] * s2 * qd[0]
    C[1, 1] = 0.0


@njit(cache=True)
def friction(kind, pp, qd, out):
    """Viscous friction F_v q̇."""
    if kind == ONE_LINK:
        out[0] = pp[1] * qd[0]
        return
    out[0] = pp[3] * qd[0]
    out[1] = pp[4] * qd[1]


@njit(cache=True)
def forward_dynamics(kind, pp, q, qd, tau_in, qdd):
    """q̈ = M⁻¹ (τ_in − C q̇ − F_v q̇), the PLANT block (2×2 solved in closed form)."""
    if kind == ONE_LINK:
        qdd[0] = (tau_in[0] - pp[1] * qd[0]) / pp[0]
        return
    c2 = np.cos(q[1])
    s2 = np.sin(q[1])
    m11 = pp[0] + 2.0 * pp[1] * c2
    m12 = pp[2] + pp[1] * c2
    m22 = pp[2]
    h = pp[1] * s2
    b1 = tau_in[0] + h * qd[1] * qd[0] + h * (qd[0] + qd[1]) * qd[1] - pp[3] * qd[0]
    b2 = tau_in[1] - h * qd[0] * qd[0] - pp[4] * qd[1]
    det = m11 * m22 - m12 * m12
    qdd[0] = (m22 * b1 - m12 * b2) / det
    qdd[1] = (m11 * b2 - m12 * b1) / det


@njit(cache=True)
def slotine_li_regressor(kind, q, qd, v, a, Y):
    """Y(q, q̇, v, a) with Y θ = M(q) a + C(q, q̇) v + F_v q̇ + dz.

    With v = q̇, a = q̈ it is the plant regressor (2.11); with v = q̇_r = q̇_d − α e,
    a = q̈_r = q̈_d − α ė it is (minus) the AdaptiveController block's regressor.
    ``Y`` has shape (n, p): (1, 3) or (2, 7).
    """
    if kind == ONE_LINK:
        Y[0, 0] = a[0]
        Y[0, 1] = qd[0]
        Y[0, 2] = 1.0
        return
    c2 = np.cos(q[1])
    s2 = np.sin(q[1])
    Y[0, 0] = a[0]
    Y[0, 1] = c2 * (2.0 * a[0] + a[1]) - s2 * (qd[1] * v[0] + (qd[0] + qd[1]) * v[1])
    Y[0, 2] = a[1]
    Y[0, 3] = qd[0]
    Y[0, 4] = 0.0
    Y[0, 5] = 1.0
    Y[0, 6] = 0.0
    Y[1, 0] = 0.0
    Y[1, 1] = c2 * a[0] + s2 * qd[0] * v[0]
    Y[1, 2] = a[0] + a[1]
    Y[1, 3] = 0.0
    Y[1, 4] = qd[1]
    Y[1, 5] = 0.0
    Y[1, 6] = 1.0


@njit(cache=True)
def filter_regressors(kind, q, qd, G, R):
    """The two parts of the regressor that dynamic filtering (§3.3) needs without q̈.

    ``G θ = M(q) q̇`` (generalised momentum) and ``R θ = (C − Ṁ) q̇ + F_v q̇ + dz``,
    so that ``Φ θ = d/dt(G θ) + R θ`` (since M q̈ = d/dt(M q̇) − Ṁ q̇).
    For the arm, ``(C − Ṁ) q̇ = −Cᵀ q̇ = p2 s2 [0, q̇1² + q̇1 q̇2]``.
    """
    if kind == ONE_LINK:
        G[0, 0] = qd[0]
        G[0, 1] = 0.0
        G[0, 2] = 0.0
        R[0, 0] = 0.0
        R[0, 1] = qd[0]
        R[0, 2] = 1.0
        return
    c2 = np.cos(q[1])
    s2 = np.sin(q[1])
    for i in range(2):
        for j in range(7):
            G[i, j] = 0.0
            R[i, j] = 0.0
    G[0, 0] = qd[0]
    G[0, 1] = c2 * (2.0 * qd[0] + qd[1])
    G[0, 2] = qd[1]
    G[1, 1] = c2 * qd[0]
    G[1, 2] = qd[0] + qd[1]
    R[0, 3] = qd[0]
    R[0, 5] = 1.0
    R[1, 1] = s2 * (qd[0] * qd[0] + qd[0] * qd[1])
    R[1, 4] = qd[1]
    R[1, 6] = 1.0
