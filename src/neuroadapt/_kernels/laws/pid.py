"""PID per joint: τ = −(K_p e + K_i ∫e dt + K_d ė) (4.2), block Two Link PID."""

from __future__ import annotations

from numba import njit

from ..layout import at, slots
from ..signals import E, E_DOT, TAU

CODE = 1
PARAMS = ("kp", "ki", "kd")
S_KP, S_KI, S_KD = slots(PARAMS)


@njit(cache=True, _nrt=False, inline='always')
def law_pid(cp, sig, xv, xo, dxv, dxo):
    """τ = −(K_p e + K_i ∫e + K_d ė), per joint; ẋ_c = e."""
    n = sig.shape[1]
    okp = at(cp, S_KP)
    oki = at(cp, S_KI)
    okd = at(cp, S_KD)
    for j in range(n):
        e = sig[E, j]
        sig[TAU, j] = -(cp[okp + j] * e + cp[oki + j] * xv[xo + j] + cp[okd + j] * sig[E_DOT, j])
        dxv[dxo + j] = e
    return False
