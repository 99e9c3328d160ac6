"""Compiled helper of the bench: the spectral norm over a recorded V̂(t) sequence."""

from __future__ import annotations

import numpy as np
from numba import njit

from ..._kernels import spectral as _k


@njit(cache=True)
def spectral_norms(Vs, out):
    """out[i] = ‖Vs[i]‖₂ by the kernel's warm-started method, in sequence (as in a run)."""
    n_seq, m, k = Vs.shape
    v = np.zeros(k)
    s = np.zeros(2 * k * k + k)
    for i in range(n_seq):
        out[i] = _k.spectral_norm(Vs[i], v, s)
