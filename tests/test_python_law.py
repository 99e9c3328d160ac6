"""controller.kind = "python": the user's own controller, called at controller.period.

The reference is the built-in sampled PID (neuroadapt._kernels.sampled): at t_s it reads
the sensors, τ_s = −(K_p e_s + K_i x_c,s + K_d ė_s) with x_c,s the integral, held over
the period, and x_c,s+1 = x_c,s + T_s e_s.  The same law written here in numpy must give
the same run to 1e-12.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
from typer.testing import CliRunner

import neuroadapt as na
from neuroadapt.faces.cli import app
from neuroadapt.errors import ScenarioError, UserCodeError

SIGNALS = ("q", "qd", "e", "r", "tau", "u", "tau_in", "q_des")


def python_pid(s):
    """The built-in PID of ``s.controller`` as a Python law; returns (law, calls) with
    ``calls`` the list of the sample times it was called at."""
    c = s.controller
    kp, ki, kd, Ts = np.array(c.kp), np.array(c.ki), np.array(c.kd), c.period
    calls = []

    def law(t, q, qd, q_d, qd_d, qdd_d, integral):
        calls.append(t)
        e = q - q_d
        tau = -(kp * e + ki * integral + kd * (qd - qd_d))
        return tau, integral + Ts * e
    return law, calls


def as_python(s, law, state0=None):
    return s.with_overrides({"controller.kind": "python", "controller.callable": law,
                             "controller.state0": state0 if state0 is not None else [0.0] * s.plant.n})


def assert_same_run(r0, r1):
    for k in SIGNALS:
        np.testing.assert_allclose(getattr(r1, k), getattr(r0, k), rtol=0, atol=1e-12, err_msg=k)
    for k in ("ise", "iae", "rms_tau", "tv_u"):
        assert r1.metrics[k] == pytest.approx(r0.metrics[k], rel=1e-12, abs=1e-15), k


@pytest.mark.parametrize("sensors", [{}, {"sensors.counts_per_rev": 4096, "sensors.velocity": "difference",
                                          "sensors.velocity_cutoff": 100.0, "sensors.noise_q": 1e-4,
                                          "sensors.delay": 0.002}])
def test_python_pid_equals_builtin_sampled_pid_thesis_arm(sensors):
    s = na.preset("thesis-2link", controller="pid",
                  overrides={"simulation.horizon": 1.0, "controller.period": 1e-3, **sensors})
    assert s.actuator.deadzone.kind != "none" and s.actuator.inverse.enabled  # the thesis deadzone
    r0 = na.simulate(s)
    law, calls = python_pid(s)
    r1 = na.simulate(as_python(s, law))
    assert_same_run(r0, r1)
    # called once per sample t_s = s T_s, s = 0 … 1000, and the torque held in between (ZOH)
    np.testing.assert_allclose(calls, np.arange(1001) * 1e-3, rtol=0, atol=1e-15)
    tau = r1.tau[:-1].reshape(1000, 10, 2)
    assert np.all(tau == tau[:, :1]) and np.ptp(r1.tau) > 0.1


def test_python_pid_equals_builtin_sampled_pid_panda():
    s = na.preset("panda-track", overrides={"simulation.horizon": 0.2, "controller.period": 5e-4})
    r0 = na.simulate(s)
    law, _ = python_pid(s)
    r1 = na.simulate(as_python(s, law))
    assert_same_run(r0, r1)
    assert np.max(np.abs(r1.tau)) > 1.0  # gravity: a real torque


def test_a_pure_torque_return_keeps_the_state_and_a_pair_is_tau_alone_when_scalars():
    s = na.preset("thesis-2link", overrides={"simulation.horizon": 0.01})
    seen = []

    def law(t, q, qd, q_d, qd_d, qdd_d, state):
        seen.append(state)
        return (0.5, -0.25)  # n = 2 numbers: τ, not (τ, state)
    r = na.simulate(s.with_overrides({"controller.kind": "python", "controller.callable": law,
                                      "controller.period": 1e-3, "controller.state0": {"k": 1}}))
    assert seen == [{"k": 1}] * 11
    np.testing.assert_array_equal(r.tau, np.tile([0.5, -0.25], (r.t.size, 1)))
    assert r.states == {} and not r.has_estimate


def test_batch_runs_python_laws_alone_with_the_same_metrics():
    s = na.preset("thesis-2link", controller="pid", overrides={"simulation.horizon": 0.2, "controller.period": 1e-3})
    law, _ = python_pid(s)
    p = as_python(s, law)
    (item,) = na.simulate_batch([p])
    assert item.status == "ok" and item.metrics["ise"] == na.simulate(p).metrics["ise"]


def test_a_diverging_plant_stops_as_for_the_built_in_laws():
    # a constant 500 N m on both joints, held: the built-in open loop at the same period does the same
    s = na.preset("thesis-2link", overrides={
        "controller.kind": "open_loop", "controller.offset": [500.0, 500.0], "controller.amplitude": [0.0, 0.0],
        "controller.period": 1e-3, "simulation.horizon": 2.0, "simulation.divergence_bound": 50.0})
    with pytest.raises(na.SimulationDiverged) as built_in:
        na.simulate(s)
    p = s.with_overrides({"controller.kind": "python", "controller.period": 1e-3,
                          "controller.callable": lambda t, *rest: [500.0, 500.0]})
    with pytest.raises(na.SimulationDiverged) as mine:
        na.simulate(p)
    assert 0 < mine.value.t == built_in.value.t < 2.0
    np.testing.assert_array_equal(mine.value.state["q"], built_in.value.state["q"])
    assert np.max(np.abs(np.concatenate([mine.value.state["q"], mine.value.state["qd"]]))) > 50.0


# ---- bad input ------------------------------------------------------------------------
def _thesis(**over):
    return na.preset("thesis-2link", overrides={"simulation.horizon": 0.01, "controller.kind": "python",
                                                "controller.period": 1e-3, **over})


@pytest.mark.parametrize("ret, what", [([1.0, 2.0, 3.0], r"shape \(3,\)"), ([np.nan, 0.0], "non-finite"),
                                       ("ab", "str 'ab'"), (object(), "object"), (None, "NoneType")])
def test_a_bad_return_names_the_callable_and_the_time(ret, what):
    def bad_law(t, q, qd, q_d, qd_d, qdd_d, state):
        return [0.0, 0.0] if t < 0.0025 else ret
    with pytest.raises(UserCodeError, match=rf"bad_law.* returned .*{what}.* at t = 0\.003 s.*2 finite numbers") as err:
        na.simulate(_thesis(**{"controller.callable": bad_law}))
    assert err.value.user_traceback is None


def test_an_exception_in_the_callable_names_it_and_the_time_and_keeps_its_traceback():
    def failing_law(t, q, qd, q_d, qd_d, qdd_d, state):
        if t > 0.004:
            return 1.0 / 0.0
        return [0.0, 0.0]
    with pytest.raises(UserCodeError, match=r"failing_law.* raised ZeroDivisionError at t = 0\.005 s") as err:
        na.simulate(_thesis(**{"controller.callable": failing_law}))
    tb = err.value.user_traceback
    assert "return 1.0 / 0.0" in tb and "ZeroDivisionError" in tb and "python_loop" not in tb


def test_the_period_and_the_callable_are_required_to_run():
    s = na.preset("thesis-2link", overrides={"controller.kind": "python", "controller.callable": "m:f"})
    with pytest.raises(ScenarioError, match=r"controller.period is required for controller.kind = 'python'"):
        na.simulate(s)
    with pytest.raises(ScenarioError, match=r"controller.callable is required for controller.kind = 'python'"):
        na.simulate(na.preset("thesis-2link", controller="python"))


@pytest.mark.parametrize("spec, message", [
    ("no_such_module_xyz:law", r"no module named 'no_such_module_xyz'"),
    ("numpy:no_such_law", r"module 'numpy' has no attribute 'no_such_law'"),
    ("numpy:pi", r"'pi' is a float, not a function"),
])
def test_import_errors_are_clear(spec, message):
    with pytest.raises(ScenarioError, match=rf"controller.callable = '{spec}': {message}"):
        na.simulate(_thesis(**{"controller.callable": spec}))


def test_a_callable_name_must_be_module_colon_function():
    with pytest.raises(ScenarioError, match=r"must be 'module:function'"):
        _thesis(**{"controller.callable": "just_a_name"})


# ---- the command line: --allow-code ---------------------------------------------------
@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """A scenario file naming ``userlaw:law`` (a PD law) in a fresh folder, the current one."""
    (tmp_path / "userlaw.py").write_text(textwrap.dedent("""
        import numpy as np

        def law(t, q, qd, q_d, qd_d, qdd_d, state):
            return -20.0 * (q - q_d) - 5.0 * (qd - qd_d)

        def failing(t, q, qd, q_d, qd_d, qdd_d, state):
            raise RuntimeError("my bug")

        def short(t, q, qd, q_d, qd_d, qdd_d, state):
            return [1.0]
    """))
    (tmp_path / "needs_missing.py").write_text("import no_such_dependency_xyz\n")
    (tmp_path / "scenario.toml").write_text(textwrap.dedent("""
        [controller]
        kind = "python"
        callable = "userlaw:law"
        period = 0.001
        [simulation]
        horizon = 0.05
    """))
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("command", [["run", "scenario.toml"], ["compare", "scenario.toml", "-c", "python"]])
def test_a_file_naming_code_is_refused_without_allow_code(user_module, command):
    res = CliRunner().invoke(app, command)
    assert res.exit_code == 2, res.output
    assert "names Python code" in res.output and "--allow-code" in res.output
    assert na.laws.python.code_allowed()  # the refusal is the command's, not the process's


def test_allow_code_runs_it(user_module):
    res = CliRunner().invoke(app, ["run", "scenario.toml", "--allow-code", "--json"])
    assert res.exit_code == 0, res.output
    assert '"ise"' in res.output
    # the API's policy (code allowed) is back after the command
    assert na.laws.python.code_allowed()


def test_the_cli_shows_the_users_traceback_and_exits_2(user_module):
    res = CliRunner().invoke(app, ["run", "scenario.toml", "--allow-code", "--set", "controller.callable=userlaw:failing"])
    assert res.exit_code == 2
    assert 'raise RuntimeError("my bug")' in res.output and "userlaw.py" in res.output
    assert "'userlaw:failing' raised RuntimeError at t = 0 s: my bug" in res.output
    res = CliRunner().invoke(app, ["run", "scenario.toml", "--allow-code", "--set", "controller.callable=userlaw:short"])
    assert res.exit_code == 2 and "returned shape (1,) at t = 0 s" in res.output and "Traceback" not in res.output
    # a module that imports something missing: the user's error, with the user's traceback
    res = CliRunner().invoke(app, ["run", "scenario.toml", "--allow-code", "--set",
                                   "controller.callable=needs_missing:law"])
    assert res.exit_code == 2
    assert "importing 'needs_missing' raised ModuleNotFoundError" in res.output
    assert "needs_missing.py" in res.output and "import no_such_dependency_xyz" in res.output


def test_sweep_and_tune_refuse_before_writing_anything(user_module):
    for extra in ("dask", "distributed", "optuna", "cmaes"):
        pytest.importorskip(extra)
    (user_module / "sweep.toml").write_text(textwrap.dedent("""
        name = "py"
        samples = 2
        [[controllers]]
        kind = "python"
        overrides = {"controller.callable" = "userlaw:law", "controller.period" = 0.001}
        [base]
        preset = "thesis-2link"
    """))
    (user_module / "tune.toml").write_text(textwrap.dedent("""
        controller = "python"
        [base]
        preset = "thesis-2link"
        overrides = {"controller.callable" = "userlaw:law", "controller.period" = 0.001}
        [[gain]]
        path = "controller.alpha"
        low = 0.5
        high = 5.0
        [objective]
        error = "ise"
    """))
    before = sorted(p.name for p in user_module.iterdir())
    for command in (["sweep", "sweep.toml", "--no-progress"], ["tune", "tune.toml"]):
        res = CliRunner().invoke(app, command)
        assert res.exit_code == 2, res.output
        assert "names Python code" in res.output and "--allow-code" in res.output
    assert sorted(p.name for p in user_module.iterdir()) == before
