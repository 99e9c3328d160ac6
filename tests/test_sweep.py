"""Sweeps: definition checks, determinism (chunk size, workers), resume, replay, summary,
effort matching.  Short horizons (1 s, dt 1e-3) keep these fast."""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import neuroadapt as na
from neuroadapt.studies import sampling, sweep
from neuroadapt.faces.reports import sweep_report
from neuroadapt.studies.sweep import analysis as sweep_stats
from neuroadapt.faces.cli import app

runner = CliRunner()

BASE = {"preset": "thesis-2link", "overrides": {"simulation.horizon": 1.0, "simulation.dt": 1e-3}}
PARAMS = [
    {"path": "actuator.deadzone.d_plus", "kind": "uniform", "low": 0.25, "high": 0.45},
    {"path": "actuator.deadzone.d_minus_omega", "kind": "loguniform", "low": 0.2, "high": 2.0},
    {"path": "plant.p1", "kind": "normal", "mean": 1.0, "std": 0.1, "mode": "scale"},
    {"path": "simulation.q0", "kind": "uniform", "low": 2.3, "high": 2.7, "per_entry": True},
    {"path": "reference.amplitude", "kind": "choice", "values": [[1.0, 1.0], [1.2, 1.2]]},
    {"path": "simulation.divergence_bound", "kind": "grid", "values": [1e6, 3.0]},
]


def definition(**kw) -> dict:
    d = {"name": "t", "samples": 7, "seed": 11, "chunk_size": 3, "controllers": ["pid", "adaptive"],
         "base": BASE, "params": PARAMS}
    d.update(kw)
    return d


def write_toml(path: Path, d: dict) -> Path:
    import tomli_w

    path.write_text(tomli_w.dumps(d))
    return path


def said(r) -> str:
    """The command's output with rich's line wrapping undone."""
    return " ".join(r.output.split())


def digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """One uninterrupted run of the default definition."""
    out = tmp_path_factory.mktemp("ref") / "out"
    sweep.run(sweep.from_dict(definition()), out, progress=False, report=sweep_report.write_outputs)
    return out


def test_outputs_and_rows(reference):
    df = pd.read_parquet(reference / "samples.parquet")
    assert len(df) == 7 * 2
    assert list(df["sample"]) == [i for i in range(7) for _ in range(2)]
    assert list(df["controller"]) == ["pid", "adaptive"] * 7
    for name in ("summary.csv", "summary.md", "report.html", "sweep.json", "figures/box_ise_itae.png",
                 "figures/ise_vs_fields.png", "figures/ise_vs_rms_tau.png", "figures/pareto.png"):
        assert (reference / name).is_file(), name
    html = (reference / "report.html").read_text()
    assert "data:image/png;base64," in html and "at least 70" in html
    from neuroadapt.studies._outdir import MARKER, marker_command

    assert marker_command(reference) == "sweep"  # neuroadapt's own output folder
    assert not any(p.name.startswith(".") for p in reference.rglob("*") if p.name != MARKER)  # no temporary file


def test_inputs_are_the_sampled_values(reference):
    """Each row's inputs are sample i's draws, recomputed here alone from (seed, i)."""
    df = pd.read_parquet(reference / "samples.parquet")
    base = na.preset("thesis-2link", controller="pid", overrides=BASE["overrides"])
    params = sweep.from_dict(definition()).params
    for i in range(7):
        row = df[(df["sample"] == i) & (df["controller"] == "pid")].iloc[0]
        over = sampling.overrides(base, params, 11, i)
        assert row["in:actuator.deadzone.d_plus"] == over["actuator.deadzone.d_plus"]
        assert 0.25 <= row["in:actuator.deadzone.d_plus"] <= 0.45
        assert 0.2 <= row["in:actuator.deadzone.d_minus_omega"] <= 2.0
        assert row["in:plant.p1"] == over["plant.p1"]
        assert over["plant.p1"] != 3.473 and abs(over["plant.p1"] / 3.473 - 1) < 0.6  # scaled draw
        assert row["in:simulation.q0.0"] != row["in:simulation.q0.1"]  # per_entry draws
        assert row["in:simulation.divergence_bound"] == [1e6, 3.0][i % 2]  # grid enumerates
        s = sampling.sample(base, params, 11, i)
        assert s.simulation.q0 == [row["in:simulation.q0.0"], row["in:simulation.q0.1"]]


