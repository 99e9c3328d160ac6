"""State feedback τ = −K x + N q_d, x = [q, q̇] (4.5), block ControlInput (one link)."""

from __future__ import annotations

from numba import njit

from ..layout import at, slots
from ..signals import Q_DES, Q_M, QD_M, TAU

CODE = 2
PARAMS = ("K", "feedforward")
S_K, S_N = slots(PARAMS)


@njit(cache=True, _nrt=False, inline='always')
def law_state_feedback(cp, sig):
    ok = at(cp, S_K)
    sig[TAU, 0] = -(cp[ok] * sig[Q_M, 0] + cp[ok + 1] * sig[QD_M, 0]) + cp[at(cp, S_N)] * sig[Q_DES, 0]
    return False
