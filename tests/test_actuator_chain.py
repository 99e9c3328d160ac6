"""Actuator chain elements against their definitions, kernel against plain function."""

from __future__ import annotations

import numpy as np
import pytest

from neuroadapt.definitions import actuators as A
from neuroadapt._kernels import actuators as K
from neuroadapt.errors import ScenarioError
from neuroadapt.simulation.scenario.sections import Actuator
from neuroadapt.simulation.scenario.presets import preset

DT = 1e-3


def chain(elements, n=1, inverse=False, deadzone=None, **sections):
    return Actuator(deadzone=deadzone or {"kind": "none"}, inverse={"enabled": inverse},
                    chain=list(elements), **sections)


def drive(act: Actuator, tau: np.ndarray, dt: float = DT):
    """Run the compiled chain over the samples of tau (shape (K, n)), one step each."""
    tau = np.ascontiguousarray(tau, dtype=float)
    n = tau.shape[1]
    ap = act.pack(n, 10.0, dt)
    hs = act.initial_state(n, dt)
    out = np.empty_like(tau)
    u = np.empty_like(tau)
    K.drive(ap, tau, hs, out, u)
    return out, u


SWEEP = np.linspace(-3.0, 3.0, 2001)[:, None]


def test_empty_chain_is_the_thesis_actuator():
    act = Actuator(deadzone={"kind": "constant", "d_plus": 0.3, "d_minus": -0.2})
    out, u = drive(act, SWEEP)
    np.testing.assert_array_equal(u[:, 0], A.inverse_deadzone(SWEEP[:, 0]))
    np.testing.assert_array_equal(out[:, 0], A.deadzone(u[:, 0], 0.3, -0.2))


def test_saturation_definition():
    out, _ = drive(chain(["saturation"], saturation={"u_max": 1.5}), SWEEP)
    y = out[:, 0]
    np.testing.assert_array_equal(y, A.saturation(SWEEP[:, 0], 1.5))
    assert np.max(np.abs(y)) == 1.5
    inside = np.abs(SWEEP[:, 0]) <= 1.5
    np.testing.assert_array_equal(y[inside], SWEEP[inside, 0])
    np.testing.assert_array_equal(y[~inside], 1.5 * np.sign(SWEEP[~inside, 0]))


def test_per_joint_parameters():
    tau = np.column_stack([SWEEP[:, 0], SWEEP[:, 0]])
    out, _ = drive(chain(["saturation"], saturation={"u_max": [1.0, 2.0]}), tau)
    assert np.max(out[:, 0]) == 1.0 and np.max(out[:, 1]) == 2.0


def test_deadband_definition_and_distinct_from_deadzone():
    w, c = 0.4, 0.1
    out, _ = drive(chain(["deadband"], deadband={"width": w, "center": c}), SWEEP)
    y = out[:, 0]
    u = SWEEP[:, 0]
    np.testing.assert_array_equal(y, A.deadband(u, w, c))
    inside = np.abs(u - c) <= w
    assert np.all(y[inside] == c)
    np.testing.assert_array_equal(y[~inside], u[~inside])  # not shifted, unlike (3.1)
    # the deadzone (3.1) with the same break points is shifted by them outside
    dz = A.deadzone(u, c + w, c - w)
    above, below = u > c + w, u < c - w
    np.testing.assert_allclose(y[above] - dz[above], c + w, rtol=1e-12)
    np.testing.assert_allclose(y[below] - dz[below], c - w, rtol=1e-12)
    # the output jumps by ≈ w at the upper edge
    k = np.argmax(u > c + w)
    assert y[k] - y[k - 1] > w


