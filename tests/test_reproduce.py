"""`neuroadapt reproduce thesis` end to end: one run of the command (session fixture),
then checks of its tables, verdicts, figures, animation and report against the
numbers it wrote and against the thesis's (docs/conventions.md §8)."""

from __future__ import annotations

import csv
import json
import math
import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from PIL import Image

from neuroadapt.studies import reproduce as rp

pytestmark = pytest.mark.slow

EXPECTED_FIGURES = [
    "fig_3_1_deadzone", "fig_3_2_inverse_deadzone", "fig_4_1_pid", "fig_4_2_state_feedback", "fig_4_3_adaptive",
    "fig_5_2_pid", "fig_5_3_adaptive", "fig_5_4_slnn_thesis", "fig_5_5_mlnn_thesis", "fig_5_4_slnn_corrected",
    "fig_5_5_mlnn_corrected", "fig_5_6_error_norm_thesis", "fig_5_7_filtered_error_norm_thesis",
    "fig_5_6_error_norm_corrected", "fig_5_7_filtered_error_norm_corrected", "torque_thesis",
    "estimation_error_thesis", "weight_norm_thesis", "torque_corrected", "estimation_error_corrected",
    "weight_norm_corrected", "one_link_torque", "extra_composite_tracking",
]


@pytest.fixture(scope="module")
def out(reproduction_dir):
    return reproduction_dir  # one run of the command per session, see conftest.py


def _csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _f(x: str) -> float:
    return float(x)


def test_no_temporary_folder_left(out):
    assert sorted(p.name for p in out.parent.iterdir()) == ["reproduction"]


def test_table_4_1_numbers_and_ranks(out):
    rows = {r["controller"]: r for r in _csv(out / "table_4_1.csv")}
    assert set(rows) == {"pid", "state_feedback", "adaptive", "composite"}
    assert rows["composite"]["in_thesis"] == "no" and rows["composite"]["thesis_rms_e"] == ""
    thesis = {k: _f(rows[k]["thesis_rms_e"]) for k in rp.THESIS_TABLE_4_1}
    assert thesis == rp.THESIS_TABLE_4_1
    ours = {k: _f(rows[k]["rms_e"]) for k in rp.THESIS_TABLE_4_1}
    order = sorted(ours, key=ours.get)
    for k in ours:
        assert int(rows[k]["rank"]) == order.index(k) + 1
        ratio = ours[k] / ours["adaptive"]
        assert math.isclose(_f(rows[k]["ratio_to_adaptive"]), ratio, rel_tol=1e-12)
        th_ratio = thesis[k] / thesis["adaptive"]
        if k != "adaptive":
            flag = 1 / rp.RATIO_FACTOR <= ratio / th_ratio <= rp.RATIO_FACTOR
            assert rows[k]["ratio_within_factor"] == ("yes" if flag else "no")
    # every RMS is a small positive angle error: the loops are stable and track
    assert all(0 < v < 0.5 for v in ours.values())


