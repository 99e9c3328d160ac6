"""Reading an input file whole, bounded: the scenario, sweep and tune TOML files and the
data files a scenario names (a recorded reference)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import ScenarioError


def read_regular(path: str | Path, what: str, limit: int, expect: str, too_large: str = "",
                 error: type[ScenarioError] = ScenarioError) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    A folder, a device such as ``/dev/zero`` or a FIFO is refused without blocking (the
    file is opened with ``O_NONBLOCK`` and checked by ``fstat`` before it is read); so is a
    file larger than ``limit`` bytes (at most ``limit + 1`` are read).  Every refusal raises
    ``error`` with a message that starts with ``what`` and the path.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is, for the messages (``"scenario file"``, ``"reference.file"``).
    limit : int
        Largest size read [bytes].
    expect : str
        What to give instead of a folder or device (``"a TOML file"``).
    too_large : str
        Appended to the message for a file over ``limit`` (``"; not a scenario file"``).
    error : type
        The exception raised.
    """
    path = Path(path)
    try:
        # O_NONBLOCK: opening a FIFO returns at once instead of waiting for a writer
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise error(f"{what} {str(path)!r} does not exist") from None
    except OSError as err:
        raise error(f"{what} {path}: cannot read: {err.strerror}") from None
    except ValueError as err:  # a path with a NUL character
        raise error(f"{what} {str(path)!r}: not a usable path ({err})") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        kind = "a folder" if stat.S_ISDIR(mode) else "not a regular file (a device, pipe or socket)"
        raise error(f"{what} {path}: is {kind}; give {expect}")
    with os.fdopen(fd, "rb") as f:
        try:
            raw = f.read(limit + 1)
        except OSError as err:
            raise error(f"{what} {path}: cannot read: {err.strerror}") from None
    if len(raw) > limit:
        raise error(f"{what} {path}: larger than {limit // 2**20} MiB{too_large}")
    return raw
