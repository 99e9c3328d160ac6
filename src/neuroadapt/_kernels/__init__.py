"""Compiled (numba) kernels: plants, actuators, references, control laws, closed loop.

Every kernel is a plain ``@njit(cache=True)`` function of arrays; there is no jitted
function passed as an argument anywhere, so every closed-loop combination is served
from numba's on-disk cache in a new process.

numba keys a cached function on its own source file only, not on the files of the
functions it calls.  To make a change anywhere in this package invalidate every
cached kernel, the cache lives in a folder named after a hash of all kernel sources
and of the numba version; this module sets it before any kernel is decorated.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

_HERE = Path(__file__).resolve().parent


def _source_hash() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(_HERE.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Folder of the on-disk kernel cache for this exact kernel source."""
    root = os.environ.get("NEUROADAPT_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
        "neuroadapt",
    )
    return Path(root) / f"kernels-{_source_hash()}"


numba.config.CACHE_DIR = str(cache_dir())