def test_table_5_1_consistent(out):
    rows = _csv(out / "table_5_1.csv")
    assert {r["variant_set"] for r in rows} == {"thesis", "corrected"}
    for vset in ("thesis", "corrected"):
        sub = {r["controller"]: r for r in rows if r["variant_set"] == vset}
        assert set(sub) == {"pid", "adaptive", "slnn", "mlnn", "composite"}
        assert sub["composite"]["in_thesis"] == "no" and sub["composite"]["rank_ise"] == ""
        nn = [sub["slnn"]["variant"], sub["mlnn"]["variant"]]
        assert nn == [vset, vset]
        for metric in ("ise", "itae", "raw_ise", "raw_itae"):
            vals = {k: _f(sub[k][metric]) for k in ("pid", "adaptive", "slnn", "mlnn")}
            order = sorted(vals, key=vals.get)
            for k in vals:
                assert int(sub[k][f"rank_{metric}"]) == order.index(k) + 1
                assert math.isclose(_f(sub[k][f"{metric}_ratio_to_mlnn"]), vals[k] / vals["mlnn"], rel_tol=1e-12)
        for k, (ise, itae) in rp.THESIS_TABLE_5_1.items():
            assert _f(sub[k]["thesis_ise"]) == ise and _f(sub[k]["thesis_itae"]) == itae
            # raw sums are the integrals without dt = 1e-4 (up to the trapezoid end points)
            assert math.isclose(_f(sub[k]["raw_ise"]) * 1e-4, _f(sub[k]["ise"]), rel_tol=1e-3)
            assert math.isclose(_f(sub[k]["raw_itae"]) * 1e-4, _f(sub[k]["itae"]), rel_tol=1e-3)
            if k != "mlnn":
                ratio = _f(sub[k]["raw_ise_ratio_to_mlnn"]) / (ise / rp.THESIS_TABLE_5_1["mlnn"][0])
                flag = 1 / rp.RATIO_FACTOR <= ratio <= rp.RATIO_FACTOR
                assert sub[k]["raw_ise_ratio_within_factor"] == ("yes" if flag else "no")
        # the MLNN's robust terms: gain on r at least K + c_v v̄² + c_w w̄² = 70 (docs/conventions.md §8.4)
        assert _f(sub["mlnn"]["gain_on_r_min"]) >= 70.0 - 1e-9
        assert _f(sub["adaptive"]["gain_on_r_mean"]) == 5.0
        assert sub["pid"]["gain_on_r_mean"] == ""


def test_verdicts_follow_the_tables(out):
    ver = _csv(out / "verdicts.csv")
    rows = _csv(out / "table_5_1.csv")
    assert all(v["reproduced"] in ("yes", "no") for v in ver)
    by = {(v["claim_id"], v["variant_set"]): v for v in ver}
    for vset in ("thesis", "corrected"):
        sub = {r["controller"]: r for r in rows if r["variant_set"] == vset}
        for metric in ("ise", "itae"):
            claimed = sorted(rp.THESIS_TABLE_5_1, key=lambda k: rp.THESIS_TABLE_5_1[k][0 if metric == "ise" else 1])
            same = all(sorted(vals, key=vals.get) == claimed for vals in (
                {k: _f(sub[k][m]) for k in ("pid", "adaptive", "slnn", "mlnn")} for m in (metric, f"raw_{metric}")))
            assert by[f"T5.1-{metric}-rank", vset]["reproduced"] == ("yes" if same else "no")
            for k in ("pid", "adaptive", "slnn"):
                # a ratio holds only if it holds in both conventions, against the thesis's ratio
                th = rp.THESIS_TABLE_5_1[k][0 if metric == "ise" else 1] / rp.THESIS_TABLE_5_1["mlnn"][0 if metric == "ise" else 1]
                ok = all(1 / rp.RATIO_FACTOR <= _f(sub[k][f"{m}_ratio_to_mlnn"]) / th <= rp.RATIO_FACTOR
                         for m in (metric, f"raw_{metric}"))
                assert by[f"T5.1-{metric}-ratio-{k}", vset]["reproduced"] == ("yes" if ok else "no")
        est = {k: _f(sub[k]["rms_est_error"]) for k in ("adaptive", "slnn", "mlnn")}
        v = by["S5.5-estimation", vset]
        assert v["reproduced"] == ("yes" if min(est, key=est.get) == "mlnn" else "no")
        assert math.isclose(_f(v["factor"]), est["mlnn"] / min(est["adaptive"], est["slnn"]), rel_tol=1e-12)
        for m, cid in (("rms_e", "F5.6-best-e"), ("rms_r", "F5.7-best-r")):
            vals = {k: _f(sub[k][m]) for k in ("pid", "adaptive", "slnn", "mlnn")}
            assert by[cid, vset]["reproduced"] == ("yes" if min(vals, key=vals.get) == "mlnn" else "no")
    t41 = {r["controller"]: _f(r["rms_e"]) for r in _csv(out / "table_4_1.csv") if r["in_thesis"] == "yes"}
    want = sorted(t41, key=t41.get) == ["adaptive", "pid", "state_feedback"]
    assert by["T4.1-rank", "thesis"]["reproduced"] == ("yes" if want else "no")
    assert all(v["explanation"].startswith(("Holds", "Does not hold", "The conventions disagree")) for v in ver)


