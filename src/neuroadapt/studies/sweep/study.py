"""Running a sweep (:func:`run`, :func:`sweep`) and replaying one sample."""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ...errors import ScenarioError, SimulationDiverged
from ...simulation.simulate import simulate
from .. import _outdir
from .chunk import _FIXED, _metric_columns
from .executors import _dask, _local, _progress, _submit, drain, parse_scheduler
from .plan import Plan, plan, sample_scenario
from .spec import SweepDef, default_out, from_dict, load
from .store import (
    MANIFEST,
    PARTS,
    SAMPLES,
    _open_dir,
    assemble_table,
    finished_chunks,
    load_plan,
    part_path,
    write_part,
    write_table,
)


def run(d: SweepDef, out: str | Path, folder: Path | None = None, scheduler: str | None = None,
        workers: int | None = None, progress: bool = True,
        report: Callable[[Plan, Any, Path], Any] | None = None) -> Path:
    """Run (or resume) a sweep into ``out``: its chunks and ``samples.parquet``.

    Parameters
    ----------
    d : SweepDef
        The sweep (:func:`load`).
    out : path
        Output folder; a rerun on the same folder skips finished chunks.
    folder : Path, optional
        Folder that a relative ``base.file`` is relative to.
    scheduler : str, optional
        None: this machine, through :func:`neuroadapt.simulate_batch` (``workers`` > 1:
        that many processes); ``"tcp://HOST:PORT"``: an existing Dask cluster;
        ``"local:N"``: a Dask ``LocalCluster`` of N worker processes on loopback.
    workers : int, optional
        Local processes (no scheduler), or LocalCluster workers for ``"local"``.
    progress : bool
        Show a progress bar (samples done, rate, ETA) on stderr.
    report : callable, optional
        The report writer, called as ``report(plan, samples, out)`` once ``samples.parquet``
        is written: the faces pass :func:`neuroadapt.faces.reports.sweep_report.write_outputs` (summary,
        figures and the HTML report); this study only computes.
    """
    if workers is not None and workers < 1:
        raise ScenarioError(f"--workers {workers}: must be >= 1")
    if scheduler is not None:
        parse_scheduler(scheduler)
    out = Path(out)
    p = plan(d, folder, match=False)
    # the scheduler is reached before the folder is made: an unreachable one leaves nothing
    resume = (out / MANIFEST).exists()
    all_done = resume and len(finished_chunks(out, p.n_chunks)) == p.n_chunks
    dask = _dask(scheduler, workers) if scheduler is not None and not all_done else contextlib.nullcontext()
    with dask as client:
        p = _open_dir(p, out)
        (out / PARTS).mkdir(exist_ok=True)
        _outdir.remove_stale(out / PARTS)  # part files a killed run was writing
        finished = finished_chunks(out, p.n_chunks)
        todo = [k for k in range(p.n_chunks) if k not in finished]
        done_samples = sum(len(p.chunk_range(k)) for k in finished)
        payload = p.payload()
        with _progress(done_samples, progress) as bar:
            task = bar.add_task("sweep", total=d.samples, completed=done_samples)

            def done(k: int, rows: list[dict]) -> None:
                write_part(out, k, rows)
                bar.advance(task, len(p.chunk_range(k)))

            if todo and client is None:
                _local(payload, todo, workers or 1, done)
            elif todo:
                drain(_submit(client, payload, todo, p.digest), todo, done)
    df = assemble_table(p, out)
    write_table(df, out / SAMPLES)
    if report is not None:
        report(p, df, out)
    return out



