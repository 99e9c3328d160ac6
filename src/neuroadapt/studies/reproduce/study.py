"""The thesis study: every case simulated, the tables and the verdicts on the claims."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..._format import fmt_number
from ...definitions.controllers import LABELS
from ...simulation.results import Result
from ...simulation.simulate import simulate
from .cases import (
    CASES,
    ONE_LINK,
    RATIO_FACTOR,
    THESIS_TABLE_4_1,
    THESIS_TABLE_5_1,
    VARIANT_SET_NAMES,
    VARIANT_SETS,
    Case,
    ProgressFn,
)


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
    :meth:`~neuroadapt.definitions.laws.Law.gain_on_r` of the recorded states.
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
