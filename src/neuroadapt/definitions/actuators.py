"""Actuator nonlinearities: the input deadzone (3.1), its inverse (3.2), width
profiles, and the chain of further elements between the command u and the deadzone.

Every element has a plain function here (numpy, vectorised over samples, or a loop
over samples for the stateful ones) and a scalar kernel in
:mod:`neuroadapt._kernels.actuators`, which the compiled loop uses; tests check one
against the other and both against the definitions.

Chain elements (configured in the scenario's ``[actuator]`` section, applied in the
order of ``actuator.chain``, each with per-joint parameters — a number is used for
every joint, a list gives one value per joint):

==================  ===============================================  ==================
element             law                                              compensator
==================  ===============================================  ==================
saturation          sat(u) = max(−u_max, min(u_max, u))              none (not invertible)
backlash            play operator of width b (state: output v)       backlash_inverse,
                                                                     adaptive_backlash_inverse
backlash_inverse    u = τ ± b/2 by the direction of τ (state)        —
adaptive_backlash_  u = τ + ŝ b̂/2, ḃ̂ = −(γ/2) ŝ r, b̂ ∈ [b_min, b_max]    —
inverse             (Tao & Kokotović; state: τ_prev, ŝ, b̂)
deadband            y = c for |u − c| ≤ w, y = u outside             none (output jumps)
delay               y_k = u_{k−m}, m = τ_d / dt steps, 0 before τ_d   ``actuator.predictor``
smooth_deadzone     ε ln(1+e^{(u−d⁺)/ε}) − ε ln(1+e^{(d⁻−u)/ε})      (3.2) as for (3.1)
adaptive_deadzone_  (3.2) on online estimates d̂⁺, d̂⁻ (state)           compensates (3.1)
inverse
nn_deadzone         u = τ + Ŵ_iᵀσ(τ), two tuned networks (state)       compensates (3.1)
==================  ===============================================  ==================

``smooth_deadzone`` is the smooth approximation used in analyses, *not* the thesis
model (3.1); it is an extra element, the deadzone (3.1) stays where it is.

The delay's compensator is not on the signal path: ``actuator.predictor`` feeds the law
the predicted state x̂(t + τ̂_d) (:mod:`neuroadapt._kernels.predictor`); it is packed
as a last chain element (the identity on the signal) that keeps the law's torques.

The two deadzone compensators replace the fixed inverse (3.2) (``actuator.inverse.enabled
= false``; the chain refuses both at once) and adapt on the tracking error the law sees
(docs/conventions.md §3.3):

* ``adaptive_deadzone_inverse`` — Tao & Kokotović, "Adaptive control of plants with
  unknown dead-zones", IEEE TAC 39(1), 1994, and *Adaptive Control of Systems with
  Actuator and Sensor Nonlinearities* (Wiley 1996), ch. on dead-zones.  Their deadzone
  has slopes m_r, m_l and break points b_r, b_l, estimated as θ̂ = (m̂_r, m̂_r b̂_r, m̂_l,
  m̂_l b̂_l); the thesis deadzone (3.1) has unit slopes (m_r = m_l = 1, known), so only the
  widths are estimated, θ̂ = (d̂⁺, d̂⁻) per joint.  With the inverse v = u_d + d̂⁺ χ⁺ +
  d̂⁻ χ⁻ (χ± = 1 for u_d ≷ 0, else 0) the input error is the linear error model
  τ_in − u_d = −(d⁺ − d̂⁺) χ⁺ − (d⁻ − d̂⁻) χ⁻ + d_s (d_s bounded, non-zero only while v is
  inside the true band), and the gradient (Lyapunov) law on the filtered error
  r = ė + λ e is ḋ̂± = −γ χ± r, projected onto the known box [d±_min, d±_max].
* ``nn_deadzone`` — Selmic & Lewis, "Deadzone compensation in motion control systems
  using neural networks", IEEE TAC 45(4), 2000: NN II is the precompensator
  u = τ + Ŵ_iᵀσ(τ), NN I, Ŵᵀσ(u) on the command, estimates the deadzone's clipping part
  sat_d (τ_in = u − sat_d(u)); both have fixed first layers and tuned output weights
  (their laws, written with our sign of r and for sat_d in place of their NN I's deadzone;
  :func:`neuroadapt._kernels.actuators.nn_dz`, docs/conventions.md §3.3).
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from .._config import Config
from .._kernels import actuators as _k

DBAR_PLUS = 0.4
DBAR_MINUS = -0.18


# ---- plain functions ------------------------------------------------------------------
def deadzone(u, d_plus, d_minus):
    """τ_in = u − d⁺ (u > d⁺); 0 (d⁻ ≤ u ≤ d⁺); u − d⁻ (u < d⁻)   (3.1)."""
    u, d_plus, d_minus = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (u, d_plus, d_minus)))
    return np.where(u > d_plus, u - d_plus, np.where(u < d_minus, u - d_minus, 0.0))


def inverse_deadzone(tau, dbar_plus=DBAR_PLUS, dbar_minus=DBAR_MINUS):
    """u = τ + d̄⁺ (τ > 0); 0 (τ = 0); τ + d̄⁻ (τ < 0)   (3.2), block Inv_DZ."""
    tau = np.asarray(tau, dtype=float)
    return np.where(tau > 0, tau + dbar_plus, np.where(tau < 0, tau + dbar_minus, 0.0))


def saturation(u, u_max):
    r"""Symmetric saturation :math:`\operatorname{sat}(u) = \max(-u_{max}, \min(u_{max}, u))`."""
    u_max = np.asarray(u_max, dtype=float)
    return np.clip(np.asarray(u, dtype=float), -u_max, u_max)


def deadband(u, width, center=0.0):
    r"""Deadband: :math:`y = c` for :math:`|u - c| \le w`, :math:`y = u` otherwise.

    Distinct from the deadzone (3.1): outside the band the output equals the input
    (it is not shifted by the width), so it jumps by w at the band's edges.
    """
    u = np.asarray(u, dtype=float)
    c = np.broadcast_to(np.asarray(center, dtype=float), u.shape)
    return np.where(np.abs(u - c) <= width, c, u)


def backlash(u, width, v0=0.0):
    r"""Backlash (play operator) of width b driven by the samples ``u`` (axis 0).

    .. math:: v_k = \min\bigl(u_k + b/2,\ \max(u_k - b/2,\ v_{k-1})\bigr),\quad v_{-1} = v_0.

    Exact at the samples for an input that is monotone between them (the operator is
    rate-independent).
    """
    u = np.asarray(u, dtype=float)
    h = 0.5 * np.asarray(width, dtype=float)
    v = np.empty_like(u)
    prev = np.broadcast_to(np.asarray(v0, dtype=float), u.shape[1:]).copy()
    for k in range(u.shape[0]):
        prev = np.minimum(u[k] + h, np.maximum(u[k] - h, prev))
        v[k] = prev
    return v


def backlash_inverse(tau, width):
    r"""Backlash inverse: :math:`u_k = \tau_k + b/2` if :math:`\tau_k > \tau_{k-1}`,
    :math:`\tau_k - b/2` if :math:`\tau_k < \tau_{k-1}`, else :math:`u_{k-1}`
    (:math:`u_0 = \tau_0`).

    ``backlash(backlash_inverse(τ, b), b, v0)`` equals τ from the first sample at
    which τ has moved (either way) on.
    """
    tau = np.asarray(tau, dtype=float)
    h = 0.5 * np.asarray(width, dtype=float)
    u = np.empty_like(tau)
    u[0] = tau[0]
    for k in range(1, tau.shape[0]):
        u[k] = np.where(tau[k] > tau[k - 1], tau[k] + h, np.where(tau[k] < tau[k - 1], tau[k] - h, u[k - 1]))
    return u


def delay(u, steps):
    """Input (transport) delay of ``steps`` samples: y_k = u_{k−m}, 0 for k < m."""
    u = np.asarray(u, dtype=float)
    y = np.zeros_like(u)
    if steps == 0:
        return u.copy()
    y[steps:] = u[:-steps]
    return y


def smooth_deadzone(u, d_plus, d_minus, epsilon):
    r"""Smooth deadzone approximation (for analysis; not the thesis model (3.1)).

    .. math:: D_\varepsilon(u) = \varepsilon \ln\bigl(1 + e^{(u - d^+)/\varepsilon}\bigr)
              - \varepsilon \ln\bigl(1 + e^{(d^- - u)/\varepsilon}\bigr)

    with :math:`|D_\varepsilon(u) - D(u)| \le \varepsilon \ln 2`, approached at the break
    points; :math:`D_\varepsilon \to D` as :math:`\varepsilon \to 0`.
    """
    u = np.asarray(u, dtype=float)
    return epsilon * (np.logaddexp(0.0, (u - d_plus) / epsilon) - np.logaddexp(0.0, (d_minus - u) / epsilon))


def adaptive_deadzone_inverse(tau, e, ed, dt, lam, gamma, d_plus0, d_minus0, bounds, every=1):
    r"""Plain reference of the adaptive deadzone inverse over samples (axis 0, one per step).

    .. math:: v_k = \tau_k + \hat d^+_k\,\chi^+_k + \hat d^-_k\,\chi^-_k, \qquad
              \hat d^\pm_{k+1} = \Pi_{[\underline d^\pm, \overline d^\pm]}
              \bigl(\hat d^\pm_k - h\,\gamma\,\chi^\pm_k\,(\dot e_k + \lambda e_k)\bigr)

    updated every ``every``-th sample k with h = every · dt, the new value used from sample
    k + every on (explicit Euler at the period, held in between);
    ``bounds = (d⁺_min, d⁺_max, d⁻_min, d⁻_max)``.  Returns ``(v, d̂⁺, d̂⁻)``, the
    estimates those used at each sample.
    """
    tau, e, ed = (np.asarray(a, dtype=float) for a in (tau, e, ed))
    lo_p, hi_p, lo_m, hi_m = bounds
    v, dp_k, dm_k = np.empty_like(tau), np.empty_like(tau), np.empty_like(tau)
    dp = np.broadcast_to(np.asarray(d_plus0, dtype=float), tau.shape[1:]).copy()
    dm = np.broadcast_to(np.asarray(d_minus0, dtype=float), tau.shape[1:]).copy()
    h = every * dt
    next_p, next_m = dp, dm
    for k in range(tau.shape[0]):
        if k % every == 0:  # the update computed at the last update instant takes effect
            dp, dm = next_p, next_m
        dp_k[k], dm_k[k] = dp, dm
        v[k] = np.where(tau[k] > 0, tau[k] + dp, np.where(tau[k] < 0, tau[k] + dm, 0.0))
        if k % every == 0:
            g = h * gamma * (ed[k] + lam * e[k])
            next_p = np.where(tau[k] > 0, np.clip(dp - g, lo_p, hi_p), dp)
            next_m = np.where(tau[k] < 0, np.clip(dm - g, lo_m, hi_m), dm)
    return v, dp_k, dm_k


def nn_grid(hidden: int) -> tuple[np.ndarray, float]:
    """The fixed first layer of the NN compensator's networks: ``hidden`` centres evenly over
    [−1, 1] (of the input scaled by the joint's span) and their spacing Δ, the units' scale."""
    return np.linspace(-1.0, 1.0, hidden), 2.0 / (hidden - 1)


def nn_features(w, hidden: int, span: float):
    r"""σ(w) = [1, tanh((w/a − c_k)/Δ) …] and σ'(w) = dσ/dw, shape (…, K), K = hidden + 1."""
    c, dlt = nn_grid(hidden)
    a = np.tanh((np.asarray(w, dtype=float)[..., None] / span - c) / dlt)
    one = np.ones(a.shape[:-1] + (1,))
    return np.concatenate([one, a], axis=-1), np.concatenate([0 * one, (1 - a * a) / (dlt * span)], axis=-1)


def nn_initial_weights(hidden: int, span, d_plus0, d_minus0) -> tuple[np.ndarray, np.ndarray]:
    r"""Initial output weights (per joint, shape (n, K)) of the NN deadzone compensator:
    least-squares fits on [−3a, 3a] (a the joint's span) of NN I to
    sat_d(w) = min(d⁺₀, max(d⁻₀, w)) and of NN II to the fixed inverse's offset d⁺₀ (w > 0),
    d⁻₀ (w < 0), so that at t = 0 the precompensator is a smoothed inverse (3.2) on the
    guesses d±₀."""
    span, dp, dm = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, dtype=float)) for v in (span, d_plus0, d_minus0)))
    W = np.empty((dp.size, hidden + 1))
    Wi = np.empty((dp.size, hidden + 1))
    for j in range(dp.size):
        w = np.linspace(-3 * span[j], 3 * span[j], 1201)
        phi, _ = nn_features(w, hidden, span[j])
        W[j] = np.linalg.lstsq(phi, np.clip(w, dm[j], dp[j]), rcond=None)[0]
        Wi[j] = np.linalg.lstsq(phi, np.where(w > 0, dp[j], np.where(w < 0, dm[j], 0.0)), rcond=None)[0]
    return W, Wi


