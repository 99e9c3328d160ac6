"""Outputs of a sweep (a face): the summary tables, figures, the degradation sentences and a
self-contained HTML section, from the statistics of :mod:`neuroadapt.studies.sweep.analysis`."""

from __future__ import annotations

import io
import math
import os
from pathlib import Path

import numpy as np

from ...studies._outdir import remove_stale
from ...studies.sweep.analysis import DEGRADATION_FACTOR, _unit, degradation, summary


def _v(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v).lower() if isinstance(v, bool) else str(v)


def degradation_statement(items: list[dict], metric: str = "ise", factor: float = DEGRADATION_FACTOR) -> list[str]:
    """:func:`degradation` in words: one sentence per swept field and side, the
    controllers in the order in which they break (first the one that breaks at the level
    closest to the base value)."""
    out = []
    keys = list(dict.fromkeys((it["field"], it["side"]) for it in items))
    for field, side in keys:
        sub = [it for it in items if it["field"] == field and it["side"] == side]
        base = sub[0]["base"]
        unit = f" {sub[0]['unit']}" if sub[0].get("unit") else ""
        dist = (lambda it: abs(it["level"] - base) if it["level"] is not None else math.inf)
        per = {}
        for it in sub:
            per.setdefault(it["controller"], []).append(it)
        order = sorted(per, key=lambda lb: min(dist(it) for it in per[lb]))

        def where(it):
            g = ", ".join(f"{k} = {_v(v)}" for k, v in it["group"].items())
            g = f" with {g}" if g else ""
            if it["level"] is None:
                return f"not within the swept range{g} (at most {it['ratio']:.3g} × at {_v(it['at'])}{unit})"
            return f"at {_v(it['level'])}{unit}{g} ({it['ratio']:.3g} ×)"

        parts = [f"{lb} " + ", ".join(where(it) for it in sorted(per[lb], key=dist)) for lb in order]
        head = min(per[order[0]], key=dist)
        lead = (f"{order[0]} degrades first, {where(head)}" if head["level"] is not None
                else f"no controller's median exceeds {factor:g} × its nominal value")
        out.append(f"Along `{field}` ({side} the base value {_v(base)}{unit}), median {metric.upper()} against "
                   f"{factor:g} × its nominal value (the median at {_v(base)} in the base scenario's "
                   f"configuration): {lead}. Each controller: " + "; ".join(parts) + ".")
    return out


def gains_statement(plan) -> str:
    """Plain statement of the feedback gains on r of the compared controllers (docs/conventions.md §8.4)."""
    parts = [f"{lb}: {s.controller.gain_text()}" for lb, s in plan.bases.items() if s.controller.gains]
    text = ("The thesis compares controllers at unequal gains: with its gains the multilayer NN's robust "
            "terms give an effective feedback gain on r of at least 70, against K = 5 for the adaptive and "
            "single-layer NN controllers (docs/conventions.md §8.4). A lower error at a higher gain is not a like-for-like win; "
            "read error beside effort (the Pareto plot), or set match_effort. Gains in this sweep: "
            + "; ".join(parts) + ".")
    eff = getattr(plan, "effort", None)
    if eff:
        text += (" Effort matched: every controller's feedback gains were scaled so that its RMS torque on the "
                 "nominal scenario is " + ", ".join(f"{lb} ×{eff[lb]['scale']:.4g} → {eff[lb]['rms_tau']:.4g} N m"
                                                      for lb in plan.labels if lb in eff)
                 + f" (target {next(iter(eff.values()))['target_rms_tau']:g} N m).")
    return text


# ---- figures --------------------------------------------------------------------------
def _ok(df):
    return df[df["status"] == "ok"]


#: Axis labels of the metrics the figures plot (quantity and unit, docs/conventions.md §7).
AXIS = {"ise": "ISE = ∫‖e‖² dt [rad² s]", "itae": "ITAE = ∫t‖e‖₁ dt [rad s²]", "rms_tau": "RMS torque τ [N m]"}


def _styles(df, labels) -> dict[str, dict]:
    """One style per controller label (neuroadapt.faces.plots.styles), from the table's kind and variant."""
    from ..plots import styles

    kv = {}
    for lb in labels:
        sub = df[df["controller"] == lb]
        kind = str(sub["kind"].iloc[0]) if len(sub) and "kind" in sub else lb
        variant = (str(sub["variant"].iloc[0]) or None) if len(sub) and "variant" in sub else None
        kv[lb] = (kind, variant)
    return styles(kv)


def field_axis_label(path: str, base=None) -> str:
    """Axis label of a swept field: its path and the unit from the scenario schema's
    description (``[N m]`` …), e.g. ``actuator.deadzone.d_plus [N m]``.

    ``base`` (a Scenario) resolves the controller's fields; a field whose description
    gives no unit is labelled "(unit: see docs/scenario.md)".
    """
    unit = _unit(base, path) if base is not None else ""
    return f"{path} [{unit}]" if unit else f"{path} (unit: see docs/scenario.md)"


