"""Output folders: written whole or not at all, and never over anything neuroadapt did not write.

Every folder neuroadapt creates for its outputs holds a marker file, :data:`MARKER`
(JSON: the command, the neuroadapt version, the time).  The rules, for every command:

* ``--out`` naming an existing file (or a symbolic link) is refused;
* an existing empty folder is used;
* an existing non-empty folder is replaced only if it holds the marker *and* the user
  passed ``--force`` (:func:`replacing`), or continued in if it is the command's own
  kind of folder (:func:`check_resume`, :func:`create`: a sweep or tune folder);
* anything else is refused, naming the folder and what to do.

A folder that is replaced is built in a temporary folder beside it,
``.NAME.tmp-PID-XXXX``, which then takes the folder's place in one rename; the old
folder is first renamed aside (``.NAME.old-PID-XXXX``) and removed only once the new one
is in place.  A failure (an exception, Ctrl-C, or SIGTERM, which the command line turns
into :class:`SystemExit`) removes the temporary folder.  A process killed outright
(``kill -9``) cannot clean up; the PID in the name lets the next run into the same place
remove what such a process left (:func:`remove_stale`: only names of this pattern whose
process is no longer alive on this machine).
"""

from __future__ import annotations

import contextlib
import datetime
import json
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Callable, Iterator

from ..errors import ScenarioError

#: The marker file in every output folder neuroadapt creates.
MARKER = ".neuroadapt-output"

_TEMP = re.compile(r"^\.(?P<name>.+)\.(?:tmp|old)-(?P<pid>\d+)(?:-.*)?$")


class OutputFolderError(ScenarioError):
    """``--out`` names something neuroadapt must not write over (exit code 2)."""


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine (ours or another user's)."""
    if pid <= 0:
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, belongs to another user
        return True
    except OSError:
        return True  # cannot tell: keep its files
    return True


def remove_stale(folder: Path, name: str | None = None) -> list[Path]:
    """Remove what killed processes left in ``folder``: entries named
    ``.NAME.tmp-PID…`` or ``.NAME.old-PID…`` (for this ``name`` only, if given) whose
    PID is not alive.  Returns the removed paths."""
    removed = []
    try:
        entries = list(Path(folder).iterdir())
    except OSError:
        return removed
    for p in entries:
        m = _TEMP.match(p.name)
        if m is None or (name is not None and m["name"] != name) or pid_alive(int(m["pid"])):
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                p.unlink()
        removed.append(p)
    return removed


def write_marker(folder: Path, command: str) -> None:
    """Write :data:`MARKER` into ``folder``: the command, the version and the time."""
    from .._version import __version__

    doc = {"written_by": "neuroadapt", "version": __version__, "command": command,
           "argv": [Path(sys.argv[0]).name, *sys.argv[1:]] if sys.argv and sys.argv[0] else [],
           "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")}
    (Path(folder) / MARKER).write_text(json.dumps(doc, indent=1) + "\n")


def marker_command(folder: Path) -> str | None:
    """The command that wrote the output folder ``folder`` (from its marker), or None if
    ``folder`` holds no marker (neuroadapt did not write it)."""
    path = Path(folder) / MARKER
    if not path.is_file() or path.is_symlink():
        return None
    try:
        doc = json.loads(path.read_text()[:10_000])
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("written_by") != "neuroadapt":
        return None
    return str(doc.get("command", "?"))


def _entries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _not_a_folder(out: Path, option: str) -> OutputFolderError | None:
    if out.is_symlink():
        return OutputFolderError(f"{option} {str(out)!r} is a symbolic link; give the folder itself "
                                 "(or a new name)")
    if out.exists() and not out.is_dir():
        return OutputFolderError(f"{option} {str(out)!r} is an existing file, not a folder; neuroadapt does "
                                 "not write over files: give a folder name")
    return None


def _foreign(out: Path, option: str, entries: list[str]) -> OutputFolderError:
    shown = ", ".join(entries[:5]) + (", …" if len(entries) > 5 else "")
    return OutputFolderError(f"{option} {str(out)!r} is a folder that neuroadapt did not write (it holds "
                             f"{shown}); neuroadapt replaces only its own output folders: give a new or "
                             "empty folder")


