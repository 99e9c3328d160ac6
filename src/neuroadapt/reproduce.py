"""The thesis study, reproduced: Table 4.1 (one link) and Table 5.1 (two links), the
figures 3.1–5.7 and verdicts on the thesis's claims (the study: it computes; the folder with
the figures, the HTML/Markdown report and the GIF is written by the face,
:func:`neuroadapt._report.reproduce_thesis`).

:func:`run_study` simulates every case, :func:`table_4_1`, :func:`table_5_1` and
:func:`verdicts` turn the metrics into rows (plain dicts), and
:func:`neuroadapt._report.reproduce_thesis` writes everything into one folder.  The claims
tested are the rankings and the ratios between controllers (docs/conventions.md §8.3); a
ratio "reproduces" when ours is within a factor :data:`RATIO_FACTOR` of the thesis's, i.e.

.. math:: 1/F \\le \\frac{m_X / m_{\\mathrm{ref}}}{m^{\\mathrm{thesis}}_X / m^{\\mathrm{thesis}}_{\\mathrm{ref}}} \\le F .

No gain is tuned here: every case is the preset with the thesis's gains.
"""

from __future__ import annotations

import csv
import io
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ._format import fmt, fmt_number
from .controllers import LABELS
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

#: The one-link desired path (docs/conventions.md §4.1; the thesis gives none).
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

