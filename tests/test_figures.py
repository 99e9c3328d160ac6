"""Every figure the project writes: each axis says what it shows and in which unit, and a
controller keeps one colour and line style across the figures of a report.

The figures keep their axes' labels and legend styles in their PNG metadata
(:func:`neuroadapt.faces.plots.describe`); these tests read the written files back."""

from __future__ import annotations

import re

import pytest
from typer.testing import CliRunner

import neuroadapt as na
from neuroadapt.faces import plots
from neuroadapt.faces.cli import app

UNIT = re.compile(r"\[[^\]]+\]|\([^)]+\)")
SHORT = {"simulation.horizon": 0.5, "simulation.dt": 1e-3}


def check_axes(png) -> list[dict]:
    """Every visible axis of the figure in ``png`` has a label, and every numeric one a
    unit in brackets or parentheses; returns the axes' descriptions."""
    axes = plots.read_metadata(png)
    assert axes, f"{png.name}: no axes described"
    for i, ax in enumerate(axes):
        for which in ("x", "y"):
            text = ax[f"{which}label"]
            where = f"{png.name}, axes {i}, {which} axis"
            assert text.strip(), f"{where}: no label"
            if not ax[f"{which}categorical"]:
                assert UNIT.search(text), f"{where}: label {text!r} gives no unit in [..] or (..)"
    return axes


def controller_styles(figures: list[list[dict]], names) -> dict[str, set]:
    """Label → the set of (colour, line style) it is drawn with, over the figures, for the
    legend labels that name a controller (``names(label)`` gives the controller part or None)."""
    out: dict[str, set] = {}
    for axes in figures:
        for ax in axes:
            for label, st in ax["legend"].items():
                name = names(label)
                if name is not None:
                    out.setdefault(name, set()).add((st["color"], st["linestyle"]))
    return out


def _one_style_each(found: dict[str, set]) -> None:
    assert found, "no controller appears in a legend"
    for name, sts in found.items():
        colours = {c for c, _ in sts}
        assert len(colours) == 1, f"{name} is drawn in several colours: {sorted(colours)}"
    firsts = {name: sorted(sts)[0] for name, sts in found.items()}
    assert len(set(firsts.values())) == len(firsts), f"two controllers share a style: {firsts}"


def test_palette_is_one_style_per_controller():
    kinds = list(plots.COLOURS)
    assert len({plots.COLOURS[k] for k in kinds}) == len(kinds)
    assert plots.style("mlnn", "thesis") != plots.style("mlnn", "corrected")
    assert plots.style("mlnn", "corrected")["color"] == plots.style("mlnn")["color"]
    st = plots.styles({"a": ("mlnn", None), "b": ("mlnn", None), "c": ("pid", None)})
    assert st["a"] != st["b"] and st["a"]["color"] == st["b"]["color"] and st["c"] == plots.style("pid")


@pytest.mark.slow
def test_reproduction_figures(reproduction_dir):
    pngs = sorted((reproduction_dir / "figures").glob("*.png"))
    assert len(pngs) >= 20
    described = [check_axes(p) for p in pngs]

    names = sorted(plots.LABELS.values(), key=len, reverse=True)

    def controller(label):
        head = label.split(":")[0].strip()
        return head if any(head.startswith(n) for n in names) else None

    found = controller_styles(described, controller)
    _one_style_each(found)
    for name, sts in found.items():  # the palette's colour of the controller's kind
        kind = next(k for k, v in plots.LABELS.items() if name.startswith(v))
        assert {c for c, _ in sts} == {plots.COLOURS[kind]}, name
    # the weight-norm axis says what it is, not "SI units of the estimate"
    wn = plots.read_metadata(reproduction_dir / "figures" / "weight_norm_thesis.png")
    assert wn[0]["ylabel"] == plots.NORM_LABEL and "Frobenius" in wn[0]["ylabel"]


@pytest.mark.slow
def test_animation_is_legible(reproduction_dir):
    from PIL import Image

    with Image.open(reproduction_dir / "mlnn_arm.gif") as im:
        assert min(im.size) >= 480


