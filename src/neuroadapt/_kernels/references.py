"""Reference kernel: q_d(t) = offset + Σ_k a_k sin(ω_k t + φ_k) per joint, exact derivatives.

Reference array ``rp``: ``[K, offset_1, (a, ω, φ) × K, offset_2, (a, ω, φ) × K]``.
K = 0 is a constant set-point; K = 1 is the thesis sinusoid (5.50).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, _nrt=False, inline='always')
def joint(rp, t, j):
    """(q_d, q̇_d, q̈_d) of joint ``j`` at time t."""
    K = int(rp[0])
    base = 1 + j * (1 + 3 * K)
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
    return p, v, a


@njit(cache=True)
def evaluate(rp, t, n, q_des, qd_des, qdd_des):
    for j in range(n):
        q_des[j], qd_des[j], qdd_des[j] = joint(rp, t, j)


@njit(cache=True, _nrt=False, inline='always')
def into(rp, t, n, sig, row):
    """The reference at t into rows ``row``, ``row + 1``, ``row + 2`` of ``sig``.

    A joint whose parameters equal the first joint's (the thesis path (5.50)) copies
    its values instead of evaluating the same sines again; with one sine term, a joint
    with the first joint's ω and φ (other offset or amplitude) reuses its sine and cosine."""
    K = int(rp[0])
    stride = 1 + 3 * K
    # one sine term (the arm presets): the sine and cosine of the first joint's phase
    # serve every joint with the same ω and φ (same arguments, same values)
    s0 = np.sin(rp[3] * t + rp[4]) if K == 1 else 0.0
    c0 = np.cos(rp[3] * t + rp[4]) if K == 1 else 0.0
    for j in range(n):
        same = j > 0
        for i in range(stride):
            if same and rp[1 + j * stride + i] != rp[1 + i]:
                same = False
        b = 1 + j * stride
        if same:
            for d in range(3):
                sig[row + d, j] = sig[row + d, 0]
        elif K == 1 and rp[b + 2] == rp[3] and rp[b + 3] == rp[4]:
            # joint()'s arithmetic, term for term
            amp = rp[b + 1]
            w = rp[b + 2]
            p = rp[b]
            v = 0.0
            a = 0.0
            p += amp * s0
            v += amp * w * c0
            a -= amp * w * w * s0
            sig[row, j], sig[row + 1, j], sig[row + 2, j] = p, v, a
        else:
            sig[row, j], sig[row + 1, j], sig[row + 2, j] = joint(rp, t, j)
