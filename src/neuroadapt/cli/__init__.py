"""The ``neuroadapt`` command line (typer).  Each command group lives in its own module
with a ``register(app)`` function; this module only assembles them."""

from __future__ import annotations

import importlib

import typer

app = typer.Typer(no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False,
                  help="Simulate, compare, tune and stress-test adaptive and neuroadaptive "
                       "controllers for manipulators with input deadzone.")

_MODULES = ("run", "reproduce", "bench", "sweep", "tune", "models")

for _name in _MODULES:
    try:
        _mod = importlib.import_module(f"{__name__}.{_name}")
    except ModuleNotFoundError as _err:  # a command group not written yet
        if _err.name != f"{__name__}.{_name}":
            raise
        continue
    _mod.register(app)


def main() -> None:
    app()
