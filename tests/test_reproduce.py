"""`neuroadapt reproduce thesis` end to end: one run of the command (session fixture),
then checks of its tables, verdicts, figures, animation and report against the
numbers it wrote and against the thesis's (SPEC §7)."""

from __future__ import annotations

import csv
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from PIL import Image

from neuroadapt import reproduce as rp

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
        # the MLNN's robust terms: gain on r at least K + c_v v̄² + c_w w̄² = 70 (SPEC §7)
        assert _f(sub["mlnn"]["gain_on_r_min"]) >= 70.0 - 1e-9
        assert _f(sub["adaptive"]["gain_on_r_mean"]) == 5.0
        assert sub["pid"]["gain_on_r_mean"] == ""


def test_verdicts_follow_the_tables(out):
    ver = _csv(out / "verdicts.csv")
    rows = _csv(out / "table_5_1.csv")
    assert all(v["reproduced"] in ("yes", "no") for v in ver)
    for vset in ("thesis", "corrected"):
        sub = {r["controller"]: r for r in rows if r["variant_set"] == vset}
        for metric, conv in (("ise", "true integral"), ("raw_itae", "raw sample sum")):
            vals = {k: _f(sub[k][metric]) for k in ("pid", "adaptive", "slnn", "mlnn")}
            claimed = sorted(rp.THESIS_TABLE_5_1, key=lambda k: rp.THESIS_TABLE_5_1[k][0 if "ise" in metric else 1])
            same = sorted(vals, key=vals.get) == claimed
            v = [x for x in ver if x["variant_set"] == vset and x["table"] == "5.1"
                 and x["claim"] == f"ranking by {metric.removeprefix('raw_').upper()} ({conv})"]
            assert len(v) == 1 and v[0]["reproduced"] == ("yes" if same else "no")
        est = {k: _f(sub[k]["rms_est_error"]) for k in ("adaptive", "slnn", "mlnn")}
        v = [x for x in ver if x["variant_set"] == vset and x["table"] == "§5.5"]
        assert len(v) == 1 and v[0]["reproduced"] == ("yes" if min(est, key=est.get) == "mlnn" else "no")
    t41 = {r["controller"]: _f(r["rms_e"]) for r in _csv(out / "table_4_1.csv") if r["in_thesis"] == "yes"}
    v = [x for x in ver if x["table"] == "4.1" and x["claim"] == "ranking by RMS of e"]
    assert v[0]["reproduced"] == ("yes" if sorted(t41, key=t41.get) == ["adaptive", "pid", "state_feedback"] else "no")
    for name in ("table_4_1.md", "table_5_1.md", "verdicts.md"):
        text = (out / name).read_text()
        assert "|---" in text and "yes" in text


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
        assert "−0.185 ± j0.869" in text  # SPEC row 5, beside the computed poles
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
    from neuroadapt.cli import app

    def boom(progress=None):
        raise SimulationDiverged(1.25, {"q": np.array([1e7, 0.0])}, 1e6)

    monkeypatch.setattr(rp, "run_study", boom)
    target = tmp_path / "reproduction"
    result = CliRunner().invoke(app, ["reproduce", "thesis", "--out", str(target)])
    assert result.exit_code == 3
    assert list(tmp_path.iterdir()) == []


def test_out_is_a_file(tmp_path):
    from typer.testing import CliRunner

    from neuroadapt.cli import app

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
