"""Commands ``run``, ``compare``, ``presets``, ``controllers`` and ``scenario show``.

``run`` and ``compare`` print a table (stdout) or, with ``--out DIR``, write a whole
folder that appears at once or not at all.  Progress goes to stderr, so ``--json``
leaves exactly one JSON object on stdout.
"""

from __future__ import annotations

import contextlib
import json
import sys
from pathlib import Path
from typing import Annotated, Iterator, Optional

import typer
from rich.markup import escape
from rich.table import Table

from ._common import console, echo_error, err_console, handle_errors, load_scenario, output_dir, parse_sets, shown

SetOpt = Annotated[Optional[list[str]], typer.Option(
    "--set", "-s", metavar="KEY.PATH=VALUE",
    help="Override a scenario field, value as a TOML literal (repeatable), e.g. simulation.horizon=2.")]
OutOpt = Annotated[Optional[Path], typer.Option(
    "--out", "-o", help="Write the results into this folder (replaced whole on success).")]
SpecArg = Annotated[str, typer.Argument(metavar="SCENARIO_OR_PRESET",
                                        help="A preset name (see `neuroadapt presets`) or a scenario TOML file.")]

_NN = ("slnn", "mlnn")


def _table_console():
    """The stdout console for tables: a terminal's own width; a pipe or file gets 160 columns
    (rich would otherwise cut a wide table to 80)."""
    if console.is_terminal:
        return console
    from rich.console import Console

    return Console(width=160)


@contextlib.contextmanager
def _writing(out: Path) -> Iterator[Path]:
    """:func:`output_dir`, with a folder that cannot be written reported as bad input (exit 2)."""
    try:
        with output_dir(out) as tmp:
            yield tmp
    except OSError as err:
        echo_error(f"--out {out}: cannot write: {err.strerror or err}")


def _scenario(spec: str, controller: str | None, variant: str | None, sets: list[str] | None):
    """The scenario of ``spec`` with the controller (kind, variant) replaced, then ``--set``."""
    from ..scenario import PRESETS, preset

    if spec in PRESETS:
        return preset(spec, controller=controller, variant=variant, overrides=parse_sets(sets))
    base = load_scenario(spec)
    over = {}
    if controller is not None:
        over["controller.kind"] = controller
    if variant is not None:
        over["controller.variant"] = variant
    return base.with_overrides(over).with_overrides(parse_sets(sets))


def run(spec: SpecArg, sets: SetOpt = None, out: OutOpt = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print the metrics as one JSON object.")] = False,
        controller: Annotated[Optional[str], typer.Option(help="Replace the controller kind.")] = None,
        variant: Annotated[Optional[str], typer.Option(help="thesis or corrected (slnn, mlnn).")] = None) -> None:
    """Simulate one scenario and report its metrics (and, with --out, write its files)."""
    from ..io import metrics_json
    from ..simulate import simulate

    with handle_errors():
        s = _scenario(spec, controller, variant, sets)
        with err_console.status(f"simulating {shown(s.name)} ({s.simulation.horizon:g} s, dt = {s.simulation.dt:g} s)"):
            result = simulate(s)
        if out is not None:
            with err_console.status(f"writing {shown(out)}"), _writing(out) as tmp:
                from ._output import write_run

                write_run(result, tmp)
        if as_json:
            sys.stdout.write(metrics_json(result) + "\n")
            return
        from ._output import metrics_table

        _table_console().print(metrics_table(result.metrics, f"{shown(s.name)}: {s.simulation.horizon:g} s, "
                                                             f"{result.info['wall_time_s']:.2f} s wall"))
        if out is not None:
            console.print(f"wrote {shown(out)}/: scenario.toml, metrics.json, timeseries.parquet, figures/",
                          highlight=False)


def _parse_controllers(text: str) -> list[tuple[str, str | None]]:
    """``"pid,mlnn:corrected"`` → ``[("pid", None), ("mlnn", "corrected")]``."""
    from ..controllers import KINDS
    from ..errors import ScenarioError

    out = []
    for item in (x.strip() for x in text.split(",")):
        if not item:
            continue
        kind, _, variant = item.partition(":")
        if kind not in KINDS:
            raise ScenarioError(f"--controllers: controller {kind!r} does not exist (allowed: {', '.join(KINDS)})")
        if variant and kind not in _NN:
            raise ScenarioError(f"--controllers: {item!r}: a variant applies to slnn and mlnn only")
        if variant and variant not in ("thesis", "corrected"):
            raise ScenarioError(f"--controllers: {item!r}: variant {variant!r} does not exist "
                                "(allowed: thesis, corrected)")
        out.append((kind, variant or None))
    if not out:
        raise ScenarioError("--controllers: give at least one controller, e.g. pid,adaptive,slnn,mlnn")
    if len(set(out)) != len(out):
        raise ScenarioError(f"--controllers: {text!r} names a controller twice")
    return out