def replay(out: str | Path, index: int, label: str | None = None) -> list[dict]:
    """Re-simulate sample ``index`` alone (every controller, or ``label``) and compare
    with its stored rows.

    Returns one dict per controller: ``controller``, ``scenario``, ``result`` (the
    :class:`~neuroadapt.Result` or None if it diverged), ``status``, ``t_diverged``,
    ``replayed`` (metric columns), ``stored`` (the row, or None if its chunk is not
    finished) and ``identical`` (every stored metric equal to the bit).
    """
    import pandas as pd

    p = load_plan(out)
    labels = [label] if label is not None else p.labels
    scen = {lb: sample_scenario(p, index, lb) for lb in labels}
    k = index // p.definition.chunk_size
    part = part_path(Path(out), k)
    stored = pd.read_parquet(part) if part.exists() else None
    res = []
    for lb in labels:
        try:
            r = simulate(scen[lb])
            status, t_div, cols = "ok", math.nan, _metric_columns(r.metrics)
        except SimulationDiverged as err:
            r, status, t_div, cols = None, "diverged", err.t, {}
        row = None
        if stored is not None:
            sel = stored[(stored["sample"] == index) & (stored["controller"] == lb)]
            row = sel.iloc[0].to_dict() if len(sel) else None
        identical = None
        if row is not None:
            same_t = (math.isnan(t_div) and math.isnan(row["t_diverged"])) or t_div == row["t_diverged"]
            keys = [c for c in row if c not in _FIXED and not c.startswith("in:")
                    and not (isinstance(row[c], float) and math.isnan(row[c]))]
            identical = (row["status"] == status and same_t and set(keys) == set(cols)
                         and all(np.float64(row[c]) == np.float64(cols[c]) for c in keys))
        res.append({"controller": lb, "scenario": scen[lb], "result": r, "status": status, "t_diverged": t_div,
                    "replayed": cols, "stored": row, "identical": identical})
    return res



# ---- the Python API: neuroadapt.sweep(...) ----------------------------------------------
@dataclass(frozen=True)
class SweepResult:
    """The outcome of :func:`sweep`.

    Attributes
    ----------
    out : Path
        The sweep folder (``samples.parquet``, ``sweep.json``, ``parts/`` and, with
        a ``report`` writer, ``summary.csv``, ``report.html``, ``figures/``).
    plan : Plan
        The resolved sweep (base scenario per controller label, effort scales).
    samples : pandas.DataFrame
        One row per sample × controller: inputs ``in:<path>``, ``status``, every metric.
    """

    out: Path
    plan: Plan
    samples: Any

    @property
    def summary(self):
        """Per controller × metric: n, divergence rate, mean, std, median, 5 / 95 % quantiles,
        worst (:func:`neuroadapt.studies.sweep.analysis.summary`)."""
        from .analysis import summary

        return summary(self.samples, self.plan.labels)

    @property
    def degradation(self) -> list[dict]:
        """Where each controller's median ISE first exceeds 2 × its nominal value along each
        swept field (:func:`neuroadapt.studies.sweep.analysis.degradation`)."""
        from .analysis import degradation

        return degradation(self.plan, self.samples)



def sweep(source: str | Path | dict | SweepDef, out: str | Path | None = None, scheduler: str | None = None,
          workers: int | None = None, progress: bool = False,
          report: Callable[[Plan, Any, Path], Any] | None = None) -> SweepResult:
    """Run (or resume) a Monte Carlo sweep (the study: it computes; :func:`neuroadapt.faces.api.sweep` adds the report).

    Parameters
    ----------
    source : path, dict or SweepDef
        A sweep file (TOML; its format: this module's docstring and the README), the same
        as a dict, or a validated definition.
    out : path, optional
        Output folder (default ``sweep-NAME``); a rerun on the same folder resumes.
    scheduler, workers, progress, report
        As in :func:`run`.

    Returns
    -------
    SweepResult
        ``.samples`` (DataFrame, one row per sample × controller), ``.summary``
        (DataFrame), ``.degradation``, ``.plan``, ``.out``.

    Raises
    ------
    ScenarioError
        A bad sweep file, or the ``sweep`` extra is not installed
        (``pip install "neuroadapt[sweep]"``).
    """
    from ..._extras import require

    require("sweep", "neuroadapt sweep")
    folder = None
    if isinstance(source, SweepDef):
        d = source
    elif isinstance(source, dict):
        d = from_dict(source)
    else:
        d, folder = load(source)
    out = Path(out) if out is not None else default_out(d)
    run(d, out, folder=folder, scheduler=scheduler, workers=workers, progress=progress, report=report)
    import pandas as pd

    return SweepResult(out, load_plan(out), pd.read_parquet(out / SAMPLES))
