"""The command line: every command through typer's runner, a few as real subprocesses.

Short horizons keep each simulation to a few thousand RK4 steps.
"""

from __future__ import annotations

import csv
import io as _io
import json
import os
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

import neuroadapt as na
from neuroadapt.faces.cli import app
from neuroadapt.definitions.controllers import KINDS, ONE_LINK_DEFAULTS
from neuroadapt.studies.effort import scaled

H = ["--set", "simulation.horizon=0.1"]
ARRAYS = ("t", "q", "qd", "q_des", "qd_des", "qdd_des", "e", "r", "tau", "u", "tau_in", "f_hat", "f_true",
          "d_plus", "d_minus")


def invoke(*args: str):
    return CliRunner().invoke(app, list(args))


def message(res) -> str:
    return " ".join(res.stderr.split())


def assert_same_result(a: na.Result, b: na.Result) -> None:
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.states.keys() == b.states.keys()
    for k in a.states:
        np.testing.assert_array_equal(a.states[k], b.states[k], err_msg=k)
    assert a.metrics == b.metrics


def assert_images(folder: Path, names: list[str]) -> None:
    for name in names:
        with Image.open(folder / f"{name}.png") as im:
            im.verify()
            assert im.size[0] > 100 and im.size[1] > 100
        root = ET.parse(folder / f"{name}.svg").getroot()
        assert root.tag.endswith("svg")


# ---- listings ------------------------------------------------------------------------
def test_presets():
    res = invoke("presets")
    assert res.exit_code == 0
    for name in na.presets():
        assert name in res.stdout
    res = invoke("presets", "--json")
    assert json.loads(res.stdout) == na.presets()


def test_controllers_list_and_detail():
    res = invoke("controllers")
    assert res.exit_code == 0
    for kind in KINDS:
        assert kind in res.stdout
    data = json.loads(invoke("controllers", "--json").stdout)
    assert [c["name"] for c in data] == list(KINDS)
    res = invoke("controllers", "mlnn")
    assert res.exit_code == 0 and "controller.V_hat0" in res.stdout and "Gamma_v" in res.stdout
    assert "controller.L: int ≥ 1, ≤ 200 = 10" in res.stdout
    assert "list[list[float]] or none" in res.stdout  # brackets are not taken for rich markup
    res = invoke("controllers", "adaptive")
    assert "controller.K: float > 0 = 5.0 (one link: 10.0)" in res.stdout
    pid = json.loads(invoke("controllers", "pid", "--json").stdout)
    assert pid["fields"]["kp"]["default"] == [12.0, 6.0]
    assert pid["fields"]["kp"]["one_link_default"] == ONE_LINK_DEFAULTS["pid"]["kp"]
    assert pid["fields"]["kp"]["type"] == "list[float]"
    res = invoke("controllers", "lqr")
    assert res.exit_code == 2 and "'lqr'" in message(res) and "mlnn" in message(res)


# ---- scenario show: preset → TOML → load → identical scenario and results ------------
@pytest.mark.parametrize("args, kw", [
    (["thesis-2link"], {}),
    (["thesis-2link", "--controller", "pid"], {"controller": "pid"}),
    (["thesis-2link", "--controller", "slnn", "--variant", "corrected"], {"controller": "slnn", "variant": "corrected"}),
    (["thesis-1link"], {}),
    (["thesis-1link", "--controller", "state_feedback"], {"controller": "state_feedback"}),
])
def test_scenario_show_round_trip(args, kw, tmp_path):
    res = invoke("scenario", "show", *args)
    assert res.exit_code == 0, res.stderr
    path = tmp_path / "s.toml"
    path.write_text(res.stdout)
    loaded = na.Scenario.from_toml(path)
    original = na.preset(args[0], **kw)
    assert loaded == original.resolved()
    assert loaded.resolved() == loaded  # nothing left to write out
    assert res.stdout.startswith(loaded.to_toml())
    # every field of the schema appears: with its value, or (unset) as a comment
    data = tomllib.loads(res.stdout)
    comments = {line.split(":")[0][2:] for line in res.stdout.splitlines() if line.startswith("# ")}

    def leaves(model, prefix=""):
        for name in type(model).model_fields:
            v = getattr(model, name)
            if hasattr(type(v), "model_fields"):
                yield from leaves(v, f"{prefix}{name}.")
            else:
                yield prefix + name

    for leaf in leaves(loaded):
        node = data
        for k in leaf.split("."):
            node = node.get(k) if isinstance(node, dict) else None
        assert node is not None or leaf in comments, leaf
    for leaf in ("reference.offset", "reference.amplitude", "simulation.q0", "simulation.qd0"):
        node = data
        for k in leaf.split("."):
            node = node[k]
        assert len(node) == original.plant.n
    short = {"simulation.horizon": 0.05}
    assert_same_result(na.simulate(loaded.with_overrides(short)), na.simulate(original.with_overrides(short)))