def compare_scenarios(spec: str, controllers: list[tuple[str, str | None]], sets: list[str] | None):
    """The scenario of ``spec`` under each controller, keyed by label ``kind[/variant]``.

    ``--set controller.FIELD=…`` applies to each controller that has FIELD (a field no
    listed controller has is an error); every other ``--set`` applies to all.
    """
    from ..controllers import KINDS
    from ..errors import ScenarioError
    from ..scenario import Scenario

    over = parse_sets(sets)
    ctl_over = {k: v for k, v in over.items() if k.startswith("controller.")}
    if "controller.kind" in ctl_over:
        raise ScenarioError("--set controller.kind: use --controllers to choose the controllers")
    for key in ctl_over:
        field = key.split(".")[1]
        if not any(field in KINDS[k].model_fields for k, _ in controllers):
            allowed = sorted({f for k, _ in controllers for f in KINDS[k].model_fields} - {"kind"})
            raise ScenarioError(f"--set {key}: no controller in {', '.join(k for k, _ in controllers)} has a field "
                                f"{field!r} (allowed: {', '.join(allowed)})")
    base = load_scenario(spec).with_overrides({k: v for k, v in over.items() if k not in ctl_over})
    base_variant = getattr(base.controller, "variant", None)
    root = base.name.split("/")[0]
    out = {}
    for kind, variant in controllers:
        data = base.to_dict()
        if base.controller.kind == kind:
            c = dict(data["controller"])  # the file's own gains for its own controller
        else:
            c = {"kind": kind}
            if kind in _NN and base_variant is not None:
                c["variant"] = base_variant
            if base.controller.period is not None:  # the hardware's sample period, for every law
                c["period"] = base.controller.period
        if variant is not None:
            c["variant"] = variant
        data["controller"] = c
        mine = {k: v for k, v in ctl_over.items() if k.split(".")[1] in KINDS[kind].model_fields}
        s = Scenario.from_dict(data).with_overrides(mine)
        label = kind + (f"/{s.controller.variant}" if kind in _NN else "")
        if label in out:
            raise ScenarioError(f"--controllers: {label} appears twice")
        out[label] = s.with_overrides({"name": f"{root}/{label}"})
    return out


def compare(spec: SpecArg,
            controllers: Annotated[str, typer.Option(
                "--controllers", "-c", help="Comma-separated kinds, each optionally KIND:VARIANT "
                                            "(e.g. pid,adaptive,slnn,mlnn:corrected).")] = "pid,adaptive,slnn,mlnn",
            sets: SetOpt = None, out: OutOpt = None,
            match_effort: Annotated[Optional[float], typer.Option(
                "--match-effort", metavar="RMS_TAU",
                help="First scale each controller's feedback gains so its RMS torque is RMS_TAU [N m].")] = None,
            as_json: Annotated[bool, typer.Option("--json", help="Print the table as one JSON object.")] = False) -> None:
    """Run the same scenario under several controllers and tabulate error and effort."""
    from rich.progress import BarColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    from .. import effort
    from ..errors import SimulationDiverged
    from ..simulate import simulate
    from ._output import compare_csv, compare_markdown, compare_rows, compare_table, gain_note

    with handle_errors():
        scenarios = compare_scenarios(spec, _parse_controllers(controllers), sets)
        if match_effort is not None and not match_effort > 0:
            echo_error(f"--match-effort = {match_effort:g}: the target RMS torque must be > 0 N m")
        results, scales = {}, ({} if match_effort is not None else None)
        columns = (SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
                   TimeElapsedColumn())
        with Progress(*columns, console=err_console, transient=True) as progress:
            task = progress.add_task("compare", total=len(scenarios))
            for label, s in scenarios.items():
                try:
                    if scales is not None:
                        progress.update(task, description=f"{shown(label)}: matching RMS τ = {match_effort:g} N m")
                        s, scales[label] = effort.match_effort(s, match_effort)
                        scenarios[label] = s
                    progress.update(task, description=f"{shown(label)}: simulating")
                    results[label] = simulate(s)
                except SimulationDiverged as err:
                    raise _labelled(err, label) from None
                progress.advance(task)
        metrics = {k: r.metrics for k, r in results.items()}
        rows = compare_rows(metrics, scales)
        first = next(iter(scenarios.values()))
        title = (f"{first.name.split('/')[0]}: {first.simulation.horizon:g} s, dt = {first.simulation.dt:g} s"
                 + (f", effort-matched to RMS τ = {match_effort:g} N m" if scales is not None else ""))
        note = gain_note(scenarios, matched=scales is not None)
        if out is not None:
            with err_console.status(f"writing {shown(out)}"), _writing(out) as tmp:
                from ..io import _json_ready
                from ._output import write_overlays

                (tmp / "comparison.md").write_text(compare_markdown(rows, title, note))
                (tmp / "comparison.csv").write_text(compare_csv(rows))
                doc = {"title": title, "metrics": metrics, **({"effort": scales} if scales is not None else {})}
                (tmp / "metrics.json").write_text(json.dumps(_json_ready(doc), indent=2, allow_nan=False) + "\n")
                (tmp / "scenarios").mkdir()
                for label, s in scenarios.items():
                    s.to_toml(tmp / "scenarios" / f"{label.replace('/', '-')}.toml")
                write_overlays(results, tmp / "figures")
        if as_json:
            from ..io import _json_ready

            sys.stdout.write(json.dumps(_json_ready({"title": title, "rows": rows}), allow_nan=False) + "\n")
            return
        _table_console().print(compare_table(rows, shown(title)))
        if note:
            console.print(shown(note), highlight=False, soft_wrap=True)
        if out is not None:
            console.print(f"wrote {shown(out)}/: comparison.md, comparison.csv, metrics.json, scenarios/, figures/",
                          highlight=False)