def test_one_verdict_row_per_claim_and_variant_set(out):
    """No duplicated claim: each (claim, variant set) once in verdicts.csv and in verdicts.md;
    the one-link claims (no variants) only under the thesis's code; both variant sets have
    every two-link claim."""
    ver = _csv(out / "verdicts.csv")
    keys = [(v["claim_id"], v["variant_set"]) for v in ver]
    assert len(keys) == len(set(keys))
    claims = [(v["claim"], v["variant_set"]) for v in ver]
    assert len(claims) == len(set(claims))
    thesis = {c for c, s in keys if s == "thesis"}
    corrected = {c for c, s in keys if s == "corrected"}
    assert corrected == {c for c in thesis if not c.startswith("T4.1")}
    assert {c for c in thesis if c.startswith("T4.1")} == {"T4.1-rank", "T4.1-ratio-pid", "T4.1-ratio-state_feedback",
                                                          "T4.1-abs"}
    # an ISE/ITAE claim has both conventions in its one row
    for v in ver:
        if v["claim_id"].startswith("T5.1"):
            assert v["ours"] and v["ours_raw_sum"], v["claim_id"]
    # verdicts.md: one headline per variant set, then per set a table with one row per claim
    md = (out / "verdicts.md").read_text()
    sections = md.split("\n## ")[1:]
    assert [s.splitlines()[0] for s in sections] == list(rp.VARIANT_SET_NAMES.values())
    for section, vset in zip(sections, rp.VARIANT_SET_NAMES):
        body = [ln for ln in section.splitlines() if ln.startswith("| ") and not ln.startswith("| #")]
        assert len(body) == sum(s == vset for _, s in keys)
        assert len({ln.split(" | ")[2] for ln in body}) == len(body)  # claim texts are unique
        explained = [ln for ln in section.splitlines() if re.match(r"\d+\. ", ln)]
        assert len(explained) == len(body)
    n_thesis = sum(s == "thesis" for _, s in keys)
    n_ok = sum(v["reproduced"] == "yes" for v in ver if v["variant_set"] == "thesis")
    assert "Thesis code as written" in md and f"{n_ok} of {n_thesis} claims reproduced" in md
    summary = json.loads((out / "summary.json").read_text())
    assert summary["verdicts"]["thesis"] == {"claims": n_thesis, "hold": n_ok}


