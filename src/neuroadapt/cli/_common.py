"""What every command shares: exit codes, loading scenarios, ``--set`` parsing, error
reporting, and output folders that appear whole or not at all."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
import tomllib
from pathlib import Path
from typing import Any, Iterator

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
def output_dir(out: Path) -> Iterator[Path]:
    """Yield a temporary folder beside ``out``; on success it replaces ``out`` in one
    rename, on any failure it is removed, so no half-written folder is left."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o777 & ~umask)  # mkdtemp makes it 0700; the result is an ordinary folder
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if out.exists():
        old = out.parent / f".{out.name}.old-{os.getpid()}"
        os.replace(out, old)
    os.replace(tmp, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def echo_error(message: str, code: int = EXIT_BAD_INPUT) -> None:
    err_console.print(f"[bold red]error:[/] {escape(message)}", highlight=False, soft_wrap=True)
    raise typer.Exit(code)


__all__ = ["EXIT_BAD_INPUT", "EXIT_DIVERGED", "EXIT_OK", "console", "echo_error", "err_console",
           "handle_errors", "load_scenario", "output_dir", "parse_sets", "parse_value"]
