"""Compiled (numba) kernels: plants, actuators, references, control laws, closed loop.

Every kernel is a plain ``@njit(cache=True)`` function of arrays; there is no jitted
function passed as an argument anywhere, so every closed-loop combination is served
from numba's on-disk cache in a new process.

The hot path — the right-hand side, the control laws, actuators, plants, references
and the matrix norms — is compiled with ``_nrt=False``: without numba's reference
counting.  Otherwise every array argument of a call LLVM does not inline and every
array view costs two calls into the runtime (NRT_incref / NRT_decref); measured on
the thesis loops that was 60–75 % of the whole right-hand side (PID 0.39 → 0.12 µs
per evaluation).  The contract that makes this safe: these functions never allocate
and never return or store an array; they only read and write arrays their caller
owns for the duration of the call (views of them included).  numba refuses to
compile an allocation there, so a breach is a compile error, not a leak.  Functions
that allocate (``integrate``, ``rhs_only``, the sampled-data ``sample``) keep
reference counting.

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