def nn_deadzone(tau, e, ed, dt, cfg_values: dict, hidden: int, every: int = 1):
    r"""Plain reference of the NN deadzone precompensator over samples (axis 0, one per step).

    ``cfg_values``: per-joint arrays ``lam, T, S, k1, k2, span, d_plus0, d_minus0``.
    Returns ``(u, W, Wi)``: the command and the weights (shape (K, n, hidden + 1)) used
    at each sample; the tuning laws as in :func:`neuroadapt._kernels.actuators.nn_dz`
    (NN I's Jacobian at the command u, the factor 1 − ρ the estimated slope of the deadzone).
    """
    v = cfg_values
    tau, e, ed = (np.asarray(a, dtype=float) for a in (tau, e, ed))
    W, Wi = nn_initial_weights(hidden, v["span"], v["d_plus0"], v["d_minus0"])
    n = tau.shape[1]
    u = np.empty_like(tau)
    Ws, Wis = np.empty((tau.shape[0], n, hidden + 1)), np.empty((tau.shape[0], n, hidden + 1))
    h = every * dt
    W_next, Wi_next = W.copy(), Wi.copy()
    for k in range(tau.shape[0]):
        if k % every == 0:  # the update computed at the last update instant takes effect
            W, Wi = W_next.copy(), Wi_next.copy()
        Ws[k], Wis[k] = W, Wi
        for j in range(n):
            sig, _ = nn_features(tau[k, j], hidden, v["span"][j])
            phi = Wi[j] @ sig
            u[k, j] = tau[k, j] + phi
            if k % every == 0:
                _, dsig = nn_features(u[k, j], hidden, v["span"][j])  # NN I's Jacobian at u
                r = ed[k, j] + v["lam"][j] * e[k, j]
                rho = W[j] @ dsig
                nwi = np.linalg.norm(Wi[j])
                Wi_next[j] = Wi[j] + h * v["T"][j] * (-sig * r * (1.0 - rho) - v["k1"][j] * abs(r) * Wi[j]
                                                       - v["k2"][j] * abs(r) * nwi * Wi[j])
                W_next[j] = W[j] + h * v["S"][j] * (-dsig * phi * r - v["k1"][j] * abs(r) * W[j])
    return u, Ws, Wis