def test_divergence_is_a_row_not_a_failure(reference):
    """A bound of 3 rad is crossed (q_d reaches 3.7 rad): those rows diverge with a time."""
    df = pd.read_parquet(reference / "samples.parquet")
    small = df["in:simulation.divergence_bound"] == 3.0
    assert (df.loc[small, "status"] == "diverged").all()
    assert (df.loc[~small, "status"] == "ok").all()
    t = df.loc[small, "t_diverged"]
    assert ((t > 0) & (t <= 1.0)).all()
    assert df.loc[small, "ise"].isna().all() and df.loc[~small, "ise"].notna().all()
    summ = pd.read_csv(reference / "summary.csv")
    rate = summ[summ["metric"] == "ise"].set_index("controller")["divergence_rate"]
    assert rate["pid"] == pytest.approx(small[df["controller"] == "pid"].mean())


def test_summary_statistics(reference):
    df = pd.read_parquet(reference / "samples.parquet")
    summ = pd.read_csv(reference / "summary.csv").set_index(["controller", "metric"])
    for c in ("pid", "adaptive"):
        v = df[(df["controller"] == c) & (df["status"] == "ok")]["itae"].to_numpy()
        row = summ.loc[(c, "itae")]
        assert row["mean"] == pytest.approx(v.mean(), rel=1e-9)
        assert row["std"] == pytest.approx(v.std(ddof=1), rel=1e-9)
        assert row["median"] == pytest.approx(np.median(v), rel=1e-9)
        assert row["worst"] == pytest.approx(v.max(), rel=1e-9)
        assert row["q05"] <= row["median"] <= row["q95"] <= row["worst"]


@pytest.mark.parametrize("controller", ["pid", "adaptive"])
def test_replay_equals_its_row(reference, controller):
    df = pd.read_parquet(reference / "samples.parquet")
    for i in (0, 1, 6):
        (item,) = sweep.replay(reference, i, controller)
        row = df[(df["sample"] == i) & (df["controller"] == controller)].iloc[0]
        assert item["status"] == row["status"]
        assert item["identical"] is True
        if row["status"] == "ok":
            assert item["result"].metrics["ise"] == row["ise"]
            assert item["result"].metrics["rms_tau"] == row["rms_tau"]
        else:
            assert item["t_diverged"] == row["t_diverged"]
    r = runner.invoke(app, ["sweep", "replay", str(reference), "0"])
    assert r.exit_code == 0, r.output
    assert "NO" not in r.output


def test_independent_of_chunk_size_and_workers(reference, tmp_path):
    ref = pd.read_parquet(reference / "samples.parquet")
    sweep.run(sweep.from_dict(definition(chunk_size=1)), tmp_path / "c1", progress=False)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "c1" / "samples.parquet"), ref, check_exact=True)
    sweep.run(sweep.from_dict(definition(chunk_size=100)), tmp_path / "c100", workers=2, progress=False)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "c100" / "samples.parquet"), ref, check_exact=True)


def test_resume_skips_finished_chunks(reference, tmp_path):
    """Remove two part files and the table: a rerun redoes only those and gives the same bytes."""
    import shutil

    out = tmp_path / "out"
    shutil.copytree(reference, out)
    parts = sorted((out / "parts").glob("chunk-*.parquet"))
    kept = {p.name: p.stat().st_mtime_ns for p in parts[1:]}
    parts[0].unlink()
    (out / "samples.parquet").unlink()
    import subprocess
    import sys

    killed = subprocess.Popen([sys.executable, "-c", "pass"])
    killed.wait()  # its PID is no process's now
    half = out / "parts" / f".chunk-000002.parquet.tmp-{killed.pid}"
    half.write_bytes(b"half-written by a killed run")
    sweep.run(sweep.from_dict(definition()), out, progress=False)
    assert not half.exists()
    assert digest(out / "samples.parquet") == digest(reference / "samples.parquet")
    assert {p.name: p.stat().st_mtime_ns for p in sorted((out / "parts").glob("chunk-*.parquet"))[1:]} == kept


