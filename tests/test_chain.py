"""The serial-chain kernels (:mod:`neuroadapt._kernels.chain`) and the model loader against
independent implementations and against the mathematics:

* Pinocchio, with its own MJCF parser (``buildModelFromMJCF``): M, bias, RNEA and the
  inverse-dynamics regressor on every bundled model, 500 random states each;
* MuJoCo: ``mj_fullM``, ``qfrc_bias``, ``qfrc_passive`` and the forward dynamics;
* the Christoffel symbols of M (finite differences) for the two-velocity regressor, and
  Ṁ − 2C skew-symmetric;
* the thesis closed form (2.9), (2.11) for the thesis arm as a chain;
* energy along RK4 trajectories of the forward dynamics;
* bad model files refused with a message that names the link or joint (exit 2 at the CLI).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import neuroadapt.definitions.models as nm
from neuroadapt._kernels import chain as ck
from neuroadapt._kernels import plants as pk
from neuroadapt.errors import ScenarioError

pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

MODELS = nm.available()
N_STATES = 500
RTOL = 1e-10


def test_bundled_models():
    assert MODELS == ["panda", "planar-3link", "thesis-2link", "ur5e"]
    assert [nm.load(m).n for m in MODELS] == [7, 3, 2, 6]
    panda = nm.load("panda")
    np.testing.assert_array_equal(panda.effort_limits, [87, 87, 87, 87, 12, 12, 12])
    np.testing.assert_array_equal(panda.position_limits[3], [-3.0718, -0.0698])
    # the Panda's flange at q = 0 (Franka's documented forward kinematics): (0.088, 0, 0.926)
    np.testing.assert_allclose(panda.forward_kinematics(np.zeros(7))[-1], [0.088, 0, 0.926], atol=1e-12)
    assert nm.load("thesis-2link").effort_limits is None


def _loaded(name, rng):
    """A bundled chain with armature and friction set (so both are compared too)."""
    ch = nm.load(name)
    return ch.with_armature(rng.uniform(0.0, 0.3, ch.n)).with_friction(viscous=rng.uniform(0.1, 2.0, ch.n))


def _states(ch, rng, k):
    lo, hi = -np.pi, np.pi
    if ch.position_limits is not None:
        lo, hi = ch.position_limits[:, 0], ch.position_limits[:, 1]
    q = rng.uniform(lo, hi, (k, ch.n))
    return q, rng.uniform(-3, 3, (k, ch.n)), rng.uniform(-10, 10, (k, ch.n))


def _rel(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


def _pin_model(ch):
    model = pin.buildModelFromMJCF(ch.source)  # Pinocchio's own parser of the same file
    assert [model.names[i] for i in range(1, model.njoints)] == list(ch.joint_names)
    model.gravity.linear[:] = ch.gravity_acceleration  # (its MJCF reader ignores <option gravity>)
    model.armature[:] = ch.armature
    return model


@pytest.mark.parametrize("name", MODELS)
def test_against_pinocchio(name, rng):
    ch = _loaded(name, rng)
    model = _pin_model(ch)
    data = model.createData()
    pp = ch.pack()
    ws = np.zeros(ck.work_size(pp))
    out = np.zeros(ch.n)
    # Pinocchio's inertial parameters per joint: [m, mc, Ixx, Ixy, Iyy, Ixz, Iyz, Izz] about the
    # joint origin; ours [m, mc, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]
    perm = np.concatenate([10 * i + np.array([0, 1, 2, 3, 4, 5, 7, 6, 8, 9]) for i in range(ch.n)])
    th_pin = np.concatenate([model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)])
    np.testing.assert_allclose(ch.theta[:10 * ch.n][perm], th_pin, rtol=1e-12, atol=1e-14)
    np.testing.assert_array_equal(ck.theta(pp), ch.theta)
    worst = {}
    for q, qd, qdd in zip(*_states(ch, rng, N_STATES)):
        fric = ch.viscous * qd
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        err = {
            "M": _rel(ch.mass_matrix(q), M),
            "bias": _rel(ch.bias(q, qd), pin.nonLinearEffects(model, data, q, qd)),
            "rnea": _rel(ch.inverse_dynamics(q, qd, qdd), pin.rnea(model, data, q, qd, qdd) + fric),
            "gravity": _rel(ch.gravity(q), pin.computeGeneralizedGravity(model, data, q)),
        }
        ck.bias(pp, q, qd, ws, out)  # the loop's bias: C q̇ + g + F
        err["kernel bias"] = _rel(out, pin.nonLinearEffects(model, data, q, qd) + fric)
        Y = ch.regressor(q, qd, qd, qdd)
        Yp = pin.computeJointTorqueRegressor(model, data, q, qd, qdd)
        err["regressor"] = _rel(Y[:, perm], Yp)
        err["Y theta"] = _rel(Y @ ch.theta, pin.rnea(model, data, q, qd, qdd) + fric)
        for k, v in err.items():
            worst[k] = max(worst.get(k, 0.0), v)
    assert max(worst.values()) <= RTOL, worst


def _mj(ch):
    m = mujoco.MjModel.from_xml_path(ch.source)
    m.dof_armature[:] = ch.armature
    m.dof_damping[:] = ch.viscous
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)  # joint limits: no constraint forces
    return m, mujoco.MjData(m)


@pytest.mark.parametrize("name", MODELS)
def test_against_mujoco(name, rng):
    ch = _loaded(name, rng)
    m, d = _mj(ch)
    M = np.zeros((ch.n, ch.n))
    pp = ch.pack()
    ws = np.zeros(ck.work_size(pp))
    out = np.zeros(ch.n)
    worst = {}
    for q, qd, qdd in zip(*_states(ch, rng, N_STATES)):
        tau = rng.uniform(-20, 20, ch.n)
        d.qpos[:], d.qvel[:], d.qfrc_applied[:] = q, qd, tau
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        err = {"M": _rel(ch.mass_matrix(q), M),
               "bias": _rel(ch.bias(q, qd), d.qfrc_bias),  # C q̇ + g; damping is in qfrc_passive
               "friction": _rel(ch.friction(qd), -d.qfrc_passive),
               "forward dynamics": _rel(ch.forward_dynamics(q, qd, tau), d.qacc)}
        ck.forward_dynamics_aba(pp, q, qd, tau, ws, out)  # the articulated-body algorithm
        err["forward dynamics (ABA)"] = _rel(out, d.qacc)
        for k, v in err.items():
            worst[k] = max(worst.get(k, 0.0), v)
    # MuJoCo's forward dynamics goes through its own factorisation: one more rounding step
    assert max(worst.values()) <= RTOL, worst


def _christoffel(ch, q, h=1e-6):
    """Γ_ijk = ½(∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i), central differences, and ∂M/∂q."""
    n = ch.n
    dM = np.array([(ch.mass_matrix(q + h * e) - ch.mass_matrix(q - h * e)) / (2 * h) for e in np.eye(n)])
    # dM[k, i, j] = ∂M_ij/∂q_k
    G = 0.5 * (np.einsum("kij->ijk", dM) + np.einsum("jik->ijk", dM) - np.einsum("ijk->ijk", dM))
    return G, dM


@pytest.mark.parametrize("name", MODELS)
def test_two_velocity_regressor_is_christoffel(name, rng):
    ch = _loaded(name, rng).with_friction(coulomb=rng.uniform(0, 2, nm.load(name).n), width=0.05)
    for q, qd, qdd_r in zip(*_states(ch, rng, 20)):
        qd_r = rng.uniform(-3, 3, ch.n)
        G, dM = _christoffel(ch, q)
        C = np.einsum("ijk,k->ij", G, qd)
        expect = ch.mass_matrix(q) @ qdd_r + C @ qd_r + ch.gravity(q) + ch.friction(qd)
        Y = ch.regressor(q, qd, qd_r, qdd_r)
        assert _rel(Y @ ch.theta, expect) < 1e-7
        # Ṁ − 2C skew, Ṁ = Σ_k ∂M/∂q_k q̇_k
        Md = np.einsum("kij,k->ij", dM, qd)
        S = Md - 2 * C
        assert np.max(np.abs(S + S.T)) < 1e-7 * max(1.0, np.max(np.abs(Md)))
        # the recursion's C(q, q̇) q̇ᵣ is symmetric in the two velocities (a property of the
        # Christoffel form only), to rounding
        rigid = ch.with_friction(viscous=0.0, coulomb=0.0).with_armature(0.0)
        z = np.zeros(ch.n)
        a = rigid.regressor(q, qd, qd_r, z) @ rigid.theta
        b = rigid.regressor(q, qd_r, qd, z) @ rigid.theta
        assert _rel(a, b) < 1e-12


@pytest.mark.parametrize("name", MODELS)
def test_filter_regressors(name, rng):
    """G θ = M q̇ and R θ = −Cᵀ q̇ + g + F, with −Cᵀ q̇ = C q̇ − Ṁ q̇ (Ṁ = C + Cᵀ) and Ṁ by
    central differences along q̇."""
    ch = _loaded(name, rng).with_friction(coulomb=rng.uniform(0, 2, nm.load(name).n), width=0.05)
    h = 1e-6
    for q, qd, _ in zip(*_states(ch, rng, 20)):
        G, R = ch.filter_regressors(q, qd)
        assert _rel(G @ ch.theta, ch.mass_matrix(q) @ qd) < 1e-12
        Mdot = (ch.mass_matrix(q + h * qd) - ch.mass_matrix(q - h * qd)) / (2 * h)
        Cqd = ch.bias(q, qd) - ch.gravity(q)
        expect = Cqd - Mdot @ qd + ch.gravity(q) + ch.friction(qd)
        assert _rel(R @ ch.theta, expect) < 1e-7


def test_thesis_arm_equals_closed_form(rng):
    ch = nm.load("thesis-2link")
    arm = nm.TwoLinkArm()
    np.testing.assert_array_equal(ch.gravity_acceleration, 0.0)
    np.testing.assert_array_equal(ch.viscous, [5.3, 1.1])
    l1 = ch.translation[1, 0]
    Yt = np.zeros((2, pk.n_params(pk.TWO_LINK)))
    for q, qd, qdd in zip(*_states(ch, rng, 500)):
        qd_r = rng.uniform(-3, 3, 2)
        np.testing.assert_allclose(ch.mass_matrix(q), arm.mass_matrix(q), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ch.bias(q, qd), arm.coriolis_matrix(q, qd) @ qd, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(ch.forward_dynamics(q, qd, qdd), arm.forward_dynamics(q, qd, qdd),
                                   rtol=1e-12, atol=1e-12)
        # regressor (2.11), θ = [p1, p2, p3, fv1, fv2, dz1, dz2]; p1 = J1 + J2 + m2 l1²,
        # p2 = l1 (m2 c2), p3 = J2 with J the z inertias about the joint origins: so
        # ∂/∂J1 = Y_p1, ∂/∂J2 = Y_p1 + Y_p3, ∂/∂m2 = l1² Y_p1, ∂/∂(m2 c2) = l1 Y_p2
        pk.slotine_li_regressor(pk.TWO_LINK, q, qd, qd_r, qdd, Yt)
        Y = ch.regressor(q, qd, qd_r, qdd)
        mapped = {9: Yt[:, 0], 19: Yt[:, 0] + Yt[:, 2], 10: l1 ** 2 * Yt[:, 0], 11: l1 * Yt[:, 1],
                  20: Yt[:, 3], 21: Yt[:, 4]}
        # not thesis parameters, and 0 in this model: column 12 (m2 c2_y, the sin q2 term of a
        # centre of mass off the link axis), 22-23 (Coulomb), 24-25 (armature); every other
        # column is zero in planar motion
        off = [12, 22, 23, 24, 25]
        np.testing.assert_array_equal(ch.theta[off], 0.0)
        for col in range(Y.shape[1]):
            if col in off:
                continue
            want = mapped.get(col, np.zeros(2))
            np.testing.assert_allclose(Y[:, col], want, rtol=1e-12, atol=1e-12, err_msg=f"column {col}")
        np.testing.assert_allclose(Y @ ch.theta, Yt @ arm.theta, rtol=1e-12, atol=1e-12)
        Gt, Rt = np.zeros_like(Yt), np.zeros_like(Yt)
        pk.filter_regressors(pk.TWO_LINK, q, qd, Gt, Rt)  # (its deadzone columns meet θ's dz = 0)
        G, R = ch.filter_regressors(q, qd)
        np.testing.assert_allclose(G @ ch.theta, Gt @ arm.theta, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(R @ ch.theta, Rt @ arm.theta, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------ energy
def _rk4(ch, x0, dt, steps, tau=lambda t: 0.0):
    """RK4 of x = [q, q̇, W] with Ẇ = q̇ᵀ(τ − F(q̇)) (the work of torque and friction)."""
    n = ch.n

    def f(t, x):
        q, qd = x[:n], x[n:2 * n]
        u = tau(t) * np.ones(n)
        return np.concatenate([qd, ch.forward_dynamics(q, qd, u), [qd @ (u - ch.friction(qd))]])

    x, t = x0.copy(), 0.0
    for _ in range(steps):
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x, t = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + dt
    return x


def _energy(ch, x):
    q, qd = x[:ch.n], x[ch.n:2 * ch.n]
    return ch.kinetic_energy(q, qd) + ch.potential_energy(q)


@pytest.mark.parametrize("case", ["free", "gravity", "friction"])
def test_energy_along_rk4(case):
    ch = nm.load("panda").with_armature(0.1)
    tau = lambda t: 0.0  # noqa: E731
    if case == "free":
        ch = ch.with_gravity([0, 0, 0])
    elif case == "friction":
        ch = ch.with_friction(viscous=0.5, coulomb=0.3, width=0.1)
        tau = lambda t: 3.0 * np.sin(7.0 * t)  # noqa: E731
    x0 = np.concatenate([[0.2, -0.5, 0.3, -1.8, 0.4, 1.5, 0.1], [1.0, -0.8, 1.2, 0.6, -1.5, 1.1, 2.0], [0.0]])
    E0 = _energy(ch, x0)
    errs = []
    for dt in (0.02, 0.01):
        x = _rk4(ch, x0, dt, round(0.4 / dt), tau)
        errs.append(abs(_energy(ch, x) - E0 - x[-1]))  # E(T) − E(0) = ∫ q̇ᵀ(τ − F) dt
    ratio = errs[0] / errs[1]
    assert errs[1] < 1e-5 * E0
    assert 12.0 < ratio < 20.0, (errs, ratio)  # fourth order: 2⁴ = 16


def test_potential_energy_gradient_is_gravity_torque(rng):
    ch = nm.load("ur5e")
    q = rng.uniform(-2, 2, ch.n)
    h = 1e-6
    grad = [(ch.potential_energy(q + h * e) - ch.potential_energy(q - h * e)) / (2 * h) for e in np.eye(ch.n)]
    np.testing.assert_allclose(grad, ch.gravity(q), rtol=1e-7, atol=1e-7)


def test_payload_and_modifiers(rng):
    ch = nm.load("panda")
    heavy = ch.with_payload(2.0, [0.0, 0.0, 0.1])
    q = rng.uniform(-1, 1, 7)
    # a point mass m at p: M gains m Jpᵀ Jp; check through the potential: V gains −m gᵀ p
    R, p = ch.link_poses(q)
    tip = p[-1] + R[-1] @ [0.0, 0.0, 0.1]
    assert heavy.potential_energy(q) == pytest.approx(ch.potential_energy(q) - 2.0 * ch.gravity_acceleration @ tip)
    assert heavy.mass[-1] == pytest.approx(ch.mass[-1] + 2.0)
    with pytest.raises(ScenarioError, match="7 numbers"):
        ch.with_friction(viscous=[1.0, 2.0])
    with pytest.raises(ScenarioError, match="payload"):
        ch.with_payload(-1.0)


# ------------------------------------------------------------------ bad files
LINK = ('<link name="{n}"><inertial><origin xyz="0.1 0 0"/><mass value="{m}"/>'
        '<inertia ixx="{i}" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>')
JOINT = ('<joint name="{n}" type="{t}"><parent link="{p}"/><child link="{c}"/>'
         '<origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="5" velocity="1"/></joint>')


def _urdf(links, joints):
    return '<robot name="r"><link name="base"/>' + "".join(links) + "".join(joints) + "</robot>"


def _good(**kw):
    a = dict(m2=1.0, i2=0.1, t2="revolute")
    a.update(kw)
    return ([LINK.format(n="l1", m=1.0, i=0.1), LINK.format(n="l2", m=a["m2"], i=a["i2"])],
            [JOINT.format(n="j1", t="revolute", p="base", c="l1"), JOINT.format(n="j2", t=a["t2"], p="l1", c="l2")])


BAD = {
    "missing inertial": (lambda: _urdf(["<link name='l1'/>", _good()[0][1]], _good()[1]), "link 'l1'.*no inertial"),
    "zero mass": (lambda: _urdf(*_good(m2=0.0)), "link 'l2'.*mass 0"),
    "negative mass": (lambda: _urdf(*_good(m2=-2.0)), "link 'l2'.*mass -2"),
    "not positive definite": (lambda: _urdf(*_good(i2=0.5)), "'l2'.*inertia"),
    "branching tree": (lambda: _urdf(_good()[0] + [LINK.format(n="l3", m=1.0, i=0.1)],
                                     _good()[1] + [JOINT.format(n="j3", t="revolute", p="l1", c="l3")]),
                       "link 'l1' has 2 moving children.*'l2'.*'l3'"),
    "floating base": (lambda: _urdf(_good()[0], [JOINT.format(n="j1", t="floating", p="base", c="l1"),
                                                 _good()[1][1]]), "joint 'j1'.*free"),
    "unknown joint type": (lambda: _urdf(*_good(t2="planar")), "link 'l2' moves by 3 joints"),
    "malformed xml": (lambda: _urdf(*_good())[:-30], "cannot be read"),
    "not a model": (lambda: "<html><body>a web page</body></html>", "cannot be read.*html"),
}
BALL = ('<mujoco><worldbody><body name="b1"><joint name="shoulder" type="ball"/>'
        '<inertial pos="0 0 0" mass="1" diaginertia="0.1 0.1 0.1"/></body></worldbody></mujoco>')


@pytest.mark.parametrize("case", list(BAD) + ["ball joint"])
def test_bad_model_files_are_refused(case, tmp_path):
    if case == "ball joint":
        text, pattern, suffix = BALL, "joint 'shoulder'.*ball", ".xml"
    else:
        make, pattern = BAD[case]
        text, suffix = make(), ".urdf"
    path = tmp_path / f"bad{suffix}"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=pattern):
        nm.load(path)
    from typer.testing import CliRunner

    from neuroadapt.faces.cli import app

    res = CliRunner().invoke(app, ["models", str(path)])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output
    assert pytest.importorskip("re").search(pattern, " ".join(res.output.split()))


def test_good_urdf_fixed_joint_fused(tmp_path):
    """A URDF with a fixed joint: the fixed child's mass goes into its parent link."""
    links, joints = _good()
    links.append(LINK.format(n="tool", m=0.5, i=0.1))
    joints.append('<joint name="tool_fix" type="fixed"><parent link="l2"/><child link="tool"/>'
                  '<origin xyz="0.3 0 0"/></joint>')
    path = tmp_path / "arm.urdf"
    path.write_text(_urdf(links, joints))
    ch = nm.load(path)
    assert ch.n == 2 and ch.joint_names == ("j1", "j2")
    assert ch.mass[-1] == pytest.approx(1.5)
    np.testing.assert_allclose(ch.com[-1], [(0.1 * 1.0 + 0.4 * 0.5) / 1.5, 0, 0])
    np.testing.assert_array_equal(ch.effort_limits, [5, 5])


