"""Actuator nonlinearity: the input deadzone (3.1), its inverse (3.2), width profiles.

The plain functions below are the scalar laws vectorised with numpy; the compiled
loop uses the same scalar kernels (:mod:`neuroadapt._kernels.actuators`).
"""

from __future__ import annotations

import numpy as np

from ._kernels import actuators as _k

DBAR_PLUS = 0.4
DBAR_MINUS = -0.18


def deadzone(u, d_plus, d_minus):
    """τ_in = u − d⁺ (u > d⁺); 0 (d⁻ ≤ u ≤ d⁺); u − d⁻ (u < d⁻)   (3.1)."""
    u, d_plus, d_minus = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (u, d_plus, d_minus)))
    return np.where(u > d_plus, u - d_plus, np.where(u < d_minus, u - d_minus, 0.0))


def inverse_deadzone(tau, dbar_plus=DBAR_PLUS, dbar_minus=DBAR_MINUS):
    """u = τ + d̄⁺ (τ > 0); 0 (τ = 0); τ + d̄⁻ (τ < 0)   (3.2), block Inv_DZ."""
    tau = np.asarray(tau, dtype=float)
    return np.where(tau > 0, tau + dbar_plus, np.where(tau < 0, tau + dbar_minus, 0.0))


def widths(ap: np.ndarray, t, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Deadzone widths d⁺(t), d⁻(t), shape (len(t), n), of a packed actuator array."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    dp = np.zeros((t.size, n))
    dm = np.zeros((t.size, n))
    for i, ti in enumerate(t):
        for j in range(n):
            dp[i, j], dm[i, j] = _k.widths(ap, ti, j, n)
    return dp, dm