def test_cli_run_and_resume_refuses_other_definition(tmp_path):
    f = write_toml(tmp_path / "s.toml", definition(samples=2, chunk_size=1, params=PARAMS[:1]))
    r = runner.invoke(app, ["sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress"])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "o" / "samples.parquet").is_file()
    before = sorted(p.name for p in (tmp_path / "o").rglob("*"))
    g = write_toml(tmp_path / "s2.toml", definition(samples=3, chunk_size=1, params=PARAMS[:1]))
    r = runner.invoke(app, ["sweep", str(g), "--out", str(tmp_path / "o"), "--no-progress"])
    assert r.exit_code == 2
    assert "different sweep" in said(r)
    assert sorted(p.name for p in (tmp_path / "o").rglob("*")) == before


BAD = [
    ({"params": [{"path": "plant.p9", "kind": "uniform", "low": 0, "high": 1}]}, "plant.p9"),
    ({"params": [{"path": "controller.Gamma_w", "kind": "uniform", "low": 1, "high": 2}]}, "controller.Gamma_w"),
    ({"params": [{"path": "plant.p1", "kind": "uniform", "low": 2, "high": 1}]}, "low <= high"),
    ({"params": [{"path": "plant.p1", "kind": "normal", "mean": 1, "std": -1}]}, "std"),
    ({"params": [{"path": "plant.p1", "kind": "loguniform", "low": 0, "high": 1}]}, "low"),
    ({"params": [{"path": "plant.p1", "kind": "beta", "a": 1}]}, "beta"),
    ({"params": [{"path": "plant.p1", "kind": "grid", "values": []}]}, "values"),
    ({"params": [{"path": "actuator.deadzone.d_plus", "kind": "uniform", "low": -0.2, "high": 0.1}]}, "d_plus"),
    ({"samples": 0}, "samples"),
    ({"chunk_size": 0}, "chunk_size"),
    ({"controllers": []}, "controllers"),
    ({"controllers": ["pid", "fuzzy"]}, "fuzzy"),
    ({"controllers": ["pid", "pid"]}, "unique"),
    ({"base": {"preset": "thesis-3link"}}, "thesis-3link"),
    ({"base": {"preset": "thesis-2link", "overrides": {"simulation.dtt": 1}}}, "dtt"),
    ({"sample": 3}, "sample"),
    ({"match_effort": -1.0}, "match_effort"),
    ({"match_effort": 5.0, "effort_bracket": [2.0, 1.0]}, "0 < lo < hi"),
]


@pytest.mark.parametrize("change,needle", BAD, ids=[b[1] for b in BAD])
def test_bad_sweep_files_exit_2_and_write_nothing(tmp_path, change, needle):
    f = write_toml(tmp_path / "bad.toml", definition(**change))
    out = tmp_path / "out"
    r = runner.invoke(app, ["sweep", str(f), "--out", str(out), "--no-progress"])
    assert r.exit_code == 2, r.output
    assert needle in said(r)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_unreadable_sweep_files(tmp_path):
    (tmp_path / "broken.toml").write_text("samples = = 3")
    for f, needle in ((tmp_path / "broken.toml", "not valid TOML"), (tmp_path / "missing.toml", "does not exist")):
        r = runner.invoke(app, ["sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress"])
        assert r.exit_code == 2 and needle in said(r)
    assert not (tmp_path / "o").exists()
    r = runner.invoke(app, ["sweep", "replay", str(tmp_path), "0"])
    assert r.exit_code == 2 and "not a sweep folder" in said(r)


