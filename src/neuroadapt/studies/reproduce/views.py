"""The study's tables as rows and Markdown, and their CSV files."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from ..._format import fmt, fmt_number
from .cases import RATIO_FACTOR, VARIANT_SET_NAMES, VARIANT_SETS
from .study import _CONV, headlines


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
