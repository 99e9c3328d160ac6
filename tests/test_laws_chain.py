"""The adaptive, composite and neural laws on a serial chain (``plant.kind = "chain"``),
checked against the mathematics rather than the code's own output:

* the O(n) kernels Y θ and Yᵀ y against the explicit regressor of ``Chain.regressor``;
* the adaptive law's torque, θ̂̇ and true f against numpy from the recorded states;
* the Slotine–Li Lyapunov function V = ½ rᵀ M r + ½ θ̃ᵀ Γ⁻¹ θ̃ decreasing as −K‖r‖²
  (no deadzone, no leakage), and r → 0, on the planar three-link arm and on the Panda;
* frozen networks (Γ_w = Γ_v = 0) reduce to their fixed output and robust terms;
* the composite law drives the identifiable part P θ̂ → P θ on a persistently exciting
  path, while the part no regressor sees, (1 − P) θ̂, never moves;
* every law runs on the chain presets through ``simulate`` and the command line.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import neuroadapt as na
from neuroadapt.definitions import models
from neuroadapt._kernels import chain as ck
from neuroadapt._kernels import layout
from neuroadapt._kernels.laws import slnn as slnn_kernel
from neuroadapt.simulation.simulate import assemble

#: No deadzone, no inverse, no saturation: τ_in = τ.
IDEAL = {"actuator.deadzone.kind": "none", "actuator.inverse.enabled": False, "actuator.chain": []}


def _planar(controller: str, **over) -> na.Scenario:
    """The planar three-link arm (gravity in its plane) on a sum-of-sines path."""
    base = {"plant.kind": "chain", "plant.model": "planar-3link", "controller.kind": controller,
            "reference.offset": [0.3, -0.4, 0.5], "reference.amplitude": [0.4, 0.5, 0.6],
            "reference.omega": [1.0, 1.7, 2.3], "simulation.dt": 1e-3, "simulation.stride": 1, **IDEAL}
    return na.preset("thesis-2link", overrides={**base, **over})


def _regressor_rows(ch, res, alpha):
    """Y_SL(q, q̇, q̇_r, q̈_r) at every recorded sample (the measured state is the plant's)."""
    qdr = res.qd_des - alpha * res.e
    qddr = res.qdd_des - alpha * (res.qd - res.qd_des)
    return np.stack([ch.regressor(res.q[k], res.qd[k], qdr[k], qddr[k]) for k in range(res.t.size)])


# ---------------------------------------------------------------- (d) the O(n) kernels
@pytest.mark.parametrize("name", ["panda", "planar-3link", "ur5e"])
def test_regressor_times_and_transpose_match_the_explicit_regressor(name):
    rng = np.random.default_rng(7)
    ch = models.load(name).with_friction(coulomb=0.4, width=0.05).with_armature(0.1)
    pp = ch.pack()
    n = ch.n
    ws = np.zeros(ck.work_size(pp))
    th_true = np.zeros(13 * n)
    ck.theta_into(pp, th_true)
    np.testing.assert_array_equal(th_true, ch.theta)
    for _ in range(20):
        q, qd, qdr, qddr, y = (rng.normal(size=n) for _ in range(5))
        th = rng.normal(size=13 * n)
        Y = ch.regressor(q, qd, qdr, qddr)
        ck.two_velocity_pass(pp, q, qd, qdr, qddr, ws)
        out = np.zeros(n)
        ck.regressor_times(pp, th, qd, qddr, ws, out)
        grad = np.zeros(13 * n)
        ck.regressor_transpose_times(pp, y, qd, qddr, ws, grad)
        np.testing.assert_allclose(out, Y @ th, rtol=1e-12, atol=1e-12 * np.abs(Y @ th).max())
        np.testing.assert_allclose(grad, Y.T @ y, rtol=1e-12, atol=1e-12 * np.abs(Y.T @ y).max())
        # with the true θ it is the plant's inverse dynamics when q̇_r = q̇
        ck.two_velocity_pass(pp, q, qd, qd, qddr, ws)
        ck.regressor_times(pp, th_true, qd, qddr, ws, out)
        np.testing.assert_allclose(out, ch.inverse_dynamics(q, qd, qddr), rtol=1e-12, atol=1e-10)


# a 3-joint arm the z-axis kernels do not take: a tilted hinge, a slide, an x hinge
TILTED = """<mujoco model="tilted3">
  <worldbody>
    <body name="l1" pos="0 0 0.1" quat="0.9 0.1 0.3 0.2">
      <joint name="j1" type="hinge" axis="0.6 0 0.8"/>
      <inertial pos="0.1 0.02 0.03" mass="2" fullinertia="0.02 0.03 0.025 0.001 0.002 -0.001"/>
      <body name="l2" pos="0.3 0.05 0" quat="0.7 0.7 0 0">
        <joint name="j2" type="slide" axis="1 0 0"/>
        <inertial pos="0.15 0 0.01" mass="1.5" fullinertia="0.01 0.02 0.015 0 0.001 0"/>
        <body name="l3" pos="0.3 0 0.02" quat="0.5 0.5 0.5 0.5">
          <joint name="j3" type="hinge" axis="1 0 0"/>
          <inertial pos="0.05 0.01 0" mass="1" fullinertia="0.005 0.004 0.006 0.0005 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _fused(pp, th, q, qd, qdr, qddr, y, ws, frames=None):
    """The adaptive laws' fused pass (Γ = 2, ℓ = 0.1, θ̂ and the true θ): Y θ̂, θ̂̇, Y θ."""
    from neuroadapt._kernels.laws import _chain_ops

    n = q.size
    out = (np.zeros(n), np.zeros(13 * n), np.zeros(n))
    if frames is None:
        _chain_ops.slotine_li(pp, th, q, qd, qdr, qddr, y, 2.0, 0.1, True, True, ws, *out)
    else:
        _chain_ops.slotine_li_z(pp, th, q, qd, qdr, qddr, y, 2.0, 0.1, True, True, ws, frames, True, *out)
    return out


@pytest.mark.parametrize("name", ["panda", "planar-3link", "ur5e", "tilted"])
def test_fused_adaptive_pass_is_the_explicit_regressor(name, tmp_path):
    """The fused pass (z-axis kernel on the bundled models, generic on the tilted arm with a
    slide) against the explicit regressor: Y θ̂, −Γ Yᵀ y − Γ ℓ θ̂ and Y θ."""
    rng = np.random.default_rng(11)
    if name == "tilted":
        path = tmp_path / "tilted.xml"
        path.write_text(TILTED)
        ch = models.load(path)
    else:
        ch = models.load(name)
    ch = ch.with_friction(viscous=0.3, coulomb=0.4, width=0.05).with_armature(0.1)
    pp = ch.pack()
    assert ck.all_revolute_z(pp) == (name != "tilted")
    n = ch.n
    ws = np.zeros(ck.work_size(pp))
    for _ in range(20):
        q, qd, qdr, qddr, y = (rng.normal(size=n) for _ in range(5))
        th = ch.theta * (1.0 + 0.3 * rng.normal(size=13 * n))
        Y = ch.regressor(q, qd, qdr, qddr)
        yth, dth, ytrue = _fused(pp, th, q, qd, qdr, qddr, y, ws)
        np.testing.assert_allclose(yth, Y @ th, rtol=1e-12, atol=1e-12 * np.abs(Y @ th).max())
        ref = -2.0 * (Y.T @ y) - 2.0 * 0.1 * th
        np.testing.assert_allclose(dth, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
        np.testing.assert_allclose(ytrue, Y @ ch.theta, rtol=1e-12, atol=1e-12 * np.abs(Y @ ch.theta).max())


def test_fused_adaptive_pass_on_the_plants_rotations_is_the_same_pass():
    """Under ideal sensing the closed loop hands the adaptive law the link rotations of the
    plant's forward dynamics at the same q: the same numbers as the law's own, bit for bit."""
    rng = np.random.default_rng(12)
    ch = models.load("panda").with_friction(coulomb=0.4, width=0.05)
    pp = ch.pack()
    ws, pws = np.zeros(ck.work_size(pp)), np.zeros(ck.work_size(pp))
    for _ in range(10):
        q, qd, qdr, qddr, y = (rng.normal(size=7) for _ in range(5))
        th = ch.theta * (1.0 + 0.3 * rng.normal(size=91))
        ck.dynamics_form(pp, q, qd, pws)
        given = _fused(pp, th, q, qd, qdr, qddr, y, ws, frames=pws)
        own = _fused(pp, th, q, qd, qdr, qddr, y, ws)
        for a, b in zip(given, own):
            np.testing.assert_array_equal(a, b)


def test_adaptive_law_on_the_panda_equals_its_equations():
    """τ = Y_SL θ̂ − K r, f̂ = −Y_SL θ̂ and f_true = −Y_SL θ + τ_in − τ, from the explicit
    regressor at the recorded states (deadzone on).  (θ̂̇ = −Γ Y_SLᵀ r is checked by the
    Lyapunov balance below and its kernel against Yᵀ r above.)"""
    rng = np.random.default_rng(3)
    K, Gamma, sigma, alpha = 40.0, 2.0, 0.1, 2.0
    th0 = models.load("panda").theta * (1.0 + 0.3 * rng.normal(size=91))
    s = na.preset("panda-track", controller="adaptive", overrides={
        "simulation.horizon": 0.02, "simulation.stride": 1, "controller.K": K, "controller.Gamma": Gamma,
        "controller.sigma": sigma, "controller.leakage": "sigma_e", "controller.theta_hat0": th0.tolist()})
    res = na.simulate(s)
    ch = s.plant.model()
    Y = _regressor_rows(ch, res, alpha)
    th = res.states["theta_hat"]
    tau = np.einsum("kij,kj->ki", Y, th) - K * res.r
    np.testing.assert_allclose(res.tau, tau, rtol=1e-10, atol=1e-9 * np.abs(tau).max())
    np.testing.assert_allclose(res.f_hat, -np.einsum("kij,kj->ki", Y, th), rtol=1e-10, atol=1e-9)
    f = -Y @ ch.theta + res.tau_in - res.tau
    np.testing.assert_allclose(res.f_true, f, rtol=1e-10, atol=1e-9 * np.abs(f).max())
    assert th.shape[1] == 13 * 7


# ---------------------------------------------------------------- (a) Lyapunov
def test_slotine_li_lyapunov_function_decreases_and_r_goes_to_zero():
    """V = ½ rᵀ M r + ½ θ̃ᵀ Γ⁻¹ θ̃ has V̇ = −K ‖r‖² along the closed loop (no deadzone,
    leakage none): V is non-increasing, V(t) + K ∫‖r‖² = V(0), and r → 0.

    Tolerances (RK4 at dt = 2.5e-4, every step recorded): V may rise by at most 1e-8 V(0)
    between samples (measured: it never rises); the balance holds to 1e-5 V(0) from
    t = 0.1 s on (the trapezoidal rule on the recorded ‖r‖²) and to 5e-3 V(0) from t = 0,
    where the first milliseconds' fast decay of r (K against the small link inertias)
    dominate the quadrature and the integrator error (measured 1e-3 V(0); 2.8e-2 at
    dt = 1e-3, shrinking as dt²·⁴)."""
    K, Gamma = 20.0, 5.0
    s = _planar("adaptive", **{"controller.K": K, "controller.Gamma": Gamma, "controller.leakage": "none",
                               "simulation.horizon": 6.0, "simulation.dt": 2.5e-4, "simulation.stride": 1,
                               "simulation.q0": [0.6, -0.1, 0.2]})
    res = na.simulate(s)
    ch = s.plant.model()
    theta = ch.theta
    Mr = np.einsum("kij,kj->ki", np.stack([ch.mass_matrix(q) for q in res.q]), res.r)
    tt = res.states["theta_hat"] - theta
    V = 0.5 * np.sum(res.r * Mr, axis=1) + 0.5 * np.sum(tt * tt, axis=1) / Gamma
    assert np.all(np.diff(V) <= 1e-8 * V[0]), np.diff(V).max() / V[0]
    r2 = np.sum(res.r ** 2, axis=1)
    dissipated = K * np.concatenate([[0.0], np.cumsum(0.5 * (r2[1:] + r2[:-1]) * np.diff(res.t))])
    balance = V + dissipated - V[0]
    np.testing.assert_allclose(balance, 0.0, rtol=0, atol=5e-3 * V[0])
    k0 = np.searchsorted(res.t, 0.1)
    np.testing.assert_allclose(balance[k0:], balance[k0], rtol=0, atol=1e-5 * V[0])
    r_norm = np.linalg.norm(res.r, axis=1)
    assert r_norm[-1] < 0.05 * r_norm[0], (r_norm[0], r_norm[-1])
    assert V[-1] < V[0]


def _lyapunov(res, ch, Gamma):
    """V = ½ rᵀ M(q) r + ½ θ̃ᵀ Γ⁻¹ θ̃ at every recorded sample (Γ = γ 1), M by the chain's
    CRBA kernel (tests/test_chain.py checks it against MuJoCo and Pinocchio)."""
    pp = ch.pack()
    ws = np.zeros(ck.work_size(pp))
    M = np.zeros((ch.n, ch.n))
    Mr = np.empty_like(res.r)
    for k, q in enumerate(res.q):
        ck.mass_matrix(pp, q, ws, M)
        Mr[k] = M @ res.r[k]
    tt = res.states["theta_hat"] - ch.theta
    return 0.5 * np.sum(res.r * Mr, axis=1) + 0.5 * np.sum(tt * tt, axis=1) / Gamma


def test_slotine_li_lyapunov_function_decreases_and_r_goes_to_zero_on_the_panda():
    """The same on the Panda-class model (7 joints, gravity, 91 parameters), short enough
    for the suite: 0.4 s at dt = 2e-4 (2 000 steps) from a start 0.2 rad off the path on
    every joint (q_d = ready pose + 0.3 sin t), θ̂(0) = 0.9 θ (every inertial parameter,
    hence gravity too, under-estimated by 10 %), K = 20, Γ = 5, α = 5, no deadzone, no
    leakage.  The start makes ½ rᵀ M r most of V(0) (0.85 of 0.90), so V and r have
    somewhere to go in 0.4 s.

    V̇ = −K ‖r‖² along the closed loop: V may rise by at most 1e-9 V(0) between samples
    (measured: it never rises), and V(t) + K ∫‖r‖² = V(0) holds to 2e-3 V(0) (the
    trapezoidal rule on the recorded ‖r‖², which varies fastest in the first steps, where
    the light wrist links' r decays at K / M ≈ 10³ 1/s; measured 4.7e-4).  r → 0 checked
    as a decrease: ‖r(0.4 s)‖ < 0.02 ‖r(0)‖ (measured 0.0044), and V(0.4 s) < 0.3 V(0)
    (measured 0.17)."""
    K, Gamma = 20.0, 5.0
    ch = models.load("panda")
    q_d0 = np.asarray(na.preset("panda-track").reference.offset, dtype=float)
    s = na.preset("panda-track", controller="adaptive", overrides={
        **IDEAL, "controller.K": K, "controller.Gamma": Gamma, "controller.alpha": 5.0,
        "controller.leakage": "none", "controller.theta_hat0": (0.9 * ch.theta).tolist(),
        "simulation.horizon": 0.4, "simulation.dt": 2e-4, "simulation.stride": 1,
        "simulation.q0": (q_d0 + 0.2).tolist()})
    res = na.simulate(s)
    V = _lyapunov(res, s.plant.model(), Gamma)
    assert np.all(np.diff(V) <= 1e-9 * V[0]), np.diff(V).max() / V[0]
    r2 = np.sum(res.r ** 2, axis=1)
    dissipated = K * np.concatenate([[0.0], np.cumsum(0.5 * (r2[1:] + r2[:-1]) * np.diff(res.t))])
    np.testing.assert_allclose(V + dissipated - V[0], 0.0, rtol=0, atol=2e-3 * V[0])
    r_norm = np.linalg.norm(res.r, axis=1)
    assert r_norm[-1] < 0.02 * r_norm[0], (r_norm[0], r_norm[-1])
    assert V[-1] < 0.3 * V[0], V[-1] / V[0]


# ---------------------------------------------------------------- (b) frozen networks
def _sigmoid(a):
    return 1.0 / (1.0 + np.exp(-a))


def _nn_input(res):
    n = res.q.shape[1]
    return np.concatenate([np.ones((res.t.size, 1)), res.q, res.qd, res.q_des, res.qd_des, res.qdd_des], axis=1), n


@pytest.mark.parametrize("variant", ["thesis", "corrected"])
def test_frozen_mlnn_reduces_to_its_fixed_network_and_robust_terms(variant):
    rng = np.random.default_rng(11)
    L, n = 6, 7
    W0 = rng.normal(scale=2.0, size=(L + 1, n))
    V0 = rng.normal(scale=0.05, size=(1 + 5 * n, L))
    K, c_v, v_bar, c_w, w_bar = 30.0, 0.5, 2.0, 0.4, 3.0
    s = na.preset("panda-track", controller="mlnn", variant=variant, overrides={
        "simulation.horizon": 0.2, "simulation.stride": 100, "controller.L": L, "controller.K": K,
        "controller.Gamma_w": 0.0, "controller.Gamma_v": 0.0, "controller.c_v": c_v, "controller.v_bar": v_bar,
        "controller.c_w": c_w, "controller.w_bar": w_bar, "controller.W_hat0": W0.tolist(),
        "controller.V_hat0": V0.tolist()})
    res = na.simulate(s)
    np.testing.assert_array_equal(res.states["W_hat"], np.broadcast_to(W0, res.states["W_hat"].shape))
    np.testing.assert_array_equal(res.states["V_hat"], np.broadcast_to(V0, res.states["V_hat"].shape))
    X, _ = _nn_input(res)
    S = np.concatenate([np.ones((res.t.size, 1)), _sigmoid(X @ V0)], axis=1)
    order = 2 if variant == "thesis" else "fro"
    robust = c_v * (v_bar + np.linalg.norm(V0, ord=order)) ** 2 + c_w * (w_bar + np.linalg.norm(W0, ord=order)) ** 2
    tau = -S @ W0 - K * res.r - res.e - robust * res.r
    np.testing.assert_allclose(res.tau, tau, rtol=1e-9, atol=1e-9 * np.abs(tau).max())
    np.testing.assert_allclose(res.f_hat, S @ W0, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("variant", ["thesis", "corrected"])
def test_frozen_slnn_reduces_to_its_fixed_network(variant):
    rng = np.random.default_rng(12)
    L, n = 5, 7
    W0 = rng.normal(size=(L + 1, n))
    K = 25.0
    s = na.preset("panda-track", controller="slnn", variant=variant, overrides={
        "simulation.horizon": 0.2, "simulation.stride": 100, "controller.L": L, "controller.K": K,
        "controller.Gamma_w": 0.0, "controller.W_hat0": W0.tolist()})
    res = na.simulate(s)
    X, _ = _nn_input(res)
    if variant == "thesis":  # V ≡ 1, the last unit stays 0 (docs/conventions.md §5.2)
        phi = np.concatenate([np.ones((res.t.size, 1)), np.repeat(_sigmoid(X.sum(axis=1))[:, None], L - 1, axis=1),
                              np.zeros((res.t.size, 1))], axis=1)
    else:
        V = layout.unpack(assemble(s).cp, slnn_kernel.PARAMS, "V").reshape(1 + 5 * n, L)
        phi = np.concatenate([np.ones((res.t.size, 1)), _sigmoid(X @ V)], axis=1)
    tau = -phi @ W0 - K * res.r
    np.testing.assert_allclose(res.tau, tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())


# ---------------------------------------------------------------- (c) composite
def test_composite_adaptive_identifies_the_base_parameters():
    """What converges, precisely.  With P the projector onto the row space of the
    regressor stacked over random states (rank 17 of 39 on the planar arm: its base
    parameters), θ̂̇ = −Γ Y_SLᵀ r + Γ_pe Φ_Fᵀ ε always lies in that row space, so the part
    no measurement can see, (1 − P) θ̂, stays exactly at its initial value; the base part
    P θ̂ moves towards P θ.  On a persistently exciting path (three sines per joint, no
    deadzone, no leakage) the prediction-error term speeds this up: after 10 s the error
    ‖P(θ̂ − θ)‖ is below 60 % of its initial value (measured 48 %; the weakest base
    directions converge slowly on this path), and below that of the plain adaptive law
    (Γ_pe = 0) on the same path."""
    rng = np.random.default_rng(5)
    ch = models.load("planar-3link")
    n, p = ch.n, 13 * ch.n
    rows = [ch.regressor(*(rng.normal(size=n) for _ in range(4))) for _ in range(200)]
    _, sv, Vt = np.linalg.svd(np.concatenate(rows), full_matrices=False)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    B = Vt[:rank]  # orthonormal basis of the identifiable subspace
    assert 0 < rank < p
    theta = ch.theta
    th0 = theta + 0.3 * np.abs(theta).max() * rng.normal(size=p)

    def run(gamma_pe):
        s = _planar("composite", **{
            "controller.K": 20.0, "controller.Gamma": 2.0, "controller.Gamma_pe": gamma_pe, "controller.p_F": 5.0,
            "controller.leakage": "none", "controller.theta_hat0": th0.tolist(), "simulation.horizon": 10.0,
            "simulation.dt": 5e-4, "simulation.stride": 100, "reference.harmonics": [
                {"amplitude": [0.3, 0.3, 0.3], "omega": [3.1, 2.9, 3.7], "phase": [0.0, 1.0, 2.0]},
                {"amplitude": [0.2, 0.2, 0.2], "omega": [5.3, 4.1, 6.7], "phase": [0.5, 0.0, 1.5]}]})
        return na.simulate(s).states["theta_hat"]

    th = run(10.0)
    err0 = np.linalg.norm(B @ (th0 - theta))
    err = np.linalg.norm(B @ (th[-1] - theta))
    assert err < 0.6 * err0, (err0, err)
    assert err < np.linalg.norm(B @ (run(0.0)[-1] - theta))
    # the unidentifiable part never moves
    null0 = th0 - B.T @ (B @ th0)
    null = th - (th @ B.T) @ B
    np.testing.assert_allclose(null, np.broadcast_to(null0, null.shape), rtol=0, atol=1e-9 * np.abs(th0).max())


# ---------------------------------------------------------------- (e) every law runs
@pytest.mark.parametrize("kind,variant", [("adaptive", None), ("composite", None), ("slnn", "thesis"),
                                          ("slnn", "corrected"), ("mlnn", "thesis"), ("mlnn", "corrected")])
def test_every_law_runs_on_the_panda_preset(kind, variant):
    s = na.preset("panda-track", controller=kind, variant=variant, overrides={"simulation.horizon": 0.1})
    res = na.simulate(s)
    assert res.q.shape[1] == 7 and np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.tau))
    assert res.has_estimate and np.isfinite(res.metrics["rms_est_error"])
    if kind in ("adaptive", "composite"):
        assert res.states["theta_hat"].shape[1] == 91
        assert np.isfinite(res.metrics["final_theta_error"]) if "final_theta_error" in res.metrics else True


@pytest.mark.parametrize("kind", ["adaptive", "composite", "slnn", "mlnn"])
def test_every_law_runs_on_the_ur5e_preset_from_the_command_line(kind, tmp_path):
    cmd = [sys.executable, "-m", "neuroadapt", "run", "ur5e-track", "--controller", kind,
           "--set", "simulation.horizon=0.05", "--json"]
    out = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    m = json.loads(out.stdout)
    assert np.isfinite(m["max_e"]) and "rms_est_error" in m


@pytest.mark.parametrize("kind", ["adaptive", "composite", "mlnn"])
def test_sampled_data_laws_on_the_panda_hold_their_torque(kind):
    """A 1 kHz digital controller (10 steps of dt): τ is held between samples."""
    s = na.preset("panda-track", controller=kind, overrides={
        "simulation.horizon": 0.05, "simulation.stride": 1, "controller.period": 1e-3})
    res = na.simulate(s)
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.tau))
    held = res.tau[:500].reshape(50, 10, 7)
    np.testing.assert_array_equal(held, np.broadcast_to(held[:, :1], held.shape))
    assert np.any(held[1:, 0] != held[:-1, 0])


def test_state_feedback_still_refuses_a_chain():
    with pytest.raises(na.ScenarioError) as err:
        na.preset("panda-track", controller="state_feedback")
    msg = " ".join(str(err.value).split())
    assert "controller.kind = 'state_feedback' is not available for plant.kind = 'chain'" in msg
    assert "it runs on one_link" in msg


def test_panda_deadzone_example_runs():
    path = os.path.join(os.path.dirname(__file__), "..", "examples", "scenarios", "panda-deadzone.toml")
    s = na.Scenario.from_toml(path).with_overrides({"simulation.horizon": 0.5})
    assert s.plant.kind == "chain" and s.plant.n == 7 and s.controller.kind == "mlnn"
    assert all(s.actuator.deadzone.joints) if s.actuator.deadzone.joints is not None else True
    res = na.simulate(s)
    assert np.all(np.isfinite(res.q)) and res.metrics["max_e"] < 0.1
