"""The reproduction report, as one list of blocks rendered twice: Markdown
(``report.md``, figures linked) and self-contained HTML (``report.html``, every figure
and the animation embedded as ``data:`` URIs, no external resource)."""

from __future__ import annotations

import base64
import html
import importlib.metadata
import platform
from dataclasses import dataclass
from pathlib import Path

from . import reproduce as rp

# ---- blocks ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Para:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: list[str]


@dataclass(frozen=True)
class Table:
    rows: list[dict]
    columns: list[str] | None = None


@dataclass(frozen=True)
class Image:
    path: str  # relative to the report folder
    caption: str


@dataclass(frozen=True)
class Code:
    text: str
    title: str


def to_markdown(blocks: list) -> str:
    """Render blocks as GitHub-flavoured Markdown (figures linked by relative path)."""
    out = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append("#" * b.level + " " + b.text + "\n")
        elif isinstance(b, Para):
            out.append(b.text + "\n")
        elif isinstance(b, Bullets):
            out.append("\n".join(f"- {i}" for i in b.items) + "\n")
        elif isinstance(b, Table):
            out.append(rp.markdown_table(b.rows, b.columns))
        elif isinstance(b, Image):
            out.append(f"![{b.caption}]({b.path})\n\n*{b.caption}*\n")
        elif isinstance(b, Code):
            out.append(f"**{b.title}**\n\n```toml\n{b.text.rstrip()}\n```\n")
    return "\n".join(out)


