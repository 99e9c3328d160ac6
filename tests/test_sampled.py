"""Sampled-data control (ZOH, states by RK4 over the period) and the hardware models in
the closed loop: delay and backlash on the fine grid, sensors at the samples,
bit-reproducibility alone and in a batch."""

from __future__ import annotations

import numpy as np
import pytest

import neuroadapt as na
from neuroadapt.definitions.sensors import quantise


def run(controller="pid", variant=None, **over):
    return na.simulate(na.preset("thesis-2link", controller=controller, variant=variant, overrides=over))


def test_zoh_command_constant_between_samples():
    m = 10
    res = run(**{"simulation.horizon": 1.0, "controller.period": m * 1e-4})
    tau = res.tau[:-1].reshape(-1, m, 2)
    assert np.all(tau == tau[:, :1, :])  # constant inside each period
    assert np.all(np.any(tau[1:, 0] != tau[:-1, 0], axis=-1))  # and updated at every sample
    xi = res.states["integral_e"][:-1].reshape(-1, m, 2)
    assert np.all(xi == xi[:, :1, :])  # controller states piecewise constant too


def test_pid_sample_is_the_law_on_the_sampled_state_and_integrator_is_exact():
    m = 10
    res = run(**{"simulation.horizon": 1.0, "controller.period": m * 1e-4})
    c = res.scenario.controller
    ts = slice(0, None, m)
    e = res.e[ts]
    e_dot = res.qd[ts] - res.qd_des[ts]
    xi = res.states["integral_e"][ts]
    expect = -(np.array(c.kp) * e + np.array(c.ki) * xi + np.array(c.kd) * e_dot)
    np.testing.assert_allclose(res.tau[ts], expect, rtol=1e-12, atol=1e-12)
    # x_c,s+1 = x_c,s + T_s e_s exactly (RK4 of a held input)
    np.testing.assert_allclose(np.diff(xi, axis=0), 1e-3 * e[:-1], rtol=1e-12, atol=1e-15)


def _deviation(controller, variant, dt, horizon=2.0):
    over = {"simulation.dt": dt, "simulation.horizon": horizon}
    cont = run(controller, variant, **over)
    samp = run(controller, variant, **over, **{"controller.period": dt})
    return np.max(np.abs(samp.q - cont.q))


@pytest.mark.parametrize("controller, variant", [("adaptive", None), ("mlnn", "thesis")])
def test_period_equal_dt_converges_to_continuous_at_first_order(controller, variant):
    """T_s = dt → 0: the ZOH makes the sampled loop a first-order approximation of the
    continuous one, so halving dt halves the deviation."""
    devs = [_deviation(controller, variant, dt) for dt in (4e-4, 2e-4, 1e-4)]
    ratios = [devs[0] / devs[1], devs[1] / devs[2]]
    assert devs[2] < 1e-3
    for r in ratios:
        assert 1.7 < r < 2.3, (devs, ratios)


