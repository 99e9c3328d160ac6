"""A serial chain of rigid links (revolute or prismatic joints): the definition, packed
into the flat array the compiled kernels read (:mod:`neuroadapt._kernels.chain`).

Dynamics (all in joint space, n joints)::

    M(q) q̈ + C(q, q̇) q̇ + g(q) + F(q̇) = τ,   F_i(q̇) = f_v,i q̇_i + f_c,i φ(q̇_i / w_i),

with M including the armature (rotor inertia) on its diagonal, φ = tanh for a width
w_i > 0 and sign for w_i = 0, and C the Christoffel matrix (Ṁ − 2C skew-symmetric).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..._kernels import chain as _k
from ...errors import ScenarioError


def _vec(x, n: int, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got shape {np.shape(x)}")
    return np.ascontiguousarray(a)


def _ro(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class Chain:
    """A serial chain; arrays have one row per joint (link), base first.

    Attributes
    ----------
    name, source : the model's name and the file it was read from ("" if built in code).
    joint_names : tuple of str.
    joint_type : (n,) int, 0 revolute, 1 prismatic.
    axis : (n, 3) unit joint axes in the joint frames.
    rotation, translation : (n, 3, 3) and (n, 3), the joint frame in its parent's link
        frame at q = 0 (columns of ``rotation``: the joint frame's axes).
    mass, com, inertia : (n,), (n, 3) and (n, 3, 3): mass, centre of mass (joint frame)
        and the inertia about the centre of mass (joint-frame axes).
    viscous, coulomb, width, armature : (n,) friction f_v, f_c, the Coulomb tanh width
        (0: unsmoothed sign), rotor inertia.
    gravity_acceleration : (3,) the gravity vector in base coordinates (m/s²).
    tip : (3,) the end point in the last link's frame (drawing only).
    effort_limits, position_limits : (n,) and (n, 2), or None when the file has none
        (inf for a joint without a limit when others have one).
    """

    joint_names: tuple
    joint_type: np.ndarray
    axis: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    viscous: np.ndarray
    coulomb: np.ndarray
    width: np.ndarray
    armature: np.ndarray
    gravity_acceleration: np.ndarray
    tip: np.ndarray
    effort_limits: np.ndarray | None = None
    position_limits: np.ndarray | None = None
    name: str = ""
    source: str = ""
    _pp: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        n = len(self.joint_names)
        shapes = {"joint_type": (n,), "axis": (n, 3), "rotation": (n, 3, 3), "translation": (n, 3),
                  "mass": (n,), "com": (n, 3), "inertia": (n, 3, 3), "viscous": (n,),
                  "coulomb": (n,), "width": (n,), "armature": (n,), "gravity_acceleration": (3,), "tip": (3,)}
        for f, shape in shapes.items():
            a = _ro(getattr(self, f))
            if a.shape != shape:
                raise ScenarioError(f"chain '{self.name}': {f} must have shape {shape}, got {a.shape}")
            object.__setattr__(self, f, a)
        for f, shape in (("effort_limits", (n,)), ("position_limits", (n, 2))):
            if getattr(self, f) is not None:
                a = _ro(getattr(self, f))
                if a.shape != shape:
                    raise ScenarioError(f"chain '{self.name}': {f} must have shape {shape}, got {a.shape}")
                object.__setattr__(self, f, a)
        for i, jn in enumerate(self.joint_names):
            what = f"chain '{self.name}', joint '{jn}'"
            if not np.isfinite(self.mass[i]) or self.mass[i] <= 0.0:
                raise ScenarioError(f"{what}: link mass must be positive, got {self.mass[i]}")
            Ic = self.inertia[i]
            if not np.all(np.isfinite(Ic)) or not np.allclose(Ic, Ic.T, rtol=1e-9, atol=1e-12):
                raise ScenarioError(f"{what}: link inertia must be a finite symmetric 3×3 matrix")
            ev = np.linalg.eigvalsh(Ic)
            if ev[0] <= 0.0 or ev[0] + ev[1] < ev[2] * (1.0 - 1e-9):
                raise ScenarioError(f"{what}: link inertia is not positive definite with the triangle "
                                    f"inequality (principal moments {ev.tolist()})")
            if abs(np.linalg.norm(self.axis[i]) - 1.0) > 1e-9:
                raise ScenarioError(f"{what}: joint axis must be a unit vector, got {self.axis[i].tolist()}")
            for f in ("viscous", "coulomb", "width", "armature"):
                v = getattr(self, f)[i]
                if not np.isfinite(v) or v < 0.0:
                    raise ScenarioError(f"{what}: {f} must be ≥ 0, got {v}")
        object.__setattr__(self, "_pp", self._build())

    # ------------------------------------------------------------------ packing
    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def _build(self) -> np.ndarray:
        n = self.n
        pp = np.zeros(_k.HEADER + _k.STRIDE * n)
        pp[0], pp[1], pp[2] = n, _k.HEADER, _k.STRIDE
        pp[3:6] = self.gravity_acceleration
        pp[6:9] = self.tip
        for i in range(n):
            b = _k.HEADER + i * _k.STRIDE
            pp[b] = i - 1
            pp[b + 1] = self.joint_type[i]
            pp[b + 2:b + 5] = self.axis[i]
            pp[b + 5:b + 14] = self.rotation[i].reshape(-1)
            pp[b + 14:b + 17] = self.translation[i]
            pp[b + 17] = self.mass[i]
            pp[b + 18:b + 21] = self.com[i]
            pp[b + 21:b + 30] = self.inertia[i].reshape(-1)
            pp[b + 30:b + 34] = self.viscous[i], self.coulomb[i], self.width[i], self.armature[i]
            th = self._theta_link(i)
            pp[b + 34:b + 43] = th[1:]
        pp.flags.writeable = False
        return pp

    def pack(self) -> np.ndarray:
        """The flat model array ``pp`` of :mod:`neuroadapt._kernels.chain` (a copy)."""
        return self._pp.copy()

    def _ws(self) -> np.ndarray:
        return np.zeros(_k.work_size(self._pp))

    # ------------------------------------------------------------------ dynamics
    @property
    def theta(self) -> np.ndarray:
        """θ (13 n): per link [m, m c (3), Ī about the joint-frame origin (xx, xy, xz, yy, yz,
        zz)], then f_v (n), f_c (n), armature (n); ``regressor(...) @ theta`` is the torque."""
        n = self.n
        th = np.zeros(13 * n)
        for i in range(n):
            th[10 * i:10 * i + 10] = self._theta_link(i)
        th[10 * n:11 * n] = self.viscous
        th[11 * n:12 * n] = self.coulomb
        th[12 * n:] = self.armature
        return th

    def _theta_link(self, i: int) -> np.ndarray:
        m, c = self.mass[i], self.com[i]
        Io = self.inertia[i] + m * (c @ c * np.eye(3) - np.outer(c, c))
        return np.array([m, *(m * c), Io[0, 0], Io[0, 1], Io[0, 2], Io[1, 1], Io[1, 2], Io[2, 2]])

    def mass_matrix(self, q) -> np.ndarray:
        """M(q), shape (n, n), armature included (CRBA)."""
        M = np.zeros((self.n, self.n))
        _k.mass_matrix(self._pp, _vec(q, self.n, "q"), self._ws(), M)
        return M

    def _bias(self, q, qd, gscale: float, fric: bool) -> np.ndarray:
        out = np.zeros(self.n)
        _k._bias_parts(self._pp, _vec(q, self.n, "q"), _vec(qd, self.n, "qd"), gscale, fric, self._ws(), out)
        return out

    def bias(self, q, qd) -> np.ndarray:
        """C(q, q̇) q̇ + g(q): the rigid-body bias (no friction)."""
        return self._bias(q, qd, 1.0, False)

    def gravity(self, q) -> np.ndarray:
        """g(q), the joint torque that holds the arm still against gravity."""
        return self._bias(q, np.zeros(self.n), 1.0, False)

    def friction(self, qd) -> np.ndarray:
        """F(q̇) = f_v q̇ + f_c φ(q̇ / w) per joint."""
        qd = _vec(qd, self.n, "qd")
        dry = np.where(self.width > 0, np.tanh(qd / np.where(self.width > 0, self.width, 1.0)), np.sign(qd))
        return self.viscous * qd + self.coulomb * dry

    def inverse_dynamics(self, q, qd, qdd) -> np.ndarray:
        """τ = M(q) q̈ + C(q, q̇) q̇ + g(q) + F(q̇) (RNEA; armature in M)."""
        out = np.zeros(self.n)
        _k.rnea(self._pp, _vec(q, self.n, "q"), _vec(qd, self.n, "qd"), _vec(qdd, self.n, "qdd"),
                self._ws(), out)
        return out

    def forward_dynamics(self, q, qd, tau) -> np.ndarray:
        """q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − g(q) − F(q̇))."""
        out = np.zeros(self.n)
        _k.forward_dynamics(self._pp, _vec(q, self.n, "q"), _vec(qd, self.n, "qd"), _vec(tau, self.n, "tau"),
                            self._ws(), out)
        return out

    def regressor(self, q, qd, qd_r, qdd_r) -> np.ndarray:
        """Slotine–Li regressor Y (n, 13 n): Y θ = M q̈ᵣ + C(q, q̇) q̇ᵣ + g + F(q̇), C Christoffel.

        With ``qd_r = qd`` and ``qdd_r = qdd`` it is the inverse-dynamics regressor."""
        Y = np.zeros((self.n, 13 * self.n))
        _k.regressor(self._pp, _vec(q, self.n, "q"), _vec(qd, self.n, "qd"), _vec(qd_r, self.n, "qd_r"),
                     _vec(qdd_r, self.n, "qdd_r"), self._ws(), Y)
        return Y

    def filter_regressors(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """(G, R), each (n, 13 n): G θ = M(q) q̇ and R θ = −Cᵀ(q, q̇) q̇ + g(q) + F(q̇), so that
        d/dt(G θ) + R θ = τ; what a filtered (composite) adaptive law needs without q̈."""
        G = np.zeros((self.n, 13 * self.n))
        R = np.zeros((self.n, 13 * self.n))
        _k.filter_regressors(self._pp, _vec(q, self.n, "q"), _vec(qd, self.n, "qd"), self._ws(), G, R)
        return G, R

    # ------------------------------------------------------------------ kinematics
    def forward_kinematics(self, q) -> np.ndarray:
        """Joint-frame origins and the tip in base coordinates, shape (n + 1, 3)."""
        out = np.zeros((self.n + 1, 3))
        _k.forward_kinematics(self._pp, _vec(q, self.n, "q"), self._ws(), out)
        return out

    def link_poses(self, q) -> tuple[np.ndarray, np.ndarray]:
        """World rotation (n, 3, 3) and origin (n, 3) of every link frame."""
        ws = self._ws()
        _k.link_frames(self._pp, _vec(q, self.n, "q"), ws)
        blk = ws[:_k.WL * self.n].reshape(self.n, _k.WL)
        return blk[:, _k._RW:_k._RW + 9].reshape(self.n, 3, 3).copy(), blk[:, _k._PW:_k._PW + 3].copy()

    def com_positions(self, q) -> np.ndarray:
        """Centres of mass in base coordinates, shape (n, 3)."""
        R, p = self.link_poses(q)
        return p + np.einsum("nij,nj->ni", R, self.com)

    def potential_energy(self, q) -> float:
        """V(q) = −Σ m_i gᵀ p_com,i (zero at the base)."""
        return float(-np.sum(self.mass * (self.com_positions(q) @ self.gravity_acceleration)))

    def kinetic_energy(self, q, qd) -> float:
        """T = ½ q̇ᵀ M(q) q̇ (armature included)."""
        qd = _vec(qd, self.n, "qd")
        return 0.5 * float(qd @ self.mass_matrix(q) @ qd)

    # ------------------------------------------------------------------ modifiers
    def _replace(self, **kw) -> "Chain":
        return dataclasses.replace(self, **kw)

    def _per_joint(self, x, what: str) -> np.ndarray:
        a = np.broadcast_to(np.asarray(x, dtype=float), (self.n,)) if np.ndim(x) == 0 else np.asarray(x, float)
        if a.shape != (self.n,):
            raise ScenarioError(f"chain '{self.name}': {what} must be one number or {self.n} numbers "
                                f"(one per joint), got {np.shape(x)}")
        return a.copy()

    def with_payload(self, mass: float, com=(0.0, 0.0, 0.0)) -> "Chain":
        """A point mass ``mass`` at ``com`` (last link's frame) added to the last link."""
        mass = float(mass)
        com = np.asarray(com, dtype=float).reshape(-1)
        if not np.isfinite(mass) or mass < 0 or com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ScenarioError(f"chain '{self.name}': payload mass must be ≥ 0 and com 3 finite numbers, "
                                f"got mass {mass}, com {com.tolist()}")
        if mass == 0.0:
            return self
        m, c, Ic = self.mass[-1], self.com[-1], self.inertia[-1]
        M = m + mass
        cn = (m * c + mass * com) / M
        d1, d2 = c - cn, com - cn
        In = Ic + m * (d1 @ d1 * np.eye(3) - np.outer(d1, d1)) + mass * (d2 @ d2 * np.eye(3) - np.outer(d2, d2))
        masses, coms, inert = self.mass.copy(), self.com.copy(), self.inertia.copy()
        masses[-1], coms[-1], inert[-1] = M, cn, In
        return self._replace(mass=masses, com=coms, inertia=inert)

    def with_gravity(self, g) -> "Chain":
        """The same chain under gravity ``g`` (3 numbers, base coordinates)."""
        g = np.asarray(g, dtype=float).reshape(-1)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ScenarioError(f"chain '{self.name}': gravity must be 3 finite numbers, got {g.tolist()}")
        return self._replace(gravity_acceleration=g)

    def with_friction(self, viscous=None, coulomb=None, width=None) -> "Chain":
        """Friction replaced per joint (one number for all joints, or n numbers)."""
        kw = {}
        for f, x in (("viscous", viscous), ("coulomb", coulomb), ("width", width)):
            if x is not None:
                kw[f] = self._per_joint(x, f)
        return self._replace(**kw)

    def with_armature(self, a) -> "Chain":
        """Rotor inertia per joint replaced (one number or n numbers)."""
        return self._replace(armature=self._per_joint(a, "armature"))