def check(out: Path, force: bool = False, option: str = "--out") -> None:
    """Refuse (:class:`OutputFolderError`) unless :func:`replacing` may write ``out``:
    it does not exist, is an empty folder, or is a neuroadapt output folder and
    ``force`` is true."""
    out = Path(out)
    err = _not_a_folder(out, option)
    if err is not None:
        raise err
    where, cwd = Path(os.path.abspath(out)), Path.cwd()
    if where == cwd or where in cwd.parents:
        raise OutputFolderError(f"{option} {str(out)!r} is the current folder or holds it; give a folder of "
                                "its own (it is replaced whole)")
    if not out.exists():
        return
    try:
        entries = _entries(out)
    except OSError as e:
        raise OutputFolderError(f"{option} {str(out)!r}: cannot read the folder: {e.strerror or e}") from None
    if not entries:
        return
    if marker_command(out) is None:
        raise _foreign(out, option, entries)
    if not force:
        raise OutputFolderError(f"{option} {str(out)!r} already holds neuroadapt output; pass --force to "
                                "replace it, or give another folder")


def _mkdtemp(parent: Path, name: str) -> Path:
    """A new folder ``parent/.NAME.tmp-PID-XXXX`` with the umask's ordinary permissions."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.tmp-{os.getpid()}-", dir=parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it 0700; the result is an ordinary folder
    return tmp


@contextlib.contextmanager
def replacing(out: Path, command: str, force: bool = False, option: str = "--out") -> Iterator[Path]:
    """Yield a temporary folder that becomes ``out`` when the block succeeds.

    ``out`` is checked first (:func:`check`), and again just before the rename (another
    process may have written it meanwhile).  On any exception (KeyboardInterrupt and
    SystemExit included) the temporary folder is removed and ``out`` is untouched.
    """
    check(out, force, option)
    shown, out = str(out), Path(os.path.abspath(out))  # "a/.." has a name and a parent
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        remove_stale(out.parent, out.name)
        tmp = _mkdtemp(out.parent, out.name)
    except OSError as err:
        raise OutputFolderError(f"{option} {shown!r}: cannot write there: {err.strerror or err}") from None
    try:
        write_marker(tmp, command)
        yield tmp
        check(Path(shown), force, option)
        _swap(tmp, out, shown, option)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _swap(tmp: Path, out: Path, shown: str, option: str) -> None:
    """Put ``tmp`` in the place of ``out`` (absent, empty, or moved aside and then removed)."""
    old = None
    if out.exists() and any(out.iterdir()):
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-{os.getpid()}-", dir=out.parent))
        os.replace(out, old / out.name)
    try:
        os.replace(tmp, out)  # over an absent or empty folder
    except OSError as err:
        if old is not None:
            os.replace(old / out.name, out)
            old.rmdir()
        raise OutputFolderError(f"{option} {shown!r}: cannot write there: {err.strerror or err}") from None
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def check_resume(out: Path, command: str, own: Callable[[Path], bool], option: str = "--out") -> bool:
    """Check that ``command`` may continue in ``out``; True if ``out`` holds something to resume.

    For commands that keep their state in their folder and continue it (sweep, tune):
    an absent or empty folder is fine (False: :func:`create` it); a non-empty folder is
    accepted if its marker names ``command`` or ``own(out)`` is true (a folder of this
    kind written before markers existed); anything else is refused.  Stale temporary
    entries of killed runs are removed from an accepted folder.
    """
    out = Path(out)
    err = _not_a_folder(out, option)
    if err is not None:
        raise err
    try:
        entries = _entries(out) if out.exists() else []
        if not entries:
            return False
        mine = marker_command(out)
        if mine is not None and mine != command and not own(out):
            raise OutputFolderError(f"{option} {str(out)!r} holds the output of `neuroadapt {mine}`, not of "
                                    f"`neuroadapt {command}`; give another folder")
        if mine is None and not own(out):
            raise _foreign(out, option, entries)
        remove_stale(out)
    except OSError as e:
        raise OutputFolderError(f"{option} {str(out)!r}: cannot read the folder: {e.strerror or e}") from None
    return True


def create(out: Path, command: str, option: str = "--out") -> None:
    """Create the folder ``out`` (and its parents) with the marker, for a command that
    writes into it in place (checked first with :func:`check_resume`)."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        remove_stale(out.parent, out.name)
        if not (out / MARKER).exists():
            write_marker(out, command)
    except OSError as e:
        raise OutputFolderError(f"{option} {str(out)!r}: cannot write there: {e.strerror or e}") from None


@contextlib.contextmanager
def scratch(folder: Path, name: str) -> Iterator[Path]:
    """A temporary folder ``folder/.NAME.tmp-PID-XXXX``, removed at the end; those left in
    ``folder`` by killed processes are removed first."""
    remove_stale(folder, name)
    tmp = _mkdtemp(Path(folder), name)
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


__all__ = ["MARKER", "OutputFolderError", "check", "check_resume", "create", "marker_command", "pid_alive",
           "remove_stale", "replacing", "scratch", "write_marker"]