def _data_uri(path: Path) -> str:
    """The file as a base64 ``data:`` URI (PNG, GIF or SVG)."""
    mime = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml"}[path.suffix]
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 2em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; font-size: 0.8em; margin: 0.5em 0 1.5em; display: block; overflow-x: auto; }
th, td { border: 1px solid #bbb; padding: 2px 6px; text-align: left; }
th { background: #eee; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #444; }
pre { background: #f6f6f6; padding: 0.5em; font-size: 0.75em; overflow-x: auto; }
.yes { background: #e3f5e1; } .no { background: #fbe3e3; }
"""


def to_html(blocks: list, folder: Path, title: str) -> str:
    """Render blocks as one self-contained HTML page; images are read from ``folder``
    and embedded as ``data:`` URIs."""
    esc = html.escape
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           '<meta name="viewport" content="width=device-width, initial-scale=1">',
           '<link rel="icon" href="data:,">', f"<title>{esc(title)}</title>", f"<style>{_CSS}</style>",
           "</head><body>"]
    for b in blocks:
        if isinstance(b, Heading):
            out.append(f"<h{b.level}>{esc(b.text)}</h{b.level}>")
        elif isinstance(b, Para):
            out.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            out.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Table):
            cols = b.columns or list(b.rows[0].keys())
            head = "".join(f"<th>{esc(c)}</th>" for c in cols)
            body = []
            for r in b.rows:
                cells = []
                for c in cols:
                    v = rp.fmt(r.get(c))
                    cls = f' class="{v}"' if v in ("yes", "no") else (' class="num"' if _is_number(v) else "")
                    cells.append(f"<td{cls}>{esc(v)}</td>")
                body.append("<tr>" + "".join(cells) + "</tr>")
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>")
        elif isinstance(b, Image):
            out.append(f'<figure><img src="{_data_uri(folder / b.path)}" alt="{esc(b.caption)}">'
                       f"<figcaption>{esc(b.caption)}</figcaption></figure>")
        elif isinstance(b, Code):
            out.append(f"<details><summary>{esc(b.title)}</summary><pre>{esc(b.text)}</pre></details>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _inline(text: str) -> str:
    """Escape, then render `code` spans and **bold** (the only inline Markdown used)."""
    import re

    s = html.escape(text)
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    return re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", s)


# ---- content ---------------------------------------------------------------------------
ASSUMPTIONS = [
    "SI units, angles in rad, torques in N m; e = q − q_d, r = ė + α e (5.2), α = 2.",
    "Two-link arm (2.9) with the PLANT block's values p1 = 3.473, p2 = 0.242 (cos q2 coefficient), "
    "p3 = 0.196 (= M22), fv1 = 5.3, fv2 = 1.1, no gravity. Dixon, Behal, Dawson et al. name the cos "
    "coefficient p3 and M22 p2: the same matrix, names swapped.",
    "One-link motor (2.7), (4.8): 1/J = 33.13, B/J = 0.33 (J ≈ 0.030184 kg m², B ≈ 0.0099608 N m s).",
    f"One-link desired path (the thesis gives none): {rp.ONE_LINK_PATH}. Two-link path (5.50): "
    "q_d = [2.5 + 1.2 sin t, 2.5 + 1.2 sin t].",
    "Deadzone widths (the thesis never states how they vary): d⁺(t) = 0.35 + 0.05 sin(0.5 t), "
    "d⁻(t) = −(0.14 + 0.04 sin(0.7 t)), the same for every joint.",
    "Inverse deadzone (block Inv_DZ) with the upper bounds d̄⁺ = 0.4, d̄⁻ = −0.18, applied in every run, "
    "the one-link runs included; the residual D_z = d − d̄ acts as a bounded input disturbance (3.3).",
    "Initial conditions (not in the thesis): the arm at rest at the start of the path, q(0) = q_d(0), "
    "q̇(0) = 0; θ̂(0) = 0, Ŵ(0) = 0; V̂(0) uniform in ±0.1 from seed 0; the corrected SLNN's fixed V "
    "uniform in ±0.3 from seed 0.",
    "Gains are the thesis's defaults (SPEC §4); none was tuned for this study.",
    "Integrator: fixed-step classical RK4, dt = 1e-4 s (the thesis's sampling time), 10 s, plant and "
    f"controller states in one state vector. Metrics accumulate on every step; signals are recorded every "
    f"{rp.STRIDE}th step (1 ms) for the figures, which are further decimated for plotting.",
    "ISE = ∫e² dt, ITAE = ∫t|e| dt (true integrals, trapezoidal rule) and the thesis's apparent convention, "
    "raw sample sums without dt (labelled raw_); RMS over the samples (4.29).",
    "Estimation error: RMS over the samples of ‖f̂ − f‖, where f is the unknown dynamics the controller "
    "estimates (Yθ for the adaptive laws, the NN's target for SLNN/MLNN).",
    f"A ratio between controllers reproduces when ours is within a factor {rp.RATIO_FACTOR:g} of the "
    "thesis's; a ranking reproduces when the order is the same.",
    f"The animation draws links of {rp.LINK_LENGTHS[0]:g} m and {rp.LINK_LENGTHS[1]:g} m (the thesis "
    "gives no lengths; drawing only).",
]

INCONSISTENCIES = [
    ("1", "MLNN", "logistic σ but derivative 0.5 (1 − σ²) (bipolar-sigmoid formula)", "derivative σ (1 − σ)"),
    ("2", "SLNN", "every hidden unit gets the same input ΣX (V ≡ 1), so all units are equal; the loop "
     "`for i = 2:L` leaves the last entry 0", "fixed random V (seeded), all L units used"),
    ("3", "MLNN", "no σ-modification, although §5.5 says all adaptive controllers used it",
     "σ-modification (5.44)–(5.45)"),
    ("4", "(5.48)", "the text multiplies the robust terms by ‖r‖²; the code by r", "r (the code)"),
    ("5", "§4.3", "claims closed-loop poles −0.185 ± j0.869; eig(A − BK) with (4.8) is −0.993 ± j5.67",
     "report the computed poles"),
    ("6", "(5.7) vs block", "the text's law has no leakage; the block uses σ‖e‖ (e-modification style)",
     "both selectable"),
    ("7", "MLNN robust terms", "MATLAB norm() of a matrix: the spectral norm of V̂ and Ŵ",
     "Frobenius norms, as the proof (5.40)–(5.47) uses"),
]

_VERSION_PACKAGES = ("neuroadapt", "numpy", "numba", "scipy", "pydantic", "matplotlib", "pillow", "typer", "rich")


def software_versions() -> list[dict]:
    """Python, the platform and the installed versions of the packages the study uses."""
    rows = [{"software": "python", "version": platform.python_version()},
            {"software": "platform", "version": platform.platform()}]
    for name in _VERSION_PACKAGES:
        try:
            v = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            v = "not installed"
        rows.append({"software": name, "version": v})
    return rows


def _key_findings(ver: list[dict]) -> list[str]:
    """A few sentences summing up the verdict table, per table and variant set."""

    def pick(table, vset, start):
        return [v for v in ver if v["table"] == table and v["variant_set"] == vset and v["claim"].startswith(start)]

    def word(vs):
        return "**reproduced**" if all(v["reproduced"] == "yes" for v in vs) else "**not reproduced**"

    def count(vs):
        return f"{sum(v['reproduced'] == 'yes' for v in vs)} of {len(vs)}"

    rank = pick("4.1", "—", "ranking")
    out = [f"Table 4.1 (one link): ranking {rank[0]['thesis']} {word(rank)} (ours: {rank[0]['ours']}); "
           f"ratios to the adaptive controller within a factor {rp.RATIO_FACTOR:g}: {count(pick('4.1', '—', 'RMS e ratio'))}."]
    for vset in rp.VARIANT_SETS:
        ise, itae = pick("5.1", vset, "ranking by ISE"), pick("5.1", vset, "ranking by ITAE")
        ratios = pick("5.1", vset, "ISE ratio") + pick("5.1", vset, "ITAE ratio")
        absolute = pick("5.1", vset, "absolute")
        est = pick("§5.5", vset, "the MLNN")
        best = pick("Fig. 5.6", vset, "the MLNN") + pick("Fig. 5.7", vset, "the MLNN")
        out.append(f"Table 5.1, {vset} variants of SLNN/MLNN: ranking by ISE {word(ise)} (ours: {ise[0]['ours']}), "
                   f"by ITAE {word(itae)}; ratios to the MLNN within a factor {rp.RATIO_FACTOR:g}: {count(ratios)}; "
                   f"absolute values in the raw-sum convention within a factor {rp.RATIO_FACTOR:g}: {count(absolute)}.")
        out.append(f"Estimation error, {vset} variants: the claim that the MLNN gives the least is {word(est)} "
                   f"(RMS of ‖f̂ − f‖ [N m]: {est[0]['ours']}); the MLNN is best in ‖e‖ and ‖r‖ "
                   f"(figures 5.6–5.7): {word(best)}.")
    pairs = {}
    for v in ver:
        for conv in ("true integral", "raw sample sum"):
            if v["claim"].endswith(f"({conv})"):
                pairs.setdefault((v["variant_set"], v["claim"].removesuffix(f" ({conv})")), []).append(v["reproduced"])
    same = all(len(set(p)) == 1 for p in pairs.values())
    out.append("True integrals and raw sample sums give the "
               + ("same verdicts on every ranking and ratio" if same else "different verdicts on some checks")
               + " (they differ by the factor dt = 1e-4 and the trapezoid's end points).")
    return out


def _scale_41(t41: list[dict]) -> str:
    """How far the thesis's absolute RMS values are from ours (a measured range)."""
    q = [r["thesis_rms_e"] / r["rms_e"] for r in t41 if r["thesis_rms_e"] is not None]
    return (f"The thesis's RMS values are {min(q):.3g}–{max(q):.3g} times ours: its absolute numbers use a "
            "scale or convention that the thesis does not state, so only the ranking and the ratios are compared "
            "(raw sums Σe² and true integrals ∫e² dt are in table_4_1.csv).")


def build(out: Path, study, t41, t51, ver, figures: dict[str, str], summary: dict) -> list:
    """The report's blocks, from the study's tables, verdicts, figures and run times."""
    R = study.results
    poles = R["1link-state_feedback"].info.get("closed_loop_poles")
    pole_text = ", ".join(f"{re:.4g} {'+' if im >= 0 else '−'} j{abs(im):.4g}" for re, im in poles) if poles else "—"
    n_yes, n_no = summary["verdicts"]["reproduced"], summary["verdicts"]["not_reproduced"]
    est = [v for v in ver if v["claim"].startswith("the MLNN gives the least estimation")]
    mlnn = {r["variant_set"]: r for r in t51 if r["controller"] == "mlnn"}
    b: list = [
        Heading(1, "neuroadapt — reproduction of the thesis study"),
        Para("Command: `neuroadapt reproduce thesis`. Thesis: “Multilayer Neuroadaptive Control of Two DOF "
             "Robot with Deadzone” (2021). Every number below was computed by this run; the thesis's numbers "
             "stand beside ours. The claims tested are the rankings and the ratios between controllers; "
             "absolute numbers depend on conventions and initial conditions that the thesis does not give."),
        Para(f"Of {n_yes + n_no} checks, {n_yes} reproduce and {n_no} do not (see the verdict table)."),
        Heading(2, "Key findings"),
        Bullets(_key_findings(ver)),
        Heading(2, "Table 4.1 — one link, RMS of e"),
        Para(f"Path {rp.ONE_LINK_PATH}; the one-link runs use the inverse deadzone. Ratios are to the "
             "classical adaptive controller. The composite adaptive row is not in the thesis."),
        Table(t41, rp.COLUMNS_4_1),
        Para(_scale_41(t41)),
        Para(f"State feedback K = [1, 0.05]: computed closed-loop poles of A − BK: {pole_text} "
             "(the thesis claims −0.185 ± j0.869; SPEC row 5)."),
        Heading(2, "Table 5.1 — two links, ISE and ITAE summed over both joints, 10 s"),
        Para("Our true integrals (ise, itae) and the thesis's raw sample-sum convention (raw_ise, raw_itae) "
             "beside the thesis's numbers; ratios are to the multilayer NN. The composite adaptive row is an "
             "extra, not in the thesis, and is not ranked."),
    ]
    for vset in rp.VARIANT_SETS:
        b += [Heading(3, f"{vset} variants of SLNN / MLNN"),
              Table([r for r in t51 if r["variant_set"] == vset], rp.COLUMNS_5_1)]
    b += [
        Heading(2, "Estimation error (thesis §5.5: “the multilayer neuroadaptive controller gives the least "
                   "estimation error”)"),
        Bullets([f"{v['variant_set']} variants: {v['ours']} — "
                 f"**{'reproduced' if v['reproduced'] == 'yes' else 'not reproduced'}**." for v in est]),
        Heading(2, "Effective feedback gain and effort (SPEC §7)"),
        Para("The MLNN's robust terms c_v (v̄ + ‖V̂‖)² r + c_w (w̄ + ‖Ŵ‖)² r make its feedback gain on r at "
             f"least K + c_v v̄² + c_w w̄² = 5 + 20 + 45 = 70, against K = 5 for the adaptive, composite and "
             f"SLNN laws; in these runs its mean gain on r is {mlnn['thesis']['gain_on_r_mean']:.4g} (thesis "
             f"variant, spectral norms) and {mlnn['corrected']['gain_on_r_mean']:.4g} (corrected, Frobenius). "
             "A fair comparison must show effort beside error: rms_tau, max_tau [N m], int_tau2 = ∫‖τ‖² dt "
             "[N² m² s] and tv_u (total variation of the command, chattering) [N m]."),
    ]
    for vset in rp.VARIANT_SETS:
        b += [Heading(3, f"{vset} variants"),
              Table([r for r in t51 if r["variant_set"] == vset], rp.COLUMNS_EFFORT)]
    b += [Heading(2, "All verdicts"),
          Para(f"One row per check; a ratio reproduces when ours is within a factor {rp.RATIO_FACTOR:g} of the "
               "thesis's, a ranking when the order is the same."),
          Table(ver), Heading(2, "Figures")]
    for name, caption in figures.items():
        b.append(Image(f"figures/{name}.png", caption))
    b += [Heading(2, "Animation"),
          Image("mlnn_arm.gif", f"The two-link arm under the MLNN (thesis variant) following the path (5.50); "
                                f"desired arm dashed, desired tip path dotted; links drawn "
                                f"{rp.LINK_LENGTHS[0]:g} m and {rp.LINK_LENGTHS[1]:g} m (not in the thesis)."),
          Heading(2, "Assumptions (SPEC)"), Bullets(ASSUMPTIONS),
          Heading(2, "Thesis code versus thesis text (SPEC §4, rows 1–7)"),
          Para("Both variants exist: `thesis` follows the code, `corrected` the text / proof."),
          Table([{"#": a, "where": w, "thesis code does": c, "corrected variant does": d}
                 for a, w, c, d in INCONSISTENCIES]),
          Heading(2, "Run times"),
          Table([{"run": k, "wall time [s]": v} for k, v in summary["run_wall_time_s"].items()]
                + [{"run": f"phase: {k}", "wall time [s]": v} for k, v in summary["phase_time_s"].items()]),
          Para("The first simulation of a fresh install includes numba's one-time compilation "
               "(cached on disk afterwards)."),
          Heading(2, "Software versions"), Table(software_versions()),
          Heading(2, "Scenario files used (also in scenarios/)")]
    for key in R:
        b.append(Code((out / "scenarios" / f"{key}.toml").read_text(), f"scenarios/{key}.toml"))
    return b


def write_reports(out: Path, study, t41, t51, ver, figures, summary) -> None:
    """Write ``report.md`` and ``report.html`` into ``out``."""
    blocks = build(out, study, t41, t51, ver, figures, summary)
    (out / "report.md").write_text(to_markdown(blocks))
    (out / "report.html").write_text(to_html(blocks, out, "neuroadapt — thesis reproduction"))
