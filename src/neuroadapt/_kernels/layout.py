"""The parameter layout of the law kernels, generated from each law's ``PARAMS``.

Every law kernel module declares ``PARAMS``, the names of its parameters in slot order,
and takes its slot numbers from :func:`slots`.  The packed array is

``cp = [α, start(PARAMS[0]), …, start(PARAMS[-1]), values of PARAMS[0], …]``

α (the filtered-error gain of r = ė + α e (5.2)) is always ``cp[0]``; ``cp[slot]`` is
the index where that parameter's values start (a scalar has one value, a vector or a
matrix its entries, row-major).  :func:`pack` writes this layout from a law's values by
name, so the kernel and the Python declaration share one list of names and no index
is kept by hand on either side.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def slots(params: tuple[str, ...]) -> range:
    """The slot numbers of ``params`` in ``cp`` (1, 2, …): unpack them into constants."""
    return range(1, 1 + len(params))


@njit(cache=True, _nrt=False, inline="always")
def at(cp, slot):
    """Index in ``cp`` of the first value of the parameter in ``slot``."""
    return int(cp[slot])


def pack(alpha: float, params: tuple[str, ...], values: dict) -> np.ndarray:
    """``cp`` for a law: α, the start of each parameter, then the values in ``params`` order.

    ``values`` maps every name of ``params`` (no more, no fewer) to a number or an array.
    """
    if set(values) != set(params):
        raise KeyError(f"law parameters {sorted(values)} do not match its kernel's {list(params)}")
    flat = [np.asarray(values[p], dtype=float).reshape(-1) for p in params]
    head = np.empty(1 + len(params))
    head[0] = alpha
    start = head.size
    for i, v in enumerate(flat):
        head[1 + i] = start
        start += v.size
    return np.concatenate([head, *flat])


def unpack(cp: np.ndarray, params: tuple[str, ...], name: str) -> np.ndarray:
    """The values of parameter ``name`` in a packed ``cp`` (for tests and reports)."""
    i = params.index(name)
    lo = int(cp[1 + i])
    hi = int(cp[2 + i]) if i + 1 < len(params) else cp.size
    return cp[lo:hi]