@pytest.mark.parametrize("eps", [0.1, 0.02, 0.005])
def test_smooth_deadzone_bound_and_limit(eps):
    dp, dm = 0.35, -0.14
    out, _ = drive(chain(["smooth_deadzone"], smooth_deadzone={"d_plus": dp, "d_minus": dm, "epsilon": eps}), SWEEP)
    y = out[:, 0]
    np.testing.assert_allclose(y, A.smooth_deadzone(SWEEP[:, 0], dp, dm, eps), rtol=0, atol=1e-14)
    err = np.abs(y - A.deadzone(SWEEP[:, 0], dp, dm))
    assert np.max(err) <= eps * np.log(2) * (1 + 1e-12)
    # at the break points the error is ε (ln 2 − ln(1 + e^{−(d⁺ − d⁻)/ε})) → ε ln 2
    at = A.smooth_deadzone(np.array([dp, dm]), dp, dm, eps)
    np.testing.assert_allclose(np.abs(at), eps * (np.log(2) - np.log1p(np.exp(-(dp - dm) / eps))), rtol=1e-12)
    assert np.all(np.diff(y) > 0)  # strictly increasing (smooth, invertible)


def test_backlash_hysteresis_loop():
    b, amp = 0.5, 2.0
    t = np.arange(0, 2 * 2 * np.pi, 1e-3)
    u = amp * np.sin(t)
    out, _ = drive(chain(["backlash"], backlash={"width": b}), u[:, None])
    v = out[:, 0]
    np.testing.assert_array_equal(v, A.backlash(u[:, None], b)[:, 0])
    assert np.all(np.abs(u - v) <= b / 2 + 1e-15)
    du = np.diff(u)
    dv = np.diff(v)
    moving = np.abs(dv) > 0
    # while the output moves it is in contact: v = u − b/2 pushing up, u + b/2 pushing down
    up = moving & (du > 0)
    down = moving & (du < 0)
    np.testing.assert_allclose(v[1:][up], u[1:][up] - b / 2, atol=1e-12)
    np.testing.assert_allclose(v[1:][down], u[1:][down] + b / 2, atol=1e-12)
    assert np.all(dv[~moving] == 0)
    # second cycle: the parallelogram loop, extremes A − b/2, area b (2A − b)
    second = t >= 2 * np.pi
    us, vs = u[second], v[second]
    assert vs.max() == pytest.approx(amp - b / 2, abs=1e-6)
    assert vs.min() == pytest.approx(-amp + b / 2, abs=1e-6)
    area = 0.5 * abs(np.sum(us * np.roll(vs, -1) - np.roll(us, -1) * vs))
    assert area == pytest.approx(b * (2 * amp - b), rel=2e-3)


def test_backlash_initial_state_and_play():
    # inside the play the output holds its initial value
    u = np.linspace(0.0, 0.2, 50)[:, None]
    out, _ = drive(chain(["backlash"], backlash={"width": 0.5, "initial": 0.1}), u)
    assert np.all(out[:, 0] == 0.1)


def test_backlash_inverse_cancels_backlash():
    b = 0.3
    t = np.arange(0, 12.0, 1e-2)
    tau = 1.5 * np.sin(t) + 0.4 * np.sin(3.1 * t)
    out, u = drive(chain(["backlash_inverse", "backlash"], backlash={"width": b}, backlash_inverse={"width": b}),
                   tau[:, None])
    np.testing.assert_allclose(out[1:, 0], tau[1:], rtol=0, atol=1e-12)
    # the plain pair does the same, and backlash alone does not
    v_plain = A.backlash(A.backlash_inverse(tau, b), b)
    np.testing.assert_allclose(v_plain[1:], tau[1:], atol=1e-12)
    assert np.max(np.abs(A.backlash(tau, b) - tau)) > 0.9 * b / 2


@pytest.mark.parametrize("steps", [0, 1, 7, 25])
def test_delay_is_an_exact_shift(steps):
    rng = np.random.default_rng(5)
    tau = rng.standard_normal((200, 2))
    out, _ = drive(chain(["delay"], delay={"delay": steps * DT}), tau)
    expect = np.zeros_like(tau)
    expect[steps:] = tau[:tau.shape[0] - steps]
    np.testing.assert_array_equal(out, expect)
    np.testing.assert_array_equal(A.delay(tau, steps), expect)


def test_delay_per_joint():
    tau = np.arange(1.0, 41.0).reshape(20, 2)
    out, _ = drive(chain(["delay"], delay={"delay": [2 * DT, 5 * DT]}), tau)
    np.testing.assert_array_equal(out[2:, 0], tau[:-2, 0])
    np.testing.assert_array_equal(out[5:, 1], tau[:-5, 1])
    assert np.all(out[:2, 0] == 0) and np.all(out[:5, 1] == 0)