def widths(ap: np.ndarray, t, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Deadzone widths d⁺(t), d⁻(t), shape (len(t), n), of a packed actuator array."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    dp = np.zeros((t.size, n))
    dm = np.zeros((t.size, n))
    for i, ti in enumerate(t):
        for j in range(n):
            dp[i, j], dm[i, j] = _k.widths(ap, ti, j, n)
    return dp, dm


# ---- configuration of the chain elements ---------------------------------------------------
PerJoint = float | list[float]
ElementName = Literal["saturation", "backlash", "backlash_inverse", "adaptive_backlash_inverse", "deadband",
                      "delay", "smooth_deadzone", "adaptive_deadzone_inverse", "nn_deadzone"]


class Saturation(Config):
    """Torque limit |u| ≤ u_max per joint (used if ``"saturation"`` is in the chain)."""

    u_max: PerJoint | None = Field(
        None, description="Limit u_max > 0 [N m], a number or one per joint (default: a chain model's "
                          "effort limits if its file has them, else 20).")


class Backlash(Config):
    """Backlash (play) of total width b per joint (used if ``"backlash"`` is in the chain)."""

    width: PerJoint = Field(0.05, description="Play width b ≥ 0 [N m], a number or one per joint.")
    initial: PerJoint = Field(0.0, description="Output v before t = 0 [N m].")


class BacklashInverse(Config):
    """Backlash inverse u = τ ± b/2 (used if ``"backlash_inverse"`` is in the chain)."""

    width: PerJoint = Field(0.05, description="Assumed play width b ≥ 0 [N m].")


class AdaptiveBacklashInverse(Config):
    """Adaptive backlash inverse (Tao & Kokotović; used if ``"adaptive_backlash_inverse"``
    is in the chain): u = τ + ŝ b̂/2 with the play estimated online, ḃ̂ = −(γ/2) ŝ r,
    r = ė + λ e, e = q − q_d; ŝ = ±1 the direction of τ (held while τ is), b̂ projected
    onto [b_min, b_max]; one Euler step per fine step (per controller period when
    sampled); b̂ is recorded with the run (``Result.states["b_hat"]``), docs/conventions.md §3.5."""

    initial: PerJoint = Field(0.0, description="Initial estimate b̂(0) [N m], in [b_min, b_max].")
    b_min: PerJoint = Field(0.0, description="Projection lower bound b_min ≥ 0 [N m].")
    b_max: PerJoint = Field(1.0, description="Projection upper bound b_max ≥ b_min [N m].")
    gamma: PerJoint = Field(20.0, description="Adaptation gain γ ≥ 0 [N m / rad] (0: the fixed inverse at b̂(0)).")
    lam: PerJoint = Field(5.0, description="λ > 0 of the adaptation signal r = ė + λ e [1/s].")


class Predictor(Config):
    """Delay predictor (``enabled``): the law is fed x̂(t + τ̂_d), the nominal plant
    integrated from the sensed state over the assumed delay τ̂_d with the torques
    already commanded (docs/conventions.md §3.4; :mod:`neuroadapt._kernels.predictor`).
    Continuous controllers only (``controller.period`` unset), ``simulation.method = 'rk4'``."""

    enabled: bool = Field(False, description="Feed the law the predicted state x̂(t + τ̂_d).")
    delay: float | None = Field(None, description="Assumed delay τ̂_d ≥ 0 [s], a multiple of simulation.dt, "
                                                  "at most simulation.horizon (default: actuator.delay.delay, "
                                                  "which must then be the same on every joint).")


class Deadband(Config):
    """Hysteresis-free deadband of half-width w around c (used if ``"deadband"`` is in the chain)."""

    width: PerJoint = Field(0.1, description="Half-width w ≥ 0 [N m].")
    center: PerJoint = Field(0.0, description="Band centre c [N m].")


class Delay(Config):
    """Input (transport) delay τ_d, a whole number of steps dt (``"delay"`` in the chain)."""

    delay: PerJoint = Field(0.0, description="Delay τ_d ≥ 0 [s], a multiple of simulation.dt, at most "
                                             "simulation.horizon.")


class SmoothDeadzone(Config):
    """Smooth deadzone approximation D_ε (analysis only; ``"smooth_deadzone"`` in the chain)."""

    d_plus: PerJoint = Field(0.35, description="d⁺ > 0 [N m].")
    d_minus: PerJoint = Field(-0.14, description="d⁻ < 0 [N m].")
    epsilon: PerJoint = Field(0.02, description="Smoothing ε > 0 [N m]; error ≤ ε ln 2.")


#: the projection box of the adaptive inverse by default: [0, BOX d̄⁺] and [BOX d̄⁻, 0]
BOX = 2.5
#: the NN compensator's span by default: SPAN max(d̄⁺, −d̄⁻)
SPAN = 3.0


class AdaptiveDeadzoneInverse(Config):
    """Adaptive deadzone inverse (Tao & Kokotović 1994): the inverse (3.2) on widths d̂⁺, d̂⁻
    estimated online, ḋ̂± = −γ χ± r, r = ė + λ e, projected onto [d±_min, d±_max]
    (``"adaptive_deadzone_inverse"`` in the chain, with ``actuator.inverse.enabled = false``)."""

    lam: PerJoint = Field(2.0, description="λ > 0 of its filtered error r = ė + λ e [1/s] (the law's α by "
                                           "choice; 2 as the thesis's adaptive law).")
    gamma: PerJoint = Field(5.0, description="Adaptation gain γ ≥ 0 [N m s / rad] (0: the fixed inverse on d±0).")
    d_plus0: PerJoint | None = Field(None, description="Initial estimate d̂⁺(0) [N m] (default: "
                                                       "actuator.inverse.dbar_plus, d̄⁺ of (3.2)).")
    d_minus0: PerJoint | None = Field(None, description="Initial estimate d̂⁻(0) [N m] (default: "
                                                        "actuator.inverse.dbar_minus, d̄⁻ of (3.2)).")
    d_plus_min: PerJoint = Field(0.0, description="Projection: lower bound of d̂⁺, ≥ 0 [N m].")
    d_plus_max: PerJoint | None = Field(None, description="Projection: upper bound of d̂⁺ [N m] "
                                                          f"(default {BOX} d̄⁺).")
    d_minus_min: PerJoint | None = Field(None, description="Projection: lower bound of d̂⁻ [N m] "
                                                           f"(default {BOX} d̄⁻).")
    d_minus_max: PerJoint = Field(0.0, description="Projection: upper bound of d̂⁻, ≤ 0 [N m].")


class NNDeadzone(Config):
    """NN deadzone precompensator (Selmic & Lewis 2000): u = τ + Ŵ_iᵀσ(τ), NN I Ŵᵀσ(u)
    estimating the deadzone's clipping part, both tuned online, Ŵ̇_i = −T σ(τ) r (1 − Ŵᵀσ'(u))
    − k1 T |r| Ŵ_i − k2 T |r| ‖Ŵ_i‖ Ŵ_i, Ŵ̇ = −S σ'(u) Ŵ_iᵀσ(τ) r − k1 S |r| Ŵ
    (``"nn_deadzone"`` in the chain, with ``actuator.inverse.enabled = false``;
    docs/conventions.md §3.3)."""

    lam: PerJoint = Field(2.0, description="λ > 0 of its filtered error r = ė + λ e [1/s].")
    T: PerJoint = Field(100.0, description="Tuning gain T ≥ 0 of the compensator NN II.")
    S: PerJoint = Field(10.0, description="Tuning gain S ≥ 0 of the estimator NN I.")
    k1: PerJoint = Field(0.01, description="Leakage k1 ≥ 0 (both networks, times |r|).")
    k2: PerJoint = Field(0.01, description="Leakage k2 ≥ 0 of NN II (times |r| ‖Ŵ_i‖).")
    d_plus0: PerJoint | None = Field(None, description="Width guess d⁺₀ > 0 the initial weights are fitted to "
                                                       "[N m] (default actuator.inverse.dbar_plus).")
    d_minus0: PerJoint | None = Field(None, description="Width guess d⁻₀ < 0 the initial weights are fitted to "
                                                        "[N m] (default actuator.inverse.dbar_minus).")
    span: PerJoint | None = Field(None, description="The hidden units' centres cover [−span, span] of τ [N m] "
                                                    f"(default {SPAN} max(d̄⁺, −d̄⁻)).")
    hidden: Annotated[int, Field(ge=2, le=100)] = Field(
        10, description="Hidden tanh units per network (centres evenly over [−span, span]), plus a bias unit.")


ELEMENTS: dict[str, tuple[int, type[Config], tuple[str, ...]]] = {
    "saturation": (_k.EL_SATURATION, Saturation, ("u_max",)),
    "backlash": (_k.EL_BACKLASH, Backlash, ("width", "initial")),
    "backlash_inverse": (_k.EL_BACKLASH_INVERSE, BacklashInverse, ("width",)),
    "adaptive_backlash_inverse": (_k.EL_ADAPTIVE_BACKLASH_INVERSE, AdaptiveBacklashInverse,
                                  ("b_min", "b_max", "gamma", "lam", "initial")),
    "deadband": (_k.EL_DEADBAND, Deadband, ("width", "center")),
    "delay": (_k.EL_DELAY, Delay, ("delay",)),
    "smooth_deadzone": (_k.EL_SMOOTH_DEADZONE, SmoothDeadzone, ("d_plus", "d_minus", "epsilon")),
    "adaptive_deadzone_inverse": (_k.EL_ADAPTIVE_DZ_INVERSE, AdaptiveDeadzoneInverse,
                                  ("lam", "gamma", "d_plus_min", "d_plus_max", "d_minus_min", "d_minus_max",
                                   "d_plus0", "d_minus0")),
    "nn_deadzone": (_k.EL_NN_DZ, NNDeadzone, ("lam", "T", "S", "k1", "k2", "span", "d_plus0", "d_minus0")),
}
STATEFUL = ("backlash", "backlash_inverse", "adaptive_backlash_inverse", "delay", "adaptive_deadzone_inverse",
            "nn_deadzone")
#: the chain elements that compensate the deadzone (3.1) in place of the fixed inverse (3.2)
DEADZONE_COMPENSATORS = ("adaptive_deadzone_inverse", "nn_deadzone")
_SIGN = {("saturation", "u_max"): "gt", ("backlash", "width"): "ge", ("backlash_inverse", "width"): "ge",
         ("adaptive_backlash_inverse", "b_min"): "ge", ("adaptive_backlash_inverse", "gamma"): "ge",
         ("adaptive_backlash_inverse", "lam"): "gt",
         ("deadband", "width"): "ge", ("delay", "delay"): "ge", ("smooth_deadzone", "d_plus"): "gt",
         ("smooth_deadzone", "d_minus"): "lt", ("smooth_deadzone", "epsilon"): "gt",
         ("adaptive_deadzone_inverse", "lam"): "gt", ("adaptive_deadzone_inverse", "gamma"): "ge",
         ("adaptive_deadzone_inverse", "d_plus_min"): "ge", ("adaptive_deadzone_inverse", "d_minus_max"): "le",
         ("nn_deadzone", "lam"): "gt", ("nn_deadzone", "T"): "ge", ("nn_deadzone", "S"): "ge",
         ("nn_deadzone", "k1"): "ge", ("nn_deadzone", "k2"): "ge", ("nn_deadzone", "d_plus0"): "gt",
         ("nn_deadzone", "span"): "gt",
         ("nn_deadzone", "d_minus0"): "lt"}


def per_joint(value: PerJoint, n: int, path: str) -> np.ndarray:
    """A number (every joint) or a list of n numbers, as an array of shape (n,)."""
    if type(value) is float:  # the common case, without numpy's conversions
        return np.array([value] * n)
    a = np.atleast_1d(np.asarray(value, dtype=float))
    if a.size == 1:
        return np.full(n, float(a[0]))
    if a.shape != (n,):
        raise ValueError(f"{path} = {value} must be a number or a list of {n} entries (one per joint)")
    return a


#: the saturation's limit when neither the scenario nor the model gives one [N m]
U_MAX = 20.0


def element_values(actuator, name: str, n: int, effort_limits=None) -> list[np.ndarray]:
    """The per-joint parameters of chain element ``name``, each of shape (n,).  An unset
    saturation limit is the plant's ``effort_limits`` (a chain model's), else :data:`U_MAX`."""
    cfg = getattr(actuator, name)
    out = []
    for f in ELEMENTS[name][2]:
        v = getattr(cfg, f)
        if v is None and name == "saturation":
            v = list(effort_limits) if effort_limits is not None else U_MAX
        elif v is None:  # a compensator's default from the inverse bounds d̄± of (3.2)
            inv = actuator.inverse
            dbp = per_joint(inv.dbar_plus, n, "actuator.inverse.dbar_plus")
            dbm = per_joint(inv.dbar_minus, n, "actuator.inverse.dbar_minus")
            v = {"d_plus0": dbp, "d_minus0": dbm, "d_plus_max": BOX * dbp, "d_minus_min": BOX * dbm,
                 "span": SPAN * np.maximum(dbp, -dbm)}[f]
        out.append(per_joint(v, n, f"actuator.{name}.{f}"))
    return out


def check_chain(actuator, n: int, dt: float, horizon: float, effort_limits=None) -> None:
    """Validate the chain: known, unique elements; per-joint shapes; signs; delays on the
    grid and at most the horizon (the delay line holds τ_d / dt + 1 samples per joint)."""
    chain = list(actuator.chain)
    dup = sorted({c for c in chain if chain.count(c) > 1})
    if dup:
        raise ValueError(f"actuator.chain = {chain} names {', '.join(dup)} more than once "
                         "(each element at most once)")
    for name in chain:
        _, _, fields = ELEMENTS[name]
        cfg = getattr(actuator, name)
        for f, a in zip(fields, element_values(actuator, name, n, effort_limits)):
            path = f"actuator.{name}.{f}"
            rule = _SIGN.get((name, f))
            ok = {"gt": a > 0, "ge": a >= 0, "lt": a < 0, "le": a <= 0, None: np.ones(n, bool)}[rule]
            if not np.all(ok):
                need = {"gt": "> 0", "ge": ">= 0", "lt": "< 0", "le": "<= 0"}[rule]
                shown = (getattr(cfg, f) if getattr(cfg, f) is not None else
                         f"{a.tolist()} (the model's effort limits)" if name == "saturation" else
                         f"{a.tolist()} (from actuator.inverse)")
                raise ValueError(f"{path} = {shown} must be {need}")
            if name == "delay":
                if np.any(a > horizon):
                    raise ValueError(f"{path} = {getattr(cfg, f)} s must not exceed simulation.horizon = "
                                     f"{horizon:g} s")
                m = np.round(a / dt)
                if np.any(np.abs(m * dt - a) > 1e-9 * np.maximum(a, dt)):
                    raise ValueError(f"{path} = {getattr(cfg, f)} s must be a whole number of steps "
                                     f"simulation.dt = {dt:g} s")
        if name == "adaptive_backlash_inverse":
            lo, hi, _, _, b0 = element_values(actuator, name, n)
            if np.any(hi < lo):
                raise ValueError(f"actuator.{name}.b_max = {cfg.b_max} must be >= b_min = {cfg.b_min}")
            if np.any((b0 < lo) | (b0 > hi)):
                raise ValueError(f"actuator.{name}.initial = {cfg.initial} must lie in [b_min, b_max] = "
                                 f"[{cfg.b_min}, {cfg.b_max}]")

    comp = [c for c in chain if c in DEADZONE_COMPENSATORS]
    if len(comp) > 1:
        raise ValueError(f"actuator.chain = {chain} has {len(comp)} deadzone compensators ({', '.join(comp)}); "
                         "at most one is allowed")
    if comp and actuator.inverse.enabled:
        raise ValueError(f"actuator.chain has {comp[0]}, which replaces the fixed inverse deadzone (3.2): "
                         "set actuator.inverse.enabled = false")
    if "adaptive_deadzone_inverse" in chain:
        vals = dict(zip(ELEMENTS["adaptive_deadzone_inverse"][2],
                        element_values(actuator, "adaptive_deadzone_inverse", n)))
        for side in ("plus", "minus"):
            lo, hi, x0 = vals[f"d_{side}_min"], vals[f"d_{side}_max"], vals[f"d_{side}0"]
            if not np.all((lo <= x0) & (x0 <= hi)):
                cfg = actuator.adaptive_deadzone_inverse
                raise ValueError(f"actuator.adaptive_deadzone_inverse.d_{side}0 = {getattr(cfg, f'd_{side}0')} "
                                 f"must lie in [d_{side}_min, d_{side}_max] = [{getattr(cfg, f'd_{side}_min')}, "
                                 f"{getattr(cfg, f'd_{side}_max')}] (the projection's box)")



def predictor_delay(actuator, n: int, dt: float) -> float:
    """The predictor's assumed delay τ̂_d [s]: ``actuator.predictor.delay``, or the
    delay element's (equal on every joint)."""
    pr = actuator.predictor
    if pr.delay is not None:
        return float(pr.delay)
    if "delay" not in actuator.chain:
        raise ValueError("actuator.predictor.delay is unset and actuator.chain has no 'delay': set "
                         "actuator.predictor.delay (the assumed delay τ̂_d [s]) or add 'delay' to the chain")
    d = per_joint(actuator.delay.delay, n, "actuator.delay.delay")
    if np.any(d != d[0]):
        raise ValueError(f"actuator.delay.delay = {actuator.delay.delay} differs between joints: set "
                         "actuator.predictor.delay (one assumed delay for all joints)")
    return float(d[0])


def check_predictor(actuator, n: int, dt: float, horizon: float, period, method: str) -> None:
    """Validate ``actuator.predictor`` (when enabled): a continuous controller on the RK4
    grid, τ̂_d ≥ 0, a whole number of steps dt, at most the horizon."""
    if not actuator.predictor.enabled:
        return
    if period is not None:
        raise ValueError(f"actuator.predictor.enabled = true needs a continuous controller; "
                         f"controller.period = {period:g} s is set (unset it, or turn the predictor off)")
    if method != "rk4":
        raise ValueError(f"actuator.predictor needs simulation.method = 'rk4' (it integrates on the fixed "
                         f"grid), not {method!r}")
    d = predictor_delay(actuator, n, dt)
    shown = actuator.predictor.delay if actuator.predictor.delay is not None else d
    if d < 0:
        raise ValueError(f"actuator.predictor.delay = {shown} must be >= 0")
    if d > horizon:
        raise ValueError(f"actuator.predictor.delay = {shown} s must not exceed simulation.horizon = {horizon:g} s")
    m = round(d / dt)
    if abs(m * dt - d) > 1e-9 * max(d, dt):
        raise ValueError(f"actuator.predictor.delay = {shown} s must be a whole number of steps "
                         f"simulation.dt = {dt:g} s")



def recorded(actuator, n: int) -> dict[str, tuple[int, tuple[int, ...]]]:
    """The compensator estimates the loop records, by name: (offset in ``hs[1:]``, shape).

    ``d_plus_hat``, ``d_minus_hat`` (n,): the adaptive inverse's widths; ``nn_dz_W_hat``
    (n, K) NN I and ``nn_dz_Wi_hat`` (n, K) NN II: the NN compensator's output weights
    (K = hidden + 1, the bias unit first); ``b_hat`` (n,): the adaptive backlash inverse's
    play.  Each is the estimate used over the step that starts at the sample."""
    out: dict[str, tuple[int, tuple[int, ...]]] = {}
    o = 0
    for name in actuator.chain:
        if name == "adaptive_backlash_inverse":
            out["b_hat"] = (o, (n,))
            o += n
        elif name == "adaptive_deadzone_inverse":
            out["d_plus_hat"], out["d_minus_hat"] = (o, (n,)), (o + n, (n,))
            o += 2 * n
        elif name == "nn_deadzone":
            K = actuator.nn_deadzone.hidden + 1
            out["nn_dz_W_hat"], out["nn_dz_Wi_hat"] = (o, (n, K)), (o + n * K, (n, K))
            o += 2 * n * K
    return out


def recorded_size(actuator, n: int) -> int:
    """R, the number of recorded estimates (``hs[1:1 + R]``)."""
    return sum(int(np.prod(shape)) for _, shape in recorded(actuator, n).values())


def pack_chain(actuator, n: int, dt: float, effort_limits=None, period: float | None = None
               ) -> tuple[list[float], np.ndarray]:
    """The chain block of ``ap`` and the chain's initial state (``hs[0] = 0`` included).

    The state at t = 0: backlash outputs at their ``initial`` values, delay buffers 0
    (nothing was commanded before t = 0), backlash inverses not yet started (the
    adaptive one's estimates at ``initial``), the predictor's torque ring 0; the deadzone
    compensators' estimates (recorded, in ``hs[1:1 + R]``, and their pending updates) at
    their initial values.  ``period``: a sampled controller's T_s, at which the adaptive
    elements adapt (every step dt without one).
    """
    predictor = actuator.predictor.enabled
    block: list[float] = [float(len(actuator.chain) + predictor)]
    rec = recorded(actuator, n)
    init: list[float] = [0.0] * (1 + recorded_size(actuator, n))
    m_up = 1 if period is None else int(round(period / dt))
    for name in actuator.chain:
        code = ELEMENTS[name][0]
        vals = element_values(actuator, name, n, effort_limits)
        if name == "adaptive_deadzone_inverse":
            v = dict(zip(ELEMENTS[name][2], vals))
            ro = 1 + rec["d_plus_hat"][0]
            init[ro:ro + 2 * n] = [*v["d_plus0"], *v["d_minus0"]]
            params = [x for f in ELEMENTS[name][2][:6] for x in v[f]] + [float(m_up), m_up * dt, float(ro)]
            block += [float(code), float(len(init)), float(len(params)), *params]
            init += [*v["d_plus0"], *v["d_minus0"]]
            continue
        if name == "nn_deadzone":
            cfg = actuator.nn_deadzone
            v = dict(zip(ELEMENTS[name][2], vals))
            c, dlt = nn_grid(cfg.hidden)
            W, Wi = nn_initial_weights(cfg.hidden, v["span"], v["d_plus0"], v["d_minus0"])
            w0 = [*W.reshape(-1), *Wi.reshape(-1)]
            ro = 1 + rec["nn_dz_W_hat"][0]
            init[ro:ro + len(w0)] = w0
            params = ([x for f in ("lam", "T", "S", "k1", "k2", "span") for x in v[f]]
                      + [float(cfg.hidden + 1), dlt, float(m_up), m_up * dt, float(ro), *c])
            block += [float(code), float(len(init)), float(len(params)), *params]
            init += w0
            continue
        if name == "delay":
            steps = np.round(vals[0] / dt)
            length = int(steps.max()) + 1
            params = [*steps, float(length)]
            state = [0.0] * (n * length)
        elif name == "adaptive_backlash_inverse":
            ro = 1 + rec["b_hat"][0]
            init[ro:ro + n] = list(vals[4])
            params = [x for v in vals[:4] for x in v] + [float(m_up), m_up * dt, float(ro)]
            state = [0.0] * (2 * n) + list(vals[4]) + [0.0]
        else:
            params = [x for v in vals for x in v]
            state = {"backlash": list(vals[1]) if name == "backlash" else [],
                     "backlash_inverse": [0.0] * (2 * n + 1)}.get(name, [])
        block += [float(code), float(len(init)), float(len(params)), *params]
        init += state
    if predictor:
        m = int(round(predictor_delay(actuator, n, dt) / dt))
        block += [float(_k.EL_PREDICTOR), float(len(init)), 3.0, float(m), float(m + 1), dt]
        init += [0.0] * (n * (m + 1) + 7 * 2 * n + 7 * n)
    return block, np.array(init)
