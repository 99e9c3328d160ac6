"""The law bench on the Panda: its Python baselines compute the laws they claim to (against
neuroadapt's chain kernels, an independent implementation), a law neuroadapt does not have
on a chain is reported as not available, and PID runs through all three implementations."""

from __future__ import annotations

import numpy as np
import pytest

import neuroadapt.definitions.models as nm
from neuroadapt.definitions import controllers as ctl
from neuroadapt.studies.bench import chain_laws as cl

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def panda():
    return nm.load("panda")


def _states(ch, rng, k=20):
    lo, hi = ch.position_limits[:, 0], ch.position_limits[:, 1]
    return zip(rng.uniform(lo, hi, (k, ch.n)), *(rng.uniform(-2, 2, (3, k, ch.n))))


def test_pinocchio_two_velocity_regressor_is_slotine_li(panda, rng):
    """Two one-velocity Pinocchio regressors, polarised, give the Slotine–Li Y(q, q̇, q̇ᵣ, q̈ᵣ)
    with the Christoffel C: the kernel's two-velocity regressor, column for column."""
    ch = panda.with_friction(viscous=0.3, coulomb=0.2, width=0.1).with_armature(0.05)
    dyn = cl._Pinocchio(ch)
    for q, qd, qd_r, qdd_r in _states(ch, rng):
        want = ch.regressor(q, qd, qd_r, qdd_r)
        got = dyn.regressor(q, qd, qd_r, qdd_r)
        assert np.max(np.abs(got - want)) <= 1e-10 * np.max(np.abs(want))
        # and Y θ is M q̈ᵣ + C q̇ᵣ + g + F: with q̇ᵣ = q̇ the inverse dynamics
        tau = ch.inverse_dynamics(q, qd, qdd_r)
        assert np.allclose(dyn.regressor(q, qd, qd, qdd_r) @ ch.theta, tau, rtol=1e-10, atol=1e-10 * np.abs(tau).max())


