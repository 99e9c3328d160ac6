"""What every command shares: exit codes, loading scenarios, ``--set`` parsing, error
reporting, and output folders that appear whole or not at all."""

from __future__ import annotations

import contextlib
import tomllib
from pathlib import Path
from typing import Annotated, Any, Iterator

import typer
from rich.console import Console
from rich.markup import escape

from ..errors import ScenarioError, SimulationDiverged
from ..scenario import Scenario, load

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_DIVERGED = 3

err_console = Console(stderr=True)
console = Console()


def parse_value(text: str) -> Any:
    """A ``--set`` value: a TOML value (number, bool, string, array) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_sets(items: list[str] | None) -> dict[str, Any]:
    """``["a.b=1", "c.d=[1, 2]"]`` → ``{"a.b": 1, "c.d": [1, 2]}``."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ScenarioError(f"--set {item!r}: expected KEY.PATH=VALUE, e.g. simulation.dt=1e-3")
        out[key] = parse_value(value.strip())
    return out


def load_scenario(spec: str, sets: list[str] | None = None) -> Scenario:
    """A preset name (``thesis-2link``) or a TOML file, with ``--set`` overrides."""
    return load(spec, parse_sets(sets))


@contextlib.contextmanager
def handle_errors() -> Iterator[None]:
    """Turn bad input into exit 2 and divergence into exit 3, with the message on stderr."""
    try:
        yield
    except ScenarioError as err:
        err_console.print(f"[bold red]error:[/] {escape(str(err))}", highlight=False, soft_wrap=True)
        raise typer.Exit(EXIT_BAD_INPUT) from None
    except SimulationDiverged as err:
        err_console.print(f"[bold red]diverged:[/] {escape(str(err))}", highlight=False, soft_wrap=True)
        raise typer.Exit(EXIT_DIVERGED) from None


@contextlib.contextmanager
def output_dir(out: Path, command: str, force: bool = False) -> Iterator[Path]:
    """Yield a temporary folder beside ``out`` that replaces it in one rename on success
    (:func:`neuroadapt._outdir.replacing`: never over a file or a folder neuroadapt did
    not write; over its own output only with ``force``).  On any failure it is removed,
    so no half-written folder is left."""
    from .._outdir import replacing

    with replacing(Path(out), command, force) as tmp:
        yield tmp


#: ``--force``: the option of every command whose ``--out`` replaces a folder.
ForceOpt = Annotated[bool, typer.Option(
    "--force", help="Replace --out if it holds an earlier neuroadapt output (never a folder neuroadapt "
                    "did not write, never a file).")]


def terminate_as_exit() -> None:
    """Make SIGTERM raise :class:`SystemExit` (exit code 143), so that a terminated
    command cleans up (temporary folders, workers) as it does on Ctrl-C."""
    import signal

    def _exit(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends at once
        raise SystemExit(128 + signum)

    with contextlib.suppress(ValueError):  # not the main thread: leave the default
        signal.signal(signal.SIGTERM, _exit)


def echo_error(message: str, code: int = EXIT_BAD_INPUT) -> None:
    err_console.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


__all__ = ["EXIT_BAD_INPUT", "EXIT_DIVERGED", "EXIT_OK", "ForceOpt", "console", "echo_error", "err_console",
           "handle_errors", "load_scenario", "output_dir", "parse_sets", "parse_value", "terminate_as_exit"]
