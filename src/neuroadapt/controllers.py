"""Controllers: configuration (gains, variant, initial states) and their packing for
the compiled laws in :mod:`neuroadapt._kernels.controllers`.

Every controller state (integrators, θ̂, Ŵ, V̂, filters) is part of the closed-loop
state vector and is integrated with the plant.  Gains default to the thesis values
(docs/conventions.md §4); where one-link and two-link defaults differ, the field's default is the
two-link value and the one-link value is filled in by the scenario (see
:data:`ONE_LINK_DEFAULTS`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Field, field_validator, model_validator

from ._config import Config
from ._kernels import controllers as _k

Leakage = Literal["none", "sigma", "sigma_e"]
Variant = Literal["thesis", "corrected"]
_LEAK = {"none": _k.LEAK_NONE, "sigma": _k.LEAK_SIGMA, "sigma_e": _k.LEAK_SIGMA_E}
PosFloat = Annotated[float, Field(gt=0)]
NonNegFloat = Annotated[float, Field(ge=0)]


@dataclass(frozen=True)
class Packed:
    """A controller ready for the kernel: kind code, parameters, initial states, names."""

    code: int
    params: np.ndarray
    x0: np.ndarray
    states: dict[str, tuple[int, tuple[int, ...]]]  # name -> (offset, shape)


def _rng(seed: int, stream: int) -> np.random.Generator:
    """Independent, reproducible stream ``stream`` of the scenario seed."""
    return np.random.default_rng(np.random.SeedSequence([seed, stream]))


def _matrix(value, shape: tuple[int, ...], name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"controller.{name} must have shape {shape}, got {a.shape}")
    return a


def _finite_width(name: str, a: float) -> None:
    """U(−a, a) is drawn as −a + 2a·u: 2a must be a finite float (a < 8.98e307)."""
    if not np.isfinite(2.0 * a):
        raise ValueError(f"controller.{name} = {a:g}: the interval ±{name} is wider than the largest "
                         f"float; need {name} <= {np.finfo(float).max / 2:.4g}")


class _Controller(Config):
    alpha: PosFloat = Field(2.0, description="α of the filtered error r = ė + α e (5.2).")
    period: PosFloat | None = Field(
        None, description="Sample period T_s [s] of a digital (sampled-data, ZOH) controller, a whole "
                          "number of simulation.dt; default: continuous (see neuroadapt._kernels.sampled).")

    def pack(self, n: int, seed: int, q0: np.ndarray, qd0: np.ndarray, plant_kind: int) -> Packed:
        raise NotImplementedError


class TorqueTerm(Config):
    """One more sine term of the open-loop torque, per joint."""

    amplitude: list[float] = Field(description="Amplitude per joint [N m].")
    omega: list[float] = Field(description="Angular frequency per joint [rad/s].")
    phase: list[float] | None = Field(None, description="Phase per joint [rad] (default 0).")


class OpenLoop(_Controller):
    """Open-loop torque source τ_j(t) = offset_j + Σ_k a_jk sin(ω_jk t + φ_jk), per joint.

    The first term is ``amplitude``, ``omega``, ``phase``; ``harmonics`` adds more.  A
    constant torque is ``amplitude = 0`` (every joint) with the torque in ``offset``.
    Runs on every plant; the feedback signals (e, r) are recorded but not used.
    """

    kind: Literal["open_loop"] = "open_loop"
    offset: list[float] | None = Field(None, description="Torque offset per joint [N m] (default 0).")
    amplitude: list[float] | None = Field(None, description="Torque amplitude per joint [N m] (default 1).")
    omega: list[float] | None = Field(None, description="Angular frequency per joint [rad/s] (default 1).")
    phase: list[float] | None = Field(None, description="Phase per joint [rad] (default 0).")
    harmonics: list[TorqueTerm] = Field(
        [], description="Extra sine terms added to the torque: tables [[controller.harmonics]] with "
                        "amplitude [N m], omega [rad/s] and phase [rad] (default 0), one entry per joint each.")

    def pack(self, n, seed, q0, qd0, plant_kind):
        def v(x, d):
            return np.full(n, d) if x is None else _matrix(x, (n,), "open_loop vector")
        terms = [(v(self.amplitude, 1.0), v(self.omega, 1.0), v(self.phase, 0.0))]
        terms += [(v(h.amplitude, 0.0), v(h.omega, 0.0), v(h.phase, 0.0)) for h in self.harmonics]
        off = v(self.offset, 0.0)
        # the reference layout of neuroadapt._kernels.references: [K, (offset, (a, ω, φ) × K) per joint]
        rp = [float(len(terms))]
        for j in range(n):
            rp.append(off[j])
            for a, w, ph in terms:
                rp += [a[j], w[j], ph[j]]
        return Packed(_k.OPEN_LOOP, np.array([self.alpha] + rp), np.zeros(0), {})


class PID(_Controller):
    """PID on −e per joint: τ = −(K_p e + K_i ∫e dt + K_d ė) (4.2), block Two Link PID.

    Runs on every plant; the gains have one entry per joint (defaults: the thesis's for
    two links, (4.2)'s for one link; a chain's must be given)."""

    kind: Literal["pid"] = "pid"
    kp: list[float] = Field([12.0, 6.0], description="Proportional gain per joint (one link: 4).")
    ki: list[float] = Field([3.0, 3.0], description="Integral gain per joint (one link: 3).")
    kd: list[float] = Field([10.0, 12.0], description="Derivative gain per joint (one link: 12).")

    def pack(self, n, seed, q0, qd0, plant_kind):
        g = [_matrix(x, (n,), name) for x, name in ((self.kp, "kp"), (self.ki, "ki"), (self.kd, "kd"))]
        return Packed(_k.PID, np.concatenate([[self.alpha], *g]), np.zeros(n),
                      {"integral_e": (0, (n,))})


class StateFeedback(_Controller):
    """State feedback τ = −K x + N q_d, x = [q, q̇] (4.5), block ControlInput (one link).

    K is the thesis gain [1, 0.05] unless ``poles`` are given, in which case K places
    the closed-loop poles of A − B K on the model (4.4)/(4.8) (scipy ``place_poles``).
    The resulting poles are reported in the metrics either way (docs/conventions.md §5.5).
    """

    kind: Literal["state_feedback"] = "state_feedback"
    K: list[float] = Field([1.0, 0.05], description="Feedback gain [K1, K2] on x = [q, q̇].")
    poles: list[list[float]] | None = Field(
        None, description="Desired closed-loop poles as [re, im] pairs; overrides K.")
    feedforward: float = Field(1.0, description="Gain N on q_d (the block feeds q_d directly).")

    @model_validator(mode="after")
    def _check(self):
        if len(self.K) != 2:
            raise ValueError(f"K must have 2 entries [K1, K2], got {len(self.K)}")
        if self.poles is not None:
            if len(self.poles) != 2 or any(len(p) != 2 for p in self.poles):
                raise ValueError("poles must be two [re, im] pairs")
        return self

    def gain(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """K: the given one, or the gain that places ``poles`` as the eigenvalues of A − B K.

        Raises ValueError naming ``controller.poles`` if they cannot be placed: with one
        input a pole may appear once only, a complex pole needs its conjugate, and the
        gain must come out finite.
        """
        if self.poles is None:
            return np.array(self.K, dtype=float)
        from scipy.signal import place_poles

        p = np.array([complex(a, b) for a, b in self.poles])
        try:
            K = place_poles(A, B, p).gain_matrix.reshape(-1)
        except ValueError as err:  # scipy's own reason (repeated, not conjugate, not placeable)
            raise ValueError(f"controller.poles = {self.poles} cannot be placed: {err} (give two distinct "
                             "real poles [[a, 0], [b, 0]] or a conjugate pair [[a, w], [a, -w]])") from None
        if not np.all(np.isfinite(K)):
            raise ValueError(f"controller.poles = {self.poles} give a non-finite gain K = {K.tolist()}")
        return K

    def pack(self, n, seed, q0, qd0, plant_kind, A=None, B=None):
        K = self.gain(A, B)
        return Packed(_k.STATE_FEEDBACK, np.array([self.alpha, K[0], K[1], self.feedforward]),
                      np.zeros(0), {})


class Adaptive(_Controller):
    """Classical adaptive (Slotine–Li) control, blocks AdaptiveControl / AdaptiveController.

    Two links: τ = −Y θ̂ − k r, θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂ (5.6)–(5.7); one link:
    τ = −Y Φ̂ − K r, Φ̂̇ = Γ Yᵀ r − Γ σ Φ̂ (4.17)–(4.23) with Φ = [B, J].
    ℓ is the leakage: none (5.7), σ, or σ‖e‖ (the two-link block).
    """

    kind: Literal["adaptive"] = "adaptive"
    K: PosFloat = Field(5.0, description="Feedback gain k on r (one link: 10).")
    Gamma: NonNegFloat = Field(10.0, description="Adaptation gain Γ.")
    sigma: NonNegFloat = Field(0.1, description="Leakage gain σ.")
    leakage: Leakage = Field("sigma_e", description="Leakage: none, sigma or sigma_e (σ‖e‖) (one link: sigma).")
    theta_hat0: list[float] | None = Field(None, description="Initial estimate θ̂(0) (default 0).")

    def pack(self, n, seed, q0, qd0, plant_kind):
        p = 2 if n == 1 else 7
        x0 = np.zeros(p) if self.theta_hat0 is None else _matrix(self.theta_hat0, (p,), "theta_hat0")
        name = "Phi_hat" if n == 1 else "theta_hat"
        return Packed(_k.ADAPTIVE, np.array([self.alpha, self.K, self.Gamma, self.sigma, _LEAK[self.leakage]]),
                      x0, {name: (0, (p,))})


class Composite(_Controller):
    """Composite adaptive control (Slotine & Li 1989, thesis ref [8]).

    θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂ + Γ_pe Φ_Fᵀ (τ_F − Φ_F θ̂), with the filtered regressor Φ_F and
    torque τ_F of §3.3 ((3.5)–(3.17)) computed online without q̈:
    Φ_F = G(q, q̇) + h, ḣ = −p_F h − p_F G + R, h(0) = −G(q(0), q̇(0)), τ̇_F = −p_F τ_F + τ,
    where G θ = M q̇ and R θ = (C − Ṁ) q̇ + F_v q̇ + dz.
    """

    kind: Literal["composite"] = "composite"
    K: PosFloat = Field(5.0, description="Feedback gain k on r.")
    Gamma: NonNegFloat = Field(10.0, description="Tracking adaptation gain Γ.")
    Gamma_pe: NonNegFloat = Field(10.0, description="Prediction-error adaptation gain Γ_pe.")
    p_F: PosFloat = Field(10.0, description="Filter pole p_F of (3.5)–(3.6) [1/s].")
    sigma: NonNegFloat = Field(0.1, description="Leakage gain σ.")
    leakage: Leakage = Field("sigma_e", description="Leakage: none, sigma or sigma_e (σ‖e‖).")
    theta_hat0: list[float] | None = Field(None, description="Initial estimate θ̂(0) (default 0).")

    def pack(self, n, seed, q0, qd0, plant_kind):
        from ._kernels import plants

        p = plants.n_params(plant_kind)
        th = np.zeros(p) if self.theta_hat0 is None else _matrix(self.theta_hat0, (p,), "theta_hat0")
        G = np.zeros((n, p))
        R = np.zeros((n, p))
        plants.filter_regressors(plant_kind, q0, qd0, G, R)
        x0 = np.concatenate([th, -G.reshape(-1), np.zeros(n)])
        return Packed(_k.COMPOSITE,
                      np.array([self.alpha, self.K, self.Gamma, self.sigma, _LEAK[self.leakage],
                                self.p_F, self.Gamma_pe]),
                      x0, {"theta_hat": (0, (p,)), "h": (p, (n, p)), "tau_F": (p + n * p, (n,))})


class SLNN(_Controller):
    """Single-layer neuroadaptive control (§5.3, block SLNN).

    τ = −Ŵᵀ φ(X) − K r, Ŵ̇ = Γ_w φ rᵀ − Γ_w ℓ Ŵ (5.16)–(5.17), X = [1, q, q̇, q_d, q̇_d, q̈_d].
    ``thesis``: every hidden unit gets Σ X (V ≡ 1) and the last unit stays 0 (docs/conventions.md §5.2).
    ``corrected``: a fixed input layer V, uniform in ±V_scale from the seed, all L units.
    """

    kind: Literal["slnn"] = "slnn"
    variant: Variant = Field("thesis", description="thesis (block as written) or corrected.")
    L: Annotated[int, Field(ge=1, le=200)] = Field(10, description="Number of hidden units.")
    K: PosFloat = Field(5.0, description="Feedback gain on r.")
    Gamma_w: NonNegFloat = Field(10.0, description="Output-weight adaptation gain Γ_w.")
    sigma: NonNegFloat = Field(0.1, description="Leakage gain σ.")
    leakage: Leakage = Field("sigma_e", description="Leakage: none, sigma or sigma_e (σ‖e‖).")
    V_scale: PosFloat = Field(0.3, description="Corrected variant: fixed V uniform in ±V_scale (the width "
                                                "2 V_scale must be a finite float).")
    W_hat0: list[list[float]] | None = Field(None, description="Initial Ŵ(0), shape (L+1, n) (default 0).")

    @model_validator(mode="after")
    def _width(self):
        _finite_width("V_scale", self.V_scale)
        return self

    def pack(self, n, seed, q0, qd0, plant_kind):
        L = self.L
        nin = 1 + 5 * n
        W0 = np.zeros((L + 1, n)) if self.W_hat0 is None else _matrix(self.W_hat0, (L + 1, n), "W_hat0")
        cp = [self.alpha, L, self.K, self.Gamma_w, self.sigma, _LEAK[self.leakage],
              0.0 if self.variant == "thesis" else 1.0]
        V = np.zeros((nin, L))
        if self.variant == "corrected":
            V = _rng(seed, 2).uniform(-self.V_scale, self.V_scale, (nin, L))
        return Packed(_k.SLNN, np.concatenate([cp, V.reshape(-1)]), W0.reshape(-1),
                      {"W_hat": (0, (L + 1, n))})


class MLNN(_Controller):
    """Multilayer neuroadaptive control (§5.4, block MLNN).

    σ̂ = [1, σ(V̂ᵀX)], τ = −Ŵᵀσ̂ − K r − e − c_v (v̄ + ‖V̂‖)² r − c_w (w̄ + ‖Ŵ‖)² r,
    Ŵ̇ = Γ_w (σ̂ − σ̂' V̂ᵀX) rᵀ, V̂̇ = Γ_v X rᵀ Ŵᵀ σ̂' (5.37)–(5.38).
    ``thesis``: σ̂' = 0.5 (1 − σ²), no σ-modification, spectral norms (docs/conventions.md §5.1, §5.3, §5.7).
    ``corrected``: σ̂' = σ (1 − σ), σ-modification −Γ_w σ_w Ŵ, −Γ_v σ_v V̂ (5.44)–(5.45),
    Frobenius norms as in the proof (5.40)–(5.47).
    """

    kind: Literal["mlnn"] = "mlnn"
    variant: Variant = Field("thesis", description="thesis (block as written) or corrected.")
    L: Annotated[int, Field(ge=1, le=200)] = Field(10, description="Number of hidden units.")
    K: PosFloat = Field(5.0, description="Feedback gain on r.")
    Gamma_w: NonNegFloat = Field(10.0, description="Output-weight adaptation gain Γ_w.")
    Gamma_v: NonNegFloat = Field(10.0, description="Input-weight adaptation gain Γ_v.")
    sigma_w: NonNegFloat = Field(0.1, description="σ-modification gain σ_w (corrected variant).")
    sigma_v: NonNegFloat = Field(0.1, description="σ-modification gain σ_v (corrected variant).")
    c_v: NonNegFloat = Field(5.0, description="Robust-term gain on (v̄ + ‖V̂‖)² r (block: 5).")
    v_bar: NonNegFloat = Field(2.0, description="Bound v̄ in the robust term (block: 2).")
    c_w: NonNegFloat = Field(5.0, description="Robust-term gain on (w̄ + ‖Ŵ‖)² r (block: 5).")
    w_bar: NonNegFloat = Field(3.0, description="Bound w̄ in the robust term (block: 3).")
    V_init_scale: NonNegFloat = Field(0.1, description="V̂(0) uniform in ±V_init_scale from the seed "
                                                       "(the width 2 V_init_scale must be a finite float).")
    W_hat0: list[list[float]] | None = Field(None, description="Initial Ŵ(0), shape (L+1, n) (default 0).")
    V_hat0: list[list[float]] | None = Field(None, description="Initial V̂(0), shape (1+5n, L) (default random).")

    @field_validator("V_init_scale")
    @classmethod
    def _no_negative_zero(cls, v: float) -> float:
        return v + 0.0  # −0.0 → 0.0: numpy's uniform(0.0, −0.0) refuses "high − low < 0"

    @model_validator(mode="after")
    def _width(self):
        _finite_width("V_init_scale", self.V_init_scale)
        return self

    def pack(self, n, seed, q0, qd0, plant_kind):
        L = self.L
        nin = 1 + 5 * n
        W0 = np.zeros((L + 1, n)) if self.W_hat0 is None else _matrix(self.W_hat0, (L + 1, n), "W_hat0")
        if self.V_hat0 is None:
            V0 = _rng(seed, 1).uniform(-self.V_init_scale, self.V_init_scale, (nin, L))
        else:
            V0 = _matrix(self.V_hat0, (nin, L), "V_hat0")
        thesis = self.variant == "thesis"
        cp = [self.alpha, L, self.K, self.Gamma_w, self.Gamma_v, self.sigma_w, self.sigma_v,
              self.c_v, self.v_bar, self.c_w, self.w_bar,
              _k.DERIV_THESIS if thesis else _k.DERIV_LOGISTIC,
              0.0 if thesis else 1.0,
              _k.NORM_SPECTRAL if thesis else _k.NORM_FROBENIUS]
        nW = (L + 1) * n
        return Packed(_k.MLNN, np.array(cp, dtype=float), np.concatenate([W0.reshape(-1), V0.reshape(-1)]),
                      {"W_hat": (0, (L + 1, n)), "V_hat": (nW, (nin, L))})


ControllerConfig = Annotated[
    Union[OpenLoop, PID, StateFeedback, Adaptive, Composite, SLNN, MLNN],
    Field(discriminator="kind"),
]

#: Display names of controllers, used in legends and titles.
LABELS = {"pid": "PID", "state_feedback": "State feedback", "adaptive": "Classical adaptive",
          "composite": "Composite adaptive", "slnn": "Single-layer NN", "mlnn": "Multilayer NN",
          "open_loop": "Open loop"}

KINDS: dict[str, type[_Controller]] = {
    c.model_fields["kind"].default: c for c in (PID, StateFeedback, Adaptive, Composite, SLNN, MLNN, OpenLoop)
}

#: Which plants each kind runs on.
PLANTS = {"pid": ("one_link", "two_link", "chain"), "state_feedback": ("one_link",),
          "adaptive": ("one_link", "two_link"), "composite": ("one_link", "two_link"),
          "slnn": ("one_link", "two_link"), "mlnn": ("one_link", "two_link"),
          "open_loop": ("one_link", "two_link", "chain")}

#: One-link gains of the thesis (chapter 4), filled in where the user gave none.
ONE_LINK_DEFAULTS = {
    "pid": {"kp": [4.0], "ki": [3.0], "kd": [12.0]},
    "adaptive": {"K": 10.0, "leakage": "sigma"},
}

_EQUATIONS = {"pid": "(4.2)", "state_feedback": "(4.5), (4.8)", "adaptive": "(4.23), (5.6)–(5.7)",
              "composite": "(3.5)–(3.17), Slotine & Li 1989", "slnn": "(5.16)–(5.17)",
              "mlnn": "(5.37)–(5.38), (5.44)–(5.45)", "open_loop": "—"}


def available() -> list[dict]:
    """Every controller kind: name, one-line description, thesis equation, plants, and its
    fields with defaults and descriptions."""
    out = []
    for name, cls in KINDS.items():
        fields = {
            f: {"default": info.default, "description": info.description or ""}
            for f, info in cls.model_fields.items() if f != "kind"
        }
        out.append({"name": name, "description": (cls.__doc__ or "").strip().splitlines()[0],
                    "equation": _EQUATIONS[name], "plants": list(PLANTS[name]), "fields": fields})
    return out
