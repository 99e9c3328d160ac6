"""Regression tests for hostile inputs that used to end in a traceback, a hang or an
allocation of terabytes: each must exit 2 (bad input) with a message naming the field,
or 3 (the run could not finish), quickly and without an exception."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest
import tomli_w
from typer.testing import CliRunner

from neuroadapt.faces.cli import app
from neuroadapt.errors import ScenarioError
from neuroadapt.simulation.scenario.files import MAX_FILE_BYTES
from neuroadapt.simulation.scenario.schema import Scenario
from neuroadapt.simulation.scenario.presets import preset

H = ["--set", "simulation.horizon=0.1"]


def invoke(*args: str):
    start = time.perf_counter()
    res = CliRunner().invoke(app, list(args))
    res.seconds = time.perf_counter() - start
    assert res.exception is None or isinstance(res.exception, SystemExit), repr(res.exception)
    return res


def message(res) -> str:
    return " ".join(res.stderr.split())


def refused(*args: str, needles: tuple[str, ...], limit_s: float = 30.0) -> str:
    """The command exits 2 within ``limit_s`` and its message holds every needle."""
    res = invoke(*args)
    assert res.exit_code == 2, (res.exit_code, res.output)
    text = message(res)
    for needle in needles:
        assert needle in text, (needle, text)
    assert res.seconds < limit_s, res.seconds
    assert "Traceback" not in res.output
    return text


# ---- non-finite arithmetic in validation --------------------------------------------------
@pytest.mark.parametrize("setting, needles", [
    ("plant.p2=1e308", ("plant", "p2 = 1e+308", "not positive definite")),
    ("simulation.horizon=1e308", ("simulation", "horizon / dt", "at most 50 000 000")),
    ("simulation.dt=5e-324", ("simulation", "horizon / dt", "inf steps")),
    ("controller.period=1e308", ("controller.period = 1e+308", "must not exceed simulation.horizon")),
    ("controller.V_init_scale=1e308", ("controller.V_init_scale = 1e+308", "largest float")),
])
def test_overflowing_values_are_bad_input(setting, needles):
    refused("scenario", "check", "thesis-2link", "--set", setting, needles=needles)
    refused("run", "thesis-2link", "--set", setting, needles=needles)


def test_mass_matrix_check_still_decides_right():
    """p3 (p1 − p3) > p2² is the positive-definiteness of M(q) for every q2 (Property 2.1)."""
    preset("thesis-2link", overrides={"plant.p1": 1e300, "plant.p3": 1e10})  # det ≈ 1e310 > 0: fine
    for p in ({"plant.p2": 1.0}, {"plant.p1": 0.196 + 0.242 ** 2 / 0.196 * (1 - 1e-9)}):
        with pytest.raises(ScenarioError, match="positive definite"):
            preset("thesis-2link", overrides=p)


def test_random_deadzone_segments_are_bounded():
    base = ["--set", "actuator.deadzone.kind='random'"]
    refused("run", "thesis-2link", *base, "--set", "actuator.deadzone.segment=5e-324",
            needles=("actuator.deadzone.segment", "at most 1 000 000"))
    refused("run", "thesis-2link", *base, "--set", "actuator.deadzone.segment=1e-12",
            needles=("actuator.deadzone.segment = 1e-12", "1e+13 segments", "segment >= 1e-05 s"))
    # at the cap it runs: 1 000 000 segments over 10 s (the widths table is 32 MB)
    s = preset("thesis-2link", overrides={"actuator.deadzone.kind": "random", "actuator.deadzone.segment": 1e-5})
    assert s.actuator.pack(2, s.simulation.horizon).size > 4 * 1_000_000


def test_horizon_of_5000_digits(tmp_path):
    digits = "9" * 5000
    refused("run", "thesis-2link", "--set", f"simulation.horizon={digits}",
            needles=("--set simulation.horizon", "5000 digits"))
    f = tmp_path / "s.toml"
    f.write_text(f"[simulation]\nhorizon = {digits}\n")
    refused("run", str(f), needles=("line 2", "horizon", "5000 digits"))
    f.write_text(f"[simulation]\nhorizon = {digits}.0\n")  # a float of 5000 digits is inf
    refused("run", str(f), needles=("simulation.horizon", "finite"))


# ---- buffers bounded by the horizon --------------------------------------------------------
def test_delays_longer_than_the_horizon_are_refused():
    refused("run", "thesis-2link", "--set", "actuator.chain=['delay']", "--set", "actuator.delay.delay=1e12",
            needles=("actuator.delay.delay = 1000000000000.0 s", "must not exceed simulation.horizon = 10 s"))
    refused("run", "thesis-2link", "--set", "controller.period=1e-3", "--set", "sensors.delay=1e9",
            needles=("sensors.delay = 1e+09 s", "must not exceed simulation.horizon = 10 s"))
    # a delay of the whole horizon is still allowed (the torque never arrives)
    s = preset("thesis-2link", overrides={"simulation.horizon": 0.1, "actuator.chain": ["delay"],
                                          "actuator.delay.delay": 0.1})
    assert s.actuator.delay.delay == 0.1


# ---- state-feedback poles ------------------------------------------------------------------------
@pytest.mark.parametrize("poles, reason", [
    ("[[-1, 0], [-1, 0]]", "repeated"),
    ("[[-1, 1], [-2, 0]]", "conjugates"),
])
def test_unplaceable_poles_name_the_field(poles, reason):
    args = ["thesis-1link", "--controller", "state_feedback", "--set", f"controller.poles={poles}"]
    refused("run", *args, needles=("controller.poles", reason, "cannot be placed"))
    refused("scenario", "show", *args, needles=("controller.poles",))


def test_placeable_poles_still_place():
    import numpy as np

    s = preset("thesis-1link", controller="state_feedback",
               overrides={"controller.poles": [[-3.0, 1.0], [-3.0, -1.0]], "simulation.horizon": 0.1})
    A, B = s.plant.model().state_space()
    K = s.controller.gain(A, B)
    np.testing.assert_allclose(sorted(np.linalg.eigvals(A - B @ K[None, :]), key=lambda z: z.imag),
                               [-3 - 1j, -3 + 1j], rtol=1e-9)


# ---- TOML files ------------------------------------------------------------------------------------
def test_deep_nesting_is_refused(tmp_path):
    cases = {"arrays": "name = " + "[" * 600 + "]" * 600 + "\n",
             "inline_tables": "name = " + "{a = " * 600 + "1" + "}" * 600 + "\n",
             "dotted_header": "[" + ".".join(["plant"] + ["a"] * 1000) + "]\nb = 1\n",
             "forty_deep": "name = " + "[" * 40 + "]" * 40 + "\n"}
    for name, text in cases.items():
        f = tmp_path / f"{name}.toml"
        f.write_text(text)
        refused("scenario", "check", str(f), needles=(str(f), "nested"))
        with pytest.raises(ScenarioError, match="nested"):
            Scenario.from_toml(f)
    refused("run", "thesis-2link", "--set", "name=" + "[" * 1000 + "]" * 1000, needles=("--set name", "nested"))
    with pytest.raises(ScenarioError, match="nested more than 32"):
        Scenario.from_dict({"name": [[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]})


@pytest.mark.timeout(20)
@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_devices_pipes_and_folders_are_not_read(tmp_path):
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)  # opened for reading, it would wait for a writer forever
    refused("scenario", "check", str(fifo), needles=(str(fifo), "not a regular file"))
    refused("run", "/dev/zero", needles=("/dev/zero", "not a regular file"))
    (tmp_path / "folder.toml").mkdir()
    refused("run", str(tmp_path / "folder.toml"), needles=("is a folder",))
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('samples = 1\ncontrollers = ["pid"]\n[base]\nfile = "fifo.toml"\n')
    refused("sweep", str(sweep), "--out", str(tmp_path / "o"), "--no-progress", needles=("not a regular file",))
    tune = tmp_path / "tune.toml"
    tune.write_text('controller = "mlnn"\n[base]\nfile = "/dev/zero"\n[[gain]]\npath = "controller.K"\nlow = 1.0\nhigh = 2.0\n')
    refused("tune", str(tune), "--out", str(tmp_path / "t"), needles=("/dev/zero", "not a regular file"))
    assert not (tmp_path / "o").exists()


def test_oversized_files_are_not_read(tmp_path):
    f = tmp_path / "big.toml"
    with open(f, "wb") as fh:
        fh.truncate(MAX_FILE_BYTES + 1)  # sparse: no disk used
    refused("scenario", "check", str(f), needles=("larger than 4 MiB",))


# ---- user strings in the terminal ---------------------------------------------------------------
NASTY = "[/] [link=https://example.com]click[/link] \x1b[2J \u202e end"


def test_markup_and_control_characters_in_names_print_as_text():
    sets = ["--set", "name=" + tomli_w.dumps({"v": NASTY}).split("=", 1)[1].strip()]  # a TOML basic string
    for args in (["scenario", "check", "thesis-2link", *sets], ["run", "thesis-2link", *H, *sets]):
        res = invoke(*args)
        assert res.exit_code == 0, res.output
        assert "[/] [link=https://example.com]click[/link]" in res.stdout
        assert "\x1b" not in res.output and "\u202e" not in res.output
        assert "\\x1b[2J" in res.stdout and "\\u202e" in res.stdout


def test_control_characters_in_error_messages_are_shown_escaped(tmp_path):
    f = tmp_path / "s.toml"
    f.write_bytes(tomli_w.dumps({"plant": {"\x1b[2J[/]": 1.0}}).encode())
    text = refused("scenario", "check", str(f), needles=("plant", "[/]", "\\x1b[2J"))
    assert "\x1b" not in text


def test_sweep_names_and_labels_print_as_text(tmp_path):
    f = tmp_path / "sweep.toml"
    f.write_text(tomli_w.dumps({
        "name": "[/]x[bold]", "samples": 1, "chunk_size": 1,
        "controllers": [{"kind": "pid", "label": "[/]pid\x1b[2J"}],
        "base": {"preset": "thesis-2link", "overrides": {"simulation.horizon": 0.05, "simulation.dt": 1e-3}}}))
    res = invoke("sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress")
    assert res.exit_code == 0, res.output
    assert "sweep [/]x[bold]: 1 samples" in res.stdout
    assert "[/]pid\\x1b[2J" in res.stdout and "\x1b" not in res.stdout


# ---- sweep and tune distributions ---------------------------------------------------------------------
def _sweep(tmp_path, param: dict) -> Path:
    f = tmp_path / "sweep.toml"
    f.write_text(tomli_w.dumps({"samples": 2, "controllers": ["pid"], "base": {"preset": "thesis-2link"},
                                "params": [param]}))
    return f


@pytest.mark.parametrize("param, needles", [
    ({"path": "name", "kind": "uniform", "low": 0.5, "high": 2.0, "mode": "scale"},
     ("'name'", "mode 'scale'", "not a number")),
    ({"path": "actuator.deadzone", "kind": "uniform", "low": 0.5, "high": 2.0, "mode": "scale"},
     ("'actuator.deadzone'", "mode 'scale'", "not a number")),
    ({"path": "plant.p1", "kind": "choice", "values": ["a", "b"], "mode": "scale"},
     ("'plant.p1'", "'a' is not a number")),
    ({"path": "plant.p1", "kind": "uniform", "low": -1e308, "high": 1e308},
     ("params.0", "uniform over [-1e+308, 1e+308]", "largest float")),
    ({"path": "actuator.deadzone.seed", "kind": "integers", "low": 0, "high": 2 ** 70},
     ("params.0", "high")),
])
def test_bad_distributions_are_bad_input(tmp_path, param, needles):
    refused("sweep", str(_sweep(tmp_path, param)), "--out", str(tmp_path / "o"), "--no-progress", needles=needles)
    assert not (tmp_path / "o").exists()


def test_tune_monte_carlo_distributions_are_checked(tmp_path):
    doc = {"controller": "pid", "base": {"preset": "thesis-1link"},
           "gain": [{"path": "controller.kp", "low": 1.0, "high": 10.0}],
           "monte_carlo": {"param": [{"path": "name", "kind": "uniform", "low": 0.5, "high": 2.0, "mode": "scale"}]}}
    f = tmp_path / "tune.toml"
    f.write_text(tomli_w.dumps(doc))
    refused("tune", str(f), "--out", str(tmp_path / "t"), needles=("monte_carlo.param", "mode 'scale'"))
    doc["monte_carlo"]["param"] = [{"path": "plant.J", "kind": "uniform", "low": -1e308, "high": 1e308}]
    f.write_text(tomli_w.dumps(doc))
    refused("tune", str(f), "--out", str(tmp_path / "t"), needles=("monte_carlo.param", "largest float"))
    doc["monte_carlo"]["param"] = [{"path": "plant.J", "kind": "uniform", "low": 0.9, "high": 1.1}]
    doc["gain"] = [{"path": "controller.kp", "low": -1e308, "high": 1e308, "scale": "linear"}]
    f.write_text(tomli_w.dumps(doc))
    refused("tune", str(f), "--out", str(tmp_path / "t"), needles=("gain.0", "largest float"))
    doc["gain"] = [{"path": "controller.kp", "low": 1.0, "high": 10.0}]
    doc["study"] = {"seed": 2 ** 40}
    f.write_text(tomli_w.dumps(doc))
    refused("tune", str(f), "--out", str(tmp_path / "t"), needles=("study.seed",))


def test_grid_larger_than_int64_enumerates(tmp_path):
    from neuroadapt.studies import sampling
    from neuroadapt.studies.sweep.spec import from_dict

    d = from_dict({"samples": 1, "controllers": ["pid"], "base": {"preset": "thesis-2link"},
                   "params": [{"path": f"reference.harmonics.{i}", "kind": "grid", "values": list(range(1000))}
                              for i in range(8)]})
    assert sampling.n_grid(d.params) == 1000 ** 8  # beyond int64: no wrap-around
    assert sampling._digits(1000 ** 8 - 1, [1000] * 8) == [999] * 8


# ---- a controller kind that is not a word (found by the fuzz suite) --------------------------------
def test_controller_kind_of_the_wrong_type():
    refused("run", "thesis-1link", "--set", "controller.kind=[[], [1]]", needles=("controller",))


# ---- solve_ivp's own failures ------------------------------------------------------------------------
def test_solve_ivp_failure_reports_the_solvers_message():
    res = invoke("run", "thesis-2link", "--set", "simulation.method='solve_ivp'", "--set",
                 "simulation.ivp_method='DOP853'", "--set", "simulation.horizon=0.05", "--set",
                 "simulation.rtol=1e-13", "--set", "simulation.atol=1e-300")
    assert res.exit_code == 3, res.output
    text = message(res)
    assert "solver failed" in text and "Required step size is less than spacing between numbers" in text
    assert "diverged" not in text and "simulation.rtol" in text


# ---- the safety net ------------------------------------------------------------------------------------
def test_an_unexpected_exception_is_one_line_and_exit_1(monkeypatch, capsys):
    import neuroadapt.faces.cli as cli
    import neuroadapt.simulation.simulate  # noqa: F401  (the module, shadowed by the function in the package)

    def boom(*a, **k):
        raise KeyError("\x1b[2J[/]")

    monkeypatch.setattr(sys.modules["neuroadapt.simulation.simulate"], "simulate", boom)
    monkeypatch.setattr(sys, "argv", ["neuroadapt", "run", "thesis-2link"])
    monkeypatch.delenv("NEUROADAPT_DEBUG", raising=False)
    with pytest.raises(SystemExit) as exit_:
        cli.main()
    assert exit_.value.code == 1
    err = capsys.readouterr().err
    assert "internal error: KeyError" in " ".join(err.split()) and "Traceback" not in err and "\x1b" not in err


def test_solve_ivp_that_crawls_stops_at_its_evaluation_budget():
    """The one-link adaptive loop chatters across the deadzone: DOP853 takes ever smaller
    steps (minutes for 0.05 s); it stops after 100 evaluations per step dt, exit 3."""
    from neuroadapt.simulation.simulate import SOLVE_IVP_EVALUATIONS_PER_STEP

    res = invoke("run", "thesis-1link", "--set", "simulation.method='solve_ivp'", "--set", "simulation.horizon=0.05")
    assert res.exit_code == 3, res.output
    text = message(res)
    assert f"more than {SOLVE_IVP_EVALUATIONS_PER_STEP * 1000} right-hand-side evaluations" in text
    assert "solver failed" in text and res.seconds < 60


def test_a_stride_beyond_int64_is_bad_input():
    """Found by the hostile-input campaign: the compiled loop takes the stride as int64."""
    refused("run", "thesis-2link", "--set", "simulation.stride=9223372036854775808", *H,
            needles=("simulation.stride", "50000000"))


def test_negative_zero_init_scale_runs():
    """Found by the hostile-input campaign: V_init_scale = -0.0 passed ">= 0" and then
    numpy's uniform(0.0, -0.0) raised; it is read as 0.0 (V̂(0) = 0)."""
    res = invoke("run", "thesis-2link", "--set", "controller.V_init_scale=-0.0", *H)
    assert res.exit_code == 0, res.output
    assert str(preset("thesis-2link", overrides={"controller.V_init_scale": -0.0}).controller.V_init_scale) == "0.0"


def test_uniform_between_zero_and_negative_zero():
    from neuroadapt.studies import sampling
    from neuroadapt.studies.sweep.spec import from_dict

    d = from_dict({"samples": 1, "controllers": ["pid"], "base": {"preset": "thesis-2link"},
                   "params": [{"path": "simulation.seed", "kind": "uniform", "low": 0.0, "high": -0.0}]})
    assert sampling.overrides(preset("thesis-2link"), d.params, 0, 0) == {"simulation.seed": 0.0}


def test_an_unknown_home_folder_in_a_model_path_is_bad_input(tmp_path):
    f = tmp_path / "tilde.toml"
    f.write_text('[plant]\nkind = "chain"\nmodel = "~nosuchuser-neuroadapt/x.xml"\n')
    refused("scenario", "check", str(f), needles=("plant.model", "neither a bundled model"))