def test_scenario_show_of_a_file_with_sets(tmp_path):
    path = tmp_path / "s.toml"
    na.preset("thesis-2link").to_toml(path)
    res = invoke("scenario", "show", str(path), "--set", "plant.p1=4.0", "--set", "reference.offset=[1.0, 2.0]")
    assert res.exit_code == 0
    s = na.Scenario.from_dict(tomllib.loads(res.stdout))
    assert s.plant.p1 == 4.0 and s.reference.offset == [1.0, 2.0]


def test_scenario_show_bad_variant():
    res = invoke("scenario", "show", "thesis-2link", "--controller", "pid", "--variant", "corrected")
    assert res.exit_code == 2 and "variant" in message(res)
    res = invoke("scenario", "show", "no-such-preset")
    assert res.exit_code == 2 and "thesis-2link" in message(res)


def test_scenario_check(tmp_path):
    path = tmp_path / "s.toml"
    na.preset("thesis-1link").to_toml(path)
    res = invoke("scenario", "check", str(path))
    assert res.exit_code == 0 and "ok" in res.stdout


# ---- run ----------------------------------------------------------------------------
def test_run_json_is_the_library_result():
    res = invoke("run", "thesis-2link", "--controller", "adaptive", *H, "--set", "simulation.stride=10", "--json")
    assert res.exit_code == 0, res.stderr
    metrics = json.loads(res.stdout)  # stdout holds exactly one JSON object
    lib = na.simulate(na.preset("thesis-2link", controller="adaptive",
                                overrides={"simulation.horizon": 0.1, "simulation.stride": 10}))
    assert metrics == json.loads(json.dumps(lib.metrics))
    # the raw sums are the integrals without dt (to trapezoid end corrections)
    assert metrics["raw_ise"] * 1e-4 == pytest.approx(metrics["ise"], rel=1e-2)


def test_run_table():
    res = invoke("run", "thesis-1link", *H)
    assert res.exit_code == 0, res.stderr
    for key in ("ise", "raw_itae", "rms_tau", "theta_error_final"):
        assert key in res.stdout


@pytest.mark.parametrize("setting, field", [
    ("simulation.dt=abc", "simulation.dt"),
    ("simulation.horizon=[1, 2]", "simulation.horizon"),
    ("actuator.inverse.enabled=7.5", "actuator.inverse.enabled"),
    ("controller.L=2.5", "controller.L"),
    ("reference.offset=2.5", "reference.offset"),
    ("simulation.stride=0", "simulation.stride"),
    ("plant.nope=1", "plant.nope"),
    ("nosuch.field=1", "nosuch"),
    ("simulation.dt", "KEY.PATH=VALUE"),
])
def test_run_set_is_type_checked(setting, field, tmp_path):
    res = invoke("run", "thesis-2link", "--set", setting, "--out", str(tmp_path / "out"))
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert field in message(res)
    assert list(tmp_path.iterdir()) == []


