"""Deadzone (3.1), inverse deadzone (3.2) and the width profiles."""

import numpy as np
import pytest

import neuroadapt as na
from neuroadapt.definitions.actuators import deadzone, inverse_deadzone, widths
from neuroadapt._kernels import actuators as kact


def test_deadzone_definition():
    u = np.linspace(-2, 2, 4001)
    y = deadzone(u, 0.35, -0.14)
    expect = np.where(u > 0.35, u - 0.35, np.where(u < -0.14, u + 0.14, 0.0))
    np.testing.assert_array_equal(y, expect)
    # the compiled scalar law is the same function
    np.testing.assert_array_equal([kact.deadzone(x, 0.35, -0.14) for x in u], y)
    # continuous, slope 1 outside the band, 0 inside
    assert np.max(np.abs(np.diff(y))) <= np.diff(u).max() + 1e-15


def test_inverse_deadzone_block():
    tau = np.array([-1.0, -1e-9, 0.0, 1e-9, 2.0])
    np.testing.assert_array_equal(inverse_deadzone(tau), [-1.18, -1e-9 - 0.18, 0.0, 0.4 + 1e-9, 2.4])
    np.testing.assert_array_equal([kact.inverse_deadzone(t, 0.4, -0.18) for t in tau], inverse_deadzone(tau))


def test_deadzone_of_exact_inverse_is_identity_away_from_zero(rng):
    tau = rng.uniform(-5, 5, 10000)
    tau = tau[np.abs(tau) > 1e-6]
    dp, dm = rng.uniform(0.05, 0.5, tau.size), -rng.uniform(0.05, 0.5, tau.size)
    out = deadzone(inverse_deadzone(tau, dp, dm), dp, dm)
    np.testing.assert_allclose(out, tau, rtol=0, atol=1e-15)


def test_residual_with_thesis_bounds_stays_within_dbar_minus_d(rng):
    # D_z = τ_in − τ = d̄ − d: in [0, d̄⁺ − d⁺] for τ > 0 and [d̄⁻ − d⁻, 0] for τ < 0
    tau = rng.uniform(-3, 3, 5000)
    dp = rng.uniform(0.3, 0.4, tau.size)
    dm = rng.uniform(-0.18, -0.1, tau.size)
    res = deadzone(inverse_deadzone(tau), dp, dm) - tau
    pos = tau > 0
    assert np.all(res[pos] >= -1e-15) and np.all(res[pos] <= 0.4 - dp[pos] + 1e-15)
    assert np.all(res[~pos] <= 1e-15) and np.all(res[~pos] >= -0.18 - dm[~pos] - 1e-15)


def test_closed_loop_residual_within_bounds():
    res = na.simulate(na.preset("thesis-2link", controller="adaptive", overrides={"simulation.horizon": 3.0}))
    D = res.tau_in - res.tau
    nz = res.tau != 0
    lo = np.where(res.tau > 0, 0.0, -0.18 - res.d_minus)
    hi = np.where(res.tau > 0, 0.4 - res.d_plus, 0.0)
    assert np.all((D >= lo - 1e-12) & (D <= hi + 1e-12) | ~nz)
    # the default profile (docs/conventions.md §3.1)
    t = res.t
    np.testing.assert_allclose(res.d_plus[:, 0], 0.35 + 0.05 * np.sin(0.5 * t), atol=1e-15)
    np.testing.assert_allclose(res.d_minus[:, 1], -(0.14 + 0.04 * np.sin(0.7 * t)), atol=1e-15)


def test_run_with_exact_inverse_equals_run_without_deadzone():
    base = {"simulation.horizon": 3.0, "actuator.deadzone.kind": "constant",
            "actuator.deadzone.d_plus": 0.3, "actuator.deadzone.d_minus": -0.15}
    exact = na.simulate(na.preset("thesis-2link", controller="adaptive", overrides={
        **base, "actuator.inverse.dbar_plus": 0.3, "actuator.inverse.dbar_minus": -0.15}))
    none = na.simulate(na.preset("thesis-2link", controller="adaptive", overrides={
        "simulation.horizon": 3.0, "actuator.deadzone.kind": "none", "actuator.inverse.enabled": False}))
    np.testing.assert_allclose(exact.q, none.q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(exact.tau_in, none.tau_in, rtol=0, atol=1e-10)
    # and the deadzone really acts in the exact-inverse run
    assert np.abs(exact.u - exact.tau).max() >= 0.15


def test_profiles_and_joint_switch(rng):
    s = na.preset("thesis-2link", controller="pid", overrides={
        "actuator.deadzone.kind": "random", "actuator.deadzone.segment": 0.5,
        "actuator.deadzone.seed": 5, "actuator.deadzone.joints": [True, False]})
    ap = s.actuator.pack(2, s.simulation.horizon)
    t = np.linspace(0, 10, 2001)
    dp, dm = widths(ap, t, 2)
    assert np.all((dp[:, 0] >= 0.3) & (dp[:, 0] <= 0.4) & (dm[:, 0] >= -0.18) & (dm[:, 0] <= -0.1))
    np.testing.assert_array_equal(dp[:, 1], 0.0)  # joint 2 switched off
    # piecewise constant on 0.5 s segments, and reproducible from the seed
    seg = np.floor(t / 0.5).astype(int)
    for k in np.unique(seg):
        assert np.ptp(dp[seg == k, 0]) == 0.0
    assert len(np.unique(dp[:, 0])) > 10
    ap2 = s.actuator.pack(2, s.simulation.horizon)
    np.testing.assert_array_equal(ap, ap2)
    other = s.with_overrides({"actuator.deadzone.seed": 6}).actuator.pack(2, 10.0)
    assert not np.array_equal(ap, other)
    # constant profile
    c = s.with_overrides({"actuator.deadzone.kind": "constant", "actuator.deadzone.joints": None})
    dp, dm = widths(c.actuator.pack(2, 10.0), t, 2)
    np.testing.assert_array_equal(dp, 0.35)
    np.testing.assert_array_equal(dm, -0.14)


def test_sinusoidal_profile_must_keep_its_sign():
    with pytest.raises(na.ScenarioError, match="d_plus"):
        na.preset("thesis-2link", overrides={"actuator.deadzone.d_plus_amplitude": 0.5})