def test_effort_matching_reaches_target(tmp_path):
    target, rtol = 20.0, 0.01
    d = sweep.from_dict(definition(samples=2, chunk_size=2, match_effort=target, effort_rtol=rtol,
                                   params=PARAMS[:1]))
    out = sweep.run(d, tmp_path / "o", progress=False, report=sweep_report.write_outputs)
    m = json.loads((out / "sweep.json").read_text())
    plan = sweep.load_plan(out)
    for lb, kind in (("pid", "pid"), ("adaptive", "adaptive")):
        info = m["effort"][lb]
        nominal = na.preset("thesis-2link", controller=kind, overrides=BASE["overrides"])
        scaled = plan.bases[lb]
        # the stored scenario is the nominal one with its feedback gains times the scale …
        if kind == "pid":
            assert scaled.controller.kp == pytest.approx([info["scale"] * k for k in nominal.controller.kp])
            assert scaled.controller.kd == pytest.approx([info["scale"] * k for k in nominal.controller.kd])
        else:
            assert scaled.controller.K == pytest.approx(info["scale"] * nominal.controller.K)
            assert scaled.controller.Gamma == nominal.controller.Gamma
        # … and its RMS torque on the nominal scenario, simulated here, is the target within rtol
        rms = na.simulate(scaled).metrics["rms_tau"]
        assert abs(rms - target) <= rtol * target
        assert abs(na.simulate(nominal).metrics["rms_tau"] - target) > rtol * target
    assert "Effort matched" in (out / "summary.md").read_text()
    (item,) = sweep.replay(out, 1, "adaptive")
    assert item["identical"] is True


def test_unreachable_effort_target_is_bad_input(tmp_path):
    f = write_toml(tmp_path / "s.toml", definition(samples=1, match_effort=1e-4, params=PARAMS[:1]))
    r = runner.invoke(app, ["sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress"])
    assert r.exit_code == 2 and "not reachable" in said(r)
    assert not (tmp_path / "o").exists()


def test_example_sweeps_are_valid():
    root = Path(__file__).resolve().parents[1] / "examples" / "sweeps"
    d, folder = sweep.load(root / "deadzone.toml")
    assert [c.kind for c in d.controllers] == ["pid", "adaptive", "slnn", "mlnn"]
    p = sweep.plan(d, folder, match=False)
    assert all(getattr(s.controller, "variant", "thesis") == "thesis" for s in p.bases.values())
    assert {q.path.split(".")[1] for q in d.params} == {"deadzone", "inverse"}
    # true widths far beyond the inverse deadzone's bound, with the inverse on and off,
    # every grid point drawn the same number of times
    grid = {q.path: q.values for q in d.params if q.kind == "grid"}
    dbar = p.bases["pid"].actuator.inverse.dbar_plus
    assert max(grid["actuator.deadzone.d_plus"]) >= 10 * dbar
    assert grid["actuator.inverse.enabled"] == [True, False]
    assert d.samples % sampling.n_grid(d.params) == 0 and d.samples > sampling.n_grid(d.params)
    d, folder = sweep.load(root / "payload.toml")
    p = sweep.plan(d, folder, match=False)
    paths = {q.path for q in d.params}
    assert {"plant.p1", "plant.p2", "plant.p3"} <= paths and "simulation.q0" in paths
    for i in range(d.samples):
        s = sweep.sample_scenario(p, i, p.labels[0])
        assert 0.7 * 3.473 - 1e-12 <= s.plant.p1 <= 1.3 * 3.473 + 1e-12


def test_pareto_front():
    from neuroadapt.faces.reports.sweep_report import pareto_front

    x = np.array([1.0, 2.0, 3.0, 2.5, 0.5])
    y = np.array([5.0, 3.0, 1.0, 4.0, 9.0])
    assert list(pareto_front(x, y)) == [4, 0, 1, 2]
    assert math.isfinite(float(x[pareto_front(x, y)].sum()))