def test_run_set_takes_effect():
    sets = ["--controller", "pid", "--set", "simulation.horizon=0.2", "--set", "simulation.stride=20",
            "--set", "controller.kp=[20.0, 8.0]"]
    shown = invoke("scenario", "show", "thesis-2link", *sets)
    s = na.Scenario.from_dict(tomllib.loads(shown.stdout))
    assert s.simulation.horizon == 0.2 and s.simulation.stride == 20
    assert s.controller.kind == "pid" and s.controller.kp == [20.0, 8.0]
    res = invoke("run", "thesis-2link", *sets, "--json")
    assert res.exit_code == 0, res.stderr
    assert json.loads(res.stdout) == json.loads(json.dumps(na.simulate(s).metrics))
    default = json.loads(invoke("run", "thesis-2link", "--controller", "pid", "--set", "simulation.horizon=0.2",
                                "--json").stdout)
    assert default["ise"] != json.loads(res.stdout)["ise"]


def test_run_out_writes_everything(tmp_path):
    from neuroadapt.studies._outdir import MARKER, write_marker

    out = tmp_path / "run"
    (out).mkdir()
    write_marker(out, "run")  # an earlier output of neuroadapt: replaced whole with --force
    (out / "stale.txt").write_text("from an earlier run")
    res = invoke("run", "thesis-2link", *H, "--out", str(out), "--json", "--force")
    assert res.exit_code == 0, res.stderr
    printed = json.loads(res.stdout)
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "figures", "metrics.json", "scenario.toml",
                                                    "timeseries.parquet"]
    assert json.loads((out / "metrics.json").read_text()) == printed
    s = na.Scenario.from_toml(out / "scenario.toml")
    assert s == na.preset("thesis-2link", overrides={"simulation.horizon": 0.1})
    from neuroadapt.simulation.results import read_timeseries

    df = read_timeseries(out / "timeseries.parquet")
    assert df.attrs["units"]["tau_1"] == "N m" and df.attrs["units"]["q_2"] == "rad"
    assert {"q_1", "q_2", "tau_in_2", "W_hat_11_2", "V_hat_11_10"} <= set(df.columns)
    # the file's errors are the simulated ones: ISE from the series equals the metric
    e2 = df["e_1"] ** 2 + df["e_2"] ** 2
    assert float(e2.sum()) == pytest.approx(printed["raw_ise"], rel=1e-12)
    assert_images(out / "figures", ["result"])
    assert [p.name for p in tmp_path.iterdir()] == ["run"]  # no temporary folder left


def test_run_out_not_writable(tmp_path):
    (tmp_path / "file").write_text("a file, not a folder")
    res = invoke("run", "thesis-2link", *H, "--out", str(tmp_path / "file" / "out"))
    assert res.exit_code == 2 and "--out" in message(res) and "cannot write" in message(res)


# ---- divergence: exit 3, time and state, nothing written -----------------------------
def test_run_diverged_exit_3(tmp_path):
    from neuroadapt.studies._outdir import MARKER, write_marker

    out = tmp_path / "out"
    out.mkdir()
    write_marker(out, "run")
    (out / "keep.txt").write_text("earlier results")
    res = invoke("run", "thesis-2link", "--controller", "pid", "--set", "controller.kp=[1e9, 1e9]",
                 "--set", "controller.kd=[1e6, 1e6]", *H, "--out", str(out), "--force")
    assert res.exit_code == 3, (res.stdout, res.stderr)
    msg = message(res)
    assert "diverged at t =" in msg and "q =" in msg
    t = float(msg.split("diverged at t =")[1].split()[0])
    assert 0 < t <= 0.1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]  # no temporary folder left
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "keep.txt"]  # the earlier folder untouched


def test_run_diverged_at_start(tmp_path):
    res = invoke("run", "thesis-2link", "--set", "simulation.divergence_bound=1e-3", *H,
                 "--out", str(tmp_path / "out"))
    assert res.exit_code == 3
    assert "diverged at t = 0.0001 s" in message(res)  # |q(0)| = 2.5 > bound: caught at the first step
    assert list(tmp_path.iterdir()) == []


