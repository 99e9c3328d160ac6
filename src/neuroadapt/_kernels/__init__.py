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
and of the numba version; this module sets it before any kernel is decorated, and creates
it private (mode 0700, see :func:`_private_cache` and docs/security.md).

This package is the compiled core below every layer (definitions, simulation, studies,
faces): it imports nothing of neuroadapt outside itself, and it stays at
``neuroadapt/_kernels/`` when the rest moves into layer folders — numba keys its on-disk
cache on these files' paths, and the cache folder on a hash of their text, so moving (or
editing) them means a cold recompile of every kernel.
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


def _unsafe(path: Path) -> str | None:
    """Why another user could change the files in ``path`` (None if nobody but us can)."""
    st = path.stat()
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return f"it belongs to another user (uid {st.st_uid})"
    if st.st_mode & 0o022:
        return f"it is writable by group or others (mode {st.st_mode & 0o777:o})"
    return None


def _private_cache() -> str:
    """The folder numba caches into: :func:`cache_dir`, created with mode 0700.

    numba's cache files are pickles, loaded (executed) by every later process: whoever
    can write them runs code as the user.  The folder and its parent are therefore
    created 0700.  If either exists and another user could write into it (writable by
    group or others, or owned by someone else), it is not used: a warning names it and
    the kernels are cached for this process only, in a private temporary folder removed
    at exit.
    """
    import atexit
    import shutil
    import tempfile
    import warnings

    path = cache_dir()
    where, fix = path.parent, "chmod go-w it, or set NEUROADAPT_CACHE_DIR to a folder of your own"
    try:
        path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
        reason = _unsafe(path.parent)
        if reason is None:
            where = path
            path.mkdir(mode=0o700, exist_ok=True)
            reason = _unsafe(path)
    except OSError as err:
        reason = f"it cannot be created ({err.strerror or err})"
        fix = "set NEUROADAPT_CACHE_DIR to a folder of your own"
    if reason is None:
        return str(path)
    tmp = tempfile.mkdtemp(prefix="neuroadapt-kernels-")
    atexit.register(shutil.rmtree, tmp, ignore_errors=True)
    warnings.warn(f"neuroadapt: not using the kernel cache {where}: {reason}. Its files are pickles that every "
                  f"run loads, so only you may write there ({fix}). Kernels are compiled for this process only.",
                  RuntimeWarning, stacklevel=2)
    return tmp


numba.config.CACHE_DIR = _private_cache()