def test_tables_for_people(out):
    """Headers in words with units, at most about eight columns, 4 significant digits; the
    thesis's value beside ours with the factor (Table 4.1's gap said in the table)."""
    t41 = {r["controller"]: r for r in _csv(out / "table_4_1.csv")}
    for name in ("table_4_1.md", "table_5_1.md", "verdicts.md"):
        for line in (out / name).read_text().splitlines():
            if line.startswith("| ") and not line.startswith("| —"):
                assert line.count(" | ") + 1 <= 9, (name, line)
    md41 = (out / "table_4_1.md").read_text()
    assert "| controller | RMS of e, ours (rad) | RMS of e, thesis | thesis ÷ ours |" in md41
    row = next(ln for ln in md41.splitlines() if ln.startswith("| PID |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    gap = _f(t41["pid"]["thesis_rms_e"]) / _f(t41["pid"]["rms_e"])
    assert math.isclose(_f(t41["pid"]["thesis_over_ours"]), gap, rel_tol=1e-12)  # the CSV keeps full precision
    assert cells[3] == rp.fmt_number(gap) and 1000 < gap < 10000
    assert cells[1] == rp.fmt_number(_f(t41["pid"]["rms_e"]))
    md51 = (out / "table_5_1.md").read_text()
    assert "ISE (rad² s)" in md51 and "ITAE (rad s²)" in md51 and "raw ÷ thesis" in md51
    assert "e+0" not in md51  # no exponent notation in the people's tables


@pytest.mark.parametrize("name", EXPECTED_FIGURES)
def test_figure_files_are_valid_images(out, name):
    png = out / "figures" / f"{name}.png"
    with Image.open(png) as im:
        im.verify()
    with Image.open(png) as im:
        assert im.format == "PNG" and im.width > 200 and im.height > 200
        # not a blank canvas: several distinct colours drawn
        assert len(np.unique(np.asarray(im.convert("L")))) > 10
    root = ET.parse(out / "figures" / f"{name}.svg").getroot()
    assert root.tag.endswith("svg")


def test_animation_has_frames(out):
    with Image.open(out / "mlnn_arm.gif") as im:
        assert im.format == "GIF"
        assert 10 <= im.n_frames <= 150
        first = np.asarray(im.convert("RGB")).copy()
        im.seek(im.n_frames // 2)
        middle = np.asarray(im.convert("RGB"))
        assert np.any(first != middle)  # the arm moves


def test_report_contents(out):
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    for text in (md, html):
        assert "2.5 + 1.2 sin t" in text and "inverse deadzone" in text
        assert "−0.185 ± j0.869" in text  # docs/conventions.md §5.5, beside the computed poles
        assert "Frobenius" in text and "at least" in text  # rows 7 and §7 note
        assert "numba" in text and "neuroadapt" in text  # versions
        assert "not in the thesis" in text or "not in thesis" in text
    # every figure is embedded, nothing is fetched from outside the file
    assert html.count('src="data:image/png;base64,') >= len(EXPECTED_FIGURES)
    assert 'src="data:image/gif;base64,' in html
    assert "http://" not in html and "https://" not in html
    scen = sorted(p.stem for p in (out / "scenarios").glob("*.toml"))
    assert scen == sorted(c.key for c in rp.CASES)
    for key in scen:
        assert f"scenarios/{key}.toml" in md


def test_scenario_files_load_back(out):
    from neuroadapt import Scenario

    for case in rp.CASES:
        assert Scenario.from_toml(out / "scenarios" / f"{case.key}.toml") == case.scenario()


def test_within_factor():
    assert rp.within_factor(2.0, 1.0) and rp.within_factor(0.5, 1.0)
    assert not rp.within_factor(2.01, 1.0) and not rp.within_factor(0.49, 1.0)


def test_failed_run_leaves_no_folder(tmp_path, monkeypatch):
    from typer.testing import CliRunner

    from neuroadapt import SimulationDiverged
    from neuroadapt.faces.cli import app

    def boom(progress=None):
        raise SimulationDiverged(1.25, {"q": np.array([1e7, 0.0])}, 1e6)

    monkeypatch.setattr(rp, "run_study", boom)
    target = tmp_path / "reproduction"
    result = CliRunner().invoke(app, ["reproduce", "thesis", "--out", str(target)])
    assert result.exit_code == 3
    assert list(tmp_path.iterdir()) == []


def test_out_is_a_file(tmp_path):
    from typer.testing import CliRunner

    from neuroadapt.faces.cli import app

    f = tmp_path / "taken"
    f.write_text("x")
    result = CliRunner().invoke(app, ["reproduce", "thesis", "--out", str(f)])
    assert result.exit_code == 2
    assert "--out" in result.output and f.read_text() == "x"


def test_one_link_runs_as_the_report_states():
    """The report says: path q_d = 2.5 + 1.2 sin t, inverse deadzone on; check the runs."""
    import neuroadapt as na

    for case in rp.CASES:
        if case.preset != "thesis-1link":
            continue
        s = case.scenario().with_overrides({"simulation.horizon": 0.5, "simulation.dt": 1e-3})
        assert s.actuator.inverse.enabled
        res = na.simulate(s)
        np.testing.assert_allclose(res.q_des[:, 0], 2.5 + 1.2 * np.sin(res.t), atol=1e-12)
        # the command u is the inverse deadzone of τ (3.2)
        np.testing.assert_allclose(res.u, na.actuators.inverse_deadzone(res.tau, 0.4, -0.18), atol=1e-12)