#: How many times :func:`neuroadapt._report.reproduce_thesis` calls its progress function (once per step,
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
    (spectral norms in the thesis variant, Frobenius in the corrected one, docs/conventions.md §5.7);
    adaptive, composite, SLNN: K; PID, state feedback: none (``None``) — the law's
    :meth:`~neuroadapt.laws.Law.gain_on_r` of the recorded states.
    """
    g = result.scenario.controller.gain_on_r(result.states)
    if g is None:
        return None
    return np.broadcast_to(np.asarray(g, dtype=float), result.t.shape).copy()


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
            "rms_e": ours[ctrl], "thesis_rms_e": th, "thesis_over_ours": th / ours[ctrl] if th is not None else None,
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


#: The two variant sets, as the verdicts and headlines name them.
VARIANT_SET_NAMES = {"thesis": "Thesis code as written", "corrected": "Corrected variants"}

#: The explanations cite these sections of docs/conventions.md.
_CONV = "docs/conventions.md"

_NOT_GIVEN = (f"the thesis gives neither the initial weights nor the deadzone profile ({_CONV} §4.3, §3.1), "
              "and which of them moves the learned controllers is not known")


def _num(v: float) -> str:
    return fmt_number(v, 3)


def verdicts(study: Study) -> list[dict]:
    """One row per claim of the thesis and variant set.

    The thesis's claims were made about its own code, so the ``thesis`` variant set is the
    reproduction proper; the ``corrected`` set (SLNN and MLNN as the text and the proof
    have them, docs/conventions.md §5) says whether each two-link claim survives the
    fixes.  The one-link claims involve no variant and are tested in the ``thesis`` set
    only.  A claim about ISE or ITAE is tested in both conventions (true integrals and the
    thesis's raw sample sums) in the same row, and holds only if it holds in both.

    Each row: ``claim_id``, ``source``, ``variant_set``, ``claim``, ``thesis`` (its
    value), ``ours`` (true integrals / plain values), ``ours_raw_sum`` (the raw-sum
    convention, ISE / ITAE claims), ``factor`` and ``factor_is`` (what it divides),
    ``criterion``, ``reproduced`` (``yes`` / ``no``) and ``explanation`` (one sentence:
    what holds, what does not, and why where known).
    """
    out: list[dict] = []

    def add(cid, source, vset, claim, thesis, ours, ours_raw, factor, factor_is, criterion, ok, why):
        out.append({"claim_id": cid, "source": source, "variant_set": vset, "claim": claim, "thesis": thesis,
                    "ours": ours, "ours_raw_sum": ours_raw, "factor": factor, "factor_is": factor_is,
                    "criterion": criterion, "reproduced": _yn(ok), "explanation": why})

    def names(order):
        return " < ".join(LABELS[k] for k in order)

    crit_ratio = f"within a factor {RATIO_FACTOR:g}"

    # ---- Table 4.1, one link (no variants) ----
    rows41 = {r["controller"]: r for r in table_4_1(study) if r["in_thesis"] == "yes"}
    ours = {k: r["rms_e"] for k, r in rows41.items()}
    same = _order(ours) == _order(THESIS_TABLE_4_1)
    add("T4.1-rank", "Table 4.1", "thesis", "ranking by RMS of e (adaptive best, state feedback worst, §4.6)",
        names(_order(THESIS_TABLE_4_1)), names(_order(ours)), "", None, "", "same order", same,
        ("Holds: " if same else "Does not hold: ") + f"ours is {names(_order(ours))}"
        + ("" if same else f", the thesis's {names(_order(THESIS_TABLE_4_1))}") + ".")
    for k in ("pid", "state_feedback"):
        r = rows41[k]
        q = r["ratio_to_adaptive"] / r["thesis_ratio_to_adaptive"]
        ok = within_factor(r["ratio_to_adaptive"], r["thesis_ratio_to_adaptive"])
        add(f"T4.1-ratio-{k}", "Table 4.1", "thesis", f"RMS of e, {LABELS[k]} ÷ Classical adaptive",
            _num(r["thesis_ratio_to_adaptive"]), _num(r["ratio_to_adaptive"]), "", q, "ours ÷ thesis", crit_ratio, ok,
            f"{'Holds' if ok else 'Does not hold'}: ours is {_num(r['ratio_to_adaptive'])} against "
            f"{_num(r['thesis_ratio_to_adaptive'])} (×{_num(q)})" + ("." if ok else
            f"; the thesis gives no one-link path (ours is chosen, {_CONV} §4.1) and its RMS values are on a "
            "scale it does not state (§8.1), so why is not known."))
    gap = [r["thesis_rms_e"] / r["rms_e"] for r in rows41.values()]
    add("T4.1-abs", "Table 4.1", "thesis", "the RMS values of e (6.523, 120.1, 1.097)",
        ", ".join(f"{LABELS[k]} {THESIS_TABLE_4_1[k]:g}" for k in rows41),
        ", ".join(f"{LABELS[k]} {_num(r['rms_e'])} rad" for k, r in rows41.items()), "",
        f"{fmt_number(min(gap), 3)}–{fmt_number(max(gap), 3)}", "thesis ÷ ours", crit_ratio,
        all(within_factor(g, 1.0) for g in gap),
        f"Does not hold: the thesis's values are {fmt_number(min(gap), 3)}–{fmt_number(max(gap), 3)} times ours, "
        "a factor that differs between controllers, so it is neither a unit nor a missing dt; the thesis does "
        f"not state its scale ({_CONV} §8.1).")

    # ---- Table 5.1, figures 5.6–5.7, §5.5: per variant set ----
    for vset in VARIANT_SETS:
        rows = {r["controller"]: r for r in table_5_1(study, vset) if r["in_thesis"] == "yes"}
        note = ""
        for metric, idx in (("ise", 0), ("itae", 1)):
            M = metric.upper()
            th = {k: v[idx] for k, v in THESIS_TABLE_5_1.items()}
            true_o = _order({k: r[metric] for k, r in rows.items()})
            raw_o = _order({k: r[f"raw_{metric}"] for k, r in rows.items()})
            ok = true_o == _order(th) and raw_o == _order(th)
            why = (f"Holds in both conventions: ours is {names(raw_o)}" if ok else
                   f"Does not hold in either convention: ours is {names(raw_o)}, the thesis's {names(_order(th))}")
            if true_o != raw_o:
                why = f"The conventions disagree: true integrals give {names(true_o)}, raw sums {names(raw_o)}"
            if not ok and vset != "thesis":
                why += _variant_reason(study, metric)
            add(f"T5.1-{metric}-rank", "Table 5.1", vset, f"ranking by {M}", names(_order(th)), names(true_o),
                names(raw_o), None, "", "same order", ok, why + ".")
            for k in ("pid", "adaptive", "slnn"):
                r = rows[k]
                a, b = r[f"{metric}_ratio_to_mlnn"], r[f"raw_{metric}_ratio_to_mlnn"]
                t = r[f"thesis_{metric}_ratio_to_mlnn"]
                ok = within_factor(a, t) and within_factor(b, t)
                big = "above" if b > t else "below"
                add(f"T5.1-{metric}-ratio-{k}", "Table 5.1", vset, f"{M}, {LABELS[k]} ÷ Multilayer NN",
                    _num(t), _num(a), _num(b), b / t, "ours ÷ thesis", crit_ratio, ok,
                    f"{'Holds' if ok else 'Does not hold'}: ours is {_num(b)} against {_num(t)} "
                    f"(×{_num(b / t)}, {big} the thesis's){note}" + ("." if ok else "; " + _ratio_reason(rows, metric)))
            gaps = {k: rows[k][f"raw_{metric}"] / th[k] for k in rows}
            ok = all(within_factor(g, 1.0) for g in gaps.values())
            off = [LABELS[k] for k, g in gaps.items() if not within_factor(g, 1.0)]
            add(f"T5.1-{metric}-abs", "Table 5.1", vset, f"the {M} values (raw sample sums at dt = 1e-4 s)",
                ", ".join(f"{LABELS[k]} {th[k]:g}" for k in rows),
                ", ".join(f"{LABELS[k]} {_num(rows[k][metric])}" for k in rows),
                ", ".join(f"{LABELS[k]} {_num(rows[k][f'raw_{metric}'])}" for k in rows),
                f"{fmt_number(min(gaps.values()), 3)}–{fmt_number(max(gaps.values()), 3)}", "ours (raw) ÷ thesis",
                crit_ratio, ok,
                (f"Holds for every controller{note}: " if ok else
                 f"Does not hold for {', '.join(off)}{note}: ")
                + f"ours ÷ thesis is {', '.join(f'{LABELS[k]} {_num(g)}' for k, g in gaps.items())}; the PID, which "
                f"has no learned terms, is within {_num(100 * abs(gaps['pid'] - 1))} % of the thesis, which supports "
                f"the raw-sum convention and the initial state ({_CONV} §8.2)"
                + ("." if ok else f", while for the learned controllers {_NOT_GIVEN}."))
        est = {k: rows[k]["rms_est_error"] for k in ("adaptive", "slnn", "mlnn")}
        best_other = min((k for k in est if k != "mlnn"), key=est.get)
        ok = min(est, key=est.get) == "mlnn"
        q = est["mlnn"] / est[best_other]
        add("S5.5-estimation", "§5.5", vset, "the MLNN gives the least estimation error (RMS of ‖f̂ − f‖)",
            "Multilayer NN least", ", ".join(f"{LABELS[k]} {_num(v)} N m" for k, v in est.items()), "",
            q, f"MLNN ÷ {LABELS[best_other]}", "the MLNN's is the smallest", ok,
            (f"Holds{note}: " if ok else f"Does not hold{note}: ")
            + f"the MLNN's RMS ‖f̂ − f‖ is {_num(est['mlnn'])} N m, ×{_num(q)} the {LABELS[best_other]}'s "
            f"{_num(est[best_other])} N m; the thesis gives no number or figure for this claim, so what it compared "
            f"is not known; in our runs the MLNN tracks best while estimating f "
            f"{'worst' if max(est, key=est.get) == 'mlnn' else 'no better than the others'}, consistent with its tracking "
            f"coming from its robust terms (gain on r at least 70, {_CONV} §8.4) rather than from its estimate.")
        for metric, fig, sym, unit in (("rms_e", "Fig. 5.6", "‖e‖", "rad"), ("rms_r", "Fig. 5.7", "‖r‖", "rad/s")):
            vals = {k: rows[k][metric] for k in rows}
            nxt = _order(vals)[1] if _order(vals)[0] == "mlnn" else _order(vals)[0]
            ok = _order(vals)[0] == "mlnn"
            q = vals["mlnn"] / vals[nxt]
            add(f"F{fig[-3:]}-best-{metric[-1]}", fig, vset, f"the MLNN performs best in {sym} (RMS of {sym})",
                "Multilayer NN best", ", ".join(f"{LABELS[k]} {_num(v)} {unit}" for k, v in vals.items()), "",
                q, f"MLNN ÷ {LABELS[nxt]}", "the MLNN's is the smallest", ok,
                (f"Holds{note}: " if ok else f"Does not hold{note}: ")
                + f"the MLNN's RMS {sym} is {_num(vals['mlnn'])} {unit}, ×{_num(q)} the {LABELS[nxt]}'s, "
                f"at an effective gain on r of at least 70 against 5 for the adaptive and SLNN laws "
                f"({_CONV} §8.4): not a like-for-like comparison.")
    return out


def _variant_reason(study: Study, metric: str) -> str:
    """What the corrected variants change in a ranking: the SLNN's and MLNN's raw sums,
    corrected against the thesis's code."""
    raw = f"raw_{metric}"
    parts = []
    for kind, sec in (("slnn", "§5.2"), ("mlnn", "§5.1, §5.3, §5.7")):
        a = study.results[f"2link-{kind}-corrected"].metrics[raw]
        b = study.results[f"2link-{kind}-thesis"].metrics[raw]
        parts.append(f"the corrected {kind.upper()}'s raw {metric.upper()} is {_num(a)} against {_num(b)} with the "
                     f"thesis's code ({_CONV} {sec})")
    return "; " + ", and ".join(parts)


def _ratio_reason(rows: dict, metric: str) -> str:
    """Why the ratios to the MLNN differ from the thesis's, as far as the numbers say."""
    g = {k: rows[k][f"raw_{metric}"] / THESIS_TABLE_5_1[k][0 if metric == "ise" else 1] for k in rows}
    return (f"our {metric.upper()} is ×{_num(g['pid'])} the thesis's for the PID but ×{_num(g['mlnn'])} for the MLNN, "
            f"so the gap is in the learned controllers: {_NOT_GIVEN}.")


def headlines(ver: list[dict]) -> dict[str, str]:
    """One headline per variant set: how many of its claims hold, and which."""
    out = {}
    scope = {"thesis": "every claim of the thesis, on the thesis's own code",
             "corrected": f"the two-link claims, with SLNN and MLNN as the text and the proof have them, {_CONV} §5"}
    for vset, name in VARIANT_SET_NAMES.items():
        rows = [v for v in ver if v["variant_set"] == vset]
        n_ok = sum(v["reproduced"] == "yes" for v in rows)
        word = "reproduced" if vset == "thesis" else "still hold"
        out[vset] = (f"{name}: {n_ok} of {len(rows)} claims {word} ({scope[vset]}). "
                     f"Holds: {_claim_groups(rows, 'yes') or 'none'}. "
                     f"Does not hold: {_claim_groups(rows, 'no') or 'none'}.")
    return out


def _claim_groups(rows: list[dict], flag: str) -> str:
    """The claims of ``rows`` whose verdict is ``flag``, in a few words, grouped by kind."""
    def where(v):
        parts = v["claim_id"].split("-")
        return v["source"] + (f" by {parts[1].upper()}" if v["source"] == "Table 5.1" else "")

    groups: dict[str, list[dict]] = {}
    for v in rows:
        cid = v["claim_id"]
        k = ("ratio" if "-ratio-" in cid else "rank" if cid.endswith("-rank") else "abs" if cid.endswith("-abs")
             else "estimation" if cid.startswith("S5.5") else "best")
        groups.setdefault(k, []).append(v)
    parts = []
    picked = {k: [v for v in vs if v["reproduced"] == flag] for k, vs in groups.items()}
    if picked.get("rank"):
        parts.append("the rankings" if len(picked["rank"]) == len(groups["rank"]) else "the ranking")
        parts[-1] += " (" + "; ".join(where(v) for v in picked["rank"]) + ")"
    if picked.get("best"):
        figs = " and ".join("‖e‖" if v["source"] == "Fig. 5.6" else "‖r‖" for v in picked["best"])
        parts.append(f"“the MLNN performs best in {figs}”")
    if picked.get("ratio"):
        parts.append(f"{len(picked['ratio'])} of the {len(groups['ratio'])} ratios between controllers ("
                     + "; ".join(v["claim"] for v in picked["ratio"]) + ")")
    if picked.get("abs"):
        parts.append("the absolute values of " + " and ".join(where(v).replace(" by ", " ") for v in picked["abs"]))
    if picked.get("estimation"):
        parts.append("“the MLNN gives the least estimation error”")
    return "; ".join(parts)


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


def markdown_table(rows: list[dict], columns: list[str] | None = None) -> str:
    """A GitHub-flavoured Markdown table of ``rows`` (the keys are the headers)."""
    columns = columns or list(rows[0].keys())
    lines = ["| " + " | ".join(c.replace("|", "\\|") for c in columns) + " |", "|" + "---|" * len(columns)]
    for r in rows:
        lines.append("| " + " | ".join(fmt(r.get(c)).replace("|", "\\|") for c in columns) + " |")
    return "\n".join(lines) + "\n"


def _printed(v: float | None) -> str | None:
    """A number of the thesis as the thesis printed it (all its digits)."""
    return None if v is None else f"{v:g}"


def _rank(r: dict, ours: str, thesis: str) -> str:
    return f"{r[ours]} / {r[thesis]}" if r[ours] != "" else "—"


def _ratio(ours, thesis):
    return ours / thesis if thesis else None


def view_4_1(t41: list[dict]) -> tuple[list[dict], list[dict]]:
    """Table 4.1 for people: error beside the thesis's (with the factor), and effort."""
    err, eff = [], []
    for r in t41:
        th = r["thesis_rms_e"]
        err.append({"controller": r["label"], "RMS of e, ours (rad)": r["rms_e"], "RMS of e, thesis": _printed(th),
                    "thesis ÷ ours": r["thesis_over_ours"],
                    "÷ adaptive, ours": r["ratio_to_adaptive"], "÷ adaptive, thesis": r["thesis_ratio_to_adaptive"],
                    "ratio: ours ÷ thesis": (r["ratio_to_adaptive"] / r["thesis_ratio_to_adaptive"]
                                             if r["thesis_ratio_to_adaptive"] is not None else None),
                    "rank (ours / thesis)": _rank(r, "rank", "thesis_rank")})
        eff.append({"controller": r["label"], "RMS of r (rad/s)": r["rms_r"], "RMS of τ (N m)": r["rms_tau"],
                    "max |τ| (N m)": r["max_tau"], "∫‖τ‖² dt (N² m² s)": r["int_tau2"], "TV(u) (N m)": r["tv_u"]})
    return err, eff


def view_5_1(rows: list[dict], metric: str) -> list[dict]:
    """Table 5.1 for people, one metric (``"ise"`` or ``"itae"``) of one variant set."""
    M = metric.upper()
    unit, raw_unit = {"ise": ("rad² s", "rad²"), "itae": ("rad s²", "rad s")}[metric]
    out = []
    for r in rows:
        th = r[f"thesis_{metric}"]
        tr = r[f"thesis_{metric}_ratio_to_mlnn"]
        raw_ratio = r[f"raw_{metric}_ratio_to_mlnn"]
        out.append({"controller": r["label"], f"{M} ({unit})": r[metric], f"raw {M}, Σ no dt ({raw_unit})": r[f"raw_{metric}"],
                    f"{M}, thesis": _printed(th), "raw ÷ thesis": r[f"raw_{metric}_over_thesis"],
                    "÷ MLNN, ours": raw_ratio, "÷ MLNN, thesis": tr,
                    "ratio: ours ÷ thesis": _ratio(raw_ratio, tr) if tr is not None else None,
                    "rank (ours / thesis)": _rank(r, f"rank_{metric}", f"thesis_rank_{metric}")})
    return out


def view_effort(rows: list[dict]) -> list[dict]:
    """Error, estimation error, effective gain on r and effort of one variant set."""
    return [{"controller": r["label"], "RMS of e (rad)": r["rms_e"], "RMS of ‖f̂ − f‖ (N m)": r["rms_est_error"],
             "mean gain on r (N m s/rad)": r["gain_on_r_mean"],
             "RMS of τ (N m)": r["rms_tau"], "max |τ| (N m)": r["max_tau"], "∫‖τ‖² dt (N² m² s)": r["int_tau2"],
             "TV(u) (N m)": r["tv_u"]} for r in rows]


def view_verdicts(ver: list[dict], vset: str) -> list[dict]:
    """The verdict table of one variant set for people (the explanations follow it)."""
    out = []
    for i, v in enumerate((v for v in ver if v["variant_set"] == vset), 1):
        factor = v["factor"]
        if isinstance(factor, float):
            factor = f"{fmt_number(factor, 3)} ({v['factor_is']})"
        elif factor:
            factor = f"{factor} ({v['factor_is']})"
        out.append({"#": str(i), "source": v["source"], "claim": v["claim"], "thesis": v["thesis"],
                    "ours": v["ours"], "ours, raw sums": v["ours_raw_sum"], "factor": factor or "",
                    "holds": v["reproduced"]})
    return out


def table_4_1_markdown(t41: list[dict]) -> str:
    """table_4_1.md: RMS of e beside the thesis's with the factor, then effort."""
    err, eff = view_4_1(t41)
    return ("# Table 4.1 — one link, RMS of e (4.29)\n\n" + markdown_table(err)
            + "\nThe thesis's RMS values are on a scale it does not state (" + _CONV + " §8.1): the factor "
            "thesis ÷ ours differs between controllers. Ratios are to the classical adaptive controller.\n\n"
            "## Effort\n\n" + markdown_table(eff))


def table_5_1_markdown(t51: list[dict]) -> str:
    """table_5_1.md: per variant set, an ISE table and an ITAE table."""
    md = ("# Table 5.1 — two links, sum over both joints, 10 s\n\nTrue integrals and the thesis's apparent "
          "convention, raw sample sums without dt (" + _CONV + " §7, §8.2), beside the thesis's numbers. Ratios "
          "are to the multilayer NN, from the raw sums (the true integrals give the same to 3 digits). The "
          "composite adaptive row is not in the thesis and is not ranked.\n\n")
    for vset, name in VARIANT_SET_NAMES.items():
        rows = [r for r in t51 if r["variant_set"] == vset]
        md += f"## {name}\n\n### ISE\n\n" + markdown_table(view_5_1(rows, "ise"))
        md += "\n### ITAE\n\n" + markdown_table(view_5_1(rows, "itae")) + "\n"
    return md


def verdicts_markdown(ver: list[dict]) -> str:
    """verdicts.md: the headlines, then per variant set the table and one sentence per claim."""
    heads = headlines(ver)
    md = ["# Verdicts on the thesis's claims", ""]
    md += [f"- **{heads[v].split(':', 1)[0]}:**{heads[v].split(':', 1)[1]}" for v in VARIANT_SETS]
    md += ["", f"A ranking holds when the order is the same; a ratio or a value when ours is within a factor "
           f"{RATIO_FACTOR:g} of the thesis's. ISE and ITAE claims are tested in both conventions (true integrals, "
           f"and the thesis's raw sample sums without dt, {_CONV} §7) and hold only if they hold in both. "
           f"Ratios are shown from the raw sums (the true integrals give the same to 3 digits, verdicts.csv has both).", ""]
    for vset, name in VARIANT_SET_NAMES.items():
        rows = view_verdicts(ver, vset)
        md += [f"## {name}", "", markdown_table(rows)]
        md += [f"{r['#']}. {v['explanation']}" for r, v in zip(rows, (v for v in ver if v["variant_set"] == vset))]
        md.append("")
    return "\n".join(md)


__all__ = ["CASES", "Case", "LINK_LENGTHS", "ONE_LINK_PATH", "PROGRESS_STEPS", "RATIO_FACTOR", "STRIDE", "Study",
           "THESIS_TABLE_4_1", "THESIS_TABLE_5_1", "VARIANT_SET_NAMES", "effective_gain", "fmt_number", "headlines",
           "markdown_table", "run_study", "table_4_1", "table_5_1", "verdicts", "within_factor",
           "write_csv"]
