"""Outputs of a tuning study: ``best.toml``, the trials, the before/after table, the
optimisation-history and parameter-importance figures, and a report (Markdown and a
self-contained HTML page with the figures embedded).

This is a face: it writes files and draws figures; nothing in the core imports it.
"""

from __future__ import annotations

import base64
import csv
import html
import json
import math
import os
import warnings
from pathlib import Path
from typing import Any

from ...studies import _outdir
from ...studies import tune as _t
from ..plots import png_metadata

#: Minimum completed trials before parameter importances are computed, and the top
#: quantile of trials PED-ANOVA contrasts with all of them (so at least two trials).
MIN_TRIALS_IMPORTANCE = 10
IMPORTANCE_QUANTILE = 0.2


def _fmt(v: Any) -> str:
    from ..._format import fmt

    return fmt(v)


def _metric(k: str) -> str:
    """A metric of the before/after table in words with its unit."""
    from ...simulation.metrics import UNITS, heading

    if k == "cost":
        return "cost J = error + w·effort (units of the error)"
    return heading(k) if k in UNITS else k


def before_after_rows(before: dict, after: dict) -> list[list[str]]:
    """Rows ``[set, metric, before, after, after/before]`` for the nominal scenario and the
    held-out Monte Carlo set (mean ± std and 90 % quantile over the samples that did not
    diverge; counts of diverged samples and of broken constraints).  ``cost`` is the
    per-run objective term J = m_err + w·m_eff."""
    rows = []

    def ratio(a, b):
        ok = isinstance(a, float) and isinstance(b, float) and a != 0.0 and math.isfinite(a) and math.isfinite(b)
        return _fmt(b / a) if ok else "—"

    rows.append(["nominal", "objective", _fmt(before["objective"]), _fmt(after["objective"]),
                 ratio(before["objective"], after["objective"])])
    if before["reason"] or after["reason"]:
        rows.append(["nominal", "infeasible because", before["reason"] or "—", after["reason"] or "—", "—"])
    for k in ("cost",) + _t.COLUMNS[1:]:
        a, b = before["nominal"].get(k), after["nominal"].get(k)
        rows.append(["nominal", _metric(k), _fmt(a), _fmt(b), ratio(a, b)])
    hb, ha = before["holdout"], after["holdout"]
    if ha or hb:
        n = ha.get("n", hb.get("n"))
        label = f"held-out ({n})"
        rows.append([label, "diverged", str(hb.get("diverged", "—")), str(ha.get("diverged", "—")), "—"])
        rows.append([label, "constraint broken", str(hb.get("violated", "—")), str(ha.get("violated", "—")), "—"])
        rows.append([label, "aggregate of cost", _fmt(hb.get("aggregate")), _fmt(ha.get("aggregate")),
                     ratio(hb.get("aggregate"), ha.get("aggregate"))])
        for k in ("cost",) + _t.COLUMNS[1:]:
            a, b = hb.get(k), ha.get(k)
            if a is None and b is None:
                continue
            fa = f"{_fmt(a['mean'])} ± {_fmt(a['std'])} (q90 {_fmt(a['q90'])})" if a else "—"
            fb = f"{_fmt(b['mean'])} ± {_fmt(b['std'])} (q90 {_fmt(b['q90'])})" if b else "—"
            rows.append([label, _metric(k), fa, fb, ratio(a["mean"] if a else None, b["mean"] if b else None)])
    return rows


