"""Command ``tune``: Optuna gain tuning from a tune file (see :mod:`neuroadapt.studies.tune`).

``neuroadapt tune TUNE.toml [--out DIR] [--trials N] [--storage URL] [--study NAME]``

The study lives in ``DIR/study.db`` (SQLite) unless ``--storage`` names another
database (``postgresql://user:pass@host:5432/db`` lets workers on several machines share
one study).  Rerunning the command continues the study until it holds N finished
trials.  The outputs (``best.toml``, ``trials.csv``, ``summary.json``, ``history.png``,
``importance.png``, ``report.md``, ``report.html``) are written into a temporary folder
``DIR/.report.tmp-PID-…`` and each moved into DIR at the end, so a failed run leaves no
half-written output (and the next run removes such a folder left by a killed one).  DIR
must be new, empty or a tune folder: any other folder, or a file, is refused (exit 2).  A
bad tune file exits with code 2 before anything is created.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Optional

import typer

from ._common import EXIT_BAD_INPUT, AllowCodeOpt, allowing_code, err_console, handle_errors, shown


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
    code: AllowCodeOpt = False,
) -> None:
    """Tune controller gains with Optuna (CMA-ES or TPE) against a nominal or robust objective."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from ...studies import tune as _t
    from .. import api as _api

    with allowing_code(code), handle_errors():
        from ..._extras import require

        require("tune", "neuroadapt tune")  # before the progress bar
        t = _t.load(tune_file)
        target = t.spec.study.trials if trials is None else trials
        with Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                      TimeElapsedColumn(), TextColumn("{task.fields[best]}"), console=err_console,
                      transient=False) as progress:
            task = progress.add_task(f"tuning {shown(study or t.study_name)}", total=target, best="")

            def on_trial(st, trial):
                try:
                    best = f"best {st.best_value:.6g}"
                except ValueError:
                    best = "no feasible trial yet"
                progress.update(task, completed=min(target, _t.n_counted(st)), best=best)

            res = _api.tune(t, out if out is not None else Path(f"tune-{tune_file.stem}"), trials, storage, study,
                          report=report, on_trial=on_trial)
            progress.update(task, completed=min(target, _t.n_counted(res.study)))
        if res.report is not None:
            summary = res.report
            b = summary["before"]
            start = f"{b['objective']:.6g}" if b["reason"] is None else f"infeasible: {shown(b['reason'])}"
            err_console.print(f"best trial {summary['best_trial']}: objective {summary['best_value']:.6g} "
                              f"(starting gains: {start}); report in {shown(res.out)}", highlight=False)


def register(app: typer.Typer) -> None:
    app.command("tune")(tune)


__all__ = ["EXIT_BAD_INPUT", "register", "tune"]
