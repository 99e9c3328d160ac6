"""Command ``tune``: Optuna gain tuning from a tune file (see :mod:`neuroadapt.tune`).

``neuroadapt tune TUNE.toml [--out DIR] [--trials N] [--storage URL] [--study NAME]``

The study lives in ``DIR/study.db`` (SQLite) unless ``--storage`` names another
database (``postgresql://user:pass@host:5432/db`` lets workers on several machines share
one study).  Rerunning the command continues the study until it holds N finished
trials.  The outputs (``best.toml``, ``trials.csv``, ``summary.json``, ``history.png``,
``importance.png``, ``report.md``, ``report.html``) are written into a temporary folder
and each moved into DIR at the end, so a failed run leaves no half-written output.  A
bad tune file exits with code 2 before anything is created.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Annotated, Optional

import typer

from ._common import EXIT_BAD_INPUT, echo_error, err_console, handle_errors, shown

OUTPUTS = ("best.toml", "trials.csv", "summary.json", "history.png", "importance.png", "report.md", "report.html")


def tune(
    tune_file: Annotated[Path, typer.Argument(metavar="TUNE.toml", help="The tune file (see docs/tuning.md).")],
    out: Annotated[Optional[Path], typer.Option(
        "--out", "-o", help="Output folder (default: tune-<file stem>); holds the SQLite study.")] = None,
    trials: Annotated[Optional[int], typer.Option(
        help="Finished trials the study should hold (default: the file's study.trials).")] = None,
    storage: Annotated[Optional[str], typer.Option(
        help="Optuna storage URL, e.g. postgresql://user:pass@host:5432/db (default: DIR/study.db).")] = None,
    study: Annotated[Optional[str], typer.Option(
        help="Study name (default: the file's study.name, else its stem).")] = None,
    report: Annotated[bool, typer.Option(
        "--report/--no-report", help="Write best.toml, figures and the report when the study is done.")] = True,
) -> None:
    """Tune controller gains with Optuna (CMA-ES or TPE) against a nominal or robust objective."""
    from .. import tune as _t

    with handle_errors():
        t = _t.load(tune_file)
        if trials is not None and trials < 1:
            echo_error(f"--trials = {trials}: must be >= 1")
        out_dir = Path(out) if out is not None else Path(f"tune-{tune_file.stem}")
        if out_dir.exists() and not out_dir.is_dir():
            echo_error(f"--out {str(out_dir)!r} exists and is not a folder")
        name = study or t.study_name
        created = not out_dir.exists()
        if storage is None:
            out_dir.mkdir(parents=True, exist_ok=True)
            url = _t.default_storage(out_dir)
        else:
            url = storage
        try:
            st = _run(t, url, trials, name)
        except _t.TuneFileError:
            if created and storage is not None:
                shutil.rmtree(out_dir, ignore_errors=True)
            raise
        if report:
            out_dir.mkdir(parents=True, exist_ok=True)
            with err_console.status(f"writing the report into {shown(out_dir)}"):
                summary = _write(t, st, out_dir)
            b = summary["before"]
            start = f"{b['objective']:.6g}" if b["reason"] is None else f"infeasible: {shown(b['reason'])}"
            err_console.print(f"best trial {summary['best_trial']}: objective {summary['best_value']:.6g} "
                              f"(starting gains: {start}); report in {shown(out_dir)}", highlight=False)


def _run(t, url: str, trials: int | None, name: str):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from .. import tune as _t

    target = t.spec.study.trials if trials is None else trials
    with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), TextColumn("{task.fields[best]}"), console=err_console,
                  transient=False) as progress:
        task = progress.add_task(f"tuning {shown(name)}", total=target, best="")

        def on_trial(study, trial):
            try:
                best = f"best {study.best_value:.6g}"
            except ValueError:
                best = "no feasible trial yet"
            progress.update(task, completed=min(target, _t.n_counted(study)), best=best)

        st = _t.optimize(t, url, trials, name, on_trial=on_trial)
        progress.update(task, completed=min(target, _t.n_counted(st)))
    return st


def _write(t, st, out_dir: Path) -> dict:
    from .. import tune_report

    tmp = Path(tempfile.mkdtemp(prefix=".report.tmp-", dir=out_dir))
    try:
        summary = tune_report.write(t, st, tmp)
        for name in OUTPUTS:
            if (tmp / name).exists():
                os.replace(tmp / name, out_dir / name)
            elif (out_dir / name).exists():  # e.g. an importance figure from an earlier run
                (out_dir / name).unlink()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return summary


def register(app: typer.Typer) -> None:
    app.command("tune")(tune)


__all__ = ["EXIT_BAD_INPUT", "register", "tune"]
