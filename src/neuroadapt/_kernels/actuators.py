"""Actuator kernels: the time-varying input deadzone (3.1) and its inverse (3.2).

Actuator parameter array ``ap`` (built by :mod:`neuroadapt.actuators`):

====  =====================================================================
0     deadzone profile kind: 0 none, 1 constant, 2 sinusoidal, 3 random
1     inverse deadzone on (1.0) or off (0.0)
2, 3  inverse bounds d̄⁺, d̄⁻
4, 5  deadzone on for joint 1, 2 (1.0 / 0.0)
6 …   profile: constant ``[d⁺, d⁻]``; sinusoidal
      ``[d⁺0, a⁺, ω⁺, φ⁺, d⁻0, a⁻, ω⁻, φ⁻]`` with d(t) = d0 + a sin(ω t + φ);
      random ``[T_seg, n_seg, (d⁺, d⁻) for each segment and joint …]``
====  =====================================================================
"""

from __future__ import annotations

import numpy as np
from numba import njit

DZ_NONE = 0
DZ_CONSTANT = 1
DZ_SINUSOIDAL = 2
DZ_RANDOM = 3


@njit(cache=True)
def deadzone(u, d_plus, d_minus):
    """τ_in = u − d⁺ (u > d⁺); 0 (d⁻ ≤ u ≤ d⁺); u − d⁻ (u < d⁻)   (3.1)."""
    if u > d_plus:
        return u - d_plus
    if u < d_minus:
        return u - d_minus
    return 0.0


@njit(cache=True)
def inverse_deadzone(tau, dbar_plus, dbar_minus):
    """u = τ + d̄⁺ (τ > 0); 0 (τ = 0); τ + d̄⁻ (τ < 0)   (3.2), block Inv_DZ."""
    if tau > 0.0:
        return tau + dbar_plus
    if tau < 0.0:
        return tau + dbar_minus
    return 0.0


@njit(cache=True)
def widths(ap, t, j, n):
    """Deadzone widths (d⁺(t), d⁻(t)) of joint ``j``; (0, 0) where it is off."""
    kind = int(ap[0])
    if kind == DZ_NONE or ap[4 + j] == 0.0:
        return 0.0, 0.0
    if kind == DZ_CONSTANT:
        return ap[6], ap[7]
    if kind == DZ_SINUSOIDAL:
        return (ap[6] + ap[7] * np.sin(ap[8] * t + ap[9]),
                ap[10] + ap[11] * np.sin(ap[12] * t + ap[13]))
    n_seg = int(ap[7])
    k = int(t / ap[6])
    if k >= n_seg:
        k = n_seg - 1
    base = 8 + 2 * (k * n + j)
    return ap[base], ap[base + 1]


@njit(cache=True)
def apply(ap, t, tau, u, tau_in, d_plus, d_minus):
    """Controller torque τ → command u (inverse deadzone) → joint torque τ_in (deadzone)."""
    n = tau.shape[0]
    for j in range(n):
        if ap[1] != 0.0:
            u[j] = inverse_deadzone(tau[j], ap[2], ap[3])
        else:
            u[j] = tau[j]
        dp, dm = widths(ap, t, j, n)
        d_plus[j] = dp
        d_minus[j] = dm
        tau_in[j] = deadzone(u[j], dp, dm)
