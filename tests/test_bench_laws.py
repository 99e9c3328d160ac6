"""The law bench on the Panda: its Python baselines compute the laws they claim to (against
neuroadapt's chain kernels, an independent implementation), a law neuroadapt does not have
on a chain is reported as not available, and PID runs through all three implementations."""

from __future__ import annotations

import numpy as np
import pytest

import neuroadapt.models as nm
from neuroadapt import controllers as ctl
from neuroadapt.bench import chain_laws as cl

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
    (neuroadapt.bench.baselines, written independently for the thesis bench)."""
    from neuroadapt.bench import baselines
    from neuroadapt.scenario import preset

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
    monkeypatch.setitem(ctl.PLANTS, "pid", ("one_link", "two_link"))
    reason = cl.scenario("pid", 0.01)
    assert isinstance(reason, str) and reason.startswith("not available yet:") and "chain" in reason
    assert "\n" not in reason
    monkeypatch.delitem(ctl.KINDS, "pid")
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
    from neuroadapt.bench.core import Disagreement

    orig = cl._Loop.law

    def wrong(self, t, q, qd, xc):
        tau, dx = orig(self, t, q, qd, xc)
        return 1.01 * tau, dx
    monkeypatch.setattr(cl._Loop, "law", wrong)
    with pytest.raises(Disagreement, match="pid: pinocchio-rk4"):
        cl.run_law_bench(short=True, reps=1, laws=("pid",))
