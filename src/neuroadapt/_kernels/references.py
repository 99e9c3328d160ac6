"""Reference kernel: q_d(t), q̇_d(t), q̈_d(t) per joint, exact derivatives, of one of two kinds.

Sums of sines, q_d,j(t) = offset_j + Σ_k a_jk sin(ω_jk t + φ_jk); reference array ``rp``:
``[K, offset_1, (a, ω, φ) × K, offset_2, (a, ω, φ) × K, …]``.  K = 0 is a constant
set-point; K = 1 is the thesis sinusoid (5.50).

A piecewise polynomial of degree k on m pieces with breakpoints x_0 < … < x_m shared by the
joints (scipy's ``PPoly`` convention, highest power first),

.. math:: q_{d,j}(t) = \\sum_{i=0}^{k} c_{ij s}\\,(t - x_s)^{k-i}, \\quad x_s \\le t < x_{s+1},

continued by the first piece before x_0 and by the last after x_m (``PPoly(extrapolate=True)``).
Reference array: ``[PPOLY, m, k, x_0 … x_m, joint 1: piece 0 (c_0 … c_k), piece 1, …,
joint 2: …]``.  The quintic waypoint paths and the splines of recorded data are both
packed so (:mod:`neuroadapt.definitions.references`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: ``rp[0]`` of a piecewise polynomial (a sum of sines stores its K >= 0 there).
PPOLY = -1.0


@njit(cache=True, _nrt=False, inline='always')
def is_ppoly(rp):
    """Whether ``rp`` is a piecewise polynomial (else a sum of sines).

    A fact of the scenario: the loop generated for one kind reads its value here
    (:mod:`.special`), so the other kind's branch is not compiled."""
    return rp[0] < 0.0


@njit(cache=True, _nrt=False, inline='always')
def joint(rp, t, j):
    """(q_d, q̇_d, q̈_d) of joint ``j`` at time t (sums of sines)."""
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


@njit(cache=True, _nrt=False, inline='always')
def segment(rp, t):
    """The piece s that holds t: the largest s in [0, m − 1] with x_s ≤ t (0 before x_0),
    by bisection (⌈log₂ m⌉ comparisons; no state kept between calls)."""
    lo = 0
    hi = int(rp[1]) - 1
    while lo < hi:
        mid = (lo + hi + 1) >> 1
        if rp[3 + mid] <= t:
            lo = mid
        else:
            hi = mid - 1
    return lo


@njit(cache=True, _nrt=False, inline='always')
def piece(rp, t, s, j):
    """(q_d, q̇_d, q̈_d) of joint ``j`` at time t on piece ``s``: Horner's scheme for the
    polynomial in h = t − x_s and its first two derivatives."""
    m = int(rp[1])
    k = int(rp[2])
    h = t - rp[3 + s]
    at = 4 + m + (j * m + s) * (k + 1)
    p = rp[at]
    v = 0.0
    a = 0.0
    for i in range(1, k + 1):
        a = a * h + 2.0 * v
        v = v * h + p
        p = p * h + rp[at + i]
    return p, v, a


@njit(cache=True)
def evaluate(rp, t, n, q_des, qd_des, qdd_des):
    if is_ppoly(rp):
        s = segment(rp, t)
        for j in range(n):
            q_des[j], qd_des[j], qdd_des[j] = piece(rp, t, s, j)
        return
    for j in range(n):
        q_des[j], qd_des[j], qdd_des[j] = joint(rp, t, j)


@njit(cache=True, _nrt=False, inline='always')
def into(rp, t, n, sig, row):
    """The reference at t into rows ``row``, ``row + 1``, ``row + 2`` of ``sig``.

    A piecewise polynomial finds its piece once for all joints.  Sums of sines: a joint
    whose parameters equal the first joint's (the thesis path (5.50)) copies its values
    instead of evaluating the same sines again; with one sine term, a joint with the first
    joint's ω and φ (other offset or amplitude) reuses its sine and cosine."""
    if is_ppoly(rp):
        s = segment(rp, t)
        for j in range(n):
            sig[row, j], sig[row + 1, j], sig[row + 2, j] = piece(rp, t, s, j)
        return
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