def fig_box(df, labels):
    import matplotlib.pyplot as plt

    from ..plots import CATEGORICAL

    ok = _ok(df)
    st = _styles(df, labels)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for ax, m in zip(axes, ("ise", "itae")):
        data = [ok.loc[ok["controller"] == lb, m].to_numpy() for lb in labels]
        keep = [(lb, d) for lb, d in zip(labels, data) if d.size]
        if keep:
            parts = ax.violinplot([d for _, d in keep], showextrema=False)
            for body, (lb, _) in zip(parts["bodies"], keep):
                body.set_facecolor(st[lb]["color"])
                body.set_alpha(0.35)
            box = ax.boxplot([d for _, d in keep], widths=0.15)
            for line, (lb, _) in zip(box["medians"], keep):
                line.set_color(st[lb]["color"])
                line.set_linestyle(st[lb]["linestyle"])
            ax.set_xticks(range(1, len(keep) + 1), [lb for lb, _ in keep])
            ax.xaxis.set_gid(CATEGORICAL)  # the ticks name controllers
            if min(d.min() for _, d in keep) > 0:
                ax.set_yscale("log")
        ax.set_title(f"{m.upper()} over the samples (not diverged)")
        ax.set_xlabel("controller")
        ax.set_ylabel(AXIS[m])
    return fig


def fig_vs_fields(df, labels, metric="ise", base=None):
    import matplotlib.pyplot as plt

    fields = [c for c in df.columns if c.startswith("in:")
              and np.issubdtype(df[c].dtype, np.number) and df[c].nunique() > 1]
    n = max(1, len(fields))
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.3 * rows), layout="constrained", squeeze=False)
    ok = _ok(df)
    st = _styles(df, labels)
    for ax, f in zip(axes.flat, fields):
        for lb in labels:
            sub = ok[ok["controller"] == lb]
            ax.scatter(sub[f], sub[metric], s=10, label=lb, alpha=0.7, color=st[lb]["color"],
                       marker="o" if st[lb]["linestyle"] == "-" else "^")
        ax.set_xlabel(field_axis_label(f[3:], base))
        ax.set_ylabel(AXIS[metric])
        if len(ok) and (ok[metric] > 0).all():
            ax.set_yscale("log")
    for ax in list(axes.flat)[len(fields):]:
        ax.axis("off")
    if not fields:
        axes.flat[0].text(0.5, 0.5, "no numeric swept field", ha="center", va="center")
        axes.flat[0].set_axis_off()
    if axes.flat[0].get_legend_handles_labels()[0]:
        axes.flat[0].legend(fontsize=7)
    return fig


def fig_effort_scatter(df, labels):
    import matplotlib.pyplot as plt

    ok = _ok(df)
    st = _styles(df, labels)
    fig, ax = plt.subplots(figsize=(6, 4.5), layout="constrained")
    for lb in labels:
        sub = ok[ok["controller"] == lb]
        ax.scatter(sub["rms_tau"], sub["ise"], s=12, alpha=0.7, label=lb, color=st[lb]["color"],
                   marker="o" if st[lb]["linestyle"] == "-" else "^")
    ax.set_xlabel(AXIS["rms_tau"])
    ax.set_ylabel(AXIS["ise"])
    if len(ok) and (ok["ise"] > 0).all():
        ax.set_yscale("log")
    ax.set_title("Error against effort, every sample")
    if ax.get_legend_handles_labels()[0]:
        ax.legend()
    return fig


