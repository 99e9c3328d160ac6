"""Command ``bench``: the benchmark suite of :mod:`neuroadapt.bench`."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer


def register(app: typer.Typer) -> None:
    @app.command("bench")
    def bench(
        short: Annotated[bool, typer.Option("--short", help="CI mode: 0.05 s horizons, small batch.")] = False,
        reps: Annotated[Optional[int], typer.Option("--reps", min=1, help="Timed repetitions (default 5).")] = None,
        out: Annotated[Optional[Path], typer.Option(
            "--out", "-o", help="Results JSON (default bench/results.json in full mode).")] = None,
        case: Annotated[Optional[list[str]], typer.Option(
            "--case", help="Only this case (repeatable): mlnn-thesis, mlnn-corrected, adaptive.")] = None,
    ) -> None:
        """Time neuroadapt against scipy solve_ivp, python-control and a Python RK4 loop.

        Every implementation must give the same ISE and ITAE before any time is
        reported; exit code 1 if they disagree, 2 on bad input.
        """
        from .._extras import MissingExtra, require
        from ..bench.core import CASES, execute

        try:
            require("bench", "neuroadapt bench (python-control is one of the timed implementations)")
        except MissingExtra as err:
            typer.echo(f"error: {err}", err=True)
            raise typer.Exit(2) from None

        for c in case or []:
            if c not in CASES:
                typer.echo(f"error: --case {c!r} does not exist (allowed: {', '.join(CASES)})", err=True)
                raise typer.Exit(2)
        raise typer.Exit(execute(short=short, reps=reps, out=out, cases=case))
