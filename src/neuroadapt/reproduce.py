"""The thesis study, reproduced: Table 4.1 (one link) and Table 5.1 (two links), the
figures 3.1–5.7, verdicts on the thesis's claims, an HTML/Markdown report and a GIF.

:func:`run_study` simulates every case, :func:`table_4_1`, :func:`table_5_1` and
:func:`verdicts` turn the metrics into rows (plain dicts), and :func:`reproduce_thesis`
writes everything into one folder.  The claims tested are the rankings and the ratios
between controllers (SPEC §7); a ratio "reproduces" when ours is within a factor
:data:`RATIO_FACTOR` of the thesis's, i.e.

.. math:: 1/F \\le \\frac{m_X / m_{\\mathrm{ref}}}{m^{\\mathrm{thesis}}_X / m^{\\mathrm{thesis}}_{\\mathrm{ref}}} \\le F .

No gain is tuned here: every case is the preset with the thesis's gains.
"""

from __future__ import annotations

import csv
import io
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .scenario import Scenario, preset
from .simulate import Result, simulate

#: Table 4.1 of the thesis: RMS of e, one link (4.29).
THESIS_TABLE_4_1 = {"pid": 6.523, "state_feedback": 120.1, "adaptive": 1.097}

#: Table 5.1 of the thesis: (ISE, ITAE) summed over both links, 10 s.
THESIS_TABLE_5_1 = {"pid": (12716.0, 196830.0), "adaptive": (2042.4, 25355.0),
                    "slnn": (1036.6, 14006.0), "mlnn": (500.0, 6088.1)}

#: A ratio between controllers reproduces when ours is within this factor of the thesis's.
RATIO_FACTOR = 2.0

#: Recording stride of the study's runs (metrics are accumulated on every step anyway).
STRIDE = 10

#: Link lengths the animation is drawn with [m] (not in the thesis; drawing only).
LINK_LENGTHS = (1.0, 1.0)

#: The one-link desired path (SPEC §4; the thesis gives none).
ONE_LINK_PATH = "q_d(t) = 2.5 + 1.2 sin t [rad]"

ProgressFn = Callable[[str], None]


@dataclass(frozen=True)
class Case:
    """One run of the study: a preset with a controller (and variant)."""

    key: str
    preset: str
    controller: str
    variant: str | None = None
    in_thesis: bool = True

    @property
    def label(self) -> str:
        from .plots import LABELS

        name = LABELS[self.controller]
        if self.variant:
            name += f" ({self.variant})"
        return name if self.in_thesis else f"{name} [not in thesis]"

    def scenario(self) -> Scenario:
        return preset(self.preset, controller=self.controller, variant=self.variant,
                      overrides={"simulation.stride": STRIDE})


CASES: tuple[Case, ...] = (
    Case("1link-pid", "thesis-1link", "pid"),
    Case("1link-state_feedback", "thesis-1link", "state_feedback"),
    Case("1link-adaptive", "thesis-1link", "adaptive"),
    Case("1link-composite", "thesis-1link", "composite", in_thesis=False),
    Case("2link-pid", "thesis-2link", "pid"),
    Case("2link-adaptive", "thesis-2link", "adaptive"),
    Case("2link-slnn-thesis", "thesis-2link", "slnn", "thesis"),
    Case("2link-mlnn-thesis", "thesis-2link", "mlnn", "thesis"),
    Case("2link-slnn-corrected", "thesis-2link", "slnn", "corrected"),
    Case("2link-mlnn-corrected", "thesis-2link", "mlnn", "corrected"),
    Case("2link-composite", "thesis-2link", "composite", in_thesis=False),
)

#: The two-link cases of each variant set, in the order of Table 5.1.
VARIANT_SETS = {
    "thesis": ("2link-pid", "2link-adaptive", "2link-slnn-thesis", "2link-mlnn-thesis", "2link-composite"),
    "corrected": ("2link-pid", "2link-adaptive", "2link-slnn-corrected", "2link-mlnn-corrected", "2link-composite"),
}
ONE_LINK = ("1link-pid", "1link-state_feedback", "1link-adaptive", "1link-composite")