def _labelled(err, label: str):
    """The divergence error of one controller of a comparison, its label in the message."""
    from ..errors import SimulationDiverged

    new = SimulationDiverged(err.t, err.state, err.bound)
    new.args = (f"{label}: {err}",)
    return new


def presets(as_json: Annotated[bool, typer.Option("--json", help="Print as JSON.")] = False) -> None:
    """List the preset scenarios."""
    from ..scenario import PRESETS, presets as _presets

    items = _presets()
    if as_json:
        sys.stdout.write(json.dumps(items, indent=2, ensure_ascii=False) + "\n")
        return
    table = Table(title="presets (use as SCENARIO_OR_PRESET; `neuroadapt scenario show NAME` prints one as TOML)",
                  title_justify="left")
    table.add_column("name")
    table.add_column("controller")
    table.add_column("description")
    for name, text in items.items():
        table.add_row(name, PRESETS[name]["controller"]["kind"], escape(text))
    console.print(table)


def controllers(name: Annotated[Optional[str], typer.Argument(help="Show this controller's fields.")] = None,
                as_json: Annotated[bool, typer.Option("--json", help="Print as JSON.")] = False) -> None:
    """List the controller kinds, or the fields and defaults of one."""
    from ..controllers import KINDS, ONE_LINK_DEFAULTS, available
    from ..docs_gen import type_name

    with handle_errors():
        items = available()
        if name is not None:
            if name not in KINDS:
                from ..errors import ScenarioError

                raise ScenarioError(f"controller {name!r} does not exist (allowed: {', '.join(KINDS)})")
            items = [c for c in items if c["name"] == name]
        if as_json:
            from ..io import _json_ready

            for c in items:
                for f, info in c["fields"].items():
                    field = KINDS[c["name"]].model_fields[f]
                    info["type"] = type_name(field.annotation, field.metadata)
                    if f in ONE_LINK_DEFAULTS.get(c["name"], {}):
                        info["one_link_default"] = ONE_LINK_DEFAULTS[c["name"]][f]
            sys.stdout.write(json.dumps(_json_ready(items if name is None else items[0]), indent=2,
                                        ensure_ascii=False) + "\n")
            return
        if name is None:
            table = Table(title="controllers (`neuroadapt controllers NAME` shows the fields)", title_justify="left")
            for col in ("name", "description", "equations", "plants"):
                table.add_column(col)
            for c in items:
                table.add_row(c["name"], escape(c["description"]), c["equation"], ", ".join(c["plants"]))
            console.print(table)
            return
        c = items[0]
        console.print(f"[bold]{c['name']}[/]: {escape(c['description'])}\n  equations {c['equation']}; "
                      f"plants: {', '.join(c['plants'])}\n", highlight=False)
        one = ONE_LINK_DEFAULTS.get(name, {})
        for f, info in c["fields"].items():
            field = KINDS[name].model_fields[f]
            extra = f" (one link: {one[f]!r})" if f in one else ""
            console.print(f"[bold]controller.{f}[/]: {escape(type_name(field.annotation, field.metadata))} = "
                          f"{escape(repr(info['default']))}{escape(extra)}\n    {escape(info['description'])}",
                          highlight=False, soft_wrap=True)


scenario_app = typer.Typer(no_args_is_help=True, help="Inspect scenario files and presets.")


@scenario_app.command("show")
def scenario_show(spec: SpecArg,
                  controller: Annotated[Optional[str], typer.Option(help="Replace the controller kind.")] = None,
                  variant: Annotated[Optional[str], typer.Option(help="thesis or corrected (slnn, mlnn).")] = None,
                  sets: SetOpt = None) -> None:
    """Print a preset (or a scenario file) fully resolved as TOML, loadable as it is."""
    with handle_errors():
        s = _scenario(spec, controller, variant, sets)
        sys.stdout.write(s.to_toml())


@scenario_app.command("check")
def scenario_check(spec: SpecArg, sets: SetOpt = None) -> None:
    """Validate a scenario file (exit 0) or name what is wrong with it (exit 2)."""
    with handle_errors():
        s = load_scenario(spec, sets)
        console.print(f"ok: {shown(s.name)} ({s.plant.kind}, {s.controller.kind}, {s.simulation.n_steps} steps)",
                      highlight=False)


def register(app: typer.Typer) -> None:
    app.command("run")(run)
    app.command("compare")(compare)
    app.command("presets")(presets)
    app.command("controllers")(controllers)
    app.add_typer(scenario_app, name="scenario")