def test_cli_lists_models():
    from typer.testing import CliRunner

    from neuroadapt.faces.cli import app

    res = CliRunner().invoke(app, ["models"])
    assert res.exit_code == 0, res.output
    for name in MODELS:
        assert name in res.output
    res = CliRunner().invoke(app, ["models", "panda"])
    assert res.exit_code == 0 and "joint7" in res.output


# ------------------------------------------------------------------ allocation
ALLOC = r"""
import json, numpy as np
from numba import njit
from numba.core.runtime import rtsys
import neuroadapt.definitions.models as nm
from neuroadapt._kernels import chain as ck

@njit(cache=False)
def drive(pp, q, qd, ws, out, M, Y, X, reps):
    for r in range(reps):
        ck.rnea(pp, q, qd, qd, ws, out)
        ck.bias(pp, q, qd, ws, out)
        ck.mass_matrix(pp, q, ws, M)
        ck.forward_dynamics(pp, q, qd, out, ws, out)
        ck.regressor(pp, q, qd, qd, qd, ws, Y)
        ck.forward_kinematics(pp, q, ws, X)
        ck.forward_dynamics_aba(pp, q, qd, out, ws, out)
        ck.filter_regressors(pp, q, qd, ws, Y, Y)

@njit(cache=False)
def allocates(n):  # the positive control: the counters see an allocation
    return np.zeros(n).sum()

ch = nm.load("panda")
pp = ch.pack(); n = ch.n
args = (pp, np.full(n, 0.3), np.full(n, 0.2), np.zeros(ck.work_size(pp)), np.zeros(n), np.zeros((n, n)),
        np.zeros((n, ck.n_theta(pp))), np.zeros((n + 1, 3)))
drive(*args, 1)
# a call from Python boxes its array arguments (a fixed count per call); the kernels' share
# is the difference between 1001 and 1 repetitions
s0 = rtsys.get_allocation_stats()
drive(*args, 1)
s1 = rtsys.get_allocation_stats()
drive(*args, 1001)
s2 = rtsys.get_allocation_stats()
allocates(5)
s3 = rtsys.get_allocation_stats()
print(json.dumps({"alloc": (s2.alloc - s1.alloc) - (s1.alloc - s0.alloc),
                  "free": (s2.free - s1.free) - (s1.free - s0.free), "control": s3.alloc - s2.alloc}))
"""


def test_kernels_allocate_nothing():
    env = dict(os.environ, NUMBA_NRT_STATS="1")
    p = subprocess.run([sys.executable, "-c", ALLOC], env=env, capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    st = json.loads(p.stdout.strip().splitlines()[-1])
    assert st["control"] >= 1
    assert st["alloc"] == 0 and st["free"] == 0