@pytest.mark.parametrize("opts,needle", [(["--scheduler", "udp://x"], "--scheduler"),
                                         (["--scheduler", "local:0"], "local:N"),
                                         (["--workers", "0"], "--workers")])
def test_bad_execution_options_exit_2(tmp_path, opts, needle):
    f = write_toml(tmp_path / "s.toml", definition(samples=1, params=PARAMS[:1]))
    r = runner.invoke(app, ["sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress", *opts])
    assert r.exit_code == 2, r.output
    assert needle in said(r)
    assert not (tmp_path / "o").exists()


def test_all_diverged_still_summarised(tmp_path):
    """Every run beyond a 1 rad bound (q_d starts at 2.5 rad): rate 1, no statistics, no crash."""
    d = sweep.from_dict(definition(samples=2, params=[
        {"path": "simulation.divergence_bound", "kind": "choice", "values": [1.0]}]))
    out = sweep.run(d, tmp_path / "o", progress=False, report=sweep_report.write_outputs)
    df = pd.read_parquet(out / "samples.parquet")
    assert (df["status"] == "diverged").all() and (df["t_diverged"] <= 1e-3).all()
    summ = pd.read_csv(out / "summary.csv")
    assert set(summ["controller"]) == {"pid", "adaptive"}
    assert (summ["divergence_rate"] == 1.0).all() and summ["median"].isna().all()


def test_effort_matching_on_a_falling_branch(tmp_path):
    """The SLNN's RMS torque falls as its gain on r rises (its weights grow at a low gain):
    effort matching on such a bracket still reaches the target."""
    target = 12.0
    over = {"simulation.horizon": 2.0, "simulation.dt": 1e-3}
    nominal = na.preset("thesis-2link", controller="slnn", overrides=over)
    from neuroadapt.studies.effort import scaled

    assert na.simulate(scaled(nominal, 0.1)).metrics["rms_tau"] > target > na.simulate(
        scaled(nominal, 3.0)).metrics["rms_tau"]
    d = sweep.from_dict(definition(samples=1, match_effort=target, params=PARAMS[:1],
                                   base={"preset": "thesis-2link", "overrides": over},
                                   controllers=[{"kind": "slnn", "effort_bracket": [0.1, 3.0]}]))
    out = sweep.run(d, tmp_path / "o", progress=False)
    plan = sweep.load_plan(out)
    assert 0.1 < plan.effort["slnn"]["scale"] < 3.0
    assert abs(na.simulate(plan.bases["slnn"]).metrics["rms_tau"] - target) <= 0.01 * target


def test_realism_fields_are_sweepable(tmp_path):
    """Sensor noise and its seed, drawn per sample, reach the scenario; replay is exact."""
    over = {"simulation.horizon": 1.0, "simulation.dt": 5e-4, "controller.period": 1e-3}
    d = sweep.from_dict(definition(samples=3, controllers=["pid"], base={"preset": "thesis-2link", "overrides": over},
                                   params=[{"path": "sensors.noise_q", "kind": "uniform", "low": 0.0, "high": 0.01},
                                           {"path": "sensors.seed", "kind": "integers", "low": 0, "high": 1000}]))
    out = sweep.run(d, tmp_path / "o", progress=False)
    df = pd.read_parquet(out / "samples.parquet")
    assert df["in:sensors.seed"].dtype == "int64" and df["in:sensors.seed"].between(0, 1000).all()
    assert df["in:sensors.noise_q"].between(0.0, 0.01).all()
    plan = sweep.load_plan(out)
    for i in range(3):
        s = sweep.sample_scenario(plan, i, "pid")
        assert s.sensors.seed == df.loc[i, "in:sensors.seed"]
        assert sweep.replay(out, i)[0]["identical"] is True


