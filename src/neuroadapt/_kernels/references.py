"""Reference kernel: q_d(t) = offset + Σ_k a_k sin(ω_k t + φ_k) per joint, exact derivatives.

Reference array ``rp``: ``[K, offset_1, (a, ω, φ) × K, offset_2, (a, ω, φ) × K]``.
K = 0 is a constant set-point; K = 1 is the thesis sinusoid (5.50).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def evaluate(rp, t, n, q_des, qd_des, qdd_des):
    K = int(rp[0])
    stride = 1 + 3 * K
    for j in range(n):
        base = 1 + j * stride
        p = rp[base]
        v = 0.0
        a = 0.0
        for k in range(K):
            amp = rp[base + 1 + 3 * k]
            w = rp[base + 2 + 3 * k]
            phase = rp[base + 3 + 3 * k]
            s = np.sin(w * t + phase)
            c = np.cos(w * t + phase)
            p += amp * s
            v += amp * w * c
            a -= amp * w * w * s
        q_des[j] = p
        qd_des[j] = v
        qdd_des[j] = a