# ---- compare ------------------------------------------------------------------------
def test_compare_tables_and_figures(tmp_path):
    out = tmp_path / "cmp"
    res = invoke("compare", "thesis-2link", "--controllers", "pid,adaptive,mlnn", *H, "--out", str(out))
    assert res.exit_code == 0, res.stderr
    rows = list(csv.DictReader(_io.StringIO((out / "comparison.csv").read_text())))
    assert [r["controller"] for r in rows] == ["pid", "adaptive", "mlnn"]
    for r in rows:
        for k in ("ise", "iae", "itae", "rms_e", "raw_ise", "raw_iae", "raw_itae", "rms_tau", "max_tau", "tv_u"):
            assert float(r[k]) > 0
        lib = na.simulate(na.preset("thesis-2link", controller=r["controller"],
                                    overrides={"simulation.horizon": 0.1}))
        assert float(r["ise"]) == lib.metrics["ise"] and float(r["rms_tau"]) == lib.metrics["rms_tau"]
    assert rows[0]["rms_est_error"] == ""  # PID estimates nothing
    md = (out / "comparison.md").read_text()
    # two tables for people (error, effort), one row per controller in each, headers in words with units
    assert md.count("\n| pid |") == 2 and md.count("\n| mlnn (thesis) |") == 2
    assert "| controller | ISE (rad² s) |" in md and "RMS of τ (command) (N m)" in md
    for line in md.splitlines():
        if line.startswith("| controller"):
            assert line.count("|") - 1 <= 9  # at most about eight columns
    # docs/conventions.md §8.4: K + c_v v̄² + c_w w̄² = 5 + 5·4 + 5·9 for the MLNN against K = 5
    assert "adaptive 5, mlnn/thesis ≥ 70" in md
    assert sorted(p.name for p in (out / "scenarios").iterdir()) == ["adaptive.toml", "mlnn-thesis.toml", "pid.toml"]
    assert na.Scenario.from_toml(out / "scenarios" / "pid.toml").controller.kind == "pid"
    assert_images(out / "figures", ["tracking", "error_norm", "filtered_error_norm", "torque"])
    assert json.loads((out / "metrics.json").read_text())["metrics"]["pid"]["ise"] == float(rows[0]["ise"])


def test_compare_keeps_the_variant_and_routes_controller_sets(tmp_path):
    path = tmp_path / "s.toml"
    na.preset("thesis-2link", controller="mlnn", variant="corrected").to_toml(path)
    res = invoke("compare", str(path), "--controllers", "pid,slnn,mlnn:thesis", *H,
                 "--set", "controller.K=7.0", "--set", "controller.kp=[20.0, 8.0]", "--json")
    assert res.exit_code == 0, res.stderr
    rows = json.loads(res.stdout)["rows"]
    assert [(r["controller"], r["variant"]) for r in rows] == [("pid", ""), ("slnn", "corrected"), ("mlnn", "thesis")]
    pid = na.preset("thesis-2link", controller="pid", overrides={"simulation.horizon": 0.1, "controller.kp": [20.0, 8.0]})
    assert rows[0]["ise"] == na.simulate(pid).metrics["ise"]
    slnn = na.preset("thesis-2link", controller="slnn", variant="corrected",
                     overrides={"simulation.horizon": 0.1, "controller.K": 7.0})
    assert rows[1]["ise"] == na.simulate(slnn).metrics["ise"]


def test_compare_from_a_law_without_variant():
    # thesis-1link's own controller is the adaptive law: slnn/mlnn get their default variant,
    # and --set controller.variant reaches them (and is named in the labels)
    res = invoke("compare", "thesis-1link", "--controllers", "adaptive,slnn,mlnn", *H,
                 "--set", "controller.variant=corrected", "--json")
    assert res.exit_code == 0, res.stderr
    rows = json.loads(res.stdout)["rows"]
    assert [(r["controller"], r["variant"]) for r in rows] == [("adaptive", ""), ("slnn", "corrected"),
                                                              ("mlnn", "corrected")]
    mlnn = na.preset("thesis-1link", controller="mlnn", variant="corrected", overrides={"simulation.horizon": 0.1})
    assert rows[2]["ise"] == na.simulate(mlnn).metrics["ise"]