def test_base_file_and_labelled_controllers(tmp_path):
    """base.file is relative to the sweep file; two labelled variants of one kind, each with
    its own overrides, keep the file's order."""
    sc = na.preset("thesis-2link", controller="pid", overrides=BASE["overrides"])
    (tmp_path / "cases").mkdir()
    sc.with_overrides({"plant.fv1": 4.0}).to_toml(tmp_path / "cases" / "arm.toml")
    d = definition(samples=2, chunk_size=2, params=PARAMS[:1], base={"file": "cases/arm.toml"},
                   controllers=[{"kind": "adaptive", "label": "adaptive-K20", "overrides": {"controller.K": 20.0}},
                                {"kind": "adaptive", "label": "adaptive-K5"}])
    f = write_toml(tmp_path / "s.toml", d)
    r = runner.invoke(app, ["sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress"])
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(tmp_path / "o" / "samples.parquet")
    assert list(df["controller"]) == ["adaptive-K20", "adaptive-K5"] * 2
    plan = sweep.load_plan(tmp_path / "o")
    s20, s5 = (sweep.sample_scenario(plan, 1, lb) for lb in ("adaptive-K20", "adaptive-K5"))
    assert (s20.controller.K, s5.controller.K) == (20.0, 5.0)
    assert s20.plant.fv1 == s5.plant.fv1 == 4.0
    assert s20.actuator.deadzone.d_plus == s5.actuator.deadzone.d_plus == df.loc[2, "in:actuator.deadzone.d_plus"]
    ise = df.set_index(["sample", "controller"])["ise"]
    assert ise[(1, "adaptive-K20")] < ise[(1, "adaptive-K5")]  # a higher gain on r tracks closer


def test_degradation_along_a_swept_field():
    """The width at which each controller's median first exceeds 2 × its nominal value,
    on a constructed table whose medians are known."""

    d = sweep.from_dict(definition(samples=8, controllers=["pid", "adaptive", "mlnn"], params=[
        {"path": "actuator.deadzone.d_plus", "kind": "grid", "values": [0.35, 1.0, 2.0, 4.0]},
        {"path": "actuator.inverse.enabled", "kind": "grid", "values": [True, False]},
        {"path": "actuator.deadzone.d_minus", "kind": "uniform", "low": -0.3, "high": -0.1}]))
    plan = sweep.plan(d)
    rows = []
    for x in (0.35, 1.0, 2.0, 4.0):
        for inv in (True, False):
            for spread in (-0.2, 0.0, 5.0):  # three samples per level: the median is the middle one
                for lb, ise, status in (("pid", (1.0 if inv else 1.5) + x, "ok"),
                                        ("adaptive", 1.0, "diverged" if x == 4.0 and spread >= 0 else "ok"),
                                        ("mlnn", 1.0 + 0.1 * x, "ok")):
                    rows.append({"controller": lb, "status": status, "ise": ise + spread,
                                 "in:actuator.deadzone.d_plus": x, "in:actuator.inverse.enabled": inv,
                                 "in:actuator.deadzone.d_minus": -0.2})
    df = pd.DataFrame(rows)
    items = sweep_stats.degradation(plan, df)
    got = {(it["controller"], it["group"]["actuator.inverse.enabled"]): it for it in items}
    assert {it["field"] for it in items} == {"actuator.deadzone.d_plus"}  # the grid field, not the random one
    assert got[("pid", True)]["nominal"] == pytest.approx(1.35)
    assert got[("pid", True)]["level"] == 2.0 and got[("pid", False)]["level"] == 2.0  # 3.0 > 2.7; 2.5 < 2.7
    assert got[("pid", False)]["ratio"] == pytest.approx(3.5 / 1.35)
    assert got[("adaptive", True)]["level"] == 4.0  # diverged samples count as +inf
    assert got[("mlnn", True)]["level"] is None and got[("mlnn", True)]["at"] == 4.0
    assert got[("mlnn", True)]["ratio"] == pytest.approx(1.4 / 1.035)
    text = " ".join(sweep_report.degradation_statement(items))
    assert "pid degrades first, at 2 N m with actuator.inverse.enabled = true" in text
    assert "mlnn not within the swept range" in text
