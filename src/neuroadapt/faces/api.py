"""The public API functions that run a study and write its report: ``neuroadapt.sweep(...)``
and ``neuroadapt.tune(...)`` (a face, like the command line, which calls the same functions).

The studies (:mod:`neuroadapt.studies.sweep`, :mod:`neuroadapt.studies.tune`) compute and take the report
writer as an argument; the writers (:mod:`neuroadapt.faces.reports.sweep_report`,
:mod:`neuroadapt.faces.reports.tune_report`) are faces.  Each study module is callable and hands the call
to the function here (the one documented delegate upwards, beside ``Result.plot``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

from ..studies import sweep as _sweep
from ..studies import tune as _tune
from .reports.sweep_report import write_outputs
from .reports.tune_report import write_report


def sweep(source: str | Path | dict | _sweep.SweepDef, out: str | Path | None = None, scheduler: str | None = None,
          workers: int | None = None, progress: bool = False, report: bool = True) -> _sweep.SweepResult:
    """Run (or resume) a Monte Carlo sweep and write its report; ``neuroadapt sweep FILE`` calls this.

    Parameters
    ----------
    source, out, scheduler, workers, progress
        As in :func:`neuroadapt.studies.sweep.sweep`.
    report : bool
        Write the summary, figures and the HTML report besides ``samples.parquet``
        (:func:`neuroadapt.faces.reports.sweep_report.write_outputs`).

    Returns
    -------
    SweepResult
        As :func:`neuroadapt.studies.sweep.sweep`.
    """
    return _sweep.sweep(source, out, scheduler=scheduler, workers=workers, progress=progress,
                        report=write_outputs if report else None)


def tune(source: str | Path | dict | _tune.Tuning, out: str | Path | None = None, trials: int | None = None,
         storage: str | None = None, study: str | None = None, report: bool = True,
         on_trial: Callable[[Any, Any], None] | None = None) -> _tune.TuneResult:
    """Tune controller gains from a tune file and write the report; ``neuroadapt tune FILE`` calls this.

    Parameters
    ----------
    source, out, trials, storage, study, on_trial
        As in :func:`neuroadapt.studies.tune.tune`.
    report : bool
        Write ``best.toml``, ``trials.csv``, the figures and ``report.md`` / ``.html``
        (:func:`neuroadapt.faces.reports.tune_report.write_report`).

    Returns
    -------
    TuneResult
        As :func:`neuroadapt.studies.tune.tune`.
    """
    return _tune.tune(source, out, trials, storage, study, report=write_report if report else None,
                      on_trial=on_trial)


__all__ = ["sweep", "tune"]
