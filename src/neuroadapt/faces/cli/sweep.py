"""Commands ``sweep SWEEP.toml`` (run or resume a Monte Carlo sweep) and
``sweep replay DIR SAMPLE_ID`` (re-simulate one sample alone and compare it with its row).

``neuroadapt sweep FILE`` is short for ``neuroadapt sweep run FILE``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Optional

import typer
from typer.core import TyperGroup

from ._common import EXIT_BAD_INPUT, AllowCodeOpt, allowing_code, console, err_console, handle_errors, shown


class _DefaultRun(TyperGroup):
    """A group whose first argument, when it is not a subcommand, is a sweep file for ``run``."""

    def parse_args(self, ctx, args):
        if args and args[0] not in self.commands and not args[0].startswith("-"):
            args = ["run", *args]
        return super().parse_args(ctx, args)


sweep_app = typer.Typer(cls=_DefaultRun, no_args_is_help=True, add_completion=False,
                        help="Monte Carlo robustness sweeps: `neuroadapt sweep SWEEP.toml [--out DIR]`, "
                             "`neuroadapt sweep replay DIR SAMPLE_ID`.")


@sweep_app.command("run")
def run(sweep_file: Annotated[Path, typer.Argument(metavar="SWEEP.toml", help="The sweep file (TOML).")],
        out: Annotated[Optional[Path], typer.Option(
            "--out", "-o", help="Output folder (default sweep-NAME); a rerun on it resumes.")] = None,
        scheduler: Annotated[Optional[str], typer.Option(
            help="tcp://HOST:PORT (an existing Dask cluster) or local:N (a Dask LocalCluster of N "
                 "processes on loopback). Default: this machine through simulate_batch.")] = None,
        workers: Annotated[Optional[int], typer.Option(
            help="Local worker processes (default 1: simulate_batch uses the cores), or the "
                 "LocalCluster size for --scheduler local; ignored with tcp://.")] = None,
        progress: Annotated[bool, typer.Option(help="Progress bar on stderr.")] = True,
        code: AllowCodeOpt = False) -> None:
    """Run a sweep, or resume it in the same --out folder (finished chunks are kept)."""
    from .. import api as _api

    with allowing_code(code), handle_errors():
        res = _api.sweep(sweep_file, out, scheduler=scheduler, workers=workers, progress=progress)
        d, out, summ = res.plan.definition, res.out, res.summary
    from rich.table import Table

    t = Table(title=f"sweep {shown(d.name)}: {d.samples} samples (over those not diverged)")
    cols = (("ise", "median"), ("ise", "q95"), ("itae", "median"), ("itae", "q95"), ("rms_tau", "median"))
    t.add_column("controller", no_wrap=True)
    for m, stat in cols:
        t.add_column(f"{m} {stat}", justify="right")
    t.add_column("diverged", justify="right")
    for lb in summ["controller"].unique():
        sub = summ[summ["controller"] == lb].set_index("metric")
        cells = [f"{sub.at[m, stat]:.4g}" if m in sub.index and not math.isnan(sub.at[m, stat]) else "—"
                 for m, stat in cols]
        rate = sub["divergence_rate"].iloc[0] if len(sub) else float("nan")
        t.add_row(shown(lb), *cells, f"{rate:.1%}")
    console.print(t)
    from ..reports.sweep_report import degradation_statement

    for line in degradation_statement(res.degradation):
        console.print(shown(line), highlight=False, soft_wrap=True)
    console.print(f"wrote {shown(out)}/: samples.parquet, summary.csv, summary.md, report.html, figures/",
                  highlight=False)


@sweep_app.command("replay")
def replay(directory: Annotated[Path, typer.Argument(metavar="DIR", help="A sweep output folder.")],
           sample_id: Annotated[int, typer.Argument(metavar="SAMPLE_ID", help="Sample index.")],
           controller: Annotated[Optional[str], typer.Option(help="Only this controller (label).")] = None,
           save_scenario: Annotated[Optional[Path], typer.Option(
               help="Write the sample's scenario TOML here (with --controller).")] = None,
           code: AllowCodeOpt = False) -> None:
    """Re-simulate one sample alone; exit 1 if a metric differs from its stored row."""
    from rich.table import Table

    from ...errors import ScenarioError
    from ...studies import sweep as sw

    with allowing_code(code), handle_errors():
        from ..._extras import require

        require("sweep", "neuroadapt sweep")
        if save_scenario is not None and controller is None:
            raise ScenarioError("--save-scenario needs --controller (one scenario per file)")
        items = sw.replay(directory, sample_id, controller)
    all_same = True
    for it in items:
        t = Table(title=f"sample {sample_id}, {shown(it['controller'])}: {it['status']}"
                  + ("" if math.isnan(it["t_diverged"]) else f" at t = {it['t_diverged']:.6g} s"))
        for col in ("metric", "replayed", "stored", "equal"):
            t.add_column(col, justify="left" if col == "metric" else "right")
        row = it["stored"] or {}
        for k, v in it["replayed"].items():
            if "." in k:
                continue
            s = row.get(k)
            same = "—" if s is None else ("yes" if s == v else "NO")
            t.add_row(k, f"{v:.10g}", "—" if s is None else f"{s:.10g}", same)
        console.print(t)
        if it["stored"] is None:
            err_console.print(f"sample {sample_id} has no stored row yet (its chunk is not finished)")
        elif not it["identical"]:
            all_same = False
    if save_scenario is not None:
        items[0]["scenario"].to_toml(save_scenario)
        console.print(f"wrote {shown(save_scenario)}", highlight=False)
    if not all_same:
        err_console.print("[bold red]replay differs from the stored row[/]")
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    app.add_typer(sweep_app, name="sweep")


__all__ = ["register", "EXIT_BAD_INPUT"]
