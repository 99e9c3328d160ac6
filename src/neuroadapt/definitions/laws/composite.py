"""Composite adaptive control."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..._kernels import plants
from ..._kernels.laws import composite as kernel
from ._law import Context, Law, Leakage, NonNegFloat, PosFloat, matrix
from ._registry import register
from .adaptive import LEAK


@register
class Composite(Law):
    """Composite adaptive control (Slotine & Li 1989, thesis ref [8]).

    θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂ + Γ_pe Φ_Fᵀ (τ_F − Φ_F θ̂), with the filtered regressor Φ_F and
    torque τ_F of §3.3 ((3.5)–(3.17)) computed online without q̈:
    Φ_F = G(q, q̇) + h, ḣ = −p_F h − p_F G + R, h(0) = −G(q(0), q̇(0)), τ̇_F = −p_F τ_F + τ,
    where G θ = M q̇ and R θ = (C − Ṁ) q̇ + F_v q̇ + dz (a chain: + g, its 13 n parameters,
    :meth:`neuroadapt.definitions.models.Chain.filter_regressors`).
    """

    kind: Literal["composite"] = "composite"
    K: PosFloat = Field(5.0, description="Feedback gain k on r.")
    Gamma: NonNegFloat = Field(10.0, description="Tracking adaptation gain Γ.")
    Gamma_pe: NonNegFloat = Field(10.0, description="Prediction-error adaptation gain Γ_pe.")
    p_F: PosFloat = Field(10.0, description="Filter pole p_F of (3.5)–(3.6) [1/s].")
    sigma: NonNegFloat = Field(0.1, description="Leakage gain σ.")
    leakage: Leakage = Field("sigma_e", description="Leakage: none, sigma or sigma_e (σ‖e‖).")
    theta_hat0: list[float] | None = Field(None, description="Initial estimate θ̂(0) (default 0).")

    label = "Composite adaptive"
    colour = "#cc79a7"
    equations = "(3.5)–(3.17), Slotine & Li 1989"
    plants = ("one_link", "two_link", "chain")
    kernel = kernel
    gains = ("K",)
    estimates = "f = M q̈_r + C q̇_r + F_v q̇ + dz through Y θ̂ (5.5)"
    initial_fields = {"theta_hat": "theta_hat0"}

    def values(self, ctx: Context):
        return {"K": self.K, "Gamma": self.Gamma, "sigma": self.sigma, "leakage": LEAK[self.leakage],
                "p_F": self.p_F, "Gamma_pe": self.Gamma_pe}

    @staticmethod
    def _p(ctx: Context) -> int:
        """Length of θ̂: the closed forms' regressor columns, or 13 n on a chain."""
        return 13 * ctx.n if ctx.plant.kind == "chain" else plants.n_params(ctx.plant.code)

    def state_shapes(self, ctx: Context):
        n, p = ctx.n, self._p(ctx)
        return {"theta_hat": (p,), "h": (n, p), "tau_F": (n,)}

    def initial_state(self, ctx: Context):
        n, p = ctx.n, self._p(ctx)
        th = np.zeros(p) if self.theta_hat0 is None else matrix(self.theta_hat0, (p,), "theta_hat0")
        if ctx.plant.kind == "chain":
            G, _ = ctx.plant.model().filter_regressors(ctx.q0, ctx.qd0)
        else:
            G = np.zeros((n, p))
            R = np.zeros((n, p))
            plants.filter_regressors(ctx.plant.code, ctx.q0, ctx.qd0, G, R)
        return {"theta_hat": th, "h": -G, "tau_F": np.zeros(n)}

    def true_parameters(self, ctx: Context):
        """As :meth:`neuroadapt.definitions.laws.adaptive.Adaptive.true_parameters` (the chain's whole θ)."""
        m = ctx.plant.model()
        if ctx.plant.kind == "chain":
            return "theta_hat", m.theta
        return "theta_hat", (m.theta[:2] if ctx.plant.kind == "one_link" else m.theta[:5])

    def gain_on_r(self, states=None):
        return self.K