def pareto_front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the points not dominated in (x, y), both minimised, by increasing x."""
    order = np.lexsort((y, x))
    front, best = [], math.inf
    for i in order:
        if y[i] < best:
            front.append(i)
            best = y[i]
    return np.array(front, dtype=int)


def fig_pareto(df, labels, target=None):
    import matplotlib.pyplot as plt

    ok = _ok(df)
    st = _styles(df, labels)
    fig, ax = plt.subplots(figsize=(6, 4.5), layout="constrained")
    med = []
    for lb in labels:
        sub = ok[ok["controller"] == lb]
        if not len(sub):
            continue
        x, y = sub["rms_tau"].to_numpy(), sub["ise"].to_numpy()
        mx, my = np.median(x), np.median(y)
        xe = [[mx - np.quantile(x, 0.05)], [np.quantile(x, 0.95) - mx]]
        ye = [[my - np.quantile(y, 0.05)], [np.quantile(y, 0.95) - my]]
        ax.errorbar([mx], [my], xerr=xe, yerr=ye, fmt="o" if st[lb]["linestyle"] == "-" else "^", capsize=3,
                    label=lb, color=st[lb]["color"])
        med.append((lb, mx, my))
    if med:
        xs, ys = np.array([m[1] for m in med]), np.array([m[2] for m in med])
        f = pareto_front(xs, ys)
        ax.plot(xs[f], ys[f], "k--", lw=1, label="Pareto front (medians)")
    if target is not None:
        ax.axvline(target, color="grey", lw=0.8, ls=":", label=f"matched RMS τ = {target:g}")
    ax.set_xlabel("RMS torque τ [N m] (median, 5–95 %)")
    ax.set_ylabel("ISE = ∫‖e‖² dt [rad² s] (median, 5–95 %)")
    if len(ok) and (ok["ise"] > 0).all():
        ax.set_yscale("log")
    ax.set_title("Error–effort Pareto plot")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    return fig


def _save(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    from ..plots import png_metadata

    fig.savefig(buf, format="png", dpi=110, metadata=png_metadata(fig))
    plt.close(fig)
    data = buf.getvalue()
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def summary_view(summ) -> list[dict]:
    """The summary for people: one row per controller × metric, the metric in words with
    its unit, 4 significant digits (summary.csv keeps every statistic at full precision)."""
    from ...simulation.metrics import heading

    out = []
    for r in summ.to_dict("records"):
        def num(k):
            v = r[k]
            return None if isinstance(v, float) and math.isnan(v) else v

        def pm(a, b):
            from ..._format import fmt

            return "—" if num(a) is None else f"{fmt(num(a))} ± {fmt(num(b))}"

        def span(a, b):
            from ..._format import fmt

            return "—" if num(a) is None else f"{fmt(num(a))} – {fmt(num(b))}"

        out.append({"controller": r["controller"], "metric": heading(r["metric"]),
                    "not diverged": f"{r['n_ok']} of {r['n']}", "median": num("median"),
                    "5 % – 95 %": span("q05", "q95"), "worst": num("worst"), "mean ± std": pm("mean", "std")})
    return out


def blocks(plan, summ, figures: dict[str, str], degrade: list[str] | None = None) -> list:
    """The sweep's report section as blocks of :mod:`neuroadapt.faces.reports._report` (the
    reproduction report's renderer), figures given as paths relative to the report."""
    from ._report import Bullets, Heading, Image, Para, Table

    d = plan.definition
    dists = [f"`{p.path}`: {p.kind}" + (" (scale)" if p.mode == "scale" else "") + ", "
             + ", ".join(f"{k} = {v}" for k, v in p.model_dump().items()
                         if k not in ("path", "kind", "mode", "per_entry") and v is not None)
             + (", per entry" if p.per_entry else "") for p in d.params]
    rows = summary_view(summ)
    captions = {"box_ise_itae.png": "ISE and ITAE per controller (violin and box, samples not diverged).",
                "ise_vs_fields.png": "ISE against each swept field.",
                "itae_vs_fields.png": "ITAE against each swept field.",
                "ise_vs_rms_tau.png": "ISE against RMS torque, every sample.",
                "pareto.png": "Error–effort Pareto plot: median and 5–95 % of ISE and RMS torque per controller."}
    return [Heading(2, f"Robustness sweep: {d.name}"), *([Para(d.description)] if d.description else []),
            Para(f"{d.samples} samples × {len(plan.bases)} controllers ({', '.join(plan.labels)}), seed {d.seed}: "
                 f"sample i draws from `SeedSequence([{d.seed}, i])`; definition hash `{plan.digest}`. "
                 "Statistics over the samples that did not diverge; `worst` is the largest value."),
            Bullets(dists or ["no swept field (repeated nominal runs)"]),
            Para("**Unequal gains.** " + gains_statement(plan)),
            *([Heading(3, "Where each controller degrades"), Bullets(degrade)] if degrade else []),
            Table(rows),
            Para("summary.csv has every statistic at full precision."),
            *[Image(path, captions.get(Path(path).name, Path(path).name)) for path in figures.values()]]


def write_outputs(plan, df, out: Path) -> dict[str, Path]:
    """Write ``summary.csv``, ``summary.md``, the figures and ``report.html`` into ``out``."""
    import matplotlib

    from ._report import to_html, to_markdown

    matplotlib.use("Agg")
    out = Path(out)
    labels = plan.labels
    summ = summary(df, labels)
    paths = {"summary.csv": out / "summary.csv", "summary.md": out / "summary.md", "report.html": out / "report.html"}
    _write_text(paths["summary.csv"], summ.to_csv(index=False, float_format="%.10g"))
    figdir = out / "figures"
    figdir.mkdir(exist_ok=True)
    remove_stale(figdir)  # figures a killed run was writing
    target = plan.definition.match_effort if plan.effort else None
    base = next(iter(plan.bases.values()), None)
    figures = {}
    for name, fig in (("box_ise_itae.png", fig_box(df, labels)), ("ise_vs_fields.png", fig_vs_fields(df, labels, "ise", base)),
                      ("itae_vs_fields.png", fig_vs_fields(df, labels, "itae", base)),
                      ("ise_vs_rms_tau.png", fig_effort_scatter(df, labels)),
                      ("pareto.png", fig_pareto(df, labels, target))):
        paths[name] = figdir / name
        _save(fig, paths[name])
        figures[name] = f"figures/{name}"
    degrade = degradation_statement(degradation(plan, df)) if "ise" in df.columns else []
    bl = blocks(plan, summ, figures, degrade)
    _write_text(paths["summary.md"], to_markdown(bl))
    _write_text(paths["report.html"], to_html(bl, out, f"Sweep {plan.definition.name}"))
    return paths


def _write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)