#: How many times :func:`reproduce_thesis` calls its progress function (once per step,
#: as the step starts): every simulation, five figure groups, the animation, the report.
PROGRESS_STEPS = len(CASES) + 3 + len(VARIANT_SETS) + 2


@dataclass(frozen=True)
class Study:
    """Every case's scenario, result and wall time [s]."""

    cases: dict[str, Case]
    results: dict[str, Result]
    wall: dict[str, float]


def run_study(progress: ProgressFn | None = None) -> Study:
    """Simulate every case of :data:`CASES` (thesis gains, no tuning)."""
    results, wall = {}, {}
    for case in CASES:
        if progress:
            progress(f"simulating {case.key}")
        start = time.perf_counter()
        results[case.key] = simulate(case.scenario())
        wall[case.key] = time.perf_counter() - start
    return Study({c.key: c for c in CASES}, results, wall)


# ---- tables ----------------------------------------------------------------------------
def _ranks(values: dict[str, float]) -> dict[str, int]:
    """Rank 1 = smallest value."""
    order = sorted(values, key=lambda k: values[k])
    return {k: i + 1 for i, k in enumerate(order)}


def within_factor(ours: float, thesis: float, factor: float = RATIO_FACTOR) -> bool:
    """``1/factor <= ours/thesis <= factor``."""
    q = ours / thesis
    return bool(1.0 / factor <= q <= factor)


def effective_gain(result: Result) -> np.ndarray | None:
    r"""The feedback gain on r over time, where the law has one.

    MLNN: :math:`K + c_v (\bar v + \lVert \hat V \rVert)^2 + c_w (\bar w + \lVert \hat W \rVert)^2`
    (spectral norms in the thesis variant, Frobenius in the corrected one, SPEC row 7);
    adaptive, composite, SLNN: K; PID, state feedback: none (``None``).
    """
    c = result.scenario.controller
    if c.kind == "mlnn":
        W, V = result.states["W_hat"], result.states["V_hat"]
        order = 2 if c.variant == "thesis" else "fro"
        nW = np.linalg.norm(W, ord=order, axis=(1, 2))
        nV = np.linalg.norm(V, ord=order, axis=(1, 2))
        return c.K + c.c_v * (c.v_bar + nV) ** 2 + c.c_w * (c.w_bar + nW) ** 2
    if c.kind in ("adaptive", "composite", "slnn"):
        return np.full(result.t.size, float(c.K))
    return None


def _effort(m: dict) -> dict:
    return {"rms_tau": m["rms_tau"], "max_tau": m["max_tau"], "int_tau2": m["int_tau2"], "tv_u": m["tv_u"]}


def table_4_1(study: Study) -> list[dict]:
    """Table 4.1: one link, RMS of e (4.29), ours beside the thesis's, ratios to the
    classical adaptive controller (the thesis's best), ranks, effort."""
    ref = "adaptive"
    ours = {study.cases[k].controller: study.results[k].metrics["rms_e"] for k in ONE_LINK}
    ranks = _ranks({k: v for k, v in ours.items() if k in THESIS_TABLE_4_1})
    thesis_ranks = _ranks(THESIS_TABLE_4_1)
    rows = []
    for key in ONE_LINK:
        case, m = study.cases[key], study.results[key].metrics
        ctrl = case.controller
        th = THESIS_TABLE_4_1.get(ctrl)
        ratio = ours[ctrl] / ours[ref]
        th_ratio = th / THESIS_TABLE_4_1[ref] if th is not None else None
        rows.append({
            "controller": ctrl, "label": case.label, "in_thesis": _yn(case.in_thesis),
            "rms_e": ours[ctrl], "thesis_rms_e": th,
            "ratio_to_adaptive": ratio, "thesis_ratio_to_adaptive": th_ratio,
            "ratio_within_factor": (_yn(within_factor(ratio, th_ratio)) if th_ratio is not None and ctrl != ref else ""),
            "rank": ranks.get(ctrl, ""), "thesis_rank": thesis_ranks.get(ctrl, ""),
            "rms_r": m["rms_r"], "ise": m["ise"], "raw_ise": m["raw_ise"],
            "rms_est_error": m.get("rms_est_error"), **_effort(m),
        })
    return rows


