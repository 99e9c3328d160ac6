"""Largest eigenpair of a small symmetric matrix by the cyclic Jacobi method, in place
in a flat scratch array (no allocation, so it runs inside the hot kernels, which are
compiled without numba's reference counting; see :mod:`neuroadapt._kernels`).

Used as the fallback of the certified spectral norm (:mod:`.spectral`) when its warm
start fails.  Cyclic Jacobi with the stable rotation of Golub & Van Loan (Algorithm
8.5.2, sym.schur2) is backward stable: every computed eigenvalue is within a few
ε ‖A‖ of an exact one.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_SWEEPS = 60


@njit(cache=True, _nrt=False)
def top_eigenpair(s, ao, k, vo, v, out_o):
    """λ_max of the k × k symmetric matrix s[ao:ao + k²] (row-major; destroyed) and
    its unit eigenvector into v[out_o:out_o + k].  s[vo:vo + k²] is scratch (the
    accumulated rotations)."""
    for i in range(k):
        for j in range(k):
            s[vo + i * k + j] = 1.0 if i == j else 0.0
    # the stopping test on entries scaled by the largest |a_ij| (no overflow or
    # underflow of the squares at any scale): off-diagonal mass ≤ ε² ‖A‖_F²
    amax = 0.0
    for i in range(k * k):
        amax = max(amax, abs(s[ao + i]))
    inv = 1.0 / amax if amax > 0.0 else 1.0
    norm2 = 0.0
    for i in range(k * k):
        norm2 += (s[ao + i] * inv) ** 2
    tiny = (2.2e-16 * 2.2e-16) * norm2
    for _ in range(MAX_SWEEPS):
        off = 0.0
        for p in range(k):
            for q in range(p + 1, k):
                off += (s[ao + p * k + q] * inv) ** 2
        if not off > tiny:
            break
        for p in range(k - 1):
            for q in range(p + 1, k):
                apq = s[ao + p * k + q]
                if apq == 0.0:
                    continue
                tau = (s[ao + q * k + q] - s[ao + p * k + p]) / (2.0 * apq)
                t = 1.0 / (abs(tau) + np.sqrt(1.0 + tau * tau))
                if tau < 0.0:
                    t = -t
                c = 1.0 / np.sqrt(1.0 + t * t)
                sn = t * c
                # A ← Jᵀ A J on rows and columns p, q
                for r in range(k):
                    arp = s[ao + r * k + p]
                    arq = s[ao + r * k + q]
                    s[ao + r * k + p] = c * arp - sn * arq
                    s[ao + r * k + q] = sn * arp + c * arq
                for r in range(k):
                    apr = s[ao + p * k + r]
                    aqr = s[ao + q * k + r]
                    s[ao + p * k + r] = c * apr - sn * aqr
                    s[ao + q * k + r] = sn * apr + c * aqr
                for r in range(k):
                    vrp = s[vo + r * k + p]
                    vrq = s[vo + r * k + q]
                    s[vo + r * k + p] = c * vrp - sn * vrq
                    s[vo + r * k + q] = sn * vrp + c * vrq
    best = 0
    for i in range(1, k):
        if s[ao + i * k + i] > s[ao + best * k + best]:
            best = i
    for i in range(k):
        v[out_o + i] = s[vo + i * k + best]
    return s[ao + best * k + best]
