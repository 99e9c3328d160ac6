"""simulation.method = "switch": RK4 with the inverse deadzone's switch at τ = 0 located and slid
on.  Its error against a fine RK4 reference falls faster than first order as dt halves (plain
RK4 converges at first order there) and reaches 1e-6 rad; on a case built to chatter it slides
(τ held at 0) and agrees with the fine-RK4 limit; what it cannot serve is refused."""

import numpy as np
import pytest

import neuroadapt as na
from neuroadapt.errors import ScenarioError
from neuroadapt.simulation.simulate import simulate, simulate_batch

GRID = 0.01  # the comparison grid [s]


def _q(s, dt, method="rk4"):
    m = round(GRID / dt)
    return simulate(s.with_overrides({"simulation.dt": dt, "simulation.stride": m, "simulation.method": method})).q


@pytest.mark.parametrize("kind,variant", [("mlnn", "thesis"), ("adaptive", None)])
def test_order_above_one_and_reaches_1e_6_on_the_thesis_arm(kind, variant):
    s = na.preset("thesis-2link", controller=kind, variant=variant, overrides={"simulation.horizon": 2.0})
    fine = _q(s, GRID / 128, "switch")
    rk4_fine = _q(s, GRID / 1280)  # RK4 at 7.8e-6 s: first order, its own error is about 1e-8 rad
    assert np.max(np.abs(fine - rk4_fine)) < 1e-7  # two independent references agree
    steps = [GRID / 4, GRID / 8, GRID / 16]
    err = [float(np.max(np.abs(_q(s, dt, "switch") - fine))) for dt in steps]
    orders = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert np.all(orders > 1.5), (err, orders)  # RK4 through the switch: about 1 (docs/performance.md)
    err_rk4 = float(np.max(np.abs(_q(s, GRID / 8) - rk4_fine)))
    err_sw = float(np.max(np.abs(_q(s, GRID / 8, "switch") - rk4_fine)))
    # 1.25e-3 s: 1e-6 rad, and no worse than RK4 (on 2 s the MLNN's largest error at this step is
    # the smooth start, the same for both; over 10 s RK4 is about 35 times worse, docs/performance.md)
    assert err_sw <= 1e-6 and err_sw <= err_rk4, (err_sw, err_rk4)


def _chattering(horizon=1.0):
    # one-link motor held at a constant position by PID: with RK4, τ crosses 0 thousands of
    # times (the inverse deadzone jumps between +d⁺ and −d⁻); the exact loop slides on τ = 0
    return na.preset("thesis-1link", controller="pid", overrides={
        "reference.kind": "constant", "simulation.horizon": horizon, "simulation.q0": [2.3]})


def test_chattering_case_slides_on_tau_zero_and_matches_the_fine_rk4_limit():
    s = _chattering()
    dt = 1e-3
    r = simulate(s.with_overrides({"simulation.dt": dt, "simulation.stride": 1, "simulation.method": "switch"}))
    assert r.info["switch_events"] > 0 and r.info["switch_sliding_evaluations"] > 0
    assert r.info["switch_unresolved_steps"] == 0
    # it chatters with RK4 at this step ...
    plain = simulate(s.with_overrides({"simulation.dt": dt, "simulation.stride": 1}))
    assert np.sum(np.diff(np.sign(plain.tau[:, 0])) != 0) > 20  # 35 sign changes measured
    # ... while the switch method reaches τ = 0 and stays there (the sliding mode): after the
    # first crossing τ does not change sign again and stays within 1e-8 N m of 0
    tau = r.tau[:, 0]
    first = int(np.argmax(np.abs(tau) < 1e-8))
    assert first > 0 and np.all(np.abs(tau[first:]) < 1e-8), np.max(np.abs(tau[first:]))
    # the equivalent control lies between the two branches of the inverse deadzone
    assert np.all((r.u[first:, 0] >= -0.18 - 1e-12) & (r.u[first:, 0] <= 0.4 + 1e-12))
    # the fine-RK4 limit: RK4 converges (at first order) to the sliding solution
    ref = _q(s, GRID / 1280)
    e_rk4 = [float(np.max(np.abs(_q(s, GRID / m) - ref))) for m in (20, 160)]
    e_sw = float(np.max(np.abs(_q(s, dt, "switch") - ref)))
    assert e_sw < e_rk4[1] < e_rk4[0]  # closer to the limit than RK4 at an eight times finer step
    q_sw = _q(s, dt, "switch")
    q_fine_sw = _q(s, dt / 8, "switch")
    assert np.max(np.abs(q_sw - q_fine_sw)) < 5e-8  # and converged in itself (RK4's order: 8e-9 measured)


def test_metrics_on_the_grid_and_batch_runs_alone():
    s = _chattering(0.5).with_overrides({"simulation.dt": 1e-3, "simulation.method": "switch"})
    r = simulate(s)
    assert r.metrics["n_samples"] == 501 and r.info["method"] == "switch"
    (item,) = simulate_batch([s])
    assert item.status == "ok" and item.metrics["ise"] == r.metrics["ise"]


@pytest.mark.parametrize("override,field", [
    ({"actuator.chain": ["saturation"]}, "actuator.chain"),
    ({"actuator.deadzone.kind": "random"}, "actuator.deadzone.kind"),
    ({"controller.period": 0.001}, "controller.period"),
    ({"simulation.tolerance": 1e-5}, "simulation.tolerance"),
    ({"controller.kind": "python"}, "controller.kind"),
    ({"actuator.predictor.enabled": True}, "actuator.predictor"),
])
def test_refuses_what_it_cannot_serve(override, field):
    with pytest.raises((ScenarioError, ValueError)) as err:
        na.preset("thesis-2link", controller="pid", overrides={"simulation.method": "switch", **override})
    msg = str(err.value)
    assert field in msg and "'switch'" in msg, msg