def table_5_1(study: Study, variant_set: str) -> list[dict]:
    """Table 5.1 for one variant set: ISE and ITAE summed over joints, true integrals
    and the thesis's raw sample sums, the thesis's numbers, ratios to the MLNN (the
    thesis's best), ranks, estimation error, effective gain on r and effort."""
    keys = VARIANT_SETS[variant_set]
    res = {k: study.results[k] for k in keys}
    mlnn = keys[3]
    rows = []
    ranked = {}
    for metric in ("ise", "raw_ise", "itae", "raw_itae"):
        ranked[metric] = _ranks({study.cases[k].controller: res[k].metrics[metric] for k in keys[:4]})
    th_rank_ise = _ranks({k: v[0] for k, v in THESIS_TABLE_5_1.items()})
    th_rank_itae = _ranks({k: v[1] for k, v in THESIS_TABLE_5_1.items()})
    for key in keys:
        case, m = study.cases[key], res[key].metrics
        ctrl = case.controller
        th = THESIS_TABLE_5_1.get(ctrl)
        row = {"variant_set": variant_set, "controller": ctrl, "variant": case.variant or "",
               "label": case.label, "in_thesis": _yn(case.in_thesis)}
        for i, metric in enumerate(("ise", "itae")):
            th_v = th[i] if th else None
            th_ref = THESIS_TABLE_5_1["mlnn"][i]
            th_ratio = th_v / th_ref if th else None
            row[metric] = m[metric]
            row[f"raw_{metric}"] = m[f"raw_{metric}"]
            row[f"thesis_{metric}"] = th_v
            row[f"raw_{metric}_over_thesis"] = m[f"raw_{metric}"] / th_v if th else None
            for conv in (metric, f"raw_{metric}"):
                ratio = m[conv] / res[mlnn].metrics[conv]
                row[f"{conv}_ratio_to_mlnn"] = ratio
                row[f"{conv}_ratio_within_factor"] = (
                    _yn(within_factor(ratio, th_ratio)) if th and ctrl != "mlnn" else "")
            row[f"thesis_{metric}_ratio_to_mlnn"] = th_ratio
        for metric in ("ise", "raw_ise", "itae", "raw_itae"):
            row[f"rank_{metric}"] = ranked[metric].get(ctrl, "") if case.in_thesis else ""
        row["thesis_rank_ise"] = th_rank_ise.get(ctrl, "") if case.in_thesis else ""
        row["thesis_rank_itae"] = th_rank_itae.get(ctrl, "") if case.in_thesis else ""
        row["rms_e"] = m["rms_e"]
        row["rms_r"] = m["rms_r"]
        row["rms_est_error"] = m.get("rms_est_error")
        g = effective_gain(res[key])
        row["gain_on_r_min"] = float(g.min()) if g is not None else None
        row["gain_on_r_mean"] = float(g.mean()) if g is not None else None
        row.update(_effort(m))
        rows.append(row)
    return rows


def _yn(flag: bool) -> str:
    return "yes" if flag else "no"


def _order(values: dict[str, float]) -> list[str]:
    return sorted(values, key=lambda k: values[k])