@pytest.mark.parametrize("args, text", [
    (["--controllers", "pid,lqr"], "'lqr'"),
    (["--controllers", "pid:corrected"], "slnn and mlnn only"),
    (["--controllers", "mlnn:fixed"], "'fixed'"),
    (["--controllers", "pid,pid"], "twice"),
    (["--controllers", "mlnn,mlnn:thesis"], "mlnn/thesis appears twice"),
    (["--controllers", "pid", "--set", "controller.K=3.0"], "'K'"),
    (["--controllers", "pid,mlnn", "--set", "controller.kind=slnn"], "--controllers"),
    (["--match-effort", "-1"], "> 0"),
])
def test_compare_bad_input(args, text, tmp_path):
    res = invoke("compare", "thesis-2link", *H, *args, "--out", str(tmp_path / "o"))
    assert res.exit_code == 2, (res.stdout, res.stderr)
    assert text in message(res)
    assert list(tmp_path.iterdir()) == []


def test_compare_diverged(tmp_path):
    res = invoke("compare", "thesis-2link", "--controllers", "pid,mlnn", *H,
                 "--set", "simulation.divergence_bound=1e-3", "--out", str(tmp_path / "o"))
    assert res.exit_code == 3 and "pid: simulation diverged at t = 0.0001 s" in message(res)
    assert list(tmp_path.iterdir()) == []


def test_compare_match_effort():
    base = {"simulation.horizon": 0.1}
    target = na.simulate(na.preset("thesis-2link", controller="adaptive", overrides=base)).metrics["rms_tau"]
    res = invoke("compare", "thesis-2link", "--controllers", "adaptive,pid", *H,
                 "--match-effort", repr(target), "--json")
    assert res.exit_code == 0, res.stderr
    rows = json.loads(res.stdout)["rows"]
    assert rows[0]["effort_scale"] == 1.0  # the target is the adaptive law's own effort
    for r in rows:
        assert r["rms_tau"] == pytest.approx(target, rel=0.01)
    scale = rows[1]["effort_scale"]
    assert scale > 1.0  # PID needs more gain to spend as much torque
    pid = scaled(na.preset("thesis-2link", controller="pid", overrides=base), scale)
    assert pid.controller.kp == pytest.approx([12.0 * scale, 6.0 * scale], rel=1e-12)
    assert na.simulate(pid).metrics["ise"] == rows[1]["ise"]
    res = invoke("compare", "thesis-2link", "--controllers", "pid", *H, "--match-effort", "1e9")
    assert res.exit_code == 2 and "not reachable" in message(res)


# ---- real processes -----------------------------------------------------------------
def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "COLUMNS": "200"}
    return subprocess.run([sys.executable, "-m", "neuroadapt", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def test_subprocess_json_and_exit_codes(tmp_path):
    p = _run("run", "thesis-2link", "--set", "simulation.horizon=0.05", "--json", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["n_samples"] == 501
    bad = Path(__file__).parent / "bad_scenarios" / "wrong_type_dt.toml"
    p = _run("run", str(bad), "--out", "o", cwd=tmp_path)
    assert p.returncode == 2 and "simulation.dt" in p.stderr and p.stdout == ""
    p = _run("run", "thesis-2link", "--set", "simulation.divergence_bound=1e-3", "--out", "o", cwd=tmp_path)
    assert p.returncode == 3 and "diverged at t = 0.0001 s" in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_subprocess_help_lists_commands(tmp_path):
    p = _run("--help", cwd=tmp_path)
    assert p.returncode == 0
    for cmd in ("run", "compare", "presets", "controllers", "scenario"):
        assert cmd in p.stdout
