"""Reference trajectories q_d(t) with exact first and second derivatives."""

from __future__ import annotations

import numpy as np

from ._kernels import references as _k


def evaluate(rp: np.ndarray, t, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q_d, q̇_d, q̈_d at times ``t`` (shape (len(t), n)) of a packed reference array."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    out = np.zeros((3, t.size, n))
    for i, ti in enumerate(t):
        _k.evaluate(rp, ti, n, out[0, i], out[1, i], out[2, i])
    return out[0], out[1], out[2]