def test_saturation_after_inverse_deadzone():
    """sat ∘ (3.2) then (3.1): exact compensation up to u_max − d̄⁺, then a torque limit.

    With constant widths d⁺ ≤ d̄⁺: τ_in = τ + d̄⁺ − d⁺ for 0 < τ ≤ u_max − d̄⁺, and
    τ_in = u_max − d⁺ beyond; symmetric for τ < 0 with d̄⁻, d⁻.
    """
    u_max, dp, dm = 2.0, 0.35, -0.14
    act = chain(["saturation"], inverse=True, saturation={"u_max": u_max},
                deadzone={"kind": "constant", "d_plus": dp, "d_minus": dm})
    tau = SWEEP[:, 0]
    out, u = drive(act, SWEEP)
    y = out[:, 0]
    np.testing.assert_array_equal(y, A.deadzone(A.saturation(A.inverse_deadzone(tau), u_max), dp, dm))
    lin = (tau > 0) & (tau <= u_max - A.DBAR_PLUS)
    np.testing.assert_allclose(y[lin], tau[lin] + A.DBAR_PLUS - dp, atol=1e-15)
    assert np.all(y[tau > u_max - A.DBAR_PLUS] == u_max - dp)
    lin = (tau < 0) & (tau >= -u_max - A.DBAR_MINUS)
    np.testing.assert_allclose(y[lin], tau[lin] + A.DBAR_MINUS - dm, atol=1e-15)
    assert np.all(y[tau < -u_max - A.DBAR_MINUS] == -u_max - dm)
    # saturating before the inverse would instead cap τ itself: a different map
    assert np.max(np.abs(y)) < u_max


def test_chain_order_matters():
    u = SWEEP
    a, _ = drive(chain(["saturation", "deadband"], saturation={"u_max": 1.0}, deadband={"width": 1.5}), u)
    b, _ = drive(chain(["deadband", "saturation"], saturation={"u_max": 1.0}, deadband={"width": 1.5}), u)
    assert np.all(a == 0.0)  # saturated to ±1, inside the band
    assert np.max(np.abs(b)) == 1.0


@pytest.mark.parametrize("overrides, field", [
    ({"actuator.chain": ["saturation", "saturation"]}, "actuator.chain"),
    ({"actuator.chain": ["saturation"], "actuator.saturation.u_max": [1.0, 2.0, 3.0]}, "actuator.saturation.u_max"),
    ({"actuator.chain": ["saturation"], "actuator.saturation.u_max": -1.0}, "actuator.saturation.u_max"),
    ({"actuator.chain": ["backlash"], "actuator.backlash.width": -0.1}, "actuator.backlash.width"),
    ({"actuator.chain": ["delay"], "actuator.delay.delay": 2.5e-4}, "actuator.delay.delay"),
    ({"actuator.chain": ["smooth_deadzone"], "actuator.smooth_deadzone.epsilon": 0.0}, "actuator.smooth_deadzone.epsilon"),
    ({"actuator.chain": ["gearbox"]}, "actuator.chain"),
    ({"actuator.chain": ["backlash"], "simulation.method": "solve_ivp"}, "rk4"),
])
def test_bad_chain_is_a_clear_error(overrides, field):
    with pytest.raises(ScenarioError, match=field.replace(".", r"\.")):
        preset("thesis-2link", overrides=overrides)


def test_chain_reachable_from_set_and_toml(tmp_path):
    from neuroadapt.faces.cli._common import load_scenario

    s = load_scenario("thesis-2link", ['actuator.chain=["saturation", "backlash"]', "actuator.saturation.u_max=[15.0, 10.0]",
                                      "actuator.backlash.width=0.02"])
    assert s.actuator.chain == ["saturation", "backlash"]
    assert s.actuator.saturation.u_max == [15.0, 10.0]
    p = tmp_path / "s.toml"
    s.to_toml(p)
    assert type(s).from_toml(p) == s
