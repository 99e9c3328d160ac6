"""Plants: the planar two-link arm (2.9)–(2.12), the one-link motor (2.7), and serial
chains of any length read from URDF/MJCF files (:func:`load`, :class:`Chain`).

Both are frozen dataclasses whose methods take and return numpy arrays; the same
arithmetic runs inside the compiled closed loop (:mod:`neuroadapt._kernels.plants`).

Naming note (docs/conventions.md §2.1): p1 = 3.473, p2 = 0.242 (the cos q2 coefficient) and
p3 = 0.196 (= M22) follow the thesis.  This is the direct-drive arm of Dixon, Behal,
Dawson et al., whose books call the cos coefficient p3 and M22 p2: the same matrix
with the names swapped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._kernels import plants as _k


def _vec(x, n: int, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} entries, got shape {np.shape(x)}")
    return a


class _Plant:
    kind: int
    n: int

    def params(self) -> np.ndarray:
        raise NotImplementedError

    def mass_matrix(self, q) -> np.ndarray:
        """Inertia matrix M(q), shape (n, n)."""
        M = np.zeros((self.n, self.n))
        _k.mass_matrix(self.kind, self.params(), _vec(q, self.n, "q"), np.zeros(0), M)
        return M

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """Centripetal–Coriolis matrix C(q, q̇), shape (n, n), with Ṁ − 2C skew."""
        C = np.zeros((self.n, self.n))
        _k.coriolis_matrix(self.kind, self.params(), _vec(q, self.n, "q"), _vec(qd, self.n, "qd"), C)
        return C

    def friction(self, qd) -> np.ndarray:
        """Viscous friction torque F_v q̇, shape (n,)."""
        out = np.zeros(self.n)
        _k.friction(self.kind, self.params(), _vec(qd, self.n, "qd"), out)
        return out

    def forward_dynamics(self, q, qd, tau_in) -> np.ndarray:
        """Joint acceleration q̈ = M⁻¹ (τ_in − C q̇ − F_v q̇), shape (n,)."""
        qdd = np.zeros(self.n)
        _k.forward_dynamics(self.kind, self.params(), _vec(q, self.n, "q"), _vec(qd, self.n, "qd"),
                            _vec(tau_in, self.n, "tau_in"), np.zeros(0), qdd)
        return qdd

    def regressor(self, q, qd, qdd) -> np.ndarray:
        """Regressor Y(q, q̇, q̈) (2.11) with ``Y @ theta == M q̈ + C q̇ + F_v q̇ + dz``."""
        qd = _vec(qd, self.n, "qd")
        Y = np.zeros((self.n, _k.n_params(self.kind)))
        _k.slotine_li_regressor(self.kind, _vec(q, self.n, "q"), qd, qd, _vec(qdd, self.n, "qdd"), Y)
        return Y

    def kinetic_energy(self, q, qd) -> float:
        """T = ½ q̇ᵀ M(q) q̇."""
        qd = _vec(qd, self.n, "qd")
        return 0.5 * float(qd @ self.mass_matrix(q) @ qd)


@dataclass(frozen=True)
class TwoLinkArm(_Plant):
    """Rigid planar two-link arm, horizontal plane, no gravity (2.9)–(2.10).

    M = [[p1 + 2 p2 c2, p3 + p2 c2], [p3 + p2 c2, p3]],
    C = [[−p2 s2 q̇2, −p2 s2 (q̇1 + q̇2)], [p2 s2 q̇1, 0]], F_v = diag(fv1, fv2).
    """

    p1: float = 3.473
    p2: float = 0.242
    p3: float = 0.196
    fv1: float = 5.3
    fv2: float = 1.1
    kind = _k.TWO_LINK
    n = 2

    def params(self) -> np.ndarray:
        return np.array([self.p1, self.p2, self.p3, self.fv1, self.fv2])

    @property
    def theta(self) -> np.ndarray:
        """True parameter vector (2.12) θ = [p1, p2, p3, fv1, fv2, dz1, dz2] with dz = 0."""
        return np.array([self.p1, self.p2, self.p3, self.fv1, self.fv2, 0.0, 0.0])


@dataclass(frozen=True)
class OneLinkMotor(_Plant):
    """Loaded motor J q̈ + B q̇ = τ_in (2.7); defaults from (4.8): 1/J = 33.13, B/J = 0.33."""

    J: float = 1.0 / 33.13
    B: float = 0.33 / 33.13
    kind = _k.ONE_LINK
    n = 1

    def params(self) -> np.ndarray:
        return np.array([self.J, self.B])

    @property
    def theta(self) -> np.ndarray:
        """True parameter vector θ = [J, B, dz] with dz = 0."""
        return np.array([self.J, self.B, 0.0])

    def state_space(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) of x = [q, ω] (4.4): A = [[0, 1], [0, −B/J]], B = [0, 1/J]ᵀ."""
        A = np.array([[0.0, 1.0], [0.0, -self.B / self.J]])
        Bm = np.array([[0.0], [1.0 / self.J]])
        return A, Bm


from ._chain import Chain  # noqa: E402  (serial chains, read from URDF/MJCF by load())
from ._loader import available, load  # noqa: E402

__all__ = ["TwoLinkArm", "OneLinkMotor", "Chain", "load", "available"]