def test_run_and_compare_figures(tmp_path):
    r = CliRunner().invoke(app, ["run", "thesis-2link", "--controller", "mlnn", "--out", str(tmp_path / "run"),
                                 *[f"--set={k}={v}" for k, v in SHORT.items()]])
    assert r.exit_code == 0, r.output
    for png in (tmp_path / "run" / "figures").glob("*.png"):
        check_axes(png)
    r = CliRunner().invoke(app, ["compare", "thesis-2link", "-c", "pid,adaptive,mlnn:thesis,mlnn:corrected",
                                 "--out", str(tmp_path / "cmp"), *[f"--set={k}={v}" for k, v in SHORT.items()]])
    assert r.exit_code == 0, r.output
    pngs = sorted((tmp_path / "cmp" / "figures").glob("*.png"))
    assert len(pngs) >= 5
    described = [check_axes(p) for p in pngs]
    labels = {"pid": ("pid", None), "adaptive": ("adaptive", None), "mlnn/thesis": ("mlnn", "thesis"),
              "mlnn/corrected": ("mlnn", "corrected")}
    found = controller_styles(described, lambda lb: lb.split(":")[0] if lb.split(":")[0] in labels else None)
    _one_style_each(found)
    for lb, (kind, variant) in labels.items():
        st = plots.style(kind, variant)
        assert st["color"] in {c for c, _ in found[lb]}, lb
    # the comparison for people: headers in words with units, at most about eight columns
    md = (tmp_path / "cmp" / "comparison.md").read_text()
    heads = [ln for ln in md.splitlines() if ln.startswith("| controller")]
    assert len(heads) == 2 and all(ln.count("|") - 1 <= 9 for ln in heads)
    assert "ISE (rad² s)" in heads[0] and "RMS of τ_in (at the joints) (N m)" in heads[1]


def test_sweep_figures(tmp_path):
    from neuroadapt.studies import sweep
    from neuroadapt.faces.reports import sweep_report

    d = {"name": "fig", "samples": 4, "seed": 1, "chunk_size": 4, "base": {"preset": "thesis-2link", "overrides": SHORT},
         "controllers": ["pid", "adaptive", {"kind": "mlnn", "variant": "corrected"}],
         "params": [{"path": "actuator.deadzone.d_plus", "kind": "uniform", "low": 0.3, "high": 0.4}]}
    sweep.run(sweep.from_dict(d), tmp_path / "out", progress=False, report=sweep_report.write_outputs)
    pngs = sorted((tmp_path / "out" / "figures").glob("*.png"))
    assert len(pngs) == 5
    described = [check_axes(p) for p in pngs]
    fields = plots.read_metadata(tmp_path / "out" / "figures" / "ise_vs_fields.png")
    assert fields[0]["xlabel"] == "actuator.deadzone.d_plus [N m]" and "rad² s" in fields[0]["ylabel"]
    found = controller_styles(described, lambda lb: lb if lb in ("pid", "adaptive", "mlnn") else None)
    _one_style_each(found)
    assert {c for c, _ in found["mlnn"]} == {plots.COLOURS["mlnn"]}
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "ISE (rad² s)" in md and "| metric |" in md


def test_tune_figures(tmp_path):
    optuna = pytest.importorskip("optuna")
    from neuroadapt.faces.reports import tune_report

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    study.optimize(lambda tr: (tr.suggest_float("kp", 0.1, 10.0) - 3.0) ** 2 + tr.suggest_float("kd", 0, 1), n_trials=8)
    tune_report.history_figure(study, 5.0, tmp_path / "history.png", objective_label="objective J, ISE (rad² s)",
                               colour=plots.COLOURS["pid"])
    tune_report.importance_figure({"kp": 0.8, "kd": 0.2}, tmp_path / "importance.png")
    h = check_axes(tmp_path / "history.png")
    assert h[0]["legend"]["trial"]["color"] == plots.COLOURS["pid"]
    imp = check_axes(tmp_path / "importance.png")
    assert imp[0]["ycategorical"]


def test_plot_result_axes_have_units():
    res = na.simulate(na.preset("thesis-2link", controller="mlnn", overrides=SHORT))
    fig = res.plot()
    for ax in plots.describe(fig):
        assert UNIT.search(ax["xlabel"]) and UNIT.search(ax["ylabel"]), ax


def test_describe_reads_errorbars_and_scatter():
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.subplots()
    ax.errorbar([1], [1], yerr=[0.1], color="#123456", label="eb")
    ax.scatter([1], [2], color="#abcdef", label="sc")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    d = plots.describe(fig)[0]
    assert d["legend"]["eb"]["color"] == "#123456" and d["legend"]["sc"]["color"] == "#abcdef"
    assert d["legend"]["sc"]["linestyle"] == "none" and d["legend"]["eb"]["linestyle"] == "-"