@pytest.mark.slow
def test_adaptive_at_1khz_stays_stable_and_error_grows_linearly_with_the_period():
    cont = run("adaptive")
    res = {ts: run("adaptive", **{"controller.period": ts}) for ts in (2e-4, 5e-4, 1e-3)}
    ise = {ts: r.metrics["ise"] for ts, r in res.items()}
    assert ise[2e-4] < ise[5e-4] < ise[1e-3]
    r = res[1e-3]
    assert np.all(np.isfinite(r.q)) and np.max(np.abs(r.e[len(r.t) // 2:])) < 0.1
    assert np.max(np.abs(r.states["theta_hat"])) < 1e3
    # ISE − ISE_continuous ∝ T_s (first order in the period)
    d = {ts: ise[ts] - cont.metrics["ise"] for ts in ise}
    assert 1.8 < d[1e-3] / d[5e-4] < 2.2
    assert 2.25 < d[5e-4] / d[2e-4] < 2.75
    # and stays small at 1 kHz: under 2 % of the continuous ISE (measured: +0.8 %)
    assert d[1e-3] < 0.02 * cont.metrics["ise"]


def test_input_delay_in_the_loop_is_an_exact_shift_on_the_grid():
    m = 7
    res = run(**{"simulation.horizon": 0.5, "actuator.chain": ["delay"], "actuator.delay.delay": m * 1e-4,
                 "actuator.deadzone.kind": "none", "actuator.inverse.enabled": False})
    np.testing.assert_array_equal(res.tau_in[m:], res.u[:-m])
    assert np.all(res.tau_in[:m] == 0.0)


def test_backlash_in_the_loop_stays_within_the_play():
    b = 0.2
    res = run("adaptive", **{"simulation.horizon": 1.0, "actuator.chain": ["backlash"], "actuator.backlash.width": b,
                             "actuator.deadzone.kind": "none"})
    gap = res.u - res.tau_in
    assert np.max(np.abs(gap)) <= b / 2 + 1e-12
    assert np.max(np.abs(gap)) > 0.9 * b / 2  # the play is crossed at reversals
    assert np.any(np.diff(res.tau_in[:, 0]) == 0)  # held inside the play


def test_saturation_in_the_loop_limits_the_joint_torque():
    res = run("mlnn", "thesis", **{"simulation.horizon": 1.0, "actuator.chain": ["saturation"],
                                   "actuator.saturation.u_max": [15.0, 10.0], "actuator.deadzone.kind": "none"})
    assert np.max(np.abs(res.tau_in[:, 0])) == 15.0
    assert np.max(np.abs(res.tau_in[:, 1])) <= 10.0
    assert np.max(np.abs(res.tau)) > 15.0  # the controller asks for more


def test_encoder_reading_reaches_the_law():
    m = 10
    counts = 1024
    res = run(**{"simulation.horizon": 0.5, "controller.period": m * 1e-4, "sensors.counts_per_rev": counts})
    c = res.scenario.controller
    ts = slice(0, None, m)
    e_m = quantise(res.q[ts], counts) - res.q_des[ts]
    e_dot = res.qd[ts] - res.qd_des[ts]
    expect = -(np.array(c.kp) * e_m + np.array(c.ki) * res.states["integral_e"][ts] + np.array(c.kd) * e_dot)
    np.testing.assert_allclose(res.tau[ts], expect, rtol=1e-12, atol=1e-12)
    # and differs from the law on the true angle
    assert np.max(np.abs(e_m - res.e[ts])) > 0


HW = {"simulation.horizon": 1.0, "controller.period": 1e-3, "sensors.noise_q": 2e-4,
      "sensors.noise_qd": 5e-3, "sensors.counts_per_rev": 4096, "sensors.seed": 3,
      "actuator.chain": ["saturation", "backlash", "delay"], "actuator.saturation.u_max": 15.0,
      "actuator.backlash.width": 0.02, "actuator.delay.delay": 2e-4}


def test_noisy_hardware_run_is_bit_reproducible_and_seeded():
    a = run("adaptive", **HW)
    b = run("adaptive", **HW)
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)
    c = run("adaptive", **{**HW, "sensors.seed": 4})
    assert not np.array_equal(a.tau, c.tau)


def test_batch_equals_single_with_hardware_models():
    scen = [na.preset("thesis-2link", controller="adaptive", overrides={**HW, "sensors.seed": k}) for k in range(3)]
    scen.append(na.preset("thesis-2link", controller="adaptive", overrides={"simulation.horizon": 1.0}))
    items = na.simulate_batch(scen)
    for s, it in zip(scen, items):
        single = na.simulate(s).metrics
        assert it.status == "ok"
        for k in ("ise", "raw_itae", "rms_tau", "tv_u", "theta_error_final"):
            assert it.metrics[k] == single[k], k


def test_inactive_elements_leave_the_thesis_run_unchanged():
    over = {"simulation.horizon": 1.0}
    ref = run("adaptive", **over)
    res = run("adaptive", **over, **{"actuator.chain": ["saturation", "deadband", "delay", "backlash"],
                                     "actuator.saturation.u_max": 1e9, "actuator.deadband.width": 0.0,
                                     "actuator.delay.delay": 0.0, "actuator.backlash.width": 0.0})
    np.testing.assert_array_equal(res.q, ref.q)
    np.testing.assert_array_equal(res.tau_in, ref.tau_in)


def test_hardware_like_example_runs_as_documented():
    from pathlib import Path

    from neuroadapt.simulation.scenario.schema import Scenario

    path = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "hardware-like.toml"
    s = Scenario.from_toml(path)
    assert (s.controller.kind, s.controller.period, s.sensors.counts_per_rev) == ("mlnn", 1e-3, 4096)
    assert s.actuator.chain == ["saturation", "backlash"]
    res = na.simulate(s.with_overrides({"simulation.horizon": 0.5}))
    assert np.max(np.abs(res.u - res.u[0])) > 0 and np.max(np.abs(res.tau_in)) <= 15.0
    tau = res.tau[:-1].reshape(-1, 10, 2)
    assert np.all(tau == tau[:, :1, :])  # 1 kHz ZOH on the 10 kHz grid


def test_applied_torque_and_saturation_metrics_follow_the_recorded_signals():
    """rms_tau_in and sat_fraction, accumulated in the kernel on every step, against the
    recorded τ_in and u (stride 1: every step recorded); batch equals single."""
    from pathlib import Path

    from typer.testing import CliRunner

    from neuroadapt.faces.cli import app
    from neuroadapt.simulation.scenario.schema import Scenario

    path = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "hardware-like.toml"
    s = Scenario.from_toml(path).with_overrides({"simulation.horizon": 0.5})
    res = na.simulate(s)
    m = res.metrics
    assert m["rms_tau_in"] == pytest.approx(np.sqrt(np.mean(np.sum(res.tau_in ** 2, axis=1))), rel=1e-12)
    frac = np.mean(np.abs(res.u) > 15.0, axis=0)
    assert m["sat_fraction_joint"] == pytest.approx(frac.tolist(), abs=1e-15)
    assert m["sat_fraction"] == max(m["sat_fraction_joint"]) and 0.0 < m["sat_fraction"] < 1.0
    assert m["rms_tau_in"] < m["rms_tau"]  # the limit cuts the chattering command
    assert na.simulate_batch([s])[0].metrics == m
    # no saturation element: no sat_fraction; τ_in still reported
    free = na.simulate(na.preset("thesis-2link", controller="pid", overrides={"simulation.horizon": 0.2}))
    assert "sat_fraction" not in free.metrics and free.metrics["rms_tau_in"] > 0
    r = CliRunner().invoke(app, ["run", str(path), "--set", "simulation.horizon=0.5"])
    assert r.exit_code == 0, r.output
    said = " ".join(r.output.split())
    assert "τ is the controller's command" in said and "|u| ≤ 15 N m" in said
    assert f"{100 * frac[0]:.1f} % of the time on joint 1" in said and "rms_tau_in" in said


def test_measurement_delay_reaches_the_law():
    m, d = 10, 3
    res = run(**{"simulation.horizon": 0.5, "controller.period": m * 1e-4, "sensors.delay": d * m * 1e-4})
    c = res.scenario.controller
    ts = slice(0, None, m)
    q, qd = res.q[ts], res.qd[ts]
    q_old = np.concatenate([np.repeat(q[:1], d, axis=0), q[:-d]])  # sample s − d (sample 0 before)
    qd_old = np.concatenate([np.repeat(qd[:1], d, axis=0), qd[:-d]])
    e_m = q_old - res.q_des[ts]
    e_dot = qd_old - res.qd_des[ts]
    expect = -(np.array(c.kp) * e_m + np.array(c.ki) * res.states["integral_e"][ts] + np.array(c.kd) * e_dot)
    np.testing.assert_allclose(res.tau[ts], expect, rtol=1e-12, atol=1e-12)