def verdicts(study: Study) -> list[dict]:
    """One row per claim of the thesis: what it claims, what we find, the criterion and
    whether it reproduces."""
    from .plots import LABELS

    out = []

    def add(table, vset, claim, ours, thesis, criterion, ok):
        out.append({"table": table, "variant_set": vset, "claim": claim, "ours": ours, "thesis": thesis,
                    "criterion": criterion, "reproduced": _yn(ok)})

    def names(order):
        return " < ".join(LABELS[k] for k in order)

    rows41 = {r["controller"]: r for r in table_4_1(study) if r["in_thesis"] == "yes"}
    ours = {k: r["rms_e"] for k, r in rows41.items()}
    add("4.1", "—", "ranking by RMS of e", names(_order(ours)), names(_order(THESIS_TABLE_4_1)),
        "same order", _order(ours) == _order(THESIS_TABLE_4_1))
    for k in ("pid", "state_feedback"):
        r = rows41[k]
        add("4.1", "—", f"RMS e ratio {LABELS[k]} / Classical adaptive", f"{r['ratio_to_adaptive']:.3g}",
            f"{r['thesis_ratio_to_adaptive']:.3g}", f"within a factor {RATIO_FACTOR:g}",
            r["ratio_within_factor"] == "yes")
    for vset in VARIANT_SETS:
        rows = {r["controller"]: r for r in table_5_1(study, vset) if r["in_thesis"] == "yes"}
        for metric, idx in (("ise", 0), ("itae", 1)):
            th = {k: v[idx] for k, v in THESIS_TABLE_5_1.items()}
            for conv, conv_name in ((metric, "true integral"), (f"raw_{metric}", "raw sample sum")):
                mine = {k: r[conv] for k, r in rows.items()}
                add("5.1", vset, f"ranking by {metric.upper()} ({conv_name})", names(_order(mine)),
                    names(_order(th)), "same order", _order(mine) == _order(th))
            for k in ("pid", "adaptive", "slnn"):
                r = rows[k]
                for conv, conv_name in ((metric, "true integral"), (f"raw_{metric}", "raw sample sum")):
                    add("5.1", vset, f"{metric.upper()} ratio {LABELS[k]} / Multilayer NN ({conv_name})",
                        f"{r[f'{conv}_ratio_to_mlnn']:.3g}", f"{r[f'thesis_{metric}_ratio_to_mlnn']:.3g}",
                        f"within a factor {RATIO_FACTOR:g}", r[f"{conv}_ratio_within_factor"] == "yes")
            for k in ("pid", "adaptive", "slnn", "mlnn"):
                r = rows[k]
                q = r[f"raw_{metric}_over_thesis"]
                add("5.1", vset, f"absolute {metric.upper()} of {LABELS[k]} (raw-sum convention)",
                    f"{r[f'raw_{metric}']:.4g}", f"{r[f'thesis_{metric}']:.5g}",
                    f"within a factor {RATIO_FACTOR:g}", within_factor(q, 1.0))
        est = {k: rows[k]["rms_est_error"] for k in ("adaptive", "slnn", "mlnn")}
        add("§5.5", vset, "the MLNN gives the least estimation error (RMS of ‖f̂ − f‖)",
            ", ".join(f"{LABELS[k]} {v:.3g}" for k, v in est.items()), "Multilayer NN least",
            "MLNN has the smallest rms_est_error", min(est, key=est.get) == "mlnn")
        for metric, fig in (("rms_e", "5.6"), ("rms_r", "5.7")):
            vals = {k: rows[k][metric] for k in rows}
            add(f"Fig. {fig}", vset, f"the MLNN performs best in {'‖e‖' if metric == 'rms_e' else '‖r‖'} "
                f"({metric})", names(_order(vals)), "Multilayer NN best", "MLNN has the smallest value",
                _order(vals)[0] == "mlnn")
    return out


# ---- files -----------------------------------------------------------------------------
def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)


