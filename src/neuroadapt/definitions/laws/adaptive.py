"""Classical adaptive (Slotine–Li) control."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from ..._kernels.laws import _common
from ..._kernels.laws import adaptive as kernel
from ._law import Context, Law, Leakage, NonNegFloat, PosFloat
from ._registry import register

#: The kernels' leakage codes.
LEAK = {"none": _common.LEAK_NONE, "sigma": _common.LEAK_SIGMA, "sigma_e": _common.LEAK_SIGMA_E}


@register
class Adaptive(Law):
    """Classical adaptive (Slotine–Li) control, blocks AdaptiveControl / AdaptiveController.

    Two links: τ = −Y θ̂ − k r, θ̂̇ = Γ Yᵀ r − Γ ℓ θ̂ (5.6)–(5.7); one link:
    τ = −Y Φ̂ − K r, Φ̂̇ = Γ Yᵀ r − Γ σ Φ̂ (4.17)–(4.23) with Φ = [B, J].
    ℓ is the leakage: none (5.7), σ, or σ‖e‖ (the two-link block).  A chain: the same law
    with Y = −Y_SL(q, q̇, q̇_r, q̈_r) the chain's two-velocity regressor and θ̂ its 13 n
    parameters (:attr:`neuroadapt.definitions.models.Chain.theta`, docs/conventions.md §4.6).
    """

    kind: Literal["adaptive"] = "adaptive"
    K: PosFloat = Field(5.0, description="Feedback gain k on r (one link: 10).")
    Gamma: NonNegFloat = Field(10.0, description="Adaptation gain Γ.")
    sigma: NonNegFloat = Field(0.1, description="Leakage gain σ.")
    leakage: Leakage = Field("sigma_e", description="Leakage: none, sigma or sigma_e (σ‖e‖) (one link: sigma).")
    theta_hat0: list[float] | None = Field(None, description="Initial estimate θ̂(0) (default 0).")

    label = "Classical adaptive"
    colour = "#009e73"
    equations = "(4.23), (5.6)–(5.7)"
    plants = ("one_link", "two_link", "chain")
    kernel = kernel
    gains = ("K",)
    estimates = "f = M q̈_r + C q̇_r + F_v q̇ + dz (+ g on a chain) through Y θ̂ (5.5)"
    one_link_defaults = {"K": 10.0, "leakage": "sigma"}
    initial_fields = {"theta_hat": "theta_hat0", "Phi_hat": "theta_hat0"}  # Φ̂ on one link

    def values(self, ctx: Context):
        return {"K": self.K, "Gamma": self.Gamma, "sigma": self.sigma, "leakage": LEAK[self.leakage]}

    def _name(self, ctx: Context) -> str:
        return "Phi_hat" if ctx.n == 1 else "theta_hat"

    def state_shapes(self, ctx: Context):
        if ctx.plant.kind == "chain":
            return {"theta_hat": (13 * ctx.n,)}
        return {self._name(ctx): (2 if ctx.n == 1 else 7,)}

    def true_parameters(self, ctx: Context):
        """The true value of θ̂: [B, J] (one link), θ without dz (two links), the chain's
        whole θ (13 n).  On a chain only the base parameters (the identifiable combinations
        of θ) can converge, so ‖θ̂ − θ‖ need not go to 0 (docs/conventions.md)."""
        m = ctx.plant.model()
        if ctx.plant.kind == "one_link":
            return self._name(ctx), np.array([m.B, m.J])
        if ctx.plant.kind == "chain":
            return "theta_hat", m.theta
        return self._name(ctx), m.theta[:5]

    def gain_on_r(self, states=None):
        return self.K