def test_baseline_inverse_dynamics_and_accelerations(panda, rng):
    """The computed-torque baselines' M a + b (pin.rnea; MuJoCo's qM and qfrc_bias after
    mj_step1) and the RK4 baseline's q̈ (pin.aba) equal the chain kernels'."""
    ch = panda.with_friction(viscous=0.4)
    dyn = cl._Pinocchio(ch)
    m = mujoco.MjModel.from_xml_path(ch.source)
    m.dof_damping[:] = ch.viscous
    d = mujoco.MjData(m)
    mj = cl._MuJoCoDyn(mujoco, m, d, None)
    for q, qd, a, tau in _states(ch, rng):
        want = ch.inverse_dynamics(q, qd, a)
        assert np.allclose(dyn.inverse_dynamics(q, qd, a), want, rtol=1e-10, atol=1e-10 * np.abs(want).max())
        d.qpos[:], d.qvel[:] = q, qd
        mujoco.mj_step1(m, d)
        assert np.allclose(mj.inverse_dynamics(q, qd, a), want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
        qdd = ch.forward_dynamics(q, qd, 10 * tau)
        assert np.allclose(dyn.forward_dynamics(q, qd, 10 * tau), qdd, rtol=1e-9, atol=1e-9 * np.abs(qdd).max())


def test_mlnn_baseline_is_the_thesis_block_for_two_joints(rng):
    """The n-joint numpy MLNN (corrected) at n = 2 is the two-link transcription of block A.8
    (neuroadapt.studies.bench.baselines, written independently for the thesis bench)."""
    from neuroadapt.studies.bench import baselines
    from neuroadapt.simulation.scenario.presets import preset

    s = preset("thesis-2link", controller="mlnn", variant="corrected")
    loop = cl._Loop(s, None)
    for _ in range(5):
        t = rng.uniform(0, 10)
        q, qd = rng.uniform(1, 4, 2), rng.normal(0, 1, 2)
        W, V = rng.normal(0, 0.5, (11, 2)), rng.normal(0, 0.5, (11, 10))
        tau, dx = loop.law(t, q, qd, np.concatenate([W.ravel(), V.ravel()]))
        q_d, qd_d, qdd_d = baselines.reference(t)
        Wd, Vd, _, _, T = baselines.mlnn_controller(W, V, q_d, qd_d, qdd_d, q, qd, "corrected")
        np.testing.assert_allclose(tau, T, rtol=1e-12)
        np.testing.assert_allclose(dx, np.concatenate([Wd.ravel(), Vd.ravel()]), rtol=1e-12, atol=1e-12)


def test_law_not_on_a_chain_is_not_available(monkeypatch):
    monkeypatch.setattr(ctl.KINDS["pid"], "plants", ("one_link", "two_link"))
    reason = cl.scenario("pid", 0.01)
    assert isinstance(reason, str) and reason.startswith("not available yet:") and "chain" in reason
    assert "\n" not in reason
    monkeypatch.setattr(ctl, "KINDS", {k: v for k, v in ctl.KINDS.items() if k != "pid"})
    assert cl.scenario("pid", 0.01) == "not available yet: neuroadapt has no controller kind 'pid'"
    res = cl.run_law_bench(short=True, reps=1, laws=("pid",))
    assert res["laws"]["pid"] == {"available": False, "reason": "not available yet: neuroadapt has no "
                                                                "controller kind 'pid'"}
    assert "not available yet" in cl.markdown(res)


def test_pid_through_all_three(monkeypatch):
    res = cl.run_law_bench(short=True, reps=1)
    pid = res["laws"]["pid"]
    assert set(pid["impls"]) == set(cl.IMPLS)
    # the Python RK4 is the same method: the same final state to rounding
    assert pid["impls"]["pinocchio-rk4"]["rel_diff_final_state"] <= cl.RTOL_SAME_METHOD
    assert pid["impls"]["mujoco"]["rel_diff_ise"] <= cl.RTOL_OTHER_METHOD
    for e in pid["impls"].values():
        assert e["steps_per_s_cpu"] > 0 and e["neuroadapt_ratio"] > 0
    assert pid["impls"]["neuroadapt"]["neuroadapt_ratio"] == 1.0
    # every other law: benched if neuroadapt has it on a chain, else said why not
    for law in cl.LAWS:
        e = res["laws"][law]
        available = not isinstance(cl.scenario(law, 0.01), str)
        assert e["available"] == available
        if not available:
            assert e["reason"].startswith("not available yet")
    md = cl.markdown(res)
    assert "| pid |" in md and "Pinocchio" in md


def test_disagreeing_baseline_is_an_error(monkeypatch):
    """A baseline law with a wrong gain is a different closed loop: no time is reported."""
    from neuroadapt.studies.bench.core import Disagreement

    orig = cl._Loop.law

    def wrong(self, t, q, qd, xc):
        tau, dx = orig(self, t, q, qd, xc)
        return 1.01 * tau, dx
    monkeypatch.setattr(cl._Loop, "law", wrong)
    with pytest.raises(Disagreement, match="pid: pinocchio-rk4"):
        cl.run_law_bench(short=True, reps=1, laws=("pid",))


def _as_law(kind, params, states, n_states):
    """The PID preset's numpy loop switched to another law (what neuroadapt's scenario
    of that kind will give the baselines once it exists on a chain)."""
    from types import SimpleNamespace

    loop = cl._Loop(cl.scenario("pid", 0.01), None)
    loop.kind, loop.c, loop.states = kind, SimpleNamespace(alpha=2.0, **params), states
    loop.x0 = np.concatenate([loop.x0[:14], np.zeros(n_states)])
    return loop


def test_computed_torque_baselines_decay_as_designed(panda):
    """Exact model, actuator passing τ through: e'' + K_d e' + K_p e = 0 on every joint, in the
    Pinocchio RK4 loop (to RK4's accuracy) and in MuJoCo's Euler step (to its O(dt))."""
    kp, kd = np.full(7, 100.0), np.full(7, 20.0)  # critically damped, ω_n = 10 rad/s
    loop = _as_law("computed_torque", {"kp": kp, "kd": kd}, {}, 0)
    loop.inverse, loop.u_max = False, None
    loop.dp = [np.zeros(7)] * 4  # zero widths: the deadzone passes u through
    loop.dm = [np.zeros(7)] * 4
    loop.x0[7:14] = 0.1  # start off the path: e(0) = q0 − q_d(0), ė(0) = 0.1 − q̇_d(0)
    dt, N = 1e-3, 100
    q_d, qd_d, _ = loop.reference(0.0)
    e0, ed0 = loop.x0[:7] - q_d, loop.x0[7:14] - qd_d
    T = N * dt  # critically damped: e(t) = (e0 + (ed0 + 10 e0) t) exp(−10 t)
    want = (e0 + (ed0 + 10 * e0) * T) * np.exp(-10 * T)
    loop.dyn = cl._Pinocchio(panda)
    x, _ = cl.pinocchio_rk4(loop, dt, N)
    np.testing.assert_allclose(x[:7] - loop.reference(T)[0], want, atol=1e-9)
    # semi-implicit Euler with the law held over each step: first order, ≈ 2 % at dt = 1e-3
    x, _ = cl.mujoco_run(loop, panda.source, loop.x0, dt / 10, 10 * N)
    np.testing.assert_allclose(x[:7] - loop.reference(T)[0], want, atol=5e-3 * np.abs(want).max())


@pytest.mark.parametrize("kind", ["adaptive", "mlnn"])
def test_state_laws_run_in_both_baselines(panda, kind):
    """The adaptive and MLNN baselines run their states through both loops; with Γ = 0 the
    adaptive law is the PD law τ = −K r (θ̂ stays 0) and the RK4 loop's states stay put."""
    n = 7
    if kind == "adaptive":
        p = {"K": 5.0, "Gamma": 10.0, "sigma": 0.1, "leakage": "sigma_e"}
        states, size = {"theta_hat": (14, (13 * n,))}, 13 * n
    else:
        p = {"L": 10, "K": 5.0, "Gamma_w": 10.0, "Gamma_v": 10.0, "sigma_w": 0.1, "sigma_v": 0.1,
             "c_v": 5.0, "v_bar": 2.0, "c_w": 5.0, "w_bar": 3.0}
        states, size = {"W_hat": (14, (11, n)), "V_hat": (14 + 11 * n, (1 + 5 * n, 10))}, 11 * n + 360
    loop = _as_law(kind, p, states, size)
    loop.dyn = cl._Pinocchio(panda)
    x, ise = cl.pinocchio_rk4(loop, 1e-4, 20)
    assert x.shape == (14 + size,) and np.all(np.isfinite(x)) and ise > 0 and np.any(x[14:] != 0)
    x2, _ = cl.mujoco_run(loop, panda.source, loop.x0, 1e-4, 20, loop.dyn if kind == "adaptive" else None)
    assert np.all(np.isfinite(x2)) and np.any(x2[14:] != 0)
    if kind == "adaptive":
        frozen = _as_law(kind, {**p, "Gamma": 0.0}, states, size)
        frozen.dyn = loop.dyn
        q, qd = frozen.x0[:7] + 0.01, frozen.x0[7:14] - 0.02
        q_d, qd_d, _ = frozen.reference(0.3)
        tau, dx = frozen.law(0.3, q, qd, frozen.x0[14:])
        np.testing.assert_allclose(tau, -5.0 * ((qd - qd_d) + 2.0 * (q - q_d)), rtol=1e-14)
        assert not np.any(dx)