def history_figure(study, before_value: float, path: Path, before_label: str = "starting gains",
                   objective_label: str = "objective J (units of its error metric)", colour: str = "tab:blue") -> None:
    """Objective per trial, best so far, failed trials, and the starting gains' value
    (``colour``: the tuned controller's, neuroadapt.faces.plots.style)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    complete = [tr for tr in study.get_trials(deepcopy=False) if tr.state.name == "COMPLETE"]
    done = [(tr.number, tr.value) for tr in complete if all(v <= 0 for v in tr.constraints.values())]
    broke = [(tr.number, tr.value) for tr in complete if any(v > 0 for v in tr.constraints.values())]
    if broke:
        bx, by = zip(*broke)
        ax.plot(bx, by, "x", ms=4, color="tab:gray", label="breaks a constraint")
    failed = [tr.number for tr in study.get_trials(deepcopy=False) if tr.state.name in ("FAIL", "PRUNED")]
    if done:
        x, y = zip(*sorted(done))
        ax.plot(x, y, "o", ms=4, color=colour, label="trial")
        best, run = [], math.inf
        for v in y:
            run = min(run, v)
            best.append(run)
        ax.step(x, best, where="post", color="k", label="best so far")
        positive = all(v > 0 for v in y) and (not math.isfinite(before_value) or before_value > 0)
        if positive:
            ax.set_yscale("log")
    if math.isfinite(before_value):
        ax.axhline(before_value, ls="--", color="tab:gray", label=before_label)
    for i, n in enumerate(failed):
        ax.axvline(n, color="tab:red", alpha=0.25, lw=1, label="failed / pruned" if i == 0 else None)
    ax.set_xlabel("trial number (count)")
    ax.set_ylabel(objective_label)
    ax.set_title(f"optimisation history — study {study.study_name}")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, metadata=png_metadata(fig))
    plt.close(fig)


def importances(study, n_params: int) -> tuple[dict[str, float] | None, str]:
    """PED-ANOVA importances (Watanabe et al. 2023: how much the distribution of each
    parameter among the best ``IMPORTANCE_QUANTILE`` of the trials differs from its
    distribution among all of them; deterministic, no scikit-learn), or None with the
    reason they are not computed."""
    import optuna

    n_done = len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))
    if n_params < 2:
        return None, "one tuned parameter: importance is trivially 1 and not computed"
    if n_done < MIN_TRIALS_IMPORTANCE:
        return None, (f"{n_done} completed trials; parameter importance needs at least "
                      f"{MIN_TRIALS_IMPORTANCE}")
    try:
        ev = optuna.importance.PedAnovaImportanceEvaluator(target_quantile=IMPORTANCE_QUANTILE)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return dict(optuna.importance.get_param_importances(study, evaluator=ev)), ""
    except (RuntimeError, ValueError, ZeroDivisionError) as err:
        return None, f"parameter importance could not be computed: {err}"


def importance_figure(imp: dict[str, float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(imp)[::-1]
    fig, ax = plt.subplots(figsize=(7, 0.5 * len(names) + 1.5), dpi=110)
    ax.barh(names, [imp[n] for n in names], color="tab:blue")
    ax.set_xlabel("PED-ANOVA importance (normalised, sums to 1)")
    ax.set_ylabel("tuned gain (name)")
    ax.set_title("parameter importance")
    fig.tight_layout()
    fig.savefig(path, metadata=png_metadata(fig))
    plt.close(fig)


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _html_table(header: list[str], rows: list[list[str]]) -> str:
    h = "".join(f"<th>{html.escape(c)}</th>" for c in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def write(t: "_t.Tuning", study, out: Path) -> dict:
    """Write every output into the folder ``out`` (which must exist).  Returns the summary
    (also written as ``summary.json``)."""
    import optuna

    out = Path(out)
    best_s, best_tr = _t.best(t, study)
    best_s.to_toml(out / "best.toml")
    before = _t.summary(t, t.base)
    after = _t.summary(t, best_s)
    rows = before_after_rows(before, after)
    states = {s.name: 0 for s in optuna.trial.TrialState}
    for tr in study.get_trials(deepcopy=False):
        states[tr.state.name] += 1
    trials = _t.trial_rows(study)
    keys = list(dict.fromkeys(k for r in trials for k in r))
    with open(out / "trials.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(trials)
    from ...simulation.metrics import UNITS
    from ..plots import style

    o = t.spec.objective
    history_figure(study, before["objective"], out / "history.png",
                   "starting gains" + (" (infeasible)" if before["reason"] else ""),
                   f"objective J, {o.error.upper()}" + (f" + {o.effort_weight:g}·{o.effort}" if o.effort != "none" else "")
                   + f" ({UNITS[o.error]})", style(t.base.controller.kind, getattr(t.base.controller, "variant", None))["color"])
    imp, why = importances(study, len(t.params))
    if imp is not None:
        importance_figure(imp, out / "importance.png")
    o = t.spec.objective
    form = {"none": "nominal scenario", "mean_std": f"mean + {o.lam:g}·std over the Monte Carlo tuning set",
            "quantile": f"{o.quantile:g}-quantile over the Monte Carlo tuning set"}[o.robust]
    obj = o.error.upper() + (f" + {o.effort_weight:g}·{o.effort}" if o.effort != "none" else "")
    mc = t.spec.monte_carlo
    summary = {
        "study": study.study_name, "tune_file": t.source, "base": t.base.name,
        "controller": t.base.controller.kind, "objective": obj, "form": form,
        "sampler": t.spec.study.sampler, "pruner": t.spec.study.pruner, "seed": t.spec.study.seed,
        "trials": states, "best_trial": best_tr.number, "best_value": best_tr.value,
        "best_params": best_tr.params, "start_params": _t.start_values(t),
        "before": before, "after": after, "importance": imp, "importance_note": why,
        "monte_carlo": None if mc is None else {"tune_seed": mc.seed, "tune_samples": mc.samples,
                                                "holdout_seed": mc.holdout_seed,
                                                "holdout_samples": mc.holdout_samples},
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    header = ["set", "metric", "before (starting gains)", "after (best trial)", "after / before"]
    gains = [[p.name, _fmt(summary["start_params"][p.name]), _fmt(best_tr.params[p.name]),
              f"[{p.low:g}, {p.high:g}] {'log' if p.log else 'linear'}"] for p in t.params]
    gh = ["gain", "start", "best", "range"]
    state_line = ", ".join(f"{k.lower()} {v}" for k, v in states.items() if v)
    intro = (f"Study **{study.study_name}** ({t.spec.study.sampler}, seed {t.spec.study.seed}, pruner "
             f"{t.spec.study.pruner}) tuned the {t.base.controller.kind} gains of *{t.base.name}* on "
             f"**{obj}** ({form}). Trials: {state_line}. Best: trial {best_tr.number}, objective "
             f"{best_tr.value:.6g}.")
    hold = ("" if mc is None else
            f"The held-out Monte Carlo set has {mc.holdout_samples} samples drawn with seed "
            f"{mc.holdout_seed} (the tuning set uses seed {mc.seed}).")
    imp_md = "![parameter importance](importance.png)" if imp is not None else f"*{why}.*"
    md = "\n\n".join([
        f"## Gain tuning: {study.study_name}", intro, _md_table(gh, gains),
        "### Before / after", hold, _md_table(header, rows),
        "### Optimisation history", "![optimisation history](history.png)",
        "### Parameter importance", imp_md,
        "The tuned scenario is `best.toml` (`neuroadapt run best.toml`); every trial is in `trials.csv`.",
    ]) + "\n"
    (out / "report.md").write_text(md)

    def img(name):
        data = base64.b64encode((out / name).read_bytes()).decode()
        return f'<img alt="{name}" src="data:image/png;base64,{data}">'

    imp_html = img("importance.png") if imp is not None else f"<p><em>{html.escape(why)}.</em></p>"
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Gain tuning: {html.escape(study.study_name)}</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}}
table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:.25em .6em;text-align:left}}
img{{max-width:100%}}</style></head><body>
<h2>Gain tuning: {html.escape(study.study_name)}</h2>
<p>{html.escape(intro.replace('**', '').replace('*', ''))}</p>
{_html_table(gh, gains)}
<h3>Before / after</h3><p>{html.escape(hold)}</p>
{_html_table(header, rows)}
<h3>Optimisation history</h3>{img("history.png")}
<h3>Parameter importance</h3>{imp_html}
<p>The tuned scenario is <code>best.toml</code>; every trial is in <code>trials.csv</code>.</p>
</body></html>
"""
    (out / "report.html").write_text(page)
    return summary


def write_report(t: "_t.Tuning", study, out: Path) -> dict:
    """Write :data:`neuroadapt.studies.tune.OUTPUTS` into a temporary folder inside ``out``, then move each into
    ``out`` (a failed report leaves the earlier files as they were)."""
    with _outdir.scratch(out, "report") as tmp:  # .report.tmp-PID-…, stale ones removed first
        summ = write(t, study, tmp)
        for name in _t.OUTPUTS:
            if (tmp / name).exists():
                os.replace(tmp / name, out / name)
            elif (out / name).exists():  # e.g. an importance figure from an earlier run
                (out / name).unlink()
    return summ