def write_csv(rows: list[dict], path: Path) -> None:
    """Rows (dicts with the same keys) as CSV, floats at full precision."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(rows[0].keys())
    for r in rows:
        w.writerow([_cell(v) for v in r.values()])
    path.write_text(buf.getvalue())


def fmt(v) -> str:
    """A cell for humans: 4 significant digits, blanks for missing."""
    if v is None or v == "":
        return "—" if v is None else ""
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def markdown_table(rows: list[dict], columns: list[str] | None = None) -> str:
    """A GitHub-flavoured Markdown table of ``rows``."""
    columns = columns or list(rows[0].keys())
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        lines.append("| " + " | ".join(fmt(r.get(c)).replace("|", "\\|") for c in columns) + " |")
    return "\n".join(lines) + "\n"


#: Columns of the Markdown tables (the CSV has them all).
COLUMNS_4_1 = ["label", "rms_e", "thesis_rms_e", "ratio_to_adaptive", "thesis_ratio_to_adaptive",
               "ratio_within_factor", "rank", "thesis_rank", "rms_tau", "max_tau"]
COLUMNS_5_1 = ["label", "ise", "raw_ise", "thesis_ise", "raw_ise_ratio_to_mlnn", "thesis_ise_ratio_to_mlnn",
               "raw_ise_ratio_within_factor", "rank_ise", "thesis_rank_ise", "itae", "raw_itae", "thesis_itae",
               "raw_itae_ratio_to_mlnn", "thesis_itae_ratio_to_mlnn", "raw_itae_ratio_within_factor",
               "rank_itae", "thesis_rank_itae"]
COLUMNS_EFFORT = ["label", "rms_e", "rms_est_error", "gain_on_r_min", "gain_on_r_mean", "rms_tau", "max_tau",
                  "int_tau2", "tv_u"]


def _figures(study: Study, figdir: Path, progress: ProgressFn | None) -> dict[str, str]:
    """Draw and save every figure; returns file base name → caption."""
    from . import plots

    R = study.results
    made: dict[str, str] = {}

    def save(fig, name, caption):
        plots.save_figure(fig, figdir / name)
        made[name] = caption
        fig.clear()

    if progress:
        progress("figures 3.1–3.2")
    act = R["2link-mlnn-thesis"].scenario.actuator
    dp, dm = R["2link-mlnn-thesis"].d_plus[:, 0], R["2link-mlnn-thesis"].d_minus[:, 0]
    widths = ([float(dp.min()), float(dp.max())], [float(dm.max()), float(dm.min())])
    save(plots.plot_deadzone(*widths), "fig_3_1_deadzone",
         "Figure 3.1: input deadzone (3.1) at the smallest and largest widths of the profile.")
    save(plots.plot_inverse_deadzone(act.inverse.dbar_plus, act.inverse.dbar_minus, *widths),
         "fig_3_2_inverse_deadzone", "Figure 3.2: inverse deadzone (3.2) and the compensated chain.")
    if progress:
        progress("figures 4.1–4.3")
    for num, key in (("4_1", "1link-pid"), ("4_2", "1link-state_feedback"), ("4_3", "1link-adaptive")):
        title = f"Figure {num.replace('_', '.')}: {study.cases[key].label} tracking control of a single link"
        save(plots.plot_tracking(R[key], title), f"fig_{num}_{key.split('-', 1)[1]}", title + ".")
    one = {study.cases[k].label: R[k] for k in ONE_LINK}
    figs = plots.plot_overlay(one)
    save(figs["torque"], "one_link_torque", "One link: control torque norm of every controller.")
    save(figs["error_norm_log"], "one_link_error_norm_log", "One link: |e| of every controller, log scale.")
    for f in figs.values():
        f.clear()
    if progress:
        progress("figures 5.2–5.5")
    for num, key in (("5_2", "2link-pid"), ("5_3", "2link-adaptive"), ("5_4", "2link-slnn-thesis"),
                     ("5_5", "2link-mlnn-thesis"), ("5_4", "2link-slnn-corrected"),
                     ("5_5", "2link-mlnn-corrected")):
        title = f"Figure {num.replace('_', '.')}: {study.cases[key].label} tracking control"
        save(plots.plot_tracking(R[key], title), f"fig_{num}_{key.split('-', 1)[1].replace('-', '_')}", title + ".")
    save(plots.plot_tracking(R["2link-composite"], "Composite adaptive tracking control (not in the thesis)"),
         "extra_composite_tracking", "Composite adaptive controller (not in the thesis): tracking.")
    for vset, keys in VARIANT_SETS.items():
        if progress:
            progress(f"figures 5.6–5.7, {vset} variants")
        sub = {study.cases[k].label: R[k] for k in keys}
        figs = plots.plot_overlay(sub)
        tag = f"{vset} variants of SLNN/MLNN; composite is not in the thesis"
        figs["error_norm"].axes[0].set_title(f"Figure 5.6: tracking error norm ‖e(t)‖, {vset} variants", fontsize=10)
        figs["filtered_error_norm"].axes[0].set_title(
            f"Figure 5.7: filtered tracking error norm ‖r(t)‖, {vset} variants", fontsize=10)
        save(figs["error_norm"], f"fig_5_6_error_norm_{vset}", f"Figure 5.6: ‖e‖ of every controller ({tag}).")
        save(figs["filtered_error_norm"], f"fig_5_7_filtered_error_norm_{vset}",
             f"Figure 5.7: ‖r‖ of every controller ({tag}).")
        save(figs["error_norm_log"], f"error_norm_log_{vset}", f"‖e‖ on a log scale ({tag}).")
        save(figs["torque"], f"torque_{vset}", f"Control torque norm ‖τ‖ ({tag}).")
        save(figs["estimation_error"], f"estimation_error_{vset}",
             f"Estimation error ‖f̂ − f‖ of the estimating controllers ({tag}).")
        save(figs["weight_norm"], f"weight_norm_{vset}", f"Parameter and weight norms ({tag}).")
        for f in figs.values():
            f.clear()
    return made


def reproduce_thesis(out: Path, progress: ProgressFn | None = None) -> dict:
    """Run the whole study and write it into the folder ``out`` (which must exist).

    Writes ``table_4_1.{csv,md}``, ``table_5_1.{csv,md}``, ``verdicts.{csv,md}``,
    ``figures/*.{png,svg}``, ``mlnn_arm.gif``, ``scenarios/*.toml``, ``report.html``,
    ``report.md`` and ``summary.json``.

    Returns
    -------
    dict
        The summary (verdict counts, run times) also written to ``summary.json``.
    """
    from . import _report
    from .animation import animate_arm

    out = Path(out)
    t0 = time.perf_counter()
    times: dict[str, float] = {}
    study = run_study(progress)
    times["simulations"] = time.perf_counter() - t0

    scen = out / "scenarios"
    scen.mkdir(parents=True, exist_ok=True)
    for key, res in study.results.items():
        res.scenario.to_toml(scen / f"{key}.toml")

    t41 = table_4_1(study)
    t51 = table_5_1(study, "thesis") + table_5_1(study, "corrected")
    ver = verdicts(study)
    write_csv(t41, out / "table_4_1.csv")
    write_csv(t51, out / "table_5_1.csv")
    write_csv(ver, out / "verdicts.csv")
    (out / "table_4_1.md").write_text(
        "# Table 4.1 — one link, RMS of e (4.29)\n\n" + markdown_table(t41, COLUMNS_4_1))
    md51 = "# Table 5.1 — two links, sum over both joints, 10 s\n\n"
    for vset in VARIANT_SETS:
        rows = [r for r in t51 if r["variant_set"] == vset]
        md51 += f"## {vset} variants of SLNN / MLNN\n\n" + markdown_table(rows, COLUMNS_5_1) + "\n"
    (out / "table_5_1.md").write_text(md51)
    (out / "verdicts.md").write_text("# Verdicts on the thesis's claims\n\n" + markdown_table(ver))

    t = time.perf_counter()
    figures = _figures(study, out / "figures", progress)
    times["figures"] = time.perf_counter() - t
    if progress:
        progress("animation")
    t = time.perf_counter()
    animate_arm(study.results["2link-mlnn-thesis"], out / "mlnn_arm.gif", *LINK_LENGTHS, frames=120,
                title=f"MLNN (thesis variant), links drawn {LINK_LENGTHS[0]:g} m + {LINK_LENGTHS[1]:g} m")
    times["animation"] = time.perf_counter() - t
    if progress:
        progress("report")
    t = time.perf_counter()
    summary = {
        "verdicts": {"reproduced": sum(v["reproduced"] == "yes" for v in ver),
                     "not_reproduced": sum(v["reproduced"] == "no" for v in ver)},
        "run_wall_time_s": study.wall, "phase_time_s": times,
    }
    _report.write_reports(out, study, t41, t51, ver, figures, summary)
    times["report"] = time.perf_counter() - t
    times["total"] = time.perf_counter() - t0
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float) + "\n")
    return summary


__all__ = ["CASES", "Case", "LINK_LENGTHS", "ONE_LINK_PATH", "PROGRESS_STEPS", "RATIO_FACTOR", "STRIDE", "Study",
           "THESIS_TABLE_4_1", "THESIS_TABLE_5_1", "effective_gain", "markdown_table", "reproduce_thesis",
           "run_study", "table_4_1", "table_5_1", "verdicts", "within_factor", "write_csv"]
