"""Open-loop torque source: τ_j(t) = offset_j + Σ_k a_jk sin(ω_jk t + φ_jk)."""

from __future__ import annotations

from numba import njit

from .. import references
from ..layout import at, slots
from ..signals import TAU

CODE = 0
#: ``torque``: the reference layout of :mod:`..references` ([K, (offset, (a, ω, φ) × K) per joint]).
PARAMS = ("torque",)
(S_TORQUE,) = slots(PARAMS)


@njit(cache=True, _nrt=False, inline='always')
def law_open_loop(cp, t, sig):
    n = sig.shape[1]
    o = at(cp, S_TORQUE)
    for j in range(n):
        sig[TAU, j] = references.joint(cp[o:], t, j)[0]
    return False
